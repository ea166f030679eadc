# healthy_mixed: an hour of turns, depth changes and speed changes in current and waves.
# Exercises: every healthy manoeuvre at once over a long mission, for counting false
# alarms per hour (DESIGN.md, "How results are counted").
name: healthy_mixed
description: One hour of turns, depth and speed changes in a 0.2 m/s current and Hs 1.0 m waves
vehicle: sailfish210
duration_s: 3600
mission:
  kind: schedule
  speed_mps: 2.0
  depth_m: 10
  heading_deg: 0
  schedule:
    - {t_s: 0, depth_m: 10, heading_deg: 0, speed_mps: 2.0}
    - {t_s: 200, heading_deg: 90}
    - {t_s: 400, depth_m: 20}
    - {t_s: 600, heading_deg: 270, speed_mps: 1.5}
    - {t_s: 850, depth_m: 8}
    - {t_s: 1050, heading_deg: 315}
    - {t_s: 1250, depth_m: 25, speed_mps: 2.5}
    - {t_s: 1500, heading_deg: 135}
    - {t_s: 1700, depth_m: 15, heading_deg: 180}
    - {t_s: 1950, speed_mps: 2.0}
    - {t_s: 2150, heading_deg: 45, depth_m: 30}
    - {t_s: 2450, heading_deg: 225}
    - {t_s: 2700, depth_m: 12, speed_mps: 1.5}
    - {t_s: 2950, heading_deg: 0}
    - {t_s: 3200, depth_m: 18, heading_deg: 90, speed_mps: 2.0}
environment:
  current: {speed_mps: 0.2, direction_deg: 60, variation_mps: 0.05, period_s: 900}
  waves: {significant_height_m: 1.0, peak_period_s: 7, direction_deg: 30}
