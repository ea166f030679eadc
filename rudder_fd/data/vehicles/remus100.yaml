# REMUS 100 (Hydroid), after T. Prestero, "Verification of a six-degree of freedom simulation
# model for the REMUS autonomous underwater vehicle", MSc thesis, MIT / WHOI, 2001.
# Hydrodynamic signs as in Fossen (2011): the force on the vehicle is coefficient * term.
# Lines marked "assumed" are ours, not Prestero's.
name: remus100
description: REMUS 100 (Prestero 2001), cross fins
source: Prestero 2001, MIT MSc thesis, Tables 4.1-4.9 and Appendix
hull:
  mass_kg: 30.48              # Prestero Table 4.1 (W = 299 N)
  buoyancy_n: 306.0           # Prestero Table 4.1
  length_m: 1.33
  diameter_m: 0.191
  rho_kgm3: 1030.0            # Prestero's sea water
  cg_m: [0.0, 0.0, 0.0196]    # z_g relative to the CB (m)
  inertia_kgm2: [0.177, 3.45, 3.45]
added_mass:
  X_udot: -0.930              # kg
  Y_vdot: -35.5               # kg
  Z_wdot: -35.5               # kg
  K_pdot: -0.0141             # kg m^2
  M_qdot: -4.88               # kg m^2
  N_rdot: -4.88               # kg m^2
  Y_rdot: 1.93                # kg m
  Z_qdot: -1.93               # kg m
  M_wdot: -1.93               # kg m
  N_vdot: 1.93                # kg m
damping:
  X_uu: -1.62                 # kg/m
  Y_vv: -131.0                # kg/m  (cross-flow drag)
  Z_ww: -131.0                # kg/m
  K_pp: -0.13                 # kg m^2  Prestero appendix (tuned to trials); table value -0.0013
  M_qq: -188.0                # kg m^2  Prestero appendix (tuned to trials); table value -9.40
  N_rr: -94.0                 # kg m^2  Prestero appendix (tuned to trials); table value -9.40
  Y_rr: 0.632                 # kg
  Z_qq: -0.632                # kg
  M_ww: 3.18                  # kg
  N_vv: -3.18                 # kg
  # Body lift (Prestero's Yuvl, Zuwl, Muwl, Nuvl). The Munk moment -(Z_wdot - X_udot) u w
  # = +34.6 u w comes from the added-mass Coriolis terms and the fins add -6.15 u w, so the
  # total M_uw = -4.47 + 34.6 - 6.15 = +24.0 kg as in Prestero's combined table.
  Y_uv: -28.6                 # kg/m
  Z_uw: -28.6                 # kg/m
  M_uw: -4.47                 # kg
  N_uv: 4.47                  # kg
  X_u: -0.1                   # kg/s   assumed, low-speed linear damping
  Y_v: -1.0                   # kg/s   assumed
  Z_w: -1.0                   # kg/s   assumed
  K_p: -0.05                  # N m s  assumed
  M_q: -0.5                   # N m s  assumed
  N_r: -0.5                   # N m s  assumed
fins:
  layout: cross
  x_m: -0.638                 # Prestero x_fin
  radius_m: 0.10              # assumed: centre of pressure 0.10 m off the axis (hull radius + half span)
  area_m2: 0.00665            # Prestero S_fin
  # Chosen so one fin pair gives Prestero's lumped Y_uudr = rho S C_La = 9.64 kg/m
  # (and M_uuds = x_fin * Z_uuds = -6.15 kg).
  lift_slope_per_rad: 1.407
  stall_deg: 30.0             # assumed soft-stall scale
  drag_cd0: 0.01              # assumed
  drag_k: 0.3                 # assumed induced-drag factor
  hinge_arm_m: 0.008          # assumed: centre of pressure aft of the fin shaft
  max_deg: 30.0               # assumed fin limit
  servo_time_constant_s: 0.08 # assumed
  servo_rate_deg_s: 60.0      # assumed
propeller:
  diameter_m: 0.15            # assumed
  kt0: 0.35                   # assumed open-water curve K_T = kt0 - kt_j J
  kt_j: 0.40
  kq0: 0.05                   # assumed K_Q = kq0 - kq_j J
  kq_j: 0.05
  wake_fraction: 0.1
  time_constant_s: 0.3
  n_max_rps: 30.0
servo:
  idle_a: 0.05
  load_a_per_nm: 15.0         # assumed: about 0.5 A at a 15 deg fin at 1.5 m/s
  speed_a_per_rad_s: 0.05
  start_a: 0.95               # start transient, about 1 A in all
  start_time_constant_s: 0.15
  stall_current_a: 2.5
  stall_error_deg: 2.0
  deadband_deg: 0.3
sensors:
  ahrs_attitude_noise_deg: 0.05
  ahrs_heading_noise_deg: 0.2
  ahrs_attitude_bias_deg: 0.1
  ahrs_heading_bias_deg: 0.5
  ahrs_gyro_noise_deg_s: 0.1
  ahrs_gyro_bias_deg_s: 0.05
  ahrs_accel_noise_mps2: 0.02
  ahrs_accel_bias_mps2: 0.005
  dvl_noise_fraction: 0.01    # 1 sigma; the paper's DVL accuracy of 2 % of speed at about 2 sigma
  dvl_noise_floor_mps: 0.002
  dvl_dropout_start_prob: 0.003
  dvl_dropout_mean_s: 2.0
  propeller_noise_rps: 0.05
  current_noise_a: 0.01
  depth_noise_m: 0.02
  accuracy_attitude_deg: 0.2
  accuracy_heading_deg: 0.5
  accuracy_gyro_deg_s: 0.1
  accuracy_accel_mps2: 0.02
  accuracy_dvl_fraction: 0.02
  accuracy_propeller_fraction: 0.01
autopilot:
  depth_kp_rad_per_m: 0.15
  depth_ki_rad_per_ms: 0.004
  pitch_max_deg: 20.0
  pitch_kp: 1.5
  pitch_kd_s: 0.6
  heading_kp: 1.2
  heading_ki_per_s: 0.01
  heading_kd_s: 0.8
  controls_roll: false         # the roll loop below runs only when true (scenario: roll_control)
  roll_kp: 1.0                  # assumed: PD roll loop, virtual deflection (rad) per rad of roll
  roll_kd_s: 0.10               # assumed (s)
  speed_kp_rps_per_mps: 5.0
  speed_ki_rps_per_m: 1.0
  los_lookahead_m: 10.0
