# Setup #2 as the crew sets it: the static heights to +-0.5 mm (uniform), the springs within 3 % of
# their catalogue rate (normal, one standard deviation). `ridecalc risk` gives the probability that
# the car porpoises below its top speed + margin over these, and which of them drives the onset.
name: "#2 decay + unsteady aero, as set"
car: setup2_porpoising.yaml
uncertainty:
  static_ride_height_mm.front: {tolerance: 0.5}      # [mm] the crew's setting
  static_ride_height_mm.rear: {tolerance: 0.5}       # [mm]
  suspension.front.spring_n_per_mm: {sd_pct: 3}      # [%] of the spring's rate
  suspension.rear.spring_n_per_mm: {sd_pct: 3}       # [%]
