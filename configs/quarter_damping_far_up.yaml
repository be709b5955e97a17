# Quarter car with the dynamic term and far more damping: the suspension locks and the car
# porpoises again, bouncing on its tyres.
name: "quarter car, dynamic term, damping far up"
car: quarter_static_floor.yaml
aero: {unsteady: {time_constant_s: 0.03}}
suspension: {damper: {bump_n_s_per_mm: 60, rebound_n_s_per_mm: 60}}
integration: {step_s: 0.0002}
