# healthy_zigzag: a +-20 deg heading zigzag with a 30 s period about a straight track
# that turns back once.
# Exercises: the vertical fins swinging continuously between port and starboard, so
# yaw rate and yaw acceleration never settle -- the regime where prediction residuals
# are largest on healthy data.
name: healthy_zigzag
description: Zigzag of +-20 deg every 30 s about a straight track at 10 m, 2.0 m/s
vehicle: sailfish210
duration_s: 900
mission:
  kind: schedule
  speed_mps: 2.0
  depth_m: 10
  heading_deg: 0
  schedule:
    - {t_s: 0, heading_deg: 0}
    - {t_s: 450, heading_deg: 180}
  zigzag: {amplitude_deg: 20, period_s: 30}
environment:
  current: {speed_mps: 0.1, direction_deg: 45}
