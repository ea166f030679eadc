# healthy_envelope_4: hard manoeuvres combined, in waves -- one of six drawn at random (seed 20004)
# from the ranges of the operating envelope: heading changes of 20-180 deg every 40-150 s, half
# of them with a depth change (4-40 m), speed changes (1.5-2.5 m/s), current up to 0.4 m/s,
# Hs up to 2.5 m. The scripted missions above exercise one manoeuvre at a time; healthy data
# must also show them together (a 170 deg turn while climbing 15 m at 2.4 m/s in waves), or
# the predictor meets them first in a mission it monitors.
name: healthy_envelope_4
description: Heading changes up to 180 deg with depth and speed changes, 1.67-2.38 m/s, Hs 2.04 m, current 0.082 m/s
vehicle: sailfish210
duration_s: 900
start_depth_m: 15.3
mission:
  kind: schedule
  speed_mps: 2.38
  depth_m: 15.3
  heading_deg: 214.1
  schedule:
  - {t_s: 0.0, depth_m: 15.3, heading_deg: 214.1, speed_mps: 2.38}
  - {t_s: 34.9, heading_deg: 48.5, depth_m: 24.5}
  - {t_s: 161.4, heading_deg: 349.1}
  - {t_s: 295.4, heading_deg: 188.9, depth_m: 38.2, speed_mps: 1.67}
  - {t_s: 392.6, heading_deg: 114.4, depth_m: 34.3}
  - {t_s: 514.2, heading_deg: 181.9}
  - {t_s: 630.7, heading_deg: 156.3, depth_m: 22.2}
  - {t_s: 769.8, heading_deg: 237.5, depth_m: 37.9, speed_mps: 2.12}
  - {t_s: 870.0, heading_deg: 207.5, depth_m: 7.4, speed_mps: 2.02}
environment:
  current: {speed_mps: 0.082, direction_deg: 263.4, variation_mps: 0.05, period_s: 594}
  waves: {significant_height_m: 2.04, peak_period_s: 5.7, direction_deg: 211.5}
