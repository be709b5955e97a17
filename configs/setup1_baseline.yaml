# Setup #1: the paper's baseline, original aero maps (no decay, no unsteady aero).
name: "#1 baseline"
car: gp2_car.yaml
static_ride_height_mm: {front: 14.0, rear: 35.0}
conditions: {air_density_kg_m3: 1.2}
top_speed_kph: 290
speeds_kph: [0, 290, 10]
manoeuvre: {type: ramp, from_kph: 150, to_kph: 300, duration_s: 20}
