# healthy_rough: the lawnmower survey shallow, in a strong varying current and waves.
# Exercises: wave-induced pitch, roll and heave at 5 m depth (Hs 1.5 m, Tp 8 s) and a
# 0.4 m/s current varying by 0.1 m/s -- disturbances the threshold must absorb without
# calling them faults.
name: healthy_rough
description: Lawnmower at 5 m in waves (Hs 1.5 m, Tp 8 s) and a 0.4 m/s varying current
vehicle: sailfish210
duration_s: 1200
mission:
  kind: lawnmower
  speed_mps: 2.0
  depth_m: 5
  heading_deg: 0
  leg_length_m: 300
  spacing_m: 40
  legs: 6
environment:
  current: {speed_mps: 0.4, direction_deg: 120, variation_mps: 0.1, period_s: 600}
  waves: {significant_height_m: 1.5, peak_period_s: 8, direction_deg: 200}
