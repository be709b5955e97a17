# Setup #1 with a logged run to calibrate against: the bundled log is SYNTHETIC (made by
# benchmarks/make_synthetic_log.py from a known truth: CzS 4 % under the maps, a rear spring of
# 450 N/mm, laser offsets +1.5 / -2.0 mm, 0.3 mm noise), a straight-line aero test at 80-270 kph.
#   ridecalc calibrate configs/setup1_logged.yaml --fit aero.correlation.czs_scale \
#     --fit suspension.rear.spring_n_per_mm --fit log.frh_offset_mm --fit log.rrh_offset_mm
name: "#1 baseline, logged"
car: setup1_baseline.yaml
manoeuvre: {type: log, file: logs/synthetic_straightline.csv, speed: Ground Speed,
            frh: Ride Height Front, rrh: Ride Height Rear}
