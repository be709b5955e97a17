# Setup #2 with a tuned mass damper on the body: 10 kg of the sprung mass (so the car weighs what
# #2 weighs), over the rear axle, tuned to 7.5 Hz with 15 % damping: the best 10 kg tuning of the
# study in the README ("Inerters, a heave damper and a mass damper against porpoising").
name: "#2 + 10 kg mass damper"
car: setup2_porpoising.yaml
mass_damper: {mass_kg: 10, frequency_hz: 7.5, damping_ratio: 0.15, x_from_cg_m: -1.4}
