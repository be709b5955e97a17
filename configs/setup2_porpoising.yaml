# Setup #2: the baseline with the paper's decay functions (a = 7, reference = static ride heights)
# and an unsteady aero lag of 0.03 s on both axles: the porpoising car.
name: "#2 decay + unsteady aero"
car: gp2_car.yaml
static_ride_height_mm: {front: 14.0, rear: 35.0}
conditions: {air_density_kg_m3: 1.2}
top_speed_kph: 290
speeds_kph: [0, 290, 10]
aero:
  decay: {exponent: 7, reference: static}
  unsteady: {time_constant_s: 0.03}
manoeuvre: {type: ramp, from_kph: 150, to_kph: 300, duration_s: 20}
sweep: {front_mm: [-4, 12, 2], rear_mm: [-8, 24, 4], reference_speeds_kph: [150, 250], balance_tolerance_pct: 1.0}
