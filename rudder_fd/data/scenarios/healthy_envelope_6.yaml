# healthy_envelope_6: hard manoeuvres combined, in waves -- one of six drawn at random (seed 20006)
# from the ranges of the operating envelope: heading changes of 20-180 deg every 40-150 s, half
# of them with a depth change (4-40 m), speed changes (1.5-2.5 m/s), current up to 0.4 m/s,
# Hs up to 2.5 m. The scripted missions above exercise one manoeuvre at a time; healthy data
# must also show them together (a 170 deg turn while climbing 15 m at 2.4 m/s in waves), or
# the predictor meets them first in a mission it monitors.
name: healthy_envelope_6
description: Heading changes up to 180 deg with depth and speed changes, 1.54-2.46 m/s, Hs 0.97 m, current 0.102 m/s
vehicle: sailfish210
duration_s: 900
start_depth_m: 34.0
mission:
  kind: schedule
  speed_mps: 1.54
  depth_m: 34.0
  heading_deg: 157.7
  schedule:
  - {t_s: 0.0, depth_m: 34.0, heading_deg: 157.7, speed_mps: 1.54}
  - {t_s: 31.7, heading_deg: 320.6, depth_m: 9.7}
  - {t_s: 130.7, heading_deg: 123.2}
  - {t_s: 200.5, heading_deg: 198.8, depth_m: 25.5}
  - {t_s: 315.3, heading_deg: 306.5, depth_m: 10.2, speed_mps: 2.46}
  - {t_s: 375.4, heading_deg: 131.4, depth_m: 31.8, speed_mps: 2.23}
  - {t_s: 450.6, heading_deg: 236.6, depth_m: 34.0, speed_mps: 2.06}
  - {t_s: 556.0, heading_deg: 38.1, depth_m: 23.9, speed_mps: 1.57}
  - {t_s: 651.4, heading_deg: 60.2, depth_m: 36.9}
  - {t_s: 750.3, heading_deg: 109.5, depth_m: 28.6}
  - {t_s: 867.2, heading_deg: 132.2}
environment:
  current: {speed_mps: 0.102, direction_deg: 64.7, variation_mps: 0.05, period_s: 1151}
  waves: {significant_height_m: 0.97, peak_period_s: 7.1, direction_deg: 16.6}
