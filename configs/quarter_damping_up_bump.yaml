# Quarter car with the damping that removes porpoising, up to 240 kph and held there, over a
# 15 mm bump when the car reaches it at t = 10 s: the oscillation is set off again.
name: "quarter car, damping up, bump at 10 s"
car: quarter_static_floor.yaml
aero: {unsteady: {time_constant_s: 0.03}}
suspension: {damper: {bump_n_s_per_mm: 8, rebound_n_s_per_mm: 8}}
manoeuvre: {type: csv, file: quarter_bump_speed.csv}
road: {bumps: [{at_s: 10.0, height_mm: 15.0, length_m: 2.0}]}
