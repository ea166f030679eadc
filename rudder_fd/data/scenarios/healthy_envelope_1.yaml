# healthy_envelope_1: hard manoeuvres combined, in waves -- one of six drawn at random (seed 20001)
# from the ranges of the operating envelope: heading changes of 20-180 deg every 40-150 s, half
# of them with a depth change (4-40 m), speed changes (1.5-2.5 m/s), current up to 0.4 m/s,
# Hs up to 2.5 m. The scripted missions above exercise one manoeuvre at a time; healthy data
# must also show them together (a 170 deg turn while climbing 15 m at 2.4 m/s in waves), or
# the predictor meets them first in a mission it monitors.
name: healthy_envelope_1
description: Heading changes up to 180 deg with depth and speed changes, 1.79-2.35 m/s, Hs 1.94 m, current 0.059 m/s
vehicle: sailfish210
duration_s: 900
start_depth_m: 11.3
mission:
  kind: schedule
  speed_mps: 2.24
  depth_m: 11.3
  heading_deg: 207.3
  schedule:
  - {t_s: 0.0, depth_m: 11.3, heading_deg: 207.3, speed_mps: 2.24}
  - {t_s: 86.0, heading_deg: 309.8, depth_m: 35.1}
  - {t_s: 142.4, heading_deg: 151.9}
  - {t_s: 198.8, heading_deg: 308.6, depth_m: 11.5}
  - {t_s: 257.9, heading_deg: 188.3}
  - {t_s: 351.9, heading_deg: 138.5, depth_m: 16.7, speed_mps: 1.79}
  - {t_s: 476.9, heading_deg: 233.5, speed_mps: 2.25}
  - {t_s: 566.0, heading_deg: 44.6, speed_mps: 2.35}
  - {t_s: 689.6, heading_deg: 332.4, depth_m: 4.3, speed_mps: 1.97}
  - {t_s: 818.9, heading_deg: 12.1, depth_m: 30.1}
environment:
  current: {speed_mps: 0.059, direction_deg: 286.8, variation_mps: 0.05, period_s: 510}
  waves: {significant_height_m: 1.94, peak_period_s: 7.5, direction_deg: 162.5}
