"""AUV simulator: vehicle model, scenarios, guidance and fault injection."""
