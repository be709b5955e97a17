# The article's quarter car, case 2: the floor load follows its map through a first-order lag
# (the "magic block"): porpoising appears once the ride height drops below the floor's peak.
name: "quarter car, dynamic floor term"
car: quarter_static_floor.yaml
aero: {unsteady: {time_constant_s: 0.03}}
