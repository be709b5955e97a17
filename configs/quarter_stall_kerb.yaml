# Kerb-triggered porpoising (the article's bump that brings it back), on a floor that stalls:
# downforce flat from 14 to 20 mm, then lost steeply below 12 mm (aero_maps/quarter_floor_stall.csv).
# At 182 kph the car rides on the flat part at 15-16 mm and is linearly stable (damping ratio
# +0.04: small oscillations decay), but a 20 mm kerb throws it into the stall, where the lagged
# downforce feeds the motion more than the damper takes out: a limit cycle that does not stop.
# `ridecalc stability configs/quarter_stall_kerb.yaml --kerb` gives the smallest kerb that does
# it at each speed.
name: "quarter car, stalling floor, 20 mm kerb at 182 kph"
model: quarter_car
mass: {sprung_kg: 150, unsprung_kg: 20}
suspension:
  spring_n_per_mm: 120
  motion_ratio: 1.0
  damper: {bump_n_s_per_mm: 1.0, rebound_n_s_per_mm: 1.0}
tyre: {vertical_stiffness_n_per_mm: 300}
aero:
  upper_czs_m2: 0.45
  floor: {file: ../aero_maps/quarter_floor_stall.csv}
  unsteady: {time_constant_s: 0.03}
static_ride_height_mm: 40
top_speed_kph: 250
speeds_kph: [0, 250, 10]
manoeuvre: {type: constant, speed_kph: 182, duration_s: 12}
road: {roughness: null, bumps: [{at_s: 2.0, height_mm: 20.0, length_m: 1.0}]}
