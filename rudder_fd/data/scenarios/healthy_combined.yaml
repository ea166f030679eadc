# healthy_combined: turns and depth changes at the same time, for training.
# Exercises: the coupling of a turn with a dive or climb (roll, pitch and yaw all moving),
# which no other training mission shows; its headings, depths and times differ from
# healthy_mixed, the mission false alarms are counted on.
name: healthy_combined
description: Turns combined with dives and climbs (5-25 m) at 2.0 m/s, mild current
vehicle: sailfish210
duration_s: 900
start_depth_m: 12
mission:
  kind: schedule
  speed_mps: 2.0
  depth_m: 12
  heading_deg: 30
  schedule:
    - {t_s: 0, depth_m: 12, heading_deg: 30}
    - {t_s: 120, depth_m: 22, heading_deg: 150}
    - {t_s: 260, depth_m: 6, heading_deg: 300}
    - {t_s: 400, depth_m: 18, heading_deg: 200, speed_mps: 1.6}
    - {t_s: 540, depth_m: 25, heading_deg: 20, speed_mps: 2.2}
    - {t_s: 680, depth_m: 9, heading_deg: 250}
    - {t_s: 800, depth_m: 15, heading_deg: 110, speed_mps: 2.0}
environment:
  current: {speed_mps: 0.15, direction_deg: 200, variation_mps: 0.05, period_s: 700}
