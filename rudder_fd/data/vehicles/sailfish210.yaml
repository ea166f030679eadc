# Sailfish-210 AUV (Ocean University of China), the vehicle of the rudder-fd paper.
# From the paper's Table 2: L = 2.85 m, m = 70 kg, rho = 1024 kg/m^3, A_fin = 0.01675 m^2,
# D_prop = 0.21 m, n = +-50 r/s; Eq. 8: fin limit 40 deg; section 3.5 and Figs. 12-13:
# stall current 2.5 A, start current about 1 A. Everything else the paper does not give:
# hydrodynamic coefficients are REMUS 100's (Prestero 2001, remus100.yaml) carried to this
# hull with rudder_fd.sim.vehicle.scale_from_remus (slender-body proportionality:
# coefficient ~ rho d^a L^b, exponents in SCALING_EXPONENTS; L = 2.85 m, d = 0.20 m,
# rho = 1024 kg/m^3); test/test_vehicle.py checks these numbers against that function.
# Lines marked "assumed" are ours.
name: sailfish210
description: Sailfish-210 (the paper's Table 2), cross fins, REMUS-scaled hydrodynamics
source: paper Table 2 and Eq. 8; other coefficients scaled from Prestero 2001 (REMUS 100)
hull:
  mass_kg: 70.0                 # Table 2
  buoyancy_n: 693.5             # assumed: trimmed 1 % positively buoyant (W = 686.7 N)
  length_m: 2.85                # Table 2
  diameter_m: 0.20              # assumed (not in the paper)
  rho_kgm3: 1024.0              # Table 2
  cg_m: [0.0, 0.0, 0.0205]      # REMUS z_g scaled by d (m)
  inertia_kgm2: [0.446, 36.4, 36.4]   # REMUS Ixx scaled by m d^2, Iyy = Izz by m L^2
added_mass:                     # scaled from REMUS
  X_udot: -2.172                # kg
  Y_vdot: -82.92                # kg
  Z_wdot: -82.92                # kg
  K_pdot: -0.03611              # kg m^2
  M_qdot: -52.34                # kg m^2
  N_rdot: -52.34                # kg m^2
  Y_rdot: 9.661                 # kg m
  Z_qdot: -9.661                # kg m
  M_wdot: -9.661                # kg m
  N_vdot: 9.661                 # kg m
damping:                        # scaled from REMUS (K_pp, M_qq, N_rr from Prestero's tuned appendix values)
  X_uu: -3.614                  # kg/m
  Y_vv: -292.2                  # kg/m
  Z_ww: -292.2                  # kg/m
  K_pp: -0.333                  # kg m^2
  M_qq: -4127.                  # kg m^2
  N_rr: -2063.                  # kg m^2
  Y_rr: 6.474                   # kg
  Z_qq: -6.474                  # kg
  M_ww: 15.2                    # kg
  N_vv: -15.2                   # kg
  Y_uv: -31.18                  # kg/m  body lift
  Z_uw: -31.18                  # kg/m
  M_uw: -10.44                  # kg
  N_uv: 10.44                   # kg
  X_u: -0.2231                  # kg/s   low-speed linear damping (assumed on REMUS, scaled)
  Y_v: -2.231                   # kg/s
  Z_w: -2.231                   # kg/s
  K_p: -0.05976                 # N m s
  M_q: -5.122                   # N m s
  N_r: -5.122                   # N m s
fins:
  layout: cross
  x_m: -1.367                   # REMUS x_fin / L, times 2.85 m
  radius_m: 0.15                # assumed: hull radius 0.10 m plus about half the span
  area_m2: 0.01675              # Table 2, A_fin
  lift_slope_per_rad: 1.407     # REMUS value (see remus100.yaml)
  stall_deg: 30.0               # assumed
  drag_cd0: 0.01                # assumed
  drag_k: 0.3                   # assumed
  hinge_arm_m: 0.012            # assumed
  max_deg: 40.0                 # Eq. 8: 40 deg
  servo_time_constant_s: 0.1    # assumed
  servo_rate_deg_s: 60.0        # assumed
propeller:
  diameter_m: 0.21              # Table 2
  kt0: 0.35                     # assumed open-water curve, K_T = kt0 - kt_j J
  kt_j: 0.40
  kq0: 0.05                     # assumed, K_Q = kq0 - kq_j J
  kq_j: 0.05
  wake_fraction: 0.1            # assumed
  time_constant_s: 0.3          # assumed
  n_max_rps: 50.0               # Table 2
servo:
  idle_a: 0.05                  # assumed
  load_a_per_nm: 3.0            # assumed: about 0.5 A at a 15 deg fin at 2 m/s
  speed_a_per_rad_s: 0.05       # assumed
  start_a: 0.95                 # Fig. 13: start current close to 1 A
  start_time_constant_s: 0.15   # assumed
  stall_current_a: 2.5                  # section 3.5.1: rudder current up to 2.5 A
  stall_error_deg: 2.0          # assumed
  deadband_deg: 0.3             # assumed
sensors:                        # assumed typical AHRS / DVL grades; DVL accuracy 2 % as in the paper
  ahrs_attitude_noise_deg: 0.05
  ahrs_heading_noise_deg: 0.2
  ahrs_attitude_bias_deg: 0.1
  ahrs_heading_bias_deg: 0.5
  ahrs_gyro_noise_deg_s: 0.1
  ahrs_gyro_bias_deg_s: 0.05
  ahrs_accel_noise_mps2: 0.02
  ahrs_accel_bias_mps2: 0.005
  dvl_noise_fraction: 0.01      # 1 sigma; 2 % of speed at about 2 sigma
  dvl_noise_floor_mps: 0.002
  dvl_dropout_start_prob: 0.003 # per DVL sample
  dvl_dropout_mean_s: 2.0
  propeller_noise_rps: 0.05
  current_noise_a: 0.01
  depth_noise_m: 0.02
  accuracy_attitude_deg: 0.2
  accuracy_heading_deg: 0.5
  accuracy_gyro_deg_s: 0.1
  accuracy_accel_mps2: 0.02
  accuracy_dvl_fraction: 0.02   # the paper's DVL: 2 % of speed
  accuracy_propeller_fraction: 0.01
autopilot:
  depth_kp_rad_per_m: 0.12
  depth_ki_rad_per_ms: 0.003
  pitch_max_deg: 20.0
  pitch_kp: 2.0
  pitch_kd_s: 1.5
  heading_kp: 1.2
  heading_ki_per_s: 0.01
  heading_kd_s: 1.5
  controls_roll: false         # the roll loop below runs only when true (scenario: roll_control)
  roll_kp: 1.0                  # assumed: PD roll loop, virtual deflection (rad) per rad of roll
  roll_kd_s: 0.15               # assumed (s)
  speed_kp_rps_per_mps: 6.0
  speed_ki_rps_per_m: 1.0
  los_lookahead_m: 20.0
