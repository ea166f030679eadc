# healthy_envelope_3: hard manoeuvres combined, in waves -- one of six drawn at random (seed 20003)
# from the ranges of the operating envelope: heading changes of 20-180 deg every 40-150 s, half
# of them with a depth change (4-40 m), speed changes (1.5-2.5 m/s), current up to 0.4 m/s,
# Hs up to 2.5 m. The scripted missions above exercise one manoeuvre at a time; healthy data
# must also show them together (a 170 deg turn while climbing 15 m at 2.4 m/s in waves), or
# the predictor meets them first in a mission it monitors.
name: healthy_envelope_3
description: Heading changes up to 180 deg with depth and speed changes, 1.67-2.37 m/s, Hs 2.29 m, current 0.299 m/s
vehicle: sailfish210
duration_s: 900
start_depth_m: 25.4
mission:
  kind: schedule
  speed_mps: 2.37
  depth_m: 25.4
  heading_deg: 136.9
  schedule:
  - {t_s: 0.0, depth_m: 25.4, heading_deg: 136.9, speed_mps: 2.37}
  - {t_s: 67.0, heading_deg: 273.8, depth_m: 36.5}
  - {t_s: 156.5, heading_deg: 345.1, depth_m: 20.3, speed_mps: 1.67}
  - {t_s: 273.0, heading_deg: 16.9}
  - {t_s: 385.2, heading_deg: 282.1, depth_m: 12.3, speed_mps: 2.26}
  - {t_s: 464.4, heading_deg: 217.2, depth_m: 9.5}
  - {t_s: 604.6, heading_deg: 251.2}
  - {t_s: 671.8, heading_deg: 106.4, depth_m: 24.7, speed_mps: 1.84}
  - {t_s: 796.0, heading_deg: 11.9}
  - {t_s: 850.6, heading_deg: 294.0, depth_m: 37.9}
environment:
  current: {speed_mps: 0.299, direction_deg: 17.8, variation_mps: 0.05, period_s: 963}
  waves: {significant_height_m: 2.29, peak_period_s: 8.9, direction_deg: 273.3}
