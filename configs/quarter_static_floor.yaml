# The article's quarter car, case 1: the floor map alone (no dynamic aero term).
name: "quarter car, static floor map"
model: quarter_car
mass: {sprung_kg: 150, unsprung_kg: 20}
suspension:
  spring_n_per_mm: 120
  motion_ratio: 1.0
  damper: {bump_n_s_per_mm: 1.5, rebound_n_s_per_mm: 1.5}     # the nominal damper
tyre: {vertical_stiffness_n_per_mm: 300}
aero:
  upper_czs_m2: 0.45
  floor: {file: ../aero_maps/quarter_floor.csv}
static_ride_height_mm: 40
top_speed_kph: 250
speeds_kph: [0, 250, 10]
manoeuvre: {type: ramp, from_kph: 100, to_kph: 250, duration_s: 15}
