# Setup #4: setup #2 with static FRH +10 mm and RRH +20 mm: no porpoising, less downforce.
name: "#4 = #2, FRH +10 / RRH +20"
car: gp2_car.yaml
static_ride_height_mm: {front: 24.0, rear: 55.0}
top_speed_kph: 290
speeds_kph: [0, 290, 10]
aero:
  decay: {exponent: 7, reference: static}
  unsteady: {time_constant_s: 0.03}
manoeuvre: {type: ramp, from_kph: 150, to_kph: 300, duration_s: 20}
