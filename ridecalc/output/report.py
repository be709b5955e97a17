"""Results as rows, and rows as a table, CSV or JSON.

Each result becomes one :class:`Report` (columns with units in their names, rows of plain values,
notes, a summary); the three formats are renderings of that one object, so they never disagree.
Files are written whole or not at all (a temporary file beside the target, then a rename).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ridecalc.output import outfile
from ridecalc.errors import InputError

MM = 1e-3


@dataclass
class Report:
    title: str
    columns: list[str]
    rows: list[list]
    notes: list[str] = field(default_factory=list)
    summary: dict = field(default_factory=dict)
    marks: dict = field(default_factory=dict)   # row index -> label shown in the table only
    digits: dict = field(default_factory=dict)  # column -> decimals in the table
    table_columns: list[str] | None = None      # the table's subset (CSV and JSON carry every column)
    warnings: list[str] = field(default_factory=list)  # said once on stderr, whatever the format
    wide_csv: bool = False   # a key/value table written to CSV as one row, a column per quantity
    notes_first: int = 0     # how many of the notes a table shows before itself (an answer first)
    note_width: int | None = None  # a table wraps its one-line notes to this width (never a grid's lines)
    table_rows: int | None = None  # the table's first rows only (CSV and JSON carry every row)


def counted(n: int, noun: str) -> str:
    """``1 key``, ``3 keys``."""
    return f"{n} {noun}" + ("" if n == 1 else "s")


def _clean(v):
    if isinstance(v, (np.bool_, bool)):
        return bool(v)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating, float)):
        v = float(v)
        if not math.isfinite(v):
            return None
        # 12 significant digits: far below any physical resolution, and 150 + 93.3 is written
        # 243.3, not 243.29999999999998
        return float(f"{v:.12g}")
    return v


# decimals in a table by the unit at the end of a quantity's name: one precision per quantity
UNIT_DIGITS = (("_pct_per_cycle", 1), ("_m_s175", 2), ("_m_s2", 3), ("_m2_per_mm", 3), ("_per_m", 5), ("_mm", 2),
               ("_deg", 3), ("_kph", 1), ("_hz", 2), ("_g", 2), ("_n", 0), ("_s", 3), ("_pct", 2), ("_m2", 3),
               ("_kg", 1), ("_m", 1), ("zeta", 3), ("efficiency", 3))


def unit_digits(name: str):
    for suffix, d in UNIT_DIGITS:
        if name.endswith(suffix) or (suffix in ("zeta", "efficiency") and suffix in name):
            return d
    return None


AS_GIVEN, SIGNIFICANT_4 = "as given", "4 significant"  # digits of a column or row shown that way


def _cell(v, col: str, digits: dict) -> str:
    if isinstance(v, (float, np.floating)) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    v = _clean(v)
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        d = digits.get(col, unit_digits(col))
        if d == AS_GIVEN:  # an input: every digit the user wrote, none invented
            return repr(v)
        if d == SIGNIFICANT_4:
            return f"{v:.4g}"
        if d is None:
            if v != 0 and abs(v) < 0.01:
                return f"{v:.3e}"  # small coefficients keep their digits
            d = 3 if abs(v) < 10 else 2 if abs(v) < 1000 else 0
        return f"{v:.{d}f}"
    return str(v)


def to_csv(rep: Report) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    if rep.wide_csv:  # one value per cell and one type per column: a column per quantity
        w.writerow([str(r[0]) for r in rep.rows])
        w.writerow([_csv_cell(r[1]) for r in rep.rows])
        return buf.getvalue()
    w.writerow(rep.columns)
    for row in rep.rows:
        w.writerow([_csv_cell(v) for v in row])
    return buf.getvalue()


def _csv_cell(v):
    """A value as a CSV cell: empty for none, true/false for a boolean, else the cleaned value."""
    v = _clean(v)
    return "" if v is None else (str(v).lower() if isinstance(v, bool) else v)


def to_document(rep: Report) -> dict:
    """A report as one JSON value: title, summary, notes and the rows as dicts."""
    return {"title": rep.title, "summary": {k: _clean(v) if not isinstance(v, (list, dict)) else v
                                            for k, v in rep.summary.items()},
            "notes": rep.notes,
            "rows": [{c: _clean(v) for c, v in zip(rep.columns, row)} for row in rep.rows]}


def to_json(rep: Report) -> str:
    return json.dumps(to_document(rep), indent=2, default=_clean) + "\n"


def to_table(rep: Report, color: bool, width: int | None = None) -> str:
    """A rich table rendered to text; never narrower than its widest row (numbers never wrap)."""
    from rich import box
    from rich.console import Console
    from rich.table import Table

    shown = rep.table_columns or rep.columns
    idx = [rep.columns.index(c) for c in shown]
    # a key/value table: each row's quantity names the unit of its values
    by_row = rep.columns[0] in ("quantity", "figure", "key") or rep.columns[:2] == ["map", "item"]
    name_col = 1 if rep.columns[:2] == ["map", "item"] else 0

    def name_of(row, i):
        return str(row[name_col]) if by_row and i > name_col else rep.columns[i]

    cells = [[_cell(row[i], name_of(row, i), rep.digits) for i in idx] for row in rep.rows]
    mark_col = bool(rep.marks)
    t = Table(box=box.SIMPLE_HEAD, pad_edge=False)
    if mark_col:
        t.add_column("", no_wrap=True)
    for i, c in enumerate(shown):
        right = cells and (_numeric(cells, i) or (by_row and i > name_col and c != "note"))
        t.add_column(c, justify="right" if right else "left", no_wrap=True, min_width=len(c))
    for k, row in enumerate(cells[:rep.table_rows]):
        style = "bold" if k in rep.marks else None
        t.add_row(*(([rep.marks.get(k, "")] if mark_col else []) + row), style=style)
    buf = io.StringIO()
    # the table takes its natural width; a wide console means numbers are never wrapped or cut
    console = Console(file=buf, width=max(4000, width or 0), color_system="standard" if color else None,
                      force_terminal=color, no_color=not color, highlight=False, soft_wrap=False)
    # a terminal narrower than the notes' width wraps them to its own (the table keeps its width)
    wrap = min(rep.note_width, width) if rep.note_width and width else rep.note_width

    def note(line: str) -> None:
        if wrap and "\n" not in line and len(line) > wrap:
            import textwrap

            lead = line[: len(line) - len(line.lstrip())]
            line = textwrap.fill(line, wrap, subsequent_indent=lead + "  ", break_on_hyphens=False)
        console.print(line, soft_wrap=True, markup=False)

    console.print(rep.title, markup=False, soft_wrap=True)
    for line in rep.notes[:rep.notes_first]:
        note(line)
    console.print(t)
    if rep.table_rows is not None and len(cells) > rep.table_rows:
        console.print(f"({rep.table_rows} of {len(cells)} rows shown; --format csv or json give every one)",
                      markup=False)
    if rep.table_columns and len(rep.table_columns) < len(rep.columns):
        console.print(f"({len(shown)} of {len(rep.columns)} columns shown; --wide, --format csv or json give more)",
                      markup=False)
    for line in rep.notes[rep.notes_first:]:
        note(line)
    return "\n".join(line.rstrip() for line in buf.getvalue().splitlines()) + "\n"


def _numeric(cells, i) -> bool:
    for r in cells:
        s = r[i].lstrip("-+")
        if s and s != "-" and not s.replace(".", "", 1).isdigit():
            return False
    return True


def render(rep: Report, fmt: str, color: bool = False, width: int | None = None) -> str:
    if fmt == "csv":
        return to_csv(rep)
    if fmt == "json":
        return to_json(rep)
    return to_table(rep, color, width)


def only_rows(rep: Report, keep) -> Report:
    """The same report with only the rows where ``keep`` is true (marks dropped), flagged in its notes."""
    rows = [r for r, k in zip(rep.rows, keep) if k]
    dropped = len(rep.rows) - len(rows)
    return Report(rep.title, rep.columns, rows, rep.notes + [f"{dropped} row(s) left out: the solve did not converge there"],
                  rep.summary, {}, rep.digits, rep.table_columns, rep.warnings)


def write_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` whole or not at all."""
    outfile.write_text(path, text)


# --- result -> report converters ---------------------------------------------------------------
SOLVE_COLUMNS = ["speed_kph", "frh_mm", "rrh_mm", "rake_deg", "downforce_front_n", "downforce_rear_n",
                 "downforce_n", "drag_n", "balance_front_pct", "efficiency", "czs_m2", "cds_m2",
                 "tyre_load_front_n", "tyre_load_rear_n", "susp_travel_front_mm", "susp_travel_rear_mm",
                 "tyre_defl_front_mm", "tyre_defl_rear_mm", "aero_slope_front_n_per_mm",
                 "aero_slope_rear_n_per_mm", "bump_front", "bump_rear", "outside_map", "plank_contact", "converged"]

SOLVE_TABLE = ["speed_kph", "frh_mm", "rrh_mm", "rake_deg", "downforce_n", "downforce_front_n", "downforce_rear_n",
               "drag_n", "balance_front_pct", "efficiency", "bump_front", "bump_rear", "outside_map",
               "plank_contact"]


def solve_report(name: str, batch, res, b: int = 0) -> Report:
    """Quasi-static table of setup ``b`` (half car)."""
    q = 0.5 * batch.col("rho")[b] * (res.speed_kph / 3.6) ** 2
    fz = res["aero_f"][b] + res["aero_r"][b]
    fd = res["drag"][b]
    with np.errstate(invalid="ignore", divide="ignore"):
        eff = np.where(fd > 0, fz / np.where(fd > 0, fd, 1), np.nan)
        czs_eff = np.where(q > 0, fz / np.where(q > 0, q, 1), res["czs"][b])
    ws = [batch.col("w_static", 0)[b], batch.col("w_static", 1)[b]]
    cols = {
        "speed_kph": res.speed_kph, "frh_mm": res["frh"][b] / MM, "rrh_mm": res["rrh"][b] / MM,
        "rake_deg": res.rake_deg[b], "downforce_front_n": res["aero_f"][b], "downforce_rear_n": res["aero_r"][b],
        "downforce_n": fz, "drag_n": fd, "balance_front_pct": 100 * res.balance_front[b], "efficiency": eff,
        "czs_m2": czs_eff, "cds_m2": res["cds"][b], "tyre_load_front_n": res["tyre_f"][b],
        "tyre_load_rear_n": res["tyre_r"][b], "susp_travel_front_mm": (res["w_f"][b] - ws[0]) / MM,
        "susp_travel_rear_mm": (res["w_r"][b] - ws[1]) / MM, "tyre_defl_front_mm": res["dr_f"][b] / MM,
        "tyre_defl_rear_mm": res["dr_r"][b] / MM,
        # d(axle downforce)/d(its ride height): > 0 on the stall side (downforce falls as the car drops)
        "aero_slope_front_n_per_mm": res["slope_f"][b] * MM, "aero_slope_rear_n_per_mm": res["slope_r"][b] * MM,
        "bump_front": res.bump_engaged[b, :, 0],
        "bump_rear": res.bump_engaged[b, :, 1], "outside_map": res.outside_map[b],
        "plank_contact": res.plank_contact[b], "converged": res.converged[b],
    }
    rows = [list(r) for r in zip(*(cols[c] for c in SOLVE_COLUMNS))]
    notes, summary = [], {}
    first = res.first_bump_contact(b)
    for label in ("front", "rear"):
        start = float(res.speed_kph[first[label]]) if label in first else None
        summary[f"bump_{label}_from_kph"] = start
        notes.append(f"{label} bump stop: " + (f"touches from {start:g} kph" if start is not None
                                               else "not reached"))
    warnings = []
    if res.outside_map[b].any():
        first = float(res.speed_kph[np.argmax(res.outside_map[b])])
        warnings.append(f"{name}: ride heights leave the aero map's domain from {first:g} kph "
                        "(values there are extrapolated; rows flagged outside_map)")
    if res.plank_contact[b].any():
        first = float(res.speed_kph[np.argmax(res.plank_contact[b])])
        warnings.append(f"{name}: the plank touches the ground from {first:g} kph (floor on its contact "
                        "stiffness; rows flagged plank_contact)")
    if res.fold[b].any():
        first = float(res.speed_kph[np.argmax(res.fold[b])])
        warnings.append(f"{name}: the equilibrium branch folds or is lost near {first:g} kph")
    summary["warnings"] = warnings
    summary["setup"] = name
    digits = {"speed_kph": 0, "downforce_front_n": 0, "downforce_rear_n": 0, "downforce_n": 0, "drag_n": 0,
              "tyre_load_front_n": 0, "tyre_load_rear_n": 0, "balance_front_pct": 2, "efficiency": 3,
              "rake_deg": 3, "frh_mm": 2, "rrh_mm": 2}
    return Report(f"{name}: quasi-static ride heights and aero vs speed", SOLVE_COLUMNS, rows, notes, summary,
                  digits=digits, table_columns=SOLVE_TABLE, warnings=warnings)


QUARTER_COLUMNS = ["speed_kph", "rh_mm", "susp_travel_mm", "tyre_defl_mm", "tyre_load_n", "downforce_n",
                   "converged"]


def quarter_solve_report(name: str, batch, res, b: int = 0) -> Report:
    rh, w, dr, tyre, aero = (res[c][b] for c in ("rh", "w", "dr", "tyre", "aero"))
    ok = res.converged[b]
    w0 = batch.col("w_static", 0)[b]
    rows = [[v, rh[k] / MM, (w[k] - w0) / MM, dr[k] / MM, tyre[k], aero[k], bool(ok[k])]
            for k, v in enumerate(res.speed_kph)]
    warnings = []
    for flag, text in ((res.plank_contact[b], "the plank touches the ground"),
                       (res.fold[b], "the equilibrium jumps to another branch (snap-down) or is lost")):
        if flag.any():
            warnings.append(f"{name}: {text} from {res.speed_kph[np.argmax(flag)]:g} kph")
    return Report(f"{name}: quarter car, quasi-static ride height vs speed", QUARTER_COLUMNS, rows,
                  summary={"setup": name, "warnings": warnings},
                  digits={"speed_kph": 0, "tyre_load_n": 0, "downforce_n": 0}, warnings=warnings)


def stability_report(name: str, st, b: int = 0, kerb_mm=None) -> Report:
    """Modes per speed; with ``kerb_mm`` (per speed) the smallest kerb that sets off porpoising."""
    nm = st.freq_hz.shape[2]
    cols = ["speed_kph"]
    tags = [n.replace(" ", "_") for n in st.names]
    for m in range(nm):
        cols += [f"{tags[m]}_hz", f"{tags[m]}_zeta"]
    cols += ["min_zeta", "stable"] + (["kerb_trigger_mm"] if kerb_mm is not None else [])
    rows = []
    for k, v in enumerate(st.speed_kph):
        row = [v]
        for m in range(nm):
            row += [st.freq_hz[b, k, m], st.zeta[b, k, m]]
        row += [st.min_zeta[b, k], bool(st.stable[b, k])]
        if kerb_mm is not None:
            row.append(kerb_mm[k])
        rows.append(row)
    onset = st.onset_kph[b]
    notes = []
    if np.isfinite(onset):
        notes.append(f"onset: {onset:.0f} kph, {st.onset_hz[b]:.1f} Hz ({st.onset_mode[b]} mode loses its damping)")
    else:
        notes.append(f"onset: none up to {st.speed_kph[-1]:g} kph (every mode damped)")
    if np.isfinite(st.divergence_kph[b]):
        notes.append(f"static divergence (snap-down) from {st.divergence_kph[b]:g} kph")
    if kerb_mm is not None:
        from ridecalc.analysis.runs import KERB_HEIGHTS_MM, KERB_LENGTH_M

        trig = np.asarray(kerb_mm, float)
        low = [f"{v:g}" for v, k, ok in zip(st.speed_kph, trig, st.stable[b]) if ok and np.isfinite(k)]
        notes.append(f"kerb_trigger_mm: the smallest kerb ({KERB_LENGTH_M:g} m raised cosine met at constant speed, "
                     f"tried at {', '.join(f'{h:g}' for h in KERB_HEIGHTS_MM)} mm) after which the car porpoises "
                     "on its own; 0 where it needs none (linearly unstable), none where even the largest decays")
        if low:
            notes.append(f"kerb-triggered porpoising: linearly stable but set off by a kerb at {', '.join(low)} kph")
    summary = {"setup": name, "onset_kph": onset, "onset_hz": st.onset_hz[b], "onset_mode": st.onset_mode[b],
               "divergence_kph": st.divergence_kph[b]}
    digits = {c: 2 for c in cols if c.endswith("_hz")} | {c: 3 for c in cols if "zeta" in c} | {
        "speed_kph": 0, "kerb_trigger_mm": 0}
    return Report(f"{name}: modes vs speed (linearised about the quasi-static equilibrium)", cols, rows, notes,
                  summary, digits=digits)


VERDICT_FIELDS = ["porpoising", "onset_kph", "onset_s", "freq_hz", "frh_pp_mm", "rrh_pp_mm", "pitch_pp_deg",
                  "peak_g", "plank_strikes", "tyre_liftoffs", "wk_rms_m_s2", "vdv_m_s1_75", "mtvv_m_s2", "cycles",
                  "sustained", "growth_pct_per_cycle", "bump_response", "bump_peak_pp_mm", "bump_cycles", "decay_s",
                  "seeds", "seeds_porpoising", "onset_median_kph", "onset_max_kph", "min_frh_mm", "min_rrh_mm"]


def verdict_text(v, top_kph: float) -> str:
    if v.porpoising:
        return f"{v.onset_kph:.0f} kph, {v.freq_hz:.1f} Hz"
    return f"none < {top_kph:.0f}"


def bump_text(v) -> str:
    return (f"bump response: peak {v.bump_peak_pp_mm:.1f} mm peak-to-peak, {v.bump_cycles} cycles over the "
            f"thresholds, decayed in {v.decay_s:.2f} s ({v.growth_pct_per_cycle:+.0f} % per cycle)")


def simulate_report(name: str, outcome, b: int = 0) -> Report:
    v = outcome.verdicts[b]
    rows = [[f, getattr(v, f)] for f in VERDICT_FIELDS]
    if not outcome.sim.model.half:  # one ride height, no pitch
        one = {"frh_pp_mm": "rh_pp_mm", "min_frh_mm": "min_rh_mm"}
        rows = [[one.get(f, f), x] for f, x in rows if f not in ("rrh_pp_mm", "pitch_pp_deg", "min_rrh_mm")]
    td, qs_mean = outcome.mean_downforce_n(b)
    rows += [["mean_downforce_n", td], ["mean_downforce_quasi_static_n", qs_mean]]
    top = float(outcome.sim.speed_kph.max())
    if v.porpoising:
        verdict = (f"PORPOISING from {verdict_text(v, top)}, envelope {v.growth_pct_per_cycle:+.0f} % per cycle at "
                   f"the onset, {v.cycles} cycles over the thresholds, "
                   + ("still going at the end of the run" if v.sustained else "over before the end of the run"))
    else:
        verdict = f"no porpoising up to {top:.0f} kph"
    notes = [f"verdict: {verdict}"]
    if v.seeds > 1:
        notes.append(f"roads: {v.seeds} roughness seeds ({outcome.seeds[0]} to {outcome.seeds[-1]}); "
                     + (f"{v.seeds_porpoising} porpoise, onset earliest {v.onset_kph:.0f}, median "
                        f"{v.onset_median_kph:.0f}, latest {v.onset_max_kph:.0f} kph; the verdict is the earliest"
                        if v.porpoising else "none porpoises"))
    if v.bump_response and not v.porpoising:
        notes.append(bump_text(v))
    travel = outcome.mass_damper_travel_mm(b)
    if travel is not None:  # what stroke the mass damper needs
        rows.append(["mass_damper_stroke_mm", float(travel.max())])
        notes.append(f"mass damper: travels up to {travel.max():.1f} mm from its rest on the body (over "
                     f"{travel.shape[0]} road{'s' if travel.shape[0] > 1 else ''}; no stroke limit is modelled)")
    summary = {"setup": name} | {f: x for f, x in rows}
    return Report(f"{name}: time-domain run", ["quantity", "value"], rows, notes, summary, wide_csv=True)


TRACE_COLUMNS = ["time_s", "speed_kph", "frh_mm", "rrh_mm", "pitch_deg", "downforce_front_n",
                 "downforce_rear_n", "accel_vertical_g", "susp_travel_front_mm", "susp_travel_rear_mm",
                 "tyre_defl_front_mm", "tyre_defl_rear_mm", "tyre_load_front_n", "tyre_load_rear_n",
                 "plank_force_n"]


QUARTER_TRACE_COLUMNS = ["time_s", "speed_kph", "rh_mm", "downforce_n", "accel_vertical_g", "susp_travel_mm",
                         "tyre_defl_mm", "tyre_load_n", "plank_force_n"]


def trace_report(name: str, outcome, pitch_deg, b: int = 0) -> Report:
    s = outcome.sim
    batch_ws = outcome.static_travel_m(b)
    if not s.model.half:  # the quarter car: one corner, one ride height, no pitch
        cols = [s.t_s, s.speed_kph, s["frh"][b] / MM, s["aero_f"][b], s["accel"][b], (s["w_f"][b] - batch_ws[0]) / MM,
                s["dr_f"][b] / MM, s["tyre_f"][b], s["plank"][b]]
        names = list(QUARTER_TRACE_COLUMNS)
    else:
        cols = [s.t_s, s.speed_kph, s["frh"][b] / MM, s["rrh"][b] / MM, pitch_deg, s["aero_f"][b], s["aero_r"][b],
                s["accel"][b], (s["w_f"][b] - batch_ws[0]) / MM, (s["w_r"][b] - batch_ws[1]) / MM, s["dr_f"][b] / MM,
                s["dr_r"][b] / MM, s["tyre_f"][b] / 2, s["tyre_r"][b] / 2, s["plank"][b]]  # tyre loads per wheel
        names = list(TRACE_COLUMNS)
    if s.model.extras:  # a mass damper's travel relative to the body
        cols.append(s["md_travel"][b] / MM)
        names.append("mass_damper_travel_mm")
    return Report(f"{name}: time histories", names, [list(r) for r in zip(*cols)])


def sweep_columns(res) -> list[str]:
    keys = list(res.varied_keys)
    cols = ["point"] + keys + ["d_front_mm", "d_rear_mm", "frh_static_mm", "rrh_static_mm"]
    for v in res.ref_kph:
        cols += [f"downforce_{v:g}kph_n"]
    d = res.decision_kph
    cols += [f"drag_{d:g}kph_n", f"efficiency_{d:g}kph", f"balance_{d:g}kph_pct", "balance_shift_max_pct",
             "stability_onset_kph", "stability_hz", "divergence_kph", "td_porpoising", "td_onset_kph", "td_hz",
             "td_peak_g", "td_wk_rms_m_s2", "td_min_frh_mm", "td_min_rrh_mm", "plank_contact", "min_frh_mm",
             "min_rrh_mm", "onset_kph",
             "onset_margin_kph", "onset", "eligible", "recommended", "base", "ruled_out", "ruled_out_detail"]
    if res.lap_time_s is not None:
        cols.insert(cols.index("onset_kph"), "lap_time_s")
    return cols


def sweep_rows(res, start: int = 0, stop: int | None = None) -> Iterator[list]:
    """The rows of points ``start`` to ``stop`` (all by default), one at a time."""
    keys = list(res.varied_keys)
    laps = res.lap_time_s is not None
    k = res.ref_kph.index(res.decision_kph)
    shift = np.abs(res.balance_shift_pct).max(axis=1)
    onset_kph, source, margin = res.onset_kph, res.onset_source, res.onset_margin_kph
    reach = res.reach_kph
    for i in range(start, res.frh_mm.size if stop is None else min(stop, res.frh_mm.size)):
        v = res.td[i]
        if not np.isfinite(onset_kph[i]):
            onset = f"none < {reach:.0f}"
        elif source[i] == "time domain":
            onset = f"{onset_kph[i]:.0f} kph, {v.freq_hz:.1f} Hz"
        elif source[i] == "linear":
            onset = f"{onset_kph[i]:.0f} kph, {res.stab_hz[i]:.1f} Hz (linear)"
        else:
            onset = f"{onset_kph[i]:.0f} kph (divergence)"
        fz, fd = res.downforce_n[i, k], res.drag_n[i, k]
        row = [i] + ([float(x) for x in res.varied[i]] if keys else []) + [
            res.d_front_mm[i], res.d_rear_mm[i], res.frh_mm[i], res.rrh_mm[i]]
        row += list(res.downforce_n[i])
        row += [fd, fz / fd if fd > 0 else np.nan, res.balance_pct[i, k], shift[i], res.stab_onset_kph[i],
                res.stab_hz[i], res.stab_divergence_kph[i]]
        if v is None:
            row += [None, None, None, None, None, None, None]
        else:
            row += [v.porpoising, v.onset_kph, v.freq_hz, v.peak_g, v.wk_rms_m_s2, v.min_frh_mm, v.min_rrh_mm]
        low = res.min_rh_mm[i] if res.min_rh_mm is not None else (np.nan, np.nan)
        row += [bool(res.plank[i]), float(low[0]), float(low[1])] + ([res.lap_time_s[i]] if laps else []) + [
            onset_kph[i], margin[i], onset, bool(res.eligible[i]), i == res.best, i == res.base_index and res.base_exact,
            res.ruled_out[i] if res.ruled_out else "", res.ruled_out_detail[i] if res.ruled_out_detail else ""]
        yield row


STREAM_BLOCK = 1000  # rows per block of a streamed sweep file


def write_sweep_rows(path, res) -> int:
    """The sweep's rows as a CSV (or Parquet, with pyarrow) written block by block to a temporary
    file and renamed at the end: the rows are never held as one table or one text."""
    cols = sweep_columns(res)
    n = res.frh_mm.size
    with outfile.atomic(path) as tmp:
        if str(path).lower().endswith(".parquet"):
            pq, pa = _parquet()
            writer = None
            for start in range(0, n, STREAM_BLOCK):
                block = list(sweep_rows(res, start, start + STREAM_BLOCK))
                table = pa.table({c: [_clean(r[j]) for r in block] for j, c in enumerate(cols)})
                writer = writer or pq.ParquetWriter(tmp, table.schema)
                writer.write_table(table)
            writer.close()
        else:
            with open(tmp, "w", encoding="utf-8", newline="") as fh:
                w = csv.writer(fh, lineterminator="\n")
                w.writerow(cols)
                for row in sweep_rows(res):
                    w.writerow([_csv_cell(v) for v in row])
    return n


def _parquet():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        from ridecalc import install

        raise InputError(f"-o FILE.parquet needs pyarrow: {install.hint('parquet')} (or write .csv)") from None
    return pq, pa


def _base_values(res) -> list[float]:
    """The base setup's values of a study's keys."""
    from ridecalc.input import keys

    data = res.base.model_dump()
    return [float(keys.get(data, k)) for k in res.varied_keys]


def _pick_lines(res) -> list[str]:
    """The recommendation, as an engineer reads it first: the pick and its changes, what it buys
    against the base, its balance shift, margin and lowest ride heights; or the nearest miss."""
    keys = list(res.varied_keys)
    d = res.decision_kph
    k = res.ref_kph.index(d)
    margin, reach = res.onset_margin_kph, res.reach_kph
    clear = res.top_kph + res.margin_kph
    b, base = res.best, res.base_index
    if b < 0:
        if res.coverage_warning:
            out = [f"recommended: none: the time domain was not run up to {clear:g} kph, so no point is known "
                   "to clear it"]
        else:
            both = "both analyses" if res.td and res.td[0] is not None else "the stability analysis"
            out = [f"recommended: none: no point clears {clear:g} kph in {both} with its balance within the "
                   f"tolerance and the floor above {res.min_clearance_mm:g} mm"
                   + (", and holds it within the height tolerance" if res.checked else "")]
        return out + _nearest_miss(res)
    what = (", ".join(f"{key} = {v:g}" for key, v in zip(keys, res.varied[b])) if keys else
            f"static FRH {res.frh_mm[b]:g} mm, RRH {res.rrh_mm[b]:g} mm "
            f"({res.d_front_mm[b]:+g}/{res.d_rear_mm[b]:+g} mm from the base)")
    m = margin[b]
    held = f"{m:+.0f} kph" if np.isfinite(m) else f"{reach - res.top_kph:+.0f} kph at least (no onset up to {reach:g})"
    roads = f", on {res.seeds} roads" if res.seeds > 1 else ""
    out = [f"recommended: point {b}: {what}"]
    fz, fz0 = res.downforce_n[b, k], res.downforce_n[base, k]
    whose = "the base's" if res.base_exact else f"point {base}'s, the nearest to the base"
    buys = f"  downforce {fz:.0f} N at {d:g} kph ({fz - fz0:+.0f} N against {whose} {fz0:.0f})"
    if res.laps_s is not None:
        t0, t1 = res.laps_s
        buys += f"; quasi-static lap {t1:.2f} s ({t1 - t0:+.2f} s against the base's {t0:.2f})"
    out.append(buys)
    shift = res.balance_shift_pct[b]
    j = int(np.argmax(np.abs(shift)))
    out.append(f"  balance {shift[j]:+.2f} %-points at {res.ref_kph[j]:g} kph (at most; tolerance {res.tolerance_pct:g}); "
               f"onset margin {held} over {res.top_kph:g} kph, and at least {res.margin_kph:g} kph with both heights "
               f"{res.rh_tolerance_mm:g} mm either way{roads}")
    if res.min_rh_mm is not None:
        lo, v = res.min_rh_mm[b], res.td[b]
        td = (f"; FRH {v.min_frh_mm:.1f}, RRH {v.min_rrh_mm:.1f} mm in the time domain" if v is not None else "")
        out.append(f"  lowest ride heights: FRH {lo[0]:.1f}, RRH {lo[1]:.1f} mm quasi-static ({res.ref_kph[0]:g}-"
                   f"{res.ref_kph[-1]:g} kph){td}; the floor must stay above {res.min_clearance_mm:g} mm")
    held = res.scenario_onsets.get(b) or {}
    if held:
        out.append("  holds in every scenario: " + ", ".join(
            f"{n} (onset {o:.0f} kph)" if np.isfinite(o) else f"{n} (no onset up to {reach:g})" for n, o in held.items()))
    out += _edge(res)
    return out


def _grid_axes(res):
    nf, nr = res.shape
    return nf, nr, res.frh_mm.reshape(nf, nr)[:, 0], res.rrh_mm.reshape(nf, nr)[0]


def _edge(res) -> list[str]:
    """Whether the pick sits on the grid's edge, where the objective may improve beyond it."""
    if not res.shape or res.varied_keys:
        return []
    nf, nr, frh, rrh = _grid_axes(res)
    a, c = divmod(res.best, nr)
    where = [f"{name} {'lowest' if i == 0 else 'highest'} ({axis[i]:g} mm)"
             for name, i, n, axis in (("FRH", a, nf, frh), ("RRH", c, nr, rrh)) if i in (0, n - 1) and n > 1]
    if not where:
        return []
    return [f"  on the grid's edge at the {' and the '.join(where)}: the objective may still improve beyond it; "
            "extend the grid that way (--front/--rear) to know"]


def _nearest_miss(res) -> list[str]:
    """With no pick: the point closest to qualifying (the largest onset margin among the points whose
    balance holds) and the direction of the grid that gains most margin per mm there."""
    margin = np.nan_to_num(res.onset_margin_kph, nan=res.reach_kph - res.top_kph)
    ok_bal = np.abs(res.balance_shift_pct).max(axis=1) <= res.tolerance_pct + 1e-12
    pool = np.flatnonzero(ok_bal) if ok_bal.any() else np.arange(margin.size)
    i = int(pool[np.argmax(margin[pool])])
    where = (", ".join(f"{key} = {v:g}" for key, v in zip(res.varied_keys, res.varied[i])) if res.varied_keys else
             f"static FRH {res.frh_mm[i]:g}, RRH {res.rrh_mm[i]:g} mm")
    out = [f"  nearest miss: point {i} ({where}), its own onset margin {margin[i]:+.0f} kph ({res.margin_kph:g} "
           f"needed): {res.ruled_out_detail[i] if res.ruled_out_detail else 'ruled out'}"]
    if res.shape and not res.varied_keys:
        nf, nr, frh, rrh = _grid_axes(res)
        grid = margin.reshape(nf, nr)
        a, c = divmod(i, nr)
        slopes = []
        for name, idx, axis, along in (("FRH", a, frh, 0), ("RRH", c, rrh, 1)):
            n = axis.size
            if n > 1:
                lo, hi = max(idx - 1, 0), min(idx + 1, n - 1)
                sl = (grid[hi, c] - grid[lo, c]) if along == 0 else (grid[a, hi] - grid[a, lo])
                slopes.append((sl / (axis[hi] - axis[lo]), name))
        if slopes and res.ruled_out and res.ruled_out[i] in ("onset", "margin", "tolerance", "seeds"):
            g, name = max(slopes, key=lambda x: abs(x[0]))
            if g != 0:
                out.append(f"  what would move it: {'raising' if g > 0 else 'lowering'} the static {name} gains most, "
                           f"about {abs(g):.1f} kph of margin per mm there")
    return out


def _risk_clause(res) -> str:
    """The rule's ``max_risk``, when it bounds the pick, in the words of the rule's line."""
    rule = getattr(res, "rule", None)
    if rule is None or rule.max_risk is None:
        return ""
    return (f", and (with an uncertainty: section) a risk of an onset below {rule.clear_kph:g} kph over it of at most "
            f"{100 * rule.max_risk:g} %")


RULED_OUT_LEGEND = ("ruled_out: onset (porpoises below the top speed), margin (onset within the margin above it), "
                    "coverage (not analysed far enough), clearance (the floor comes down to --min-clearance-mm "
                    "or touches), balance (shifts more than the tolerance), tolerance (fails "
                    "with a static height moved by the height tolerance), scenario:NAME (fails in that scenario), "
                    "seeds (fails on another road), risk (its probability of porpoising over its uncertainty: "
                    "more than --max-risk); empty: the pick, or a point the rule lets through that was not "
                    "reached (column eligible: passes the grid's figures, before the candidates' checks)")


def _sweep_summary(res) -> dict:
    """A sweep's or a study's figures by name (what its JSON carries beside the rows)."""
    keys = list(res.varied_keys)
    d = res.decision_kph
    summary = {"setup": res.base.name, "points": int(res.frh_mm.size), "recommended_point": res.best if res.best >= 0 else None,
               "base_point": res.base_index if res.base_exact else None, "nearest_base_point": res.base_index,
               "decision_kph": d, "top_kph": res.top_kph,
               "balance_tolerance_pct": res.tolerance_pct, "margin_kph": res.margin_kph,
               "rh_tolerance_mm": res.rh_tolerance_mm, "seeds": res.seeds, "objective": res.objective,
               "rule": res.rule.describe() if res.rule is not None else None}
    if res.best >= 0:
        summary |= {"recommended_frh_mm": float(res.frh_mm[res.best]), "recommended_rrh_mm": float(res.rrh_mm[res.best])}
        summary |= {f"recommended_{k}": float(v) for k, v in zip(keys, res.varied[res.best])} if keys else {}
        if res.laps_s is not None:
            summary |= {"base_lap_time_s": res.laps_s[0], "recommended_lap_time_s": res.laps_s[1]}
    if res.shape and not keys:
        nf, nr, frh, rrh = _grid_axes(res)
        summary["grid"] = {"frh_static_mm": [float(v) for v in frh], "rrh_static_mm": [float(v) for v in rrh],
                           "onset_kph": [[_clean(v) for v in row] for row in res.onset_kph.reshape(nf, nr)],
                           "ruled_out": [list(res.ruled_out[a * nr:(a + 1) * nr]) for a in range(nf)]}
    if res.scenario_onsets:  # each checked candidate's onset in each scenario (None: none found)
        summary["scenario_onsets_kph"] = {str(c): {n: _clean(o) for n, o in on.items()}
                                          for c, on in res.scenario_onsets.items() if on}
    if res.sensitivity:
        summary["sensitivity"] = {f"{c.figure}:{c.key}": {"spread": c.spread, "highest_at": c.highest_at,
                                                          "end_to_end": c.end_to_end} for c in res.sensitivity}
    return summary


def sweep_report(res, rows: bool = True, wide: bool = False) -> Report:
    """The recommendation first (before the table), the onset grid, then one row per point (a
    compact set of columns; ``wide``: the former full set); the base and the pick marked.
    ``rows=False``: the notes and summary only (the rows streamed elsewhere)."""
    keys = list(res.varied_keys)
    cols = sweep_columns(res)
    laps = res.lap_time_s is not None
    d = res.decision_kph
    rows = list(sweep_rows(res)) if rows else []
    marks = {}
    for i in range(len(rows)):
        label = " ".join(x for x, on in (("base", i == res.base_index and res.base_exact), ("BEST", i == res.best))
                         if on)
        if label:
            marks[i] = label
    notes = _pick_lines(res)
    if not res.base_exact:
        here = ", ".join(f"{k} = {v:g}" for k, v in zip(res.varied_keys, _base_values(res)))
        near = ", ".join(f"{k} = {v:g}" for k, v in zip(res.varied_keys, res.varied[res.base_index]))
        notes.insert(1, f"  the base ({here}) is not a point of this study; the nearest is point {res.base_index} "
                        f"({near})")
    for i, passed, why in res.checked:
        if not passed:
            notes.append(f"  point {i} ({res.frh_mm[i]:g}/{res.rrh_mm[i]:g} mm) ruled out: {why}")
    if res.shape:
        notes += ["", _grid_view(res)]
    first = len(notes)  # printed before the table
    by = "stability and time domain" if res.td and res.td[0] is not None else "stability only: --no-time-domain"
    best_of = "shortest quasi-static lap" if laps else f"most downforce at {d:g} kph"
    notes.append(f"rule: {best_of} among points whose onset ({by}) is at least "
                 f"{res.margin_kph:g} kph above the top speed {res.top_kph:g} kph, with balance within "
                 f"{res.tolerance_pct:g} %-points of the base at {', '.join(f'{v:g}' for v in res.ref_kph)} kph, "
                 f"the floor above {res.min_clearance_mm:g} mm (--min-clearance-mm), "
                 f"still so with both static heights {res.rh_tolerance_mm:g} mm either way"
                 + (f" and on {res.seeds} road seeds" if res.seeds > 1 else "") + _risk_clause(res)
                 + f"; {int(res.eligible.sum())} of {res.frh_mm.size} qualify on the grid, {len(res.checked)} checked"
                 + (f" ({res.extra_runs} extra time-domain runs)" if res.extra_runs else ""))
    notes.append(RULED_OUT_LEGEND)
    from ridecalc.analysis import coverage

    notes.append(coverage.analysed(0, res.stab_max_kph, "linear stability")
                 + (f"; time domain up to {res.td_max_kph:.0f} kph" if np.isfinite(res.td_max_kph) else ""))
    if res.sensitivity:
        for figure, unit in (("onset_kph", "kph"), ("downforce_n", "N")):
            part = sorted((c for c in res.sensitivity if c.figure == figure), key=lambda c: -c.spread)
            if part:
                notes.append(f"sensitivity of {figure} (its mean over each key's values, highest minus lowest): "
                             + ", ".join(f"{c.key} {c.spread:.0f} {unit} (highest at {c.highest_at:g})"
                                         for c in part))
    summary = _sweep_summary(res)
    if wide:
        table = ["point"] + keys + ([] if keys else ["d_front_mm", "d_rear_mm"]) + ["frh_static_mm", "rrh_static_mm"] + \
                [f"downforce_{v:g}kph_n" for v in res.ref_kph] + \
                [f"efficiency_{d:g}kph", "balance_shift_max_pct"] + (["lap_time_s"] if laps else []) + \
                ["onset", "onset_margin_kph", "td_peak_g", "ruled_out"]
    else:  # what an engineer reads, within 120 columns
        table = ["point"] + keys + ([] if keys else ["frh_static_mm", "rrh_static_mm"]) + \
                [f"downforce_{d:g}kph_n", "balance_shift_max_pct"] + (["lap_time_s"] if laps else []) + \
                ["onset_kph", "ruled_out"]
    digits = {"d_front_mm": 0, "d_rear_mm": 0, "frh_static_mm": 1, "rrh_static_mm": 1, "balance_shift_max_pct": 2,
              "td_peak_g": 2, f"efficiency_{d:g}kph": 3, "onset_margin_kph": 0, "lap_time_s": 2,
              "onset_kph": 0} | {f"downforce_{v:g}kph_n": 0 for v in res.ref_kph}
    title = (f"{res.base.name}: study of {counted(res.frh_mm.size, 'point')} over {', '.join(keys)}" if keys else
             f"{res.base.name}: static ride-height sweep ({res.frh_mm.size} points)")
    return Report(title, cols, rows, notes, summary,
                  marks, digits, table, warnings=[res.coverage_warning] if res.coverage_warning else [],
                  notes_first=first, note_width=118)


def _grid_view(res) -> str:
    """Porpoising onset over the static FRH (rows) x RRH (columns) grid, in kph; '-' for none."""
    nf, nr = res.shape
    frh = res.frh_mm.reshape(nf, nr)[:, 0]
    rrh = res.rrh_mm.reshape(nf, nr)[0]
    reach = res.reach_kph
    lines = [f"onset speed [kph] over static FRH (rows) x RRH (columns) [mm]; '-' none up to {reach:g} kph",
             f"(a pick needs none below {res.top_kph + res.margin_kph:g}: top speed {res.top_kph:g} + margin "
             f"{res.margin_kph:g}); * recommended, [ ] base"]
    lines.append("FRH\\RRH " + "".join(f"{r:>8g}" for r in rrh))
    onset = res.onset_kph
    for a in range(nf):
        cells = []
        for c in range(nr):
            i = a * nr + c
            txt = f"{onset[i]:.0f}" if np.isfinite(onset[i]) and onset[i] < reach else "-"
            if i == res.best:
                txt = "*" + txt
            if i == res.base_index:
                txt = f"[{txt}]"
            cells.append(f"{txt:>8}")
        lines.append(f"{frh[a]:>7g} " + "".join(cells))
    return "\n".join(lines)


def _short(v) -> str:
    text = f"{v:g}" if isinstance(v, float) else "-" if v is None else str(v)
    return text if len(text) <= 48 else text[:45] + "..."


def compare_report(cmp) -> Report:
    """Each figure of every setup, and its delta against the first; first, what differs in their inputs."""
    from ridecalc.analysis.comparison import delta as comparison_delta

    letters = cmp.letters
    two = len(letters) == 2
    rows = []
    for name, *vals in cmp.figures:
        none = (lambda x: None if np.isinf(x) else x) if name.endswith("onset_kph") else (lambda x: x)  # noqa: E731
        rows.append([name, *(none(v) for v in vals), *(comparison_delta(vals[0], v) for v in vals[1:])])
    cols = ["figure", *letters] + (["delta"] if two else [f"delta_{x}" for x in letters[1:]])
    reach = cmp.reach_kph or {}
    kinds = [w for w in reach.get("a", {}) if all(w in reach.get(x, {}) for x in letters)]
    upto = "; ".join(f"{w}: " + ", ".join(f"{x} {reach[x][w]:.0f}" for x in letters) + " kph" for w in kinds)
    names = cmp.names or [cmp.name_a, cmp.name_b]
    notes = []
    if cmp.differs:
        notes.append(f"what differs ({len(cmp.differs)} input key{'s' if len(cmp.differs) != 1 else ''}, the car: "
                     "chains merged):")
        notes += [f"  {key}: " + ", ".join(f"{x} {_short(v)}" for x, v in zip(letters, vals)) for key, vals in cmp.differs]
    else:
        notes.append("what differs: no input key (the setups are the same car and setup)")
    notes.append("")
    first = len(notes)
    notes.append(f"onsets: - = no porpoising up to the speed analysed ({upto}) (+inf in --fail-if); two of them "
                 "differ by 0, none and one found by +-inf")
    summary = {x: n for x, n in zip(letters, names)} | {
        "differs": {key: [_clean(v) if not isinstance(v, (list, dict)) else v for v in vals] for key, vals in cmp.differs}}
    title = "compare: " + ", ".join(f"{x} = {n}" for x, n in zip(letters, names))
    return Report(title, cols, rows, notes, summary, notes_first=first, note_width=118)


STATIC_LABELS = {"static_ride_height_mm.front": "static FRH", "static_ride_height_mm.rear": "static RRH"}


def change_text(key: str, change: float) -> str:
    """``static FRH +3.20 mm`` or ``aero.wings.0.angle_deg +1.4``: a change as the engineer says it."""
    label = STATIC_LABELS.get(key, key)
    unit = " mm" if key in STATIC_LABELS else ""
    return f"{label} {change:+.4g}{unit}" if key not in STATIC_LABELS else f"{label} {change:+.2f}{unit}"


def with_verdict(rep: Report, verdict, what: str = "the new setup") -> Report:
    """The report with a written setup's verdict (:class:`ridecalc.analysis.verdict.Verdict`) as its
    first note, shown before the table, and in its summary (``verdict``)."""
    rep.notes.insert(0, f"{what}: {verdict.line()}")
    rep.notes_first += 1
    rep.summary["verdict"] = verdict.to_dict()
    return rep


def rounding_note(steps) -> str | None:
    """What the crew sets, where it differs from what was solved (``adjust.Rounded``)."""
    moved = [r for r in steps if r.set_to != r.value]
    if not moved:
        return None
    return "set to the crew's steps: " + ", ".join(f"{r.key} {r.set_to:g} (step {r.step:g})" for r in moved)


def target_report(t, steps=()) -> Report:
    """``ridecalc target``: each unknown's value before and after, what the crew sets (``steps``,
    rounded to the car's adjuster steps), the crew's units, and the figures at the target speed and
    at top speed against the setup's."""
    adj = t.base.adjusters
    rows = []
    crew = []
    set_to = {r.key: r.set_to for r in steps}
    for key, a, b in zip(t.keys, t.before, t.after):
        axle = {"static_ride_height_mm.front": "front", "static_ride_height_mm.rear": "rear"}.get(key)
        unit = getattr(adj, axle, None) if adj is not None and axle else None
        turns = (b - a) / unit.mm_per_unit if unit is not None else None
        rows.append([key, a, b, b - a, turns, unit.name if unit is not None else "", set_to.get(key, b)])
        if unit is not None:
            crew.append(f"{axle} {turns:+.2f} {unit.name}")
    asked = ", ".join(f"{n.upper() if n != 'balance' else 'balance'} {v:g} {'%' if n == 'balance' else 'mm'}"
                      for n, v in t.targets.items())
    notes = [f"to reach {asked} at {t.at_kph:g} kph: " + "; ".join(change_text(k, c) for k, c in zip(t.keys, t.changes))]
    if crew:
        notes.append("in the crew's units: " + ", ".join(crew))
    for v in dict.fromkeys((t.at_kph, t.base.top_speed_kph)):
        new, old = t.figures[("new", v)], t.figures[("base", v)]
        notes.append(f"at {v:g} kph: FRH {new['frh_mm']:.2f} mm (was {old['frh_mm']:.2f}), RRH {new['rrh_mm']:.2f} "
                     f"({old['rrh_mm']:.2f}), balance {new['balance_front_pct']:.2f} % ({old['balance_front_pct']:.2f})")
        notes.append(f"  downforce {new['downforce_n']:.0f} N ({old['downforce_n']:.0f}), efficiency "
                     f"{new['efficiency']:.3f} ({old['efficiency']:.3f})")
    if ("new", "top_failure") in t.figures:
        notes.append(f"warning: {t.figures[('new', 'top_failure')]}")
    notes.append(f"solved jointly by scipy's root (hybr) in {t.evaluations} quasi-static solves")
    if rounding_note(steps):
        notes.append(rounding_note(steps))
    summary = {"setup": t.base.name, "at_kph": t.at_kph, "targets": dict(t.targets),
               "set_to": {k: float(v) for k, v in set_to.items()},
               "achieved": {k: float(v) for k, v in t.achieved.items()},
               "changes": {k: float(c) for k, c in zip(t.keys, t.changes)},
               "figures": {f"{w}_{v:g}kph": {k: float(x) for k, x in f.items()} for (w, v), f in t.figures.items()
                           if v != "top_failure"}}
    columns = ["key", "before", "after", "change", "crew_units", "adjuster", "set_to"]
    if not crew:  # no adjusters: no crew's units to show
        rows = [[r[0], r[1], r[2], r[3], r[6]] for r in rows]
        columns = ["key", "before", "after", "change", "set_to"]
    return Report(f"{t.base.name}: target at {t.at_kph:g} kph", columns, rows, notes, summary,
                  digits={"before": 4, "after": 4, "change": 4, "crew_units": 2}, note_width=118)


def lap_report(o) -> Report:
    """The lap in one table: time, sectors, speeds, what porpoising cost, and where it porpoises."""
    from ridecalc.analysis.point_mass_lap import format_lap_time

    r, q = o.lap, o.quasi_static
    rows = [["lap_time", format_lap_time(r.lap_time_s)], ["lap_time_s", r.lap_time_s],
            ["lap_time_quasi_static_s", q.lap_time_s], ["time_lost_in_time_domain_s", o.time_lost_s]]
    rows += [[f"sector_{k + 1}_s", t] for k, t in enumerate(r.sector_times_s)]
    rows += [["top_speed_kph", r.top_speed_kph], ["min_speed_kph", r.min_speed_kph],
             ["mean_downforce_n", float(np.mean(r.downforce_n))], ["track_length_m", r.track.length_m],
             ["porpoising_stretches", len(o.stretches)], ["iterations", o.iterations]]
    low = o.lowest_mm()
    touch = o.plank_contacts
    rows += [["min_frh_mm", low["min_frh_mm"]], ["min_rrh_mm", low["min_rrh_mm"]],
             ["min_frh_braking_mm", low["min_frh_braking_mm"]], ["min_rrh_braking_mm", low["min_rrh_braking_mm"]],
             ["plank_contact_m", sum(b - a for a, b in touch) if touch is not None else np.nan],
             ["plank_contacts", len(touch) if touch is not None else np.nan]]
    notes = []
    if o.trace is None:
        notes.append("quasi-static aero only (--no-time-domain): no porpoising cost")
    else:
        notes.append(f"with the time domain's aero along the lap ({o.iterations} iteration"
                     f"{'s' if o.iterations != 1 else ''}): {o.time_lost_s:+.3f} s against the quasi-static lap")
        for p in o.stretches:
            notes.append(f"porpoising {p.start_m:.0f}-{p.end_m:.0f} m: ride height {p.peak_rh_pp_mm:.1f} mm "
                         f"peak-to-peak, vertical acceleration up to {p.peak_accel_g:.1f} g")
        if not o.stretches:
            notes.append("no porpoising on the lap")
    if touch:
        shown = ", ".join(f"{a:.0f}-{b:.0f} m" if b - a >= 1 else f"{a:.0f} m" for a, b in touch[:6]) + (
            " ..." if len(touch) > 6 else "")
        notes.append(f"the plank touches {len(touch)} time{'s' if len(touch) != 1 else ''}, "
                     f"{sum(b - a for a, b in touch):.1f} m in all: {shown}")
    elif touch is not None:
        notes.append("the plank never touches the ground on the lap")
    notes.append(f"lowest ride heights: FRH {low['min_frh_mm']:.1f}, RRH {low['min_rrh_mm']:.1f} mm; under braking "
                 f"(over 0.5 g): FRH {low['min_frh_braking_mm']:.1f}, RRH {low['min_rrh_braking_mm']:.1f} mm"
                 + (" (quasi-static: no pitch under braking without the time domain)" if o.trace is None else ""))
    summary = {"setup": o.setup.name} | {k: v for k, v in rows}
    digits = {"value": 3}
    return Report(f"{o.setup.name}: lap of {r.track.length_m:.0f} m", ["quantity", "value"], rows, notes,
                  summary, digits=digits, wide_csv=True)


def lap_trace_report(o) -> Report:
    ch = o.channels()
    cols = list(ch)
    return Report(f"{o.setup.name}: lap trace", cols, [list(r) for r in zip(*ch.values())])


def log_comparison_report(name: str, cmp, run, what: str) -> Report:
    """Model against the logged ride heights, per speed bin (``what``: quasi-static or time domain)."""
    cols = ["speed_kph", "samples"]
    data = [cmp.bins_kph, cmp.samples]
    for a in cmp.logged_mm:
        cols += [f"log_{a}_mm", f"model_{a}_mm", f"diff_{a}_mm"]  # diff: model - log
        data += [cmp.logged_mm[a], cmp.model_mm[a], cmp.model_mm[a] - cmp.logged_mm[a]]
    notes = [f"{a.upper()}: model - log {cmp.mean_mm[a]:+.2f} mm on average, RMS {cmp.rms_mm[a]:.2f} mm over "
             f"{cmp.used} samples" for a in cmp.logged_mm]
    summary = {f"rms_{a}_mm": cmp.rms_mm[a] for a in cmp.logged_mm}
    summary.update({f"mean_{a}_mm": cmp.mean_mm[a] for a in cmp.logged_mm})
    summary.update({"samples": cmp.used, "log": run.file, "log_format": run.kind})
    return Report(f"{name}: {what} model vs the {run.kind} log {run.file} (diff = model - log)", cols,
                  [list(r) for r in zip(*data)], notes, summary, digits={"speed_kph": 0})


def _values_text(f) -> str:
    """A factor's values as given: a range, its steps, or the catalogue."""
    if f.continuous:
        return f"{f.low:g} to {f.high:g}"
    if f.listed:
        vals = ",".join(f"{v:g}" for v in sorted(f.values))
        return vals if len(vals) <= 30 else f"{len(f.values)} values, {f.low:g} to {f.high:g}"
    step = f.values[1] - f.values[0] if len(f.values) > 1 else 0.0
    return f"{f.low:g} to {f.high:g} step {step:.6g}"


def _optimise_answer(o, finalists: list[dict], val) -> list[str]:
    """The optimisation's answer lines: the pick's changes (or that none held), its verdict and what
    it buys, each finalist ruled out and why (with its values when none held), what binds, a key at
    the end of its range."""
    res, b = o.final, o.best
    notes = _pick_lines(res)
    if b >= 0:
        changed = o.changed()
        notes[0] = ("best found: " + "; ".join(f"{STATIC_LABELS.get(k, k)} {val(k, res.varied[0, j])} -> "
                                               f"{val(k, res.varied[b, j])}"
                                               for j, k in enumerate(o.keys) if k in changed) if changed else
                    "best found: the base setup itself (no change of the keys scores higher and holds)")
    else:
        notes[0] = (f"best found: none: none of the {o.evaluations} points evaluated held the whole rule"
                    + ("" if o.screened[1] else " (none met the search's constraints with their neighbours)"))
        notes = [n for n in notes if not n.lstrip().startswith("nearest miss")]
    if b != 0 and res.ruled_out_detail and res.ruled_out[0]:
        notes.insert(1, f"  the base setup fails the rule: {res.ruled_out_detail[0]}")
    verdict = o.verdict
    if verdict is not None:
        notes.insert(1, f"{'the pick' if b >= 0 else 'the best finalist'}: {verdict.line()}")
    if b < 0:  # nothing held: each finalist with its values and why it failed
        for f in finalists[1:]:
            notes.append(f"  finalist {f['point']} ({', '.join(f'{k} {val(k, x)}' for k, x in f['values'].items())}): "
                         f"{f['why']}")
    else:
        for i, passed, why in res.checked:
            if not passed and i != 0:  # the base's reason is said above
                notes.append(f"  finalist {i} ruled out: {why}")
    if o.binding:
        by: dict = {}
        for name, key, value, said in o.binding:
            by.setdefault(name, []).append(f"{key} = {value:g}: {said}")
        notes.append("what binds: " + "; ".join(f"{name} ({', '.join(moves)})" for name, moves in by.items()))
    elif b >= 0:
        notes.append("what binds: nothing one step away scores higher (the best of the ranges' own values)")
    if b >= 0:
        edge = [f"{f.key} = {res.varied[b, j]:g} ({'lowest' if res.varied[b, j] == f.low else 'highest'})"
                for j, f in enumerate(o.factors) if res.varied[b, j] in (f.low, f.high)]
        if edge:
            notes.append("at the end of its range: " + ", ".join(edge) + ": the best may lie beyond it; widen the "
                         "range if the car can take it")
    return notes


def optimise_report(o) -> Report:
    """``ridecalc optimise``: the pick and what it buys against the base (as the sweep says it), the
    keys before and after, what binds, the search's convergence and its cost."""
    res = o.final
    b = o.best
    rows = []
    for j, f in enumerate(o.factors):
        before = float(res.varied[0, j])
        after = float(res.varied[b, j]) if b >= 0 else float("nan")
        rows.append([f.key, before, after, float(f"{after - before:.10g}"), _values_text(f)])
    cont = {f.key for f in o.factors if f.continuous}

    def val(key, v):
        return f"{v:.4g}" if key in cont else f"{v:g}"

    finalists = _finalists(o)
    notes = _optimise_answer(o, finalists, val)
    v = o.verdict
    first = len(notes)
    gens = len(o.history) - 1
    unit, fmt = ("s", "{:.3f}") if o.objective == "laptime" else ("N", "{:.0f}")
    seen, held = o.screened
    stop = (f"the budget of {o.budget} distinct points was reached" if "callback" in o.message else
            "the generations the budget allows ran (repeated points are proposed again, not evaluated again)"
            if "Maximum number" in o.message else
            "the population settled on one point" if "successfully" in o.message else
            "no point met every constraint" if "does not satisfy the constraints" in o.message else
            o.message.rstrip("."))
    if o.space:  # every point within the budget: evaluated, not searched for
        notes.append(f"search: the whole space of {o.space} points was searched (every combination of the keys' "
                     f"values, within the budget of {o.budget}): no differential evolution needed")
    else:
        notes.append(f"search: scipy's differential evolution (seed {o.seed}), {o.evaluations} distinct points evaluated "
                     f"of {o.proposed} proposed in {gens} generations (budget {o.budget}); stopped: {stop}")
    notes.append(f"final checks: {seen} of the best feasible points screened with their +-{res.rh_tolerance_mm:g} mm "
                 f"neighbours and scenarios (linear), {held} held; {counted(res.frh_mm.size - 1, 'finalist')} and the base "
                 "through the sweep's checks"
                 + (f" ({res.extra_runs} extra time-domain runs on {res.seeds} roads)" if res.extra_runs else ""))
    step = max(1, -(-len(o.history) // 8))
    last = len(o.history) - 1
    shown = [(i, o.history[i]) for i in list(range(0, len(o.history), step)) + ([last] if last % step else [])]
    what = "shortest quasi-static lap" if o.objective == "laptime" else f"most downforce at {res.decision_kph:g} kph"
    notes.append(f"convergence ({what} among feasible points; generation: evaluations, best, feasible share): "
                 + "; ".join(f"{i}: {g.evaluations}, "
                             + (fmt.format(g.best) + f" {unit}" if np.isfinite(g.best) else "none")
                             + f", {100 * g.feasible_share:.0f} %" for i, g in shown))
    by = "stability in the search; the time domain on the finalists" if res.td and res.td[0] is not None else \
        "stability only: --no-time-domain"
    notes.append(f"rule: {what}, onset ({by}) at least {res.margin_kph:g} kph over the top speed {res.top_kph:g} kph, "
                 f"balance within {res.tolerance_pct:g} %-points of the base at {', '.join(f'{v:g}' for v in res.ref_kph)} kph, "
                 f"the floor above {res.min_clearance_mm:g} mm, all still so with both static heights "
                 f"{res.rh_tolerance_mm:g} mm either way, in every scenario"
                 + (f" and on {res.seeds} road seeds" if res.seeds > 1 else "") + _risk_clause(res))
    k = res.ref_kph.index(res.decision_kph)
    summary = {"setup": o.base.name, "objective": o.objective, "seed": o.seed, "budget": o.budget,
               "evaluations": o.evaluations, "proposed": o.proposed, "generations": gens, "message": o.message,
               "decision_kph": res.decision_kph, "top_kph": res.top_kph, "margin_kph": res.margin_kph,
               "found": b >= 0,
               "base": {"downforce_n": float(res.downforce_n[0, k]), "onset_kph": _clean(res.onset_kph[0])},
               "history": [{"generation": i, "evaluations": g.evaluations, "best": _clean(g.best),
                            "feasible_share": g.feasible_share} for i, g in enumerate(o.history)],
               "binding": [{"constraint": n, "key": key, "value": v, "what": w} for n, key, v, w in o.binding],
               "best": None, "verdict": v.to_dict() if v is not None else None, "finalists": finalists,
               "rule": res.rule.describe() if res.rule is not None else None}
    if b >= 0:
        summary["best"] = {"downforce_n": float(res.downforce_n[b, k]), "onset_kph": _clean(res.onset_kph[b]),
                           "balance_shift_max_pct": float(np.abs(res.balance_shift_pct[b]).max()),
                           "lowest_mm": _clean(float(res.lowest_mm()[b])),
                           "values": {key: float(v) for key, v in zip(o.keys, res.varied[b])},
                           "changes": {key: float(res.varied[b, j] - res.varied[0, j]) for j, key in enumerate(o.keys)
                                       if key in o.changed()}}
        if res.laps_s is not None:
            summary["base"]["lap_time_s"], summary["best"]["lap_time_s"] = res.laps_s
    return Report(f"{o.base.name}: optimised over {counted(len(o.factors), 'key')}", ["key", "base", "best", "change", "values"],
                  rows, notes, summary, digits={f.key: SIGNIFICANT_4 if f.continuous else AS_GIVEN for f in o.factors},
                  notes_first=first, note_width=118,
                  warnings=[res.coverage_warning] if res.coverage_warning else [])


def _finalists(o) -> list[dict]:
    """Every point of an optimisation's final checks (0: the base) with its values, figures and
    verdict, best-scoring first after the base."""
    from ridecalc.analysis.verdict import of_point

    res = o.final
    k = res.ref_kph.index(res.decision_kph)
    out = []
    for i in range(res.frh_mm.size):
        holds = of_point(res, i).holds
        why = "holds" if holds else (res.ruled_out_detail[i] if res.ruled_out_detail else "")
        out.append({"point": i, "base": i == 0, "values": {key: float(x) for key, x in zip(o.keys, res.varied[i])},
                    "downforce_n": float(res.downforce_n[i, k]), "onset_kph": _clean(res.onset_kph[i]),
                    "lap_time_s": _clean(res.lap_time_s[i]) if res.lap_time_s is not None else None,
                    "holds": holds, "ruled_out": res.ruled_out[i] if res.ruled_out else "", "why": why})
    return out


def calibration_report(c) -> Report:
    """``ridecalc calibrate``: each unknown before and after with its 95 % interval (or why it was
    not fitted), the RMS differences before and after per ride height and per 20 kph bin, and the
    pairs of keys this log cannot tell apart."""
    from ridecalc.analysis import calibration as cal

    rows = []
    for u in c.unknowns:
        after = c.value[u.key]
        status = ("not seen: held" if u.key not in c.fitted else "undetermined" if u.key in c.undetermined else
                  "at its bound" if u.key in c.at_bound else "fitted")
        rows.append([u.key, u.given if u.given is not None else u.start, after, c.ci95.get(u.key, float("nan")),
                     u.low, u.high, status])
    used = int(c.used.sum())
    before, after = c.comparison("before"), c.comparison("after")
    notes = _calibration_findings(c, before, after)
    first = len(notes)
    notes.append(f"fitted to {used} of {c.speed_kph.size} samples: steady speed (within {cal.STEADY_ACCEL_M_S2:g} "
                 f"m/s^2 over {cal.SMOOTH_S:g} s) at {cal.MIN_SPEED_KPH:g} kph or more, every ride height logged; "
                 f"quasi-static model at each sample's speed; scipy's least_squares (trf, bounds): {c.message.rstrip('.')} "
                 f"after {c.cost_evaluations} evaluations")
    if c.fitted:
        notes.append(f"95 % intervals from the Jacobian and the residual variance, widened by the residuals' lag-one "
                     f"autocorrelation ({c.autocorrelation:.2f})")
    lines = ["model - log RMS per 20 kph bin [mm]:", "    speed  samples" + "".join(
        f"  {a.upper()} before  after" for a in c.logged_mm)]
    width = cal.logs.BIN_KPH
    for lo, count, rms in c.bin_rms(after.bins_kph, width):
        parts = [f"  {rms[a][0]:10.2f} {rms[a][1]:6.2f}" for a in c.logged_mm]
        lines.append(f"  {lo:3.0f}-{lo + width:<3.0f} {count:8d}" + "".join(parts))
    notes.append("\n".join(lines))
    names = list(c.fitted)
    summary = {"setup": c.base.name, "log": c.run.file, "samples": int(c.speed_kph.size), "used": used,
               "values": {k: float(v) for k, v in c.value.items()}, "ci95": dict(c.ci95),
               "fitted": names, "unseen_rms_mm": dict(c.unseen), "autocorrelation": c.autocorrelation,
               "correlation": {a: {b: float(c.correlation[i, j]) for j, b in enumerate(names)}
                               for i, a in enumerate(names)},
               "rms_before_mm": {a: before.rms_mm[a] for a in c.logged_mm},
               "rms_after_mm": {a: after.rms_mm[a] for a in c.logged_mm}}
    if c.porpoising:
        summary["porpoising"] = c.porpoising
    return Report(f"{c.base.name}: calibrated to {c.run.kind} log {c.run.file}",
                  ["key", "before", "after", "ci95", "low", "high", "status"], rows, notes, summary,
                  digits={u.key: SIGNIFICANT_4 for u in c.unknowns}, notes_first=first, note_width=118)


def _calibration_findings(c, before, after) -> list[str]:
    """What a calibration says first: the RMS before and after per ride height, then what the log
    could not tell (correlated, unseen, undetermined keys, a key at its bound, a start moved into
    its range) and whether what is left is noise."""
    from ridecalc.analysis import calibration as cal

    notes = []
    for a in c.logged_mm:
        m0, m1 = (round(x, 2) + 0.0 for x in (before.mean_mm[a], after.mean_mm[a]))  # no "-0.00"
        notes.append(f"{a.upper()}: model - log RMS {before.rms_mm[a]:.2f} mm before, {after.rms_mm[a]:.2f} mm after "
                     f"(mean {m0:+.2f} -> {m1:+.2f} mm)")
    for i in range(len(c.fitted)):
        for j in range(i + 1, len(c.fitted)):
            if c.fitted[i] in c.undetermined or c.fitted[j] in c.undetermined:
                continue  # said below: no interval at all
            if abs(c.correlation[i, j]) > cal.CORRELATED:
                notes.append(f"warning: {c.fitted[i]} and {c.fitted[j]} correlate {c.correlation[i, j]:+.2f}: these two "
                             "keys cannot be told apart by this log (fix one, or log where they act differently)")
    for key, rms in c.unseen.items():
        notes.append(f"{key}: this log cannot see it (moving it over its range changes the model's ride heights by "
                     f"{rms:.3f} mm RMS at the used samples, under {cal.SEEN_MM:g}): not fitted to noise")
    if c.undetermined:
        notes.append("warning: " + ", ".join(c.undetermined) + ": this log cannot determine them together (one of "
                     "their combinations leaves the ride heights unchanged, e.g. too few speeds): no interval; fix "
                     "one of them, or log more speeds")
    for key in c.at_bound:
        notes.append(f"warning: {key} ended at the end of its range ({c.value[key]:.4g}): the log wants it beyond; "
                     "widen KEY=LO:HI if the car can take it, or another key is missing")
    for u in c.unknowns:
        if u.given is not None:
            notes.append(f"note: {u.key} started at {u.start:.4g}: the setup's {u.given:.4g} lies outside "
                         f"{u.low:g}:{u.high:g} ('before' is the setup's value; the RMS before is at the start)")
    biased = [a for a in c.logged_mm if abs(after.mean_mm[a]) > max(0.1, 0.5 * after.rms_mm[a])]
    if c.fitted and (c.autocorrelation > cal.SYSTEMATIC or biased):
        why = (f"lag-one autocorrelation {c.autocorrelation:.2f}" if c.autocorrelation > cal.SYSTEMATIC else
               "a mean left on " + " and ".join(f"{a.upper()} ({after.mean_mm[a]:+.2f} mm)" for a in biased))
        notes.append(f"warning: what is left is systematic, not noise ({why}):"
                     " the model misses something this log shows (another key, a channel's unit, the car not at "
                     "rest at those speeds); the fitted values may be biased, the intervals are widened for it")
    for a in c.logged_mm:
        if c.fitted and after.rms_mm[a] > before.rms_mm[a] + 0.01:
            notes.append(f"warning: {a.upper()} fits worse after ({before.rms_mm[a]:.2f} -> {after.rms_mm[a]:.2f} mm "
                         "RMS): the keys fitted cannot explain this axle; fit its offset or another key")
    return notes


def porpoising_calibration_report(base, run, p: dict) -> Report:
    """``ridecalc calibrate --porpoising``: the keys before and after, the logged onset and
    frequency against the model's before and after, and the fitted car's margin."""
    rows = [[k, p["start"][k], p["value"][k], *p["equally_good"][k]] for k in p["keys"]]

    def said(x):
        return (f"onset {x['onset_kph']:.0f} kph at {x['freq_hz']:.2f} Hz" if x["onset_kph"] is not None
                else "no porpoising in the run")

    notes = [f"the log porpoises from {p['logged']['onset_kph']:.0f} kph at {p['logged']['freq_hz']:.2f} Hz "
             "(the project's detector on the logged ride heights)",
             f"the model driven by the log's speed: {said(p['before'])} before, {said(p['after'])} after",
             "the fitted car's margin at its top speed: " + (f"{p['margin_kph']:+.0f} kph" if p["margin_kph"] is not None
                                                            else "none found") + f" ({p['margin_note']}; both analyses)"]
    for k in p["keys"]:
        a, b = p["equally_good"][k]
        notes.append(f"{k}: {a:.4g} to {b:.4g} fit the log as well (within 5 kph of onset or 0.25 Hz of the best)")
    if p["unresolved"] and len(p["keys"]) > 1:
        notes.append("warning: this log cannot tell " + " and ".join(p["unresolved"]) + " apart from the other key "
                     "(one ramp's onset and frequency are two numbers that both keys move): fix one from elsewhere "
                     "(--fit one key), or log the car at several held speeds")
    elif p["unresolved"]:
        notes.append(f"warning: {p['unresolved'][0]} over its whole range above fits this log as well: the log's "
                     "onset and frequency barely depend on it (another key sets them)")
    notes.append("the onsets here are the detector's on ride heights alone (no acceleration channel in a log): "
                 "simulate's verdict also reads the acceleration, and the margin is the earliest of the linear "
                 "stability's and the time domain's onsets")
    first = len(notes)
    notes.append(f"fitted by {GRID_NOTE}")
    summary = {k: v for k, v in p.items() if k != "setup"} | {"setup": base.name, "log": run.file}
    return Report(f"{base.name}: porpoising calibrated to {run.kind} log {run.file}",
                  ["key", "before", "after", "as_good_from", "as_good_to"],
                  rows, notes, summary, digits={k: SIGNIFICANT_4 for k in p["keys"]}, notes_first=first,
                  note_width=118)


GRID_NOTE = ("grids of 7 x 7 setups over the keys' ranges, then a cell either side of the best, three times, each "
             "one batch of time-domain runs driven by the log's speed and judged by the same detector as the log; "
             "the miss weighs 5 kph of onset as 0.25 Hz of frequency")


def quarter_sweep_report(res) -> Report:
    """A quarter car's static heights by the sweep's rule: the pick first, a row per height."""
    k = res.ref_kph.index(res.decision_kph)
    clear = res.top_kph + res.margin_kph
    rows, marks = [], {}
    for i, h in enumerate(res.heights_mm):
        rows.append([i, float(h), float(res.downforce_n[i, k]), float(res.lowest_mm[i]), res.stab_onset_kph[i],
                     res.td_onset_kph[i], res.onset_kph[i], res.ruled_out[i]])
        label = " ".join(x for x, on in (("base", i == res.base_index), ("BEST", i == res.best)) if on)
        if label:
            marks[i] = label
    b, b0 = res.best, res.base_index
    if b >= 0:
        notes = [f"recommended: static RH {res.heights_mm[b]:g} mm ({res.heights_mm[b] - res.heights_mm[b0]:+g} mm from "
                 f"the base)",
                 f"  downforce {res.downforce_n[b, k]:.0f} N at {res.decision_kph:g} kph "
                 f"({res.downforce_n[b, k] - res.downforce_n[b0, k]:+.0f} N against the base's "
                 f"{res.downforce_n[b0, k]:.0f}); lowest ride height {res.lowest_mm[b]:.1f} mm quasi-static",
                 "  onset " + (f"{res.onset_kph[b]:.0f} kph" if np.isfinite(res.onset_kph[b]) else
                               f"none up to {min(res.stab_max_kph, res.td_max_kph):g} kph")
                 + f", and still at least {clear:g} with the height {res.rh_tolerance_mm:g} mm either way"
                 + (f", in every scenario and on {res.seeds} roads" if res.seeds > 1 else "")]
    else:
        notes = [f"recommended: none: no height clears {clear:g} kph with the floor above {res.min_clearance_mm:g} mm"
                 + (f" ({res.coverage_warning})" if res.coverage_warning else "")]
    for i, passed, why in res.checked:
        if not passed:
            notes.append(f"  {res.heights_mm[i]:g} mm ruled out: {why}")
    first = len(notes)
    notes.append(f"rule: most downforce at {res.decision_kph:g} kph among heights whose onset (linear stability"
                 + (" and time domain" if np.isfinite(res.td_max_kph) else "") + f") is at least {res.margin_kph:g} "
                 f"kph over the top speed {res.top_kph:g}, the floor above {res.min_clearance_mm:g} mm, still so "
                 f"{res.rh_tolerance_mm:g} mm either way and in every scenario (a quarter car has no balance)")
    cols = ["point", "static_rh_mm", f"downforce_{res.decision_kph:g}kph_n", "lowest_rh_mm", "stability_onset_kph",
            "td_onset_kph", "onset_kph", "ruled_out"]
    summary = {"setup": res.base.name, "points": int(res.heights_mm.size), "recommended_point": b if b >= 0 else None,
               "recommended_rh_mm": float(res.heights_mm[b]) if b >= 0 else None, "base_point": b0,
               "decision_kph": res.decision_kph, "top_kph": res.top_kph, "margin_kph": res.margin_kph}
    return Report(f"{res.base.name}: static ride-height sweep of a quarter car ({res.heights_mm.size} heights)", cols,
                  rows, notes, summary, marks=marks, table_columns=[c for c in cols if c not in (
                      "stability_onset_kph", "td_onset_kph")],
                  digits={"static_rh_mm": 1, "lowest_rh_mm": 1, "stability_onset_kph": 0,
                                                       "td_onset_kph": 0, "onset_kph": 0,
                                                       f"downforce_{res.decision_kph:g}kph_n": 0},
                  warnings=[res.coverage_warning] if res.coverage_warning else [], notes_first=first, note_width=118)


RISK_TABLE_ROWS = 10  # samples a risk table shows (CSV and JSON: every one)


def _kph_or_above(v: float, reach_kph: float) -> str:
    return f"{v:.1f}" if np.isfinite(v) else f"above {reach_kph:g}"


def _risk_lines(r) -> list[str]:
    """The answer first: the probability with its interval, the onset's quantiles, what drives it."""
    lo, hi = r.ci95
    q = r.quantiles_kph
    own = _kph_or_above(r.nominal_onset_kph, r.reach_kph)
    lines = [f"probability of a porpoising onset below {r.clear_kph:g} kph (top speed {r.top_speed_kph:g} + margin "
             f"{r.margin_kph:g}): {100 * r.probability:.1f} % (95 % interval {100 * lo:.1f} to {100 * hi:.1f} %, "
             f"{r.ci_method}; {r.samples} samples, seed {r.seed})",
             f"onset (linear, flutter or divergence): 5 % {_kph_or_above(q[5], r.reach_kph)}, median "
             f"{_kph_or_above(q[50], r.reach_kph)}, 95 % {_kph_or_above(q[95], r.reach_kph)} kph; the setup's own "
             f"{own} kph (analysed to {r.reach_kph:g} kph)"]
    if not r.sobol_base:
        return lines
    if not np.isfinite(r.sobol_total).all():
        return lines + ["what drives it: nothing (the onset, capped at the analysed reach, does not vary)"]
    width = max(len(k) for k in r.keys)
    dist = [u.describe() for u in r.inputs]
    dw = max(len(d) for d in dist)
    lines.append(f"what drives the onset's variance (Sobol indices of the onset capped at {r.reach_kph:g} kph; "
                 f"scipy.stats.sobol_indices, {r.sobol_base} x {len(r.keys) + 2} setups):")
    lines.append(f"  {'key':<{width}}  {'distribution':<{dw}}  first  total")
    order = np.argsort(-r.sobol_total)
    for i in order:
        lines.append(f"  {r.keys[i]:<{width}}  {dist[i]:<{dw}}  {r.sobol_first[i]:5.2f}  {r.sobol_total[i]:5.2f}")
    return lines


def risk_summary(r) -> dict:
    """The risk's figures by name (what JSON's summary carries; None: above the analysed reach)."""
    return {"setup": r.name, "probability": r.probability, "ci95": list(r.ci95), "ci_method": r.ci_method,
            "samples": r.samples, "seed": r.seed, "clear_kph": r.clear_kph, "top_speed_kph": r.top_speed_kph,
            "margin_kph": r.margin_kph, "reach_kph": r.reach_kph, "nominal_onset_kph": r.nominal_onset_kph,
            "quantiles_kph": {f"q{k:02d}": _clean(v) for k, v in r.quantiles_kph.items()},
            "sobol": {k: {"first": _clean(f), "total": _clean(t)}
                      for k, f, t in zip(r.keys, r.sobol_first, r.sobol_total)},
            "sobol_base": r.sobol_base}


def risk_report(r) -> Report:
    """``ridecalc risk``: the probability, the quantiles and the contributions, then every sample
    (its keys' values, its onset, whether it comes below the top speed + margin)."""
    cols = ["sample", *r.keys, "onset_kph", "below_clear"]
    rows = [[i, *map(float, r.values[i]), float(r.onset_kph[i]), bool(r.below[i])] for i in range(r.samples)]
    lines = _risk_lines(r)
    notes = lines + ["onset_kph: none (-) where no onset was found up to the analysed reach; below_clear: the onset "
                     f"comes before {r.clear_kph:g} kph"]
    return Report(f"{r.name}: the probability of porpoising over its uncertainty", cols, rows, notes,
                  risk_summary(r), notes_first=len(lines), table_rows=RISK_TABLE_ROWS)
