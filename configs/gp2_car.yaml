# GP2-like car reconstructed from the paper (shapes) and public figures (scale); SPEC section 7.
name: GP2-like (reconstructed)
mass:
  total_kg: 700                 # car + driver + fuel
  front_axle_share: 0.455       # of the total weight, on the front axle
  unsprung_front_kg: 18         # per wheel
  unsprung_rear_kg: 22          # per wheel
  cg_height_m: 0.29
  sprung_pitch_inertia_kg_m2: 900
  driver_seat_ahead_of_cg_m: 0.0 # driver metrics (ISO 2631-1) are taken here
wheelbase_m: 3.12
aero:
  czs: {file: ../aero_maps/gp2_czs.csv, values: percent_of_reference, reference_m2: 3.60}
  cds: {file: ../aero_maps/gp2_cds.csv, values: percent_of_reference, reference_m2: 1.10}
  balance: {file: ../aero_maps/gp2_balance.csv, values: delta_points, reference_front_pct: 43.5}
  fit: polynomial               # polynomial (Eq. 2) | cubic | linear
  drag_height_m: 0.0
  floor_length_m: 2.5
  # the rear wing's flap, the adjuster the engineer turns (Eq. 3, a = angle - reference_angle_deg):
  # illustrative coefficients, our own estimate (the paper gives none): about 1 % of the car's CzS
  # per degree, falling off with the angle, all of it on the rear axle (so the balance moves
  # rearward by 43.5 % of that share), and a third of it again in drag. At 12 deg, the angle the
  # maps were made at, it adds nothing: no result of the bundled setups moves.
  wings:
    - name: rear_flap
      angle_deg: 12
      reference_angle_deg: 12
      czs: {b: [-0.0006, 0.036, 0], c: 0}        # m^2
      cds: {b: [0.0001, 0.012, 0], c: 0}         # m^2
      balance: {b: [0.007, -0.43, 0], c: 0}      # %-points of front balance
suspension:
  front:
    spring_n_per_mm: 700        # at the spring
    motion_ratio: 1.6           # dW/dD
    spring_preload_n: 0
    gas_preload_n: 450
    bump_stop: {gap_mm: 3.0, coefficients: [500, 1000, 100, 0]}   # e1..e4, N/mm^k at the spring
    damper: {bump_n_s_per_mm: 8, rebound_n_s_per_mm: 12}           # at the spring
  rear:
    spring_n_per_mm: 500
    motion_ratio: 1.5
    spring_preload_n: 0
    gas_preload_n: 450
    bump_stop: {gap_mm: 5.0, coefficients: [400, 500, 50, 0]}
    damper: {bump_n_s_per_mm: 7, rebound_n_s_per_mm: 10}
tyres:                          # t1..t8 of Eq. 15 (N/mm, V in m/s, IP in bar, camber in deg)
  front: {radius_m: 0.33, pressure_bar: 1.4, camber_deg: 0, t: [0, 0.0125, 0, 320, 0, 0, -2.2e-4, 0]}
  rear:  {radius_m: 0.33, pressure_bar: 1.4, camber_deg: 0, t: [0, 0.0125, 0, 340, 0, 0, -2.2e-4, 0]}
lap:                            # the point-mass lap (ridecalc lap): powertrain and tyres
  power_kw: 456                 # 612 hp, the GP2 V8
  drivetrain_efficiency: 0.90
  tyre_grip: 1.55               # friction coefficient at the static load (calibrated on #1, README)
  grip_load_sensitivity: 0.10   # mu falls by this share when the load doubles
  braking_limit_g: 4.0          # what the brakes can do when the tyres could do more
  rolling_resistance: 0.015
  track: {file: tracks/sakhir_raceline.csv, sectors: 3}
# What a GP2 weekend sees around the 700 kg of the mid-stint car: a race's fuel burn is about 90 kg
# (start of the stint +45 kg, its end -45 kg) and the plank wears by up to 1 mm over a race. The
# sweep's pick must hold in each (every setup on this car: #1 to #4 and their variants); `--scenario
# NAME` runs any command in one. Static heights in a
# scenario are changes (the decay functions keep the setup's own static heights as reference):
# 45 kg more sits the car lower by 45 g x axle share / 2 over the wheel rate in series with the
# tyre: front 100 N / (700 / 1.6^2 and 320 N/mm: 147 N/mm) = 0.7 mm, rear 120 N / 134 N/mm = 0.9 mm.
scenarios:
  full_fuel: {mass.total_kg: 745, static_ride_height_mm: {front: -0.7, rear: -0.9}}
  empty_fuel: {mass.total_kg: 655, static_ride_height_mm: {front: 0.7, rear: 0.9}}
  worn_plank: {static_ride_height_mm: {front: -1.0, rear: -1.0}}
