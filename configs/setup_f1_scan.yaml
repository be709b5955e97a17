# The GP2-like car on a public F1 ride-height scan (aero_maps/canopy_f1_rh_scan.csv, Canopy
# Simulations, MIT; see aero_maps/NOTICE.md): a run list in its own column names and metres, with
# front and rear downforce coefficients instead of a CzS map and a balance map, and the drag
# coefficient from the same file. Static heights inside the scan's domain (FRH -23..27 mm, RRH
# 46..133 mm). The lap, the sweep and the rest work on it unchanged.
name: "GP2-like car on the Canopy F1 scan"
car: gp2_car.yaml
static_ride_height_mm: {front: 20.0, rear: 100.0}
aero:
  czs: null
  balance: null
  axles:
    file: ../aero_maps/canopy_f1_rh_scan.csv
    columns: {frh: hRideF, rrh: hRideR, front: CLiftBodyF, rear: CLiftBodyR}
    ride_height_unit: m
    values: coefficient
    reference_area_m2: 1.0
  cds:
    file: ../aero_maps/canopy_f1_rh_scan.csv
    columns: {frh: hRideF, rrh: hRideR, value: CDragBody}
    ride_height_unit: m
    values: coefficient
    reference_area_m2: 1.0
sweep: {front_mm: [-8, 4, 2], rear_mm: [-20, 20, 5], reference_speeds_kph: [150, 250], balance_tolerance_pct: 1.0}
