# Setup #2 with every damper's force doubled ("damping x2" of the paper's Section 3).
name: "#2 with damping x2"
car: gp2_car.yaml
static_ride_height_mm: {front: 14.0, rear: 35.0}
top_speed_kph: 290
speeds_kph: [0, 290, 10]
aero:
  decay: {exponent: 7, reference: static}
  unsteady: {time_constant_s: 0.03}
suspension:
  front: {damper: {bump_n_s_per_mm: 8, rebound_n_s_per_mm: 12, multiplier: 2.0}}
  rear: {damper: {bump_n_s_per_mm: 7, rebound_n_s_per_mm: 10, multiplier: 2.0}}
manoeuvre: {type: ramp, from_kph: 150, to_kph: 300, duration_s: 20}
