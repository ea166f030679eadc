# healthy_turns: heading steps of 45 to 180 deg, both ways, at constant depth and speed.
# Exercises: large rudder (top / bottom fin) commands, yaw and roll transients and the
# sway-yaw coupling the predictor must learn so that turns do not raise false alarms.
name: healthy_turns
description: Heading steps of 45-180 deg to port and starboard at 10 m, 2.0 m/s
vehicle: sailfish210
duration_s: 900
mission:
  kind: schedule
  speed_mps: 2.0
  depth_m: 10
  heading_deg: 0
  schedule:
    - {t_s: 0, heading_deg: 0}
    - {t_s: 90, heading_deg: 45}     # +45 (to starboard)
    - {t_s: 180, heading_deg: 135}   # +90
    - {t_s: 270, heading_deg: 315}   # +180
    - {t_s: 380, heading_deg: 225}   # -90 (to port)
    - {t_s: 470, heading_deg: 180}   # -45
    - {t_s: 560, heading_deg: 0}     # -180
    - {t_s: 670, heading_deg: 60}    # +60
    - {t_s: 760, heading_deg: 300}   # -120
environment:
  current: {speed_mps: 0.1, direction_deg: 45}
