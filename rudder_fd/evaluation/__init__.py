"""The benchmark behind ``rudder-fd evaluate``: sets, runs, scoring and the report (docs/evaluation.md)."""
