# Setup #2 with a stiffer rear bump stop (coefficients doubled), as tried in the paper's Section 3.
name: "#2 with stiffer rear bump stop"
car: gp2_car.yaml
static_ride_height_mm: {front: 14.0, rear: 35.0}
top_speed_kph: 290
speeds_kph: [0, 290, 10]
aero:
  decay: {exponent: 7, reference: static}
  unsteady: {time_constant_s: 0.03}
suspension:
  rear: {bump_stop: {gap_mm: 5.0, coefficients: [800, 1000, 100, 0]}}
manoeuvre: {type: ramp, from_kph: 150, to_kph: 300, duration_s: 20}
