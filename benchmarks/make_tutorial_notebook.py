"""Write examples/tutorial.ipynb (cells only, no outputs: the suite runs it). Run from the
repository root: python benchmarks/make_tutorial_notebook.py"""

import nbformat as nbf

cells = []
md = lambda s: cells.append(nbf.v4.new_markdown_cell(s))
code = lambda s: cells.append(nbf.v4.new_code_cell(s))
md("""# ridecalc in a notebook

The command line's computations as Python functions returning results with named columns
(`r.frh_mm`, `r["suspension.rear.spring_n_per_mm"]`), `to_pandas()` and `.plot()`. Run it from the
repository's `examples/` folder (or a copy made by `ridecalc examples DEST`).""")
code("""from pathlib import Path

import numpy as np
import ridecalc

here = Path.cwd()
configs = next(p / "configs" for p in (here, here.parent, here.parent.parent) if (p / "configs").is_dir())
s = ridecalc.load_setup(configs / "setup2_porpoising.yaml")
s.name, s.static_ride_height_mm""")
md("## Solve: ride heights, downforce and balance against speed")
code("""r = ridecalc.solve(s, speeds_kph=range(0, 291, 10))
df = r.to_pandas()
df[["speed_kph", "frh_mm", "rrh_mm", "downforce_n", "balance_front_pct"]].tail()""")
md("## Stability: where the linear analysis says porpoising starts")
code("""st = ridecalc.stability(s)
st.summary["onset_kph"], st.summary["onset_hz"]""")
md("## Change a value: `set_values`, validated like a file")
code("""stiffer = ridecalc.set_values(s, {"suspension.rear.spring_n_per_mm": 650, "static_ride_height_mm.rear": 39})
ridecalc.stability(stiffer).summary["onset_kph"]""")
md("## A design study as a DataFrame, and a plot of your own")
code("""study = ridecalc.sweep(s, vary={"suspension.rear.spring_n_per_mm": (400, 700, 100),
                                "static_ride_height_mm.rear": (35, 47, 4)}, time_domain=False)
table = study.to_pandas()
table[["suspension.rear.spring_n_per_mm", "static_ride_height_mm.rear", "downforce_250kph_n", "onset_kph"]].head(8)""")
code("""import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(6, 4))
for spring, part in table.groupby("suspension.rear.spring_n_per_mm"):
    ax.plot(part["static_ride_height_mm.rear"], part["onset_kph"], "o-", label=f"{spring:.0f} N/mm")
ax.axhline(s.top_speed_kph, color="k", lw=0.8)
ax.set(xlabel="static RRH [mm]", ylabel="porpoising onset [kph]", title="onset by rear spring")
ax.legend(title="rear spring");""")
md("## The lap, and two setups side by side")
code("""lap = ridecalc.lap(s, time_domain=False)
lap.summary["lap_time_s"]""")
code("""cmp = ridecalc.compare(s, stiffer, time_domain=False, speeds_kph=[150, 250])
cmp.to_pandas().set_index("figure").loc[["downforce_250kph_n", "stability_onset_kph"]]""")
md("## Calibrate to a logged run (a synthetic one, bundled)")
code("""logged = ridecalc.load_setup(configs / "setup1_logged.yaml")
cal = ridecalc.calibrate(logged, fit=["aero.correlation.czs_scale", "log.frh_offset_mm", "log.rrh_offset_mm"])
cal.summary["values"], cal.summary["rms_after_mm"]""")
nb = nbf.v4.new_notebook(cells=cells, metadata={"kernelspec": {"name": "python3", "display_name": "Python 3",
                                                               "language": "python"}})
nbf.write(nb, "examples/tutorial.ipynb")  # run from the repository root: python benchmarks/make_tutorial_notebook.py
