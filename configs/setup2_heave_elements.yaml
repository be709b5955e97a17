# Setup #2 with a third (heave) element at each axle that carries no load (no spring), ready for the
# devices of the paper's next step: a heave inerter (third_element.inerter_kg, at the element) and
# a heave damper (third_element.damper, 5 N s/mm bump and rebound at the element, scaled by its
# multiplier: 0 here, so this car is #2 until a study turns them on). README: "Inerters, a heave
# damper and a mass damper against porpoising".
name: "#2 + heave elements"
car: setup2_porpoising.yaml
suspension:
  front:
    third_element: {spring_n_per_mm: 0, motion_ratio: 1.0, inerter_kg: 0,
                    damper: {bump_n_s_per_mm: 5, rebound_n_s_per_mm: 5, multiplier: 0}}
  rear:
    third_element: {spring_n_per_mm: 0, motion_ratio: 1.0, inerter_kg: 0,
                    damper: {bump_n_s_per_mm: 5, rebound_n_s_per_mm: 5, multiplier: 0}}
