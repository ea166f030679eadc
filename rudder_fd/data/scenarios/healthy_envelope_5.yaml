# healthy_envelope_5: hard manoeuvres combined, in waves -- one of six drawn at random (seed 20005)
# from the ranges of the operating envelope: heading changes of 20-180 deg every 40-150 s, half
# of them with a depth change (4-40 m), speed changes (1.5-2.5 m/s), current up to 0.4 m/s,
# Hs up to 2.5 m. The scripted missions above exercise one manoeuvre at a time; healthy data
# must also show them together (a 170 deg turn while climbing 15 m at 2.4 m/s in waves), or
# the predictor meets them first in a mission it monitors.
name: healthy_envelope_5
description: Heading changes up to 180 deg with depth and speed changes, 1.87-2.48 m/s, Hs 2.06 m, current 0.049 m/s
vehicle: sailfish210
duration_s: 900
start_depth_m: 17.2
mission:
  kind: schedule
  speed_mps: 2.48
  depth_m: 17.2
  heading_deg: 111.9
  schedule:
  - {t_s: 0.0, depth_m: 17.2, heading_deg: 111.9, speed_mps: 2.48}
  - {t_s: 89.5, heading_deg: 268.5, depth_m: 7.5}
  - {t_s: 238.3, heading_deg: 75.9, depth_m: 38.7, speed_mps: 1.96}
  - {t_s: 388.1, heading_deg: 164.1}
  - {t_s: 461.2, heading_deg: 140.9}
  - {t_s: 521.1, heading_deg: 212.0}
  - {t_s: 619.7, heading_deg: 149.8, depth_m: 4.1, speed_mps: 1.87}
  - {t_s: 680.9, heading_deg: 223.0}
  - {t_s: 801.2, heading_deg: 199.0, depth_m: 22.9, speed_mps: 2.05}
  - {t_s: 883.5, heading_deg: 93.9}
environment:
  current: {speed_mps: 0.049, direction_deg: 279.9, variation_mps: 0.05, period_s: 1089}
  waves: {significant_height_m: 2.06, peak_period_s: 6.8, direction_deg: 34.3}
