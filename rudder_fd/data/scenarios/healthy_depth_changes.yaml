# healthy_depth_changes: depth steps 5 -> 20 -> 10 -> 30 m on a constant heading.
# Exercises: large port / starboard (horizontal) fin commands, pitch transients, dives
# and climbs, and the heave-pitch coupling, so depth changes do not raise false alarms.
name: healthy_depth_changes
description: Depth steps 5 -> 20 -> 10 -> 30 m on a constant heading, 2.0 m/s
vehicle: sailfish210
duration_s: 900
start_depth_m: 5
mission:
  kind: schedule
  speed_mps: 2.0
  depth_m: 5
  heading_deg: 90
  schedule:
    - {t_s: 0, depth_m: 5}
    - {t_s: 180, depth_m: 20}
    - {t_s: 400, depth_m: 10}
    - {t_s: 600, depth_m: 30}
environment:
  current: {speed_mps: 0.1, direction_deg: 45}
