"""The paper's next step, answered for #2: how far inerters, a heave damper and a tuned mass damper
delay porpoising, and what each costs elsewhere. Prints the README's table and the commands it
comes from, and draws benchmarks/figures/devices.png.

Each device is a design study of its key(s) (``ridecalc sweep SETUP --vary ...``, printed), every
point judged like any study point: the linear stability onset (0-320 kph) and the time-domain
verdict on the setup's ramp to 300 kph on its own rough road. Its best point is the one with the
latest stability onset (then the latest time-domain onset, then the least device); that point's
time-domain verdict is then ``ridecalc simulate``'s over the five roads. What it costs
is measured at 150 kph (the ride, little aero) and 240 kph (near #2's onset, still stable) over the
same five roads for 10 s each: the
driver's ISO 2631-1 weighted vertical acceleration (Wk RMS at the seat) and the tyre load
variation (standard deviation of each axle's tyre load over its mean); and the downforce of the
static heights the sweep picks for that car (``ridecalc sweep``), against #2's pick.

Run: python benchmarks/devices_study.py [--quick]   (about 3 minutes on 2 cores; --quick: coarse grids)
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import ridecalc

ROOT = Path(__file__).resolve().parents[1]
SETUP2 = "configs/setup2_porpoising.yaml"
HEAVE = "configs/setup2_heave_elements.yaml"
MASS_DAMPER = "configs/setup2_mass_damper.yaml"
COST_KPH = (150.0, 240.0)  # the ride on its own (little aero), and near #2's onset
QUICK = "--quick" in sys.argv


def _grid(lo, hi, step, quick_step=None):
    step = quick_step if QUICK and quick_step else step
    return f"{lo:g}:{hi:g}:{step:g}"


# name -> (setup, {key: values}, what one unit of the device is, the key(s) it is measured by)
STUDIES = {
    "rear inerter": (SETUP2, {"suspension.rear.inerter_kg": _grid(0, 400, 25, 100)}, "kg"),
    "front inerter": (SETUP2, {"suspension.front.inerter_kg": _grid(0, 400, 25, 100)}, "kg"),
    "front + rear inerters": (SETUP2, {"suspension.front.inerter_kg": _grid(0, 400, 50, 200),
                                       "suspension.rear.inerter_kg": _grid(0, 400, 50, 200)}, "kg"),
    "heave inerters": (HEAVE, {"suspension.front.third_element.inerter_kg": _grid(0, 200, 25, 100),
                               "suspension.rear.third_element.inerter_kg": _grid(0, 200, 25, 100)}, "kg"),
    "heave dampers": (HEAVE, {"suspension.front.third_element.damper.multiplier": _grid(0, 4, 0.5, 2),
                              "suspension.rear.third_element.damper.multiplier": _grid(0, 4, 0.5, 2)}, "N s/mm"),
    "mass damper": (MASS_DAMPER, {"mass_damper.mass_kg": "5,10,20",
                                  "mass_damper.frequency_hz": _grid(4, 9, 0.5, 1),
                                  "mass_damper.damping_ratio": "0.05,0.1,0.15,0.2,0.3",
                                  "mass_damper.x_from_cg_m": "-1.4,0,1.7"}, "kg"),
}


def command(setup: str, vary: dict) -> str:
    return f"ridecalc sweep {setup} " + " ".join(f"--vary {k}={v}" for k, v in vary.items())


def study(setup: str, vary: dict):
    r = ridecalc.sweep(ROOT / setup, vary=[f"{k}={v}" for k, v in vary.items()])
    keys = list(vary)
    values = np.stack([np.asarray(r[k], float) for k in keys], axis=1)
    return keys, values, np.asarray(r["stability_onset_kph"], float), np.asarray(r["td_onset_kph"], float)


def best_of(keys, values, stab, td):
    """The latest stability onset (none up to 320 kph counts as 320), then the latest time-domain
    onset (none up to 300 kph: 300), then the least of the device."""
    s = np.where(np.isfinite(stab), stab, 320.0)
    t = np.where(np.isfinite(td), td, 300.0)
    amount = values[:, 0] if keys[0] == "mass_damper.mass_kg" else values.sum(axis=1)
    order = np.lexsort((amount, -np.round(t, 0), -np.round(s, 1)))
    return int(order[0])


def with_values(setup: str, values: dict):
    return ridecalc.set_values(ridecalc.load_setup(ROOT / setup), values)


def costs(setup) -> dict:
    """Driver vibration and tyre load variation at each COST_KPH over five roads, and the sweep's pick."""
    from ridecalc.analysis import runs
    from ridecalc.input.config import Manoeuvre

    out = {"wk": [], "tyre_f": [], "tyre_r": []}
    for v in COST_KPH:
        steady = setup.model_copy(update={"manoeuvre": Manoeuvre(type="constant", speed_kph=v, duration_s=10.0)})
        outcome = runs.simulate([ridecalc.api.with_road(steady, None, None, 5)])
        sim = outcome.sim
        settled = sim.t_s > 1.0
        for ch in ("tyre_f", "tyre_r"):
            out[ch].append(100 * float(np.mean([np.std(sim[ch][m][settled]) / np.mean(sim[ch][m][settled])
                                                for m in range(sim[ch].shape[0])])))
        out["wk"].append(float(np.mean([r.wk_rms_m_s2 for r in outcome.runs])))
    ramp = ridecalc.simulate(setup)  # the verdict over the five roads (a study point is judged on its own road)
    out["td_onset"] = ramp.summary["onset_kph"] if ramp.summary["porpoising"] else np.nan
    out["td_roads"] = ramp.summary.get("seeds_porpoising", 0)
    out["stroke"] = ramp.summary.get("mass_damper_stroke_mm")
    pick = ridecalc.sweep(setup)
    k = pick.summary["recommended_point"]
    out.update({"pick": None if k is None else (pick.summary["recommended_frh_mm"], pick.summary["recommended_rrh_mm"]),
                "pick_n": None if k is None else float(pick["downforce_250kph_n"][k]),
                "lap_s": pick.summary.get("recommended_lap_time_s")})
    return out


def main() -> None:
    rows, curves = [], {}
    base = ridecalc.load_setup(ROOT / SETUP2)
    b_stab = ridecalc.stability(base).summary["onset_kph"]
    b_td = ridecalc.simulate(base).summary["onset_kph"]
    base_cost = costs(base)
    print(f"#2: stability onset {b_stab:.0f} kph, time domain {b_td:.0f} kph; {base_cost}")
    for name, (setup, vary, unit) in STUDIES.items():
        print(command(setup, vary), flush=True)
        keys, values, stab, td = study(setup, vary)
        curves[name] = (keys, values, stab, td)
        # the mass damper: its best tuning at each of its masses
        groups = [np.arange(len(stab))] if name != "mass damper" else \
            [np.flatnonzero(values[:, 0] == m) for m in np.unique(values[:, 0])]
        for sel in groups:
            rows.append(_best_row(name, setup, unit, keys, values[sel], stab[sel], td[sel]))
    _table(b_stab, b_td, base_cost, rows)
    _picture(curves, b_stab, ROOT / "benchmarks/figures/devices.png")


def _best_row(name, setup, unit, keys, values, stab, td):
    """The study's best point, its amount of the device and what it costs."""
    i = best_of(keys, values, stab, td)
    chosen = {k: float(v) for k, v in zip(keys, values[i])}
    if name == "mass damper":
        amount = chosen["mass_damper.mass_kg"]
    elif name == "heave dampers":  # multipliers of 5 N s/mm at each element
        amount = 5.0 * sum(chosen.values())
    elif name == "heave inerters":  # one element per axle
        amount = sum(chosen.values())
    else:  # an inerter beside each of an axle's two springs
        amount = 2.0 * sum(chosen.values())
    c = costs(with_values(setup, chosen))
    print(f"  best {chosen}: stability {stab[i]:.1f}, td {td[i]:.1f}; {c}", flush=True)
    return name, chosen, amount, unit, stab[i], td[i], c


def _table(b_stab, b_td, base_cost, rows) -> None:
    print()
    print("| device (best of its study) | stability onset kph | time-domain onset kph (roads of 5) | delay per unit | "
          "Wk RMS m/s^2 at 150 / 240 kph | tyre load sd F/R % at 150 / 240 kph | the sweep's pick: downforce at "
          "250, lap |")
    print("|---|---|---|---|---|---|---|")
    print(f"| none (#2) | {b_stab:.0f} | {_td(base_cost)} | - | {_ride(base_cost)} | {_pick(base_cost)} |")
    for name, chosen, amount, unit, s, t, c in rows:
        delay = (np.nan_to_num(s, nan=320.0) - b_stab) / amount if amount else np.nan
        what = ", ".join(f"{_short(k)} {v:g}" for k, v in chosen.items())
        more = ">= " if not np.isfinite(s) else ""
        stroke = f" (stroke {c['stroke']:.1f} mm)" if c.get("stroke") is not None else ""
        print(f"| {name}: {what}{stroke} | {_kph(s, 320)} | {_td(c)} | {more}{delay:+.2f} kph/{unit} | {_ride(c)} | "
              f"{_pick(c)} |")


def _short(key: str) -> str:
    """A varied key without what the row's name already says: ``front.inerter_kg``, ``frequency_hz``."""
    return key.replace("suspension.", "").replace("third_element.", "").replace("mass_damper.", "")


def _ride(c):
    wk = " / ".join(f"{w:.3f}" for w in c["wk"])
    tyre = " / ".join(f"{f:.1f}-{r:.1f}" for f, r in zip(c["tyre_f"], c["tyre_r"]))
    return f"{wk} | {tyre}"


def _td(c):
    return _kph(c["td_onset"], 300) + (f" ({c['td_roads']})" if np.isfinite(c["td_onset"]) else "")


def _kph(v, limit):
    return f"{v:.0f}" if np.isfinite(v) else f"none to {limit}"


def _pick(c):
    if c["pick"] is None:
        return "none"
    lap = f", lap {c['lap_s']:.3f} s" if c.get("lap_s") else ""
    return f"{c['pick'][0]:g}/{c['pick'][1]:g} mm, {c['pick_n']:.0f} N{lap}"


def _censored(a, x, y, limit, style, colour, label):
    """A line of onsets with the speeds past the analysis (none found up to ``limit``) drawn at
    the limit as open triangles."""
    y = np.asarray(y, float)
    a.plot(x, y, style, color=colour, label=label)
    past = ~np.isfinite(y)
    if past.any():
        a.plot(np.asarray(x)[past], np.full(past.sum(), limit), "^", mfc="none", color=colour, ms=5)


def _picture(curves, base_onset, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(11, 8))
    for a in ax.flat:
        a.axhline(base_onset, color="0.5", lw=0.8, ls=":")
        a.set_ylabel("onset [kph] (solid: stability, dashed: time domain, own road)")
        a.grid(alpha=0.3)
    # 1: inerters beside the springs, along each axle and both together (equal)
    for name, colour in (("rear inerter", "C0"), ("front inerter", "C1")):
        keys, v, s, t = curves[name]
        _censored(ax[0, 0], v[:, 0], s, 320, "-", colour, f"{name} (stability)")
        _censored(ax[0, 0], v[:, 0], t, 300, "--", colour, f"{name} (time domain)")
    keys, v, s, t = curves["front + rear inerters"]
    same = v[:, 0] == v[:, 1]
    _censored(ax[0, 0], v[same, 0], s[same], 320, "-", "C2", "front = rear (stability)")
    _censored(ax[0, 0], v[same, 0], t[same], 300, "--", "C2", "front = rear (time domain)")
    ax[0, 0].set_xlabel("inertance at each spring [kg]")
    ax[0, 0].set_title("inerters beside the springs")
    # 2: heave inerters and 3: heave dampers, front only, rear only, both equal
    for a, name, xlabel in ((ax[0, 1], "heave inerters", "heave inertance at the element [kg]"),
                            (ax[1, 0], "heave dampers", "heave damper multiplier (x 5 N s/mm)")):
        keys, v, s, t = curves[name]
        for sel, label, colour in ((v[:, 1] == 0, "front only", "C1"), (v[:, 0] == 0, "rear only", "C0"),
                                   (v[:, 0] == v[:, 1], "front = rear", "C2")):
            x = np.where(sel, v[:, 0] if label != "rear only" else v[:, 1], np.nan)
            o = np.argsort(x[sel])
            _censored(a, x[sel][o], s[sel][o], 320, "-", colour, f"{label} (stability)")
            _censored(a, x[sel][o], t[sel][o], 300, "--", colour, f"{label} (time domain)")
        a.set_xlabel(xlabel)
        a.set_title(name)
    # 4: the mass damper's best tuning per frequency, by mass and place
    keys, v, s, t = curves["mass damper"]
    a = ax[1, 1]
    for (mass, colour) in ((5.0, "C0"), (10.0, "C1"), (20.0, "C2")):
        for x_m, style in ((-1.4, "-"), (1.7, "-."), (0.0, ":")):
            sel = (v[:, 0] == mass) & (v[:, 3] == x_m)
            freqs = np.unique(v[sel, 1])
            best = [np.nanmax(np.where(np.isfinite(s[sel & (v[:, 1] == f)]), s[sel & (v[:, 1] == f)], 320.0))
                    for f in freqs]
            where = {-1.4: "rear axle", 1.7: "front axle", 0.0: "CG"}[x_m]
            best = np.array(best)
            _censored(a, freqs, np.where(best < 320.0, best, np.nan), 320, style, colour,
                      f"{mass:g} kg at the {where}")
    a.set_xlabel("mass damper frequency [Hz] (best damping ratio of 0.05-0.3 at each)")
    a.set_ylabel("stability onset [kph]")
    a.set_title("tuned mass damper")
    for a in ax.flat:
        a.legend(fontsize=7, ncol=2)
    fig.suptitle("#2: porpoising onset with each device (dotted: #2 without; open triangles: none up to the "
                 "analysis' end, 320 kph linear, 300 kph time domain)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
