# healthy_envelope_2: hard manoeuvres combined, in waves -- one of six drawn at random (seed 20002)
# from the ranges of the operating envelope: heading changes of 20-180 deg every 40-150 s, half
# of them with a depth change (4-40 m), speed changes (1.5-2.5 m/s), current up to 0.4 m/s,
# Hs up to 2.5 m. The scripted missions above exercise one manoeuvre at a time; healthy data
# must also show them together (a 170 deg turn while climbing 15 m at 2.4 m/s in waves), or
# the predictor meets them first in a mission it monitors.
name: healthy_envelope_2
description: Heading changes up to 180 deg with depth and speed changes, 1.76-2.39 m/s, Hs 2.17 m, current 0.138 m/s
vehicle: sailfish210
duration_s: 900
start_depth_m: 36.6
mission:
  kind: schedule
  speed_mps: 2.19
  depth_m: 36.6
  heading_deg: 75.3
  schedule:
  - {t_s: 0.0, depth_m: 36.6, heading_deg: 75.3, speed_mps: 2.19}
  - {t_s: 81.5, heading_deg: 242.7, depth_m: 6.2}
  - {t_s: 212.7, heading_deg: 143.9, depth_m: 15.3}
  - {t_s: 343.0, heading_deg: 54.4}
  - {t_s: 433.3, heading_deg: 28.1, speed_mps: 1.94}
  - {t_s: 502.4, heading_deg: 137.9, depth_m: 13.2, speed_mps: 1.76}
  - {t_s: 605.6, heading_deg: 39.5, depth_m: 17.0, speed_mps: 2.12}
  - {t_s: 743.8, heading_deg: 261.7}
  - {t_s: 802.4, heading_deg: 209.0}
  - {t_s: 882.5, heading_deg: 50.0, speed_mps: 2.39}
environment:
  current: {speed_mps: 0.138, direction_deg: 262.2, variation_mps: 0.05, period_s: 1050}
  waves: {significant_height_m: 2.17, peak_period_s: 7.8, direction_deg: 172.3}
