# Setup #3: setup #2 with static FRH +5 mm and RRH +10 mm (the paper's 1:2 proportion).
name: "#3 = #2, FRH +5 / RRH +10"
car: gp2_car.yaml
static_ride_height_mm: {front: 19.0, rear: 45.0}
top_speed_kph: 290
speeds_kph: [0, 290, 10]
aero:
  decay: {exponent: 7, reference: static}
  unsteady: {time_constant_s: 0.03}
manoeuvre: {type: ramp, from_kph: 150, to_kph: 300, duration_s: 20}
