# Quarter car with the dynamic term and more damping: the oscillation is damped out.
name: "quarter car, dynamic term, damping up"
car: quarter_static_floor.yaml
aero: {unsteady: {time_constant_s: 0.03}}
suspension: {damper: {bump_n_s_per_mm: 8, rebound_n_s_per_mm: 8}}
