# healthy_survey: the default scenario and the base of the generated fault scenarios
# (deflection_<fin>_<dir>, jam_<fin>, blade_off_<fin>, loe_<fin>).
# Exercises: a plain lawnmower survey at constant depth and speed -- long straight legs
# with 180 deg turns at their ends -- in a mild current and calm water. Healthy data to
# train on and the quiet background the fault scenarios disturb.
name: healthy_survey
description: Lawnmower survey at 10 m and 2.0 m/s, 300 m legs 40 m apart, mild current
vehicle: sailfish210
duration_s: 1200
mission:
  kind: lawnmower
  speed_mps: 2.0
  depth_m: 10
  heading_deg: 0
  leg_length_m: 300
  spacing_m: 40
  legs: 6
environment:
  current: {speed_mps: 0.1, direction_deg: 45}
  waves: {significant_height_m: 0}
