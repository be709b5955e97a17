"""Pictures where they help (optional: the ``plot`` extra, matplotlib).

Each function takes a result object and a file name and writes one PNG/PDF/SVG (by extension);
nothing here computes physics.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ridecalc.output import outfile
from ridecalc.errors import InputError

MM = 1e-3


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        from ridecalc import install

        raise InputError(f"plots need matplotlib: {install.hint('plot')}") from None
    return plt


PICTURE_SUFFIXES = (".png", ".pdf", ".svg")


def check(path: Path) -> None:
    """Before any work: matplotlib is there and the picture can be written."""
    outfile.check_target(path, PICTURE_SUFFIXES, "a plot")
    _pyplot()


DENSE_POINTS = 1000  # a line or patch with more vertices than this is drawn as pixels in a vector file


def _rasterize_dense(fig) -> None:
    """In a vector picture (SVG, PDF) draw the dense traces (a run's thousands of samples, a filled
    band of five roads) as an embedded image at the picture's resolution, and everything else
    (axes, text, sparse lines) as vectors: the file stays a tenth the size and prints the same."""
    for ax in fig.axes:
        for artist in list(ax.lines) + list(ax.collections):
            if artist.get_rasterized():
                continue
            if hasattr(artist, "get_xydata"):
                n = len(artist.get_xydata())
            else:
                paths = artist.get_paths() if hasattr(artist, "get_paths") else []
                n = sum(len(p.vertices) for p in paths)
                n = max(n, len(getattr(artist, "get_offsets", lambda: [])()))
            if n > DENSE_POINTS:
                artist.set_rasterized(True)


def _save(fig, path: Path) -> None:
    """Whole or not at all, like every output file: a temporary file beside the target, renamed."""
    outfile.check_target(path, PICTURE_SUFFIXES, "a plot")
    if Path(path).suffix.lower() in (".svg", ".pdf"):
        _rasterize_dense(fig)
    with outfile.atomic(path) as tmp:
        fig.savefig(tmp, dpi=130, bbox_inches="tight")
    _pyplot().close(fig)  # every picture is drawn once: free it


def solve_plot(name: str, res, path: Path, b: int = 0, maps=None, log=None) -> None:
    """The paper's Figure 11: the ride-height path with speed over the CzS and balance contours of
    the map (RRH across, FRH up, as in the sweep and the map; the map's domain outlined, each bump
    stop's first contact marked), then downforce and drag, the ride heights, and the balance and
    efficiency against speed."""
    plt = _pyplot()
    fig, ax = plt.subplots(2, 2, figsize=(12.5, 9.2))
    ax = ax.ravel()
    f, r = res["frh"][b] / MM, res["rrh"][b] / MM
    a = ax[0]
    if maps is not None:
        x0, x1, y0, y1 = maps.czs.domain
        pad_x, pad_y = 0.15 * (x1 - x0), 0.15 * (y1 - y0)
        xs = np.linspace(min(x0, f.min()) - pad_x, max(x1, f.max()) + pad_x, 120)
        ys = np.linspace(min(y0, r.min()) - pad_y, max(y1, r.max()) + pad_y, 120)
        gx, gy = np.meshgrid(xs, ys)
        cz = maps.czs(gx, gy)
        bal = 100 * maps.balance(gx, gy)
        c1 = a.contour(gy, gx, cz, levels=10, cmap="viridis", linewidths=0.8)
        a.clabel(c1, fontsize=7, fmt="%.2f")
        c2 = a.contour(gy, gx, bal, levels=8, colors="0.55", linestyles="--", linewidths=0.7)
        a.clabel(c2, fontsize=7, fmt="%.1f %%")
        a.plot([y0, y0, y1, y1, y0], [x0, x1, x1, x0, x0], color="k", lw=0.8, ls=":")
    a.plot(r, f, "o-", color="tab:red", ms=3, lw=1.2, label="ride heights with speed")
    # speed labels along the path, none closer to the last than a fifth of the path (low speeds bunch up)
    along = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(r), np.diff(f)))])
    last, total = -np.inf, max(along[-1], 1e-9)
    for k in range(res.speed_kph.size):
        final = k == res.speed_kph.size - 1 and along[k] - last > 0.05 * total
        if along[k] - last >= 0.2 * total or final:
            a.annotate(f"{res.speed_kph[k]:g}", (r[k], f[k]), fontsize=7, xytext=(6, -3), textcoords="offset points")
            last = along[k]
    first = res.first_bump_contact(b)
    for label, colour in (("front", "goldenrod"), ("rear", "tab:brown")):
        if label in first:
            k = first[label]
            a.plot(r[k], f[k], "s", color=colour, ms=7, label=f"{label} bump stop from {res.speed_kph[k]:g} kph")
    a.legend(fontsize=7, loc="lower right")
    a.set(xlabel="RRH [mm]", ylabel="FRH [mm]",
          title="ride heights with speed [kph] over CzS [m^2] (solid)\nand front balance [%] (dashed); dotted: map "
                "domain")
    fz = res["aero_f"][b] + res["aero_r"][b]
    ax[1].plot(res.speed_kph, fz, label="downforce")
    ax[1].plot(res.speed_kph, res["drag"][b], label="drag")
    ax[1].set(xlabel="speed [kph]", ylabel="force [N]", title="downforce and drag")
    ax[1].legend(fontsize=8)
    ax[2].plot(res.speed_kph, f, label="FRH")
    ax[2].plot(res.speed_kph, r, label="RRH")
    if log is not None:  # the logged samples: the same colours, dots
        for y, lab, c in ((log.frh_mm, "FRH logged", "C0"), (log.rrh_mm, "RRH logged", "C1")):
            if y is not None:
                ax[2].plot(log.v_m_s * 3.6, y, ".", ms=2, alpha=0.35, color=c, label=lab)
    ax[2].set(xlabel="speed [kph]", ylabel="ride height [mm]", title="ride heights" + (" (dots: the log)" if log else ""))
    ax[2].legend(fontsize=8)
    moving = res.speed_kph > 0
    d = ax[3]
    d.plot(res.speed_kph[moving], 100 * res.balance_front[b][moving], color="tab:purple", label="front balance")
    d.set(xlabel="speed [kph]", ylabel="front balance [%]", title="balance and efficiency (downforce / drag)")
    e = d.twinx()
    with np.errstate(divide="ignore", invalid="ignore"):
        eff = fz / res["drag"][b]
    e.plot(res.speed_kph[moving], eff[moving], color="tab:green", ls="--", label="efficiency")
    e.set_ylabel("efficiency [-]")
    # each axis in its line's colour: two curves of one shape must not be read on the wrong scale
    for axis, colour in ((d, "tab:purple"), (e, "tab:green")):
        axis.yaxis.label.set_color(colour)
        axis.tick_params(axis="y", colors=colour)
    lines = d.get_lines() + e.get_lines()
    d.legend(lines, [ln.get_label() for ln in lines], fontsize=8, loc="lower right")
    fig.suptitle(name)
    for x in ax:
        x.grid(alpha=0.3)
    fig.tight_layout()
    _save(fig, path)


def trace_plot(name: str, outcome, pitch_deg, path: Path, b: int = 0, log=None) -> None:
    """The paper's Figure 16 in time: ride heights (the quarter car's one), pitch (half car) and
    vertical acceleration, the speed on a twin axis, the bumps, the onset and the thresholds."""
    plt = _pyplot()
    s = outcome.sim
    setup = outcome.setups[b]
    quarter = not s.model.half
    thr = setup.porpoising
    panels = ([("ride height [mm]", [(s["frh"][b] / MM, "RH")])] if quarter else
              [("ride height [mm]", [(s["frh"][b] / MM, "front"), (s["rrh"][b] / MM, "rear")]),
               ("pitch [deg]", [(pitch_deg, None)])])
    panels.append(("vertical accel. [g]", [(s["accel"][b], None)]))
    fig, ax = plt.subplots(len(panels), 1, figsize=(11, 2.6 * len(panels) + 1.2), sharex=True)
    ax = np.atleast_1d(ax)
    nb = len(outcome.setups)
    roads = list(range(b, s["frh"].shape[0], nb))   # this setup on every road of the ensemble (road-major)
    for a, (label, series) in zip(ax, panels):
        for y, lab in series:
            a.plot(s.t_s, y, lw=0.7, label=f"{lab} (first road)" if lab and len(roads) > 1 else lab)
        a.set_ylabel(label)
        a.grid(alpha=0.3)
    if len(roads) > 1:  # every road: the median and the range of the ride heights
        for key, colour, lab in ((("frh", "C0", "front")), ("rrh", "C1", "rear")) if not quarter else (("frh", "C0", "RH"),):
            all_ = s[key][roads] / MM
            ax[0].fill_between(s.t_s, all_.min(axis=0), all_.max(axis=0), color=colour, alpha=0.18, lw=0,
                               label=f"{lab}: range over {len(roads)} roads")
            ax[0].plot(s.t_s, np.median(all_, axis=0), color=colour, lw=0.6, ls=":", label=f"{lab}: median")
    strikes = s["plank"][b] > 0
    if strikes.any():  # the plank on the ground (first road): ticks under the ride heights
        lo = ax[0].get_ylim()[0]
        ax[0].plot(s.t_s[strikes], np.full(strikes.sum(), lo), "|", color="tab:red", ms=10, mew=1.2,
                   label=f"plank strike ({outcome.verdicts[b].plank_strikes} in all)")
    ax[0].legend(loc="lower left", fontsize=7, ncol=3, framealpha=0.85)
    if log is not None and log.has_ride_heights:  # the logged ride heights over the model's, in black
        for y, lab, ls in ((log.frh_mm, "front logged" if not quarter else "RH logged", "-"),
                           (None if quarter else log.rrh_mm, "rear logged", "--")):
            if y is not None:
                ax[0].plot(log.t_s, y, color="k", lw=0.6, ls=ls, alpha=0.7, label=lab)
        ax[0].legend(loc="upper left", fontsize=8)
    for lim in (thr.accel_g, -thr.accel_g):
        ax[-1].axhline(lim, color="0.5", lw=0.7, ls=":")
    ax[-1].text(0.995, 0.02, f"dotted: the {thr.accel_g:g} g threshold; porpoising also needs "
                f"{thr.rh_pp_mm:g} mm peak-to-peak", transform=ax[-1].transAxes, ha="right", fontsize=8, color="0.35")
    speed = ax[0].twinx()
    speed.plot(s.t_s, s.speed_kph, color="0.55", lw=1.0, ls="--")
    speed.set_ylabel("speed [kph] (dashed)", color="0.4")
    v = outcome.verdicts[b]
    for bump in setup.road.bumps:
        t_b = bump.at_s if bump.at_s is not None else float(np.interp(bump.at_m, np.concatenate(
            [[0.0], np.cumsum(0.5 * (s.v_m_s[1:] + s.v_m_s[:-1]) * np.diff(s.t_s))]), s.t_s))
        for a in ax:
            a.axvline(t_b, color="tab:purple", lw=0.9, ls="-.")
        ax[0].text(t_b, ax[0].get_ylim()[1], f" {bump.height_mm:g} mm bump", va="top", fontsize=8, color="tab:purple")
    if v.porpoising:
        for a in ax:
            a.axvline(v.onset_s, color="red", lw=0.8, ls="--")
    ax[-1].set_xlabel("time [s]")
    if v.porpoising:
        what = f"porpoising from {v.onset_kph:.0f} kph ({v.onset_s:.2f} s), {v.freq_hz:.1f} Hz"
    elif v.bump_response:
        what = f"bump response, {v.bump_peak_pp_mm:.1f} mm peak-to-peak, decayed in {v.decay_s:.2f} s"
    else:
        what = "no porpoising"
    fig.suptitle(f"{name}: {what}")
    fig.tight_layout()
    _save(fig, path)


def sweep_plot(res, path: Path) -> None:
    """Onset speed and downforce at the decision speed over the static FRH x RRH grid; "none" in
    grey, points ruled out on the margin or the balance marked, a colour-blind-safe map."""
    plt = _pyplot()
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    nf, nr = res.shape
    frh = res.frh_mm.reshape(nf, nr)[:, 0]
    rrh = res.rrh_mm.reshape(nf, nr)[0]
    reach = res.reach_kph
    onset = np.ma.masked_invalid(np.where(res.onset_kph < reach, res.onset_kph, np.nan))
    k = res.ref_kph.index(res.decision_kph)
    clear = res.top_kph + res.margin_kph
    on_margin = ~res.eligible & ~res.porpoises() & (np.nan_to_num(res.onset_kph, nan=np.inf) < clear)
    on_balance = ~res.eligible & (np.nan_to_num(res.onset_kph, nan=np.inf) >= clear)
    held_not = np.zeros(res.frh_mm.size, bool)
    held_not[[i for i, ok, _ in res.checked if not ok]] = True
    fig, ax = plt.subplots(1, 2, figsize=(12, 5.2))
    for a, z, title, cmap in ((ax[0], onset, "porpoising onset [kph]", "cividis"),
                              (ax[1], res.downforce_n[:, k], f"downforce at {res.decision_kph:g} kph [N]", "viridis")):
        a.set_facecolor("0.85")  # masked cells: no onset in range
        m = a.pcolormesh(rrh, frh, np.ma.asarray(z).reshape(nf, nr), shading="nearest", cmap=cmap)
        fig.colorbar(m, ax=a)
        a.plot(res.rrh_mm[on_margin], res.frh_mm[on_margin], "x", color="tab:red", ms=7, mew=1.5)
        a.plot(res.rrh_mm[on_balance], res.frh_mm[on_balance], "o", mfc="none", mec="tab:orange", ms=7, mew=1.5)
        a.plot(res.rrh_mm[held_not], res.frh_mm[held_not], "+", color="tab:purple", ms=10, mew=1.8)
        a.plot(res.rrh_mm[res.base_index], res.frh_mm[res.base_index], "ks", mfc="none", ms=13, mew=1.5)
        if res.best >= 0:
            a.plot(res.rrh_mm[res.best], res.frh_mm[res.best], "w*", ms=16, mec="k")
        a.set(xlabel="static RRH [mm]", ylabel="static FRH [mm]", title=title)
    handles = [Patch(color="0.85", label=f"no onset up to {reach:g} kph"),
               Line2D([], [], ls="", marker="x", color="tab:red", mew=1.5,
                      label=f"onset between {res.top_kph:g} and {clear:g} kph (margin)"),
               Line2D([], [], ls="", marker="o", mfc="none", mec="tab:orange", mew=1.5, label="balance out of tolerance"),
               Line2D([], [], ls="", marker="+", color="tab:purple", ms=10, mew=1.8,
                      label=f"fails {res.rh_tolerance_mm:g} mm either way or on another road"),
               Line2D([], [], ls="", marker="s", mfc="none", mec="k", ms=10, label="base"),
               Line2D([], [], ls="", marker="*", mfc="w", mec="k", ms=13, label="recommended")]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle(res.base.name)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    _save(fig, path)


def stability_plot(name: str, st, path: Path, b: int = 0, bump_kph=None, kerb_mm=None) -> None:
    """Damping ratio and frequency of each mode against speed, the onset and the speeds where each
    bump stop is first touched marked; the damping axis zoomed on the least damped modes. With
    ``kerb_mm`` (``stability --kerb``) a third panel: the smallest kerb that sets off porpoising at
    each stable speed."""
    plt = _pyplot()
    kerbed = kerb_mm is not None
    fig, ax = plt.subplots(1, 3 if kerbed else 2, figsize=(17 if kerbed else 12, 4.4))
    nm = st.freq_hz.shape[2]
    for m in range(nm):
        ax[0].plot(st.speed_kph, st.zeta[b, :, m], "o-", ms=2.5, label=st.names[m])
        ax[1].plot(st.speed_kph, st.freq_hz[b, :, m], "o-", ms=2.5, label=st.names[m])
    ax[0].axhline(0.0, color="k", lw=0.8)
    # zoom on the two least damped modes (the hop modes, far more damped, go off the top)
    z = st.zeta[b]
    low = np.sort(np.where(np.isfinite(z), z, np.inf), axis=1)[:, : min(2, nm)]
    low = low[np.isfinite(low)]
    if low.size:
        top = float(np.max(low)) * 1.15 + 0.01
        bottom = min(float(np.nanmin(z)), 0.0) - 0.02
        if np.nanmax(z) > top:
            ax[0].set_ylim(bottom, top)
            ax[0].text(0.02, 0.97, f"off scale above: up to {np.nanmax(z):.2f}", transform=ax[0].transAxes,
                       va="top", fontsize=8, color="0.35")
    if np.isfinite(st.onset_kph[b]):
        for a in ax:
            a.axvline(st.onset_kph[b], color="red", ls="--", lw=0.8)
    for label, v in (bump_kph or {}).items():
        for a in ax:
            a.axvline(v, color="0.4", ls=":", lw=0.9)
    if bump_kph:
        ax[0].text(0.02, 0.03, "dotted: bump stop touched, " + ", ".join(f"{k} {v:g} kph" for k, v in bump_kph.items()),
                   transform=ax[0].transAxes, fontsize=8, color="0.3")
    ax[0].set(xlabel="speed [kph]", ylabel="damping ratio [-]", title="damping ratio (< 0: unstable)")
    ax[1].set(xlabel="speed [kph]", ylabel="frequency [Hz]", title="frequency")
    if kerbed:
        from ridecalc.analysis.runs import KERB_HEIGHTS_MM

        k = np.asarray(kerb_mm, float)
        top = max(KERB_HEIGHTS_MM)
        kerbed = np.isfinite(k) & (k > 0)
        unstable = np.isfinite(k) & (k == 0)
        ax[2].plot(st.speed_kph[kerbed], k[kerbed], "o-", color="tab:brown", ms=3,
                   label="smallest kerb that sets it off")
        ax[2].plot(st.speed_kph[unstable], k[unstable], "s", color="tab:red", ms=3,
                   label="unstable: no kerb needed")
        ax[2].plot(st.speed_kph[~np.isfinite(k)], np.full((~np.isfinite(k)).sum(), top), "^", mfc="none", mec="0.5",
                   ms=5, label=f"none of the kerbs tried (up to {top:g} mm)")
        ax[2].set(xlabel="speed [kph]", ylabel="kerb height [mm] (kerb_trigger_mm)",
                  title="kerb that sets off porpoising", ylim=(-1, top * 1.08))
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=8, loc="best")
    onset = f"onset {st.onset_kph[b]:.0f} kph, {st.onset_hz[b]:.1f} Hz" if np.isfinite(st.onset_kph[b]) else "no onset"
    fig.suptitle(f"{name}: {onset}")
    fig.tight_layout()
    _save(fig, path)


ACCEL_SCALE_G = 3.0  # the lap's vertical acceleration axis: +-3 g unless told (or exceeded), so laps compare


def track_xy(track) -> tuple[np.ndarray, np.ndarray]:
    """The track's line for a map, from its curvature: heading by integration (its total turn
    made a whole turn, the difference spread along the lap), then position (the closure gap spread
    the same way). A drawing aid: a race line given as x, y comes back as its shape, turned and
    moved to start at the origin."""
    ds = track.ds_m
    frac = track.s_m / track.length_m
    turn = np.cumsum(track.curvature_1_m * ds)
    whole = 2 * np.pi * np.round(turn[-1] / (2 * np.pi)) if abs(turn[-1]) > np.pi else 0.0
    heading = np.concatenate([[0.0], turn[:-1]]) - frac * (turn[-1] - whole)
    x = np.concatenate([[0.0], np.cumsum(np.cos(heading) * ds)])
    y = np.concatenate([[0.0], np.cumsum(np.sin(heading) * ds)])
    x, y = x[:-1] - frac * x[-1], y[:-1] - frac * y[-1]
    return np.append(x, x[0]), np.append(y, y[0])


def lap_plot(o, path: Path, accel_scale_g: float | None = None) -> None:
    """Speed, ride heights, downforce and vertical acceleration against distance (the paper's
    Figures 32-36), porpoising stretches shaded and the sectors marked; beside them the track
    coloured by speed with the porpoising stretches in red. The acceleration axis is +-3 g (or
    ``accel_scale_g``, or what the lap reaches) so that two laps' pictures compare."""
    plt = _pyplot()
    from matplotlib.collections import LineCollection

    ch = o.channels()
    s = ch["distance_m"]
    fig = plt.figure(figsize=(15, 9))
    grid = fig.add_gridspec(4, 2, width_ratios=(2.3, 1))
    ax = [fig.add_subplot(grid[0, 0])]
    ax += [fig.add_subplot(grid[k, 0], sharex=ax[0]) for k in range(1, 4)]
    ax[0].plot(s, ch["speed_kph"], lw=1)
    ax[0].set_ylabel("speed [kph]")
    ax[1].plot(s, ch["frh_mm"], lw=0.8, label="front")
    ax[1].plot(s, ch["rrh_mm"], lw=0.8, label="rear")
    ax[1].set_ylabel("ride height [mm]")
    ax[1].legend(loc="upper right", fontsize=8)
    key = "downforce_time_domain_n" if "downforce_time_domain_n" in ch else "downforce_n"
    ax[2].plot(s, ch[key], lw=0.8, label="time domain" if key != "downforce_n" else "quasi-static")
    ax[2].plot(s, o.quasi_static.downforce_n, lw=0.8, ls="--", label="quasi-static lap")
    ax[2].set_ylabel("downforce [N]")
    ax[2].legend(loc="upper right", fontsize=8)
    acc = ch["accel_vertical_g"]
    ax[3].plot(s, acc, lw=0.6)
    peak = float(np.nanmax(np.abs(acc))) if acc.size else 0.0
    scale = accel_scale_g if accel_scale_g is not None else max(ACCEL_SCALE_G, 1.05 * peak)
    ax[3].set_ylim(-scale, scale)
    ax[3].set_ylabel("vertical accel. [g]")
    ax[3].set_xlabel("distance [m]")
    track = o.lap.track
    ends = [0.0] + list(track.sector_ends_m)
    for p in o.stretches:
        for a in ax:
            a.axvspan(p.start_m, p.end_m, color="tab:red", alpha=0.12, lw=0)
    for k, e in enumerate(ends[1:-1], start=1):
        for a in ax:
            a.axvline(e, color="0.3", lw=0.8, ls=":")
    for k in range(len(ends) - 1):
        ax[0].text(0.5 * (ends[k] + ends[k + 1]), 1.02, f"S{k + 1}", transform=ax[0].get_xaxis_transform(),
                   ha="center", va="bottom", fontsize=9, color="0.3")
    for a in ax:
        a.grid(alpha=0.3)
    m = fig.add_subplot(grid[:, 1])
    x, y = track_xy(track)
    pts = np.column_stack([x, y])
    segs = np.stack([pts[:-1], pts[1:]], axis=1)       # one segment per point, the last back to the start
    speed = np.interp(track.s_m, s, ch["speed_kph"])
    lc = LineCollection(segs, cmap="viridis", linewidths=3)
    lc.set_array(speed)
    m.add_collection(lc)
    fig.colorbar(lc, ax=m, label="speed [kph]", fraction=0.046, pad=0.04, shrink=0.5)
    for p in o.stretches:
        sel = (track.s_m >= p.start_m) & (track.s_m <= p.end_m)
        m.plot(x[:-1][sel], y[:-1][sel], color="tab:red", lw=6, alpha=0.6, solid_capstyle="round")
    for k, e in enumerate(ends[:-1]):
        i = int(np.searchsorted(track.s_m, e))
        i = min(i, x.size - 1)
        m.plot(x[i], y[i], "k|" if k else "ks", ms=9, mew=2)
        m.annotate("start" if k == 0 else f"S{k + 1}", (x[i], y[i]), xytext=(6, -12), textcoords="offset points",
                   fontsize=8)
    m.set_aspect("equal")
    m.autoscale()
    m.set(xlabel="x [m]", ylabel="y [m]", title="the lap: speed; red: porpoising")
    from ridecalc.analysis.point_mass_lap import format_lap_time

    fig.suptitle(f"{o.setup.name}: {format_lap_time(o.lap.lap_time_s)} "
                 f"({o.time_lost_s:+.2f} s from the time domain); shaded: porpoising; dotted: sectors")
    fig.tight_layout()
    _save(fig, path)


def inside_hull(frh_mm, rrh_mm, gf, gr) -> np.ndarray:
    """Which grid points lie inside the data points' convex hull (a full grid's hull is its
    rectangle); all of them when the points span no area."""
    from scipy.spatial import Delaunay, QhullError

    try:
        hull = Delaunay(np.column_stack([frh_mm, rrh_mm]))
    except (QhullError, ValueError):
        return np.ones(np.shape(gf), bool)
    return hull.find_simplex(np.column_stack([np.ravel(gf), np.ravel(gr)])).reshape(np.shape(gf)) >= 0


UNIT_LABELS = {"czs": "CzS [m^2]", "cds": "CdS [m^2]", "balance": "front balance [%]"}


def floor_plot(title: str, rh_mm, czs_m2, path: Path, static_mm=None) -> None:
    """A quarter car's floor map: CzS against the ride height, the fitted curve over its points,
    the peak, the stall side (below the peak: less downforce as the car drops, what feeds
    porpoising) shaded, and the setup's static height."""
    plt = _pyplot()
    from ridecalc.physics import aero

    curve = aero.FloorCurve.from_points(rh_mm, czs_m2)
    fine = np.linspace(rh_mm[0], rh_mm[-1], 400)
    fig, a = plt.subplots(figsize=(7, 4.6))
    a.axvspan(rh_mm[0], curve.peak_rh_mm, color="tab:red", alpha=0.08, lw=0,
              label="stall side (below the peak)")
    a.plot(fine, curve(fine), color="tab:blue", label="fitted curve (cubic spline)")
    a.plot(rh_mm, czs_m2, "o", ms=4, mfc="w", mec="k", label="points")
    a.plot(curve.peak_rh_mm, curve.peak_czs_m2, "v", color="tab:red", ms=8,
           label=f"peak {curve.peak_czs_m2:.3g} m^2 at {curve.peak_rh_mm:.3g} mm")
    if static_mm is not None:
        a.axvline(static_mm, color="k", ls="--", lw=0.9, label=f"static {static_mm:g} mm")
    a.set(xlabel="ride height [mm]", ylabel="floor CzS [m^2]", title="floor map")
    a.grid(alpha=0.3)
    a.legend(fontsize=8, loc="best")
    fig.suptitle(title)
    fig.tight_layout()
    _save(fig, path)


def map_plot(title: str, fits, path: Path, static_mm=None) -> None:
    """Each fitted map quantity over the data's hull (RRH across, FRH up, as in solve and the
    sweep: nothing painted where there are no points), with the points it was fitted to, the
    three worst-fitted ringed and labelled with their residual, and the setup's static point."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(fits), figsize=(5.4 * len(fits), 4.8), squeeze=False)
    for a, f in zip(axes[0], fits):
        x0, x1, y0, y1 = f.surface.domain
        fx, ry = np.linspace(x0, x1, 121), np.linspace(y0, y1, 121)
        gf, gr = np.meshgrid(fx, ry, indexing="ij")
        z = np.asarray(f.surface(gf, gr), float)
        balance = f.label == "balance" or f.unit == "front fraction"
        scale = 100.0 if balance else 1.0
        z = z * scale
        z = np.where(inside_hull(f.data.frh_mm, f.data.rrh_mm, gf, gr), z, np.nan)
        m = a.contourf(gr, gf, z, levels=16, cmap="cividis")
        a.contour(gr, gf, z, levels=m.levels, colors="k", linewidths=0.3, alpha=0.4)
        label = UNIT_LABELS.get(f.label, f"{f.label} [{f.unit}]")
        fig.colorbar(m, ax=a, label=label)
        if static_mm is not None:  # marked and named beside it (a legend box would cover points)
            a.plot(static_mm[1], static_mm[0], "w*", ms=15, mec="k", label="static")
            a.annotate("static", (static_mm[1], static_mm[0]), xytext=(8, -4), textcoords="offset points", fontsize=8,
                       bbox=dict(boxstyle="round,pad=0.15", fc="w", ec="none", alpha=0.8))
        a.plot(f.data.rrh_mm, f.data.frh_mm, "o", ms=3, mfc="w", mec="k", mew=0.5)
        res = (f.data.values - f.surface(f.data.frh_mm, f.data.rrh_mm)) * scale
        if np.any(res != 0):  # the three worst, their labels set apart so that neighbours do not collide
            for n, k in enumerate(np.argsort(-np.abs(res))[:3]):
                a.plot(f.data.rrh_mm[k], f.data.frh_mm[k], "o", ms=9, mfc="none", mec="tab:red", mew=1.5)
                a.annotate(f"{res[k]:+.3g}", (f.data.rrh_mm[k], f.data.frh_mm[k]),
                           xytext=((6, 6), (6, -14), (-40, 6))[n], textcoords="offset points", fontsize=8,
                           color="tab:red", bbox=dict(boxstyle="round,pad=0.15", fc="w", ec="none", alpha=0.8))
        rms = float(np.sqrt(np.mean(res ** 2)))
        px, py = 0.04 * (x1 - x0), 0.04 * (y1 - y0)  # room for the points on the domain's edge
        a.set(xlabel="RRH [mm]", ylabel="FRH [mm]", xlim=(y0 - py, y1 + py), ylim=(x0 - px, x1 + px),
              title=(f"{f.label}: " if f.label != title else "") + f"{f.surface.method} fit, rms residual {rms:.3g}"
              + {"czs": " m^2", "cds": " m^2", "balance": " %-points"}.get(f.label, ""))
    fig.suptitle(title)
    fig.tight_layout()
    _save(fig, path)


def short_names(keys: list[str]) -> list[str]:
    """Each key's last two parts, with as many more as it takes to tell the keys apart
    (suspension.front.spring_n_per_mm: front spring_n_per_mm)."""
    out = []
    for key in keys:
        parts = key.split(".")
        n = min(2, len(parts))  # an axle or a group and the quantity
        while n < len(parts) and sum(k.split(".")[-n:] == parts[-n:] for k in keys) > 1:
            n += 1
        out.append(" ".join(parts[-n:]))
    return out


def study_plot(res, path: Path) -> None:
    """A design study: the porpoising onset against each varied key (no onset in the analysed
    range drawn at that range's end, hollow), each point coloured by the next key's value (so a
    tuning peak over one key is seen against the other), points that qualify ringed in black, the
    base (where it is a point of the study) and the recommended point marked; the top speed and the
    margin as lines."""
    plt = _pyplot()
    keys = list(res.varied_keys)
    x = np.asarray(res.varied, float)
    reach = res.reach_kph
    onset = res.onset_kph
    none = ~np.isfinite(onset)
    y = np.where(none, reach, onset)
    ok = np.asarray(res.eligible, bool)
    fig, axes = plt.subplots(1, len(keys), figsize=(4.6 * len(keys) + (0.8 if len(keys) > 1 else 0), 4.2),
                             squeeze=False, sharey=True)
    for j, (a, key) in enumerate(zip(axes[0], keys)):
        if len(keys) > 1:
            other = (j + 1) % len(keys)
            c = x[:, other]
            colours = plt.get_cmap("viridis")((c - c.min()) / max(float(np.ptp(c)), 1e-12))
            a.scatter(x[~none, j], y[~none], color=colours[~none], s=22)
            a.scatter(x[none, j], y[none], facecolors="none", edgecolors=colours[none], s=22)  # hollow: no onset
            a.scatter(x[ok, j], y[ok], s=60, facecolors="none", edgecolors="k", linewidths=1.0)
            bar = fig.colorbar(plt.cm.ScalarMappable(norm=plt.Normalize(c.min(), c.max()), cmap="viridis"), ax=a,
                               pad=0.02)
            bar.set_label(short_names(keys)[other], fontsize=8)
        else:
            for sel, style in ((~ok & ~none, dict(color="0.55", marker="o", ls="", ms=4)),
                               (~ok & none, dict(mec="0.55", mfc="none", marker="o", ls="", ms=4)),
                               (ok & ~none, dict(color="tab:blue", marker="o", ls="", ms=5)),
                               (ok & none, dict(mec="tab:blue", mfc="none", marker="o", ls="", ms=5, mew=1.3))):
                a.plot(x[sel, j], y[sel], **style)
        a.axhline(res.top_kph, color="k", lw=0.8)
        a.axhline(res.top_kph + res.margin_kph, color="k", lw=0.8, ls="--")
        if res.base_exact:
            a.plot(x[res.base_index, j], y[res.base_index], "ks", mfc="none", ms=11, mew=1.4)
        if res.best >= 0:
            a.plot(x[res.best, j], y[res.best], "w*", ms=15, mec="k")
        a.set(xlabel=key, title=short_names(keys)[j])
        a.grid(alpha=0.3)
    axes[0][0].set_ylabel("porpoising onset [kph]")
    how = ("colour: the next key's value; ringed: qualify" if len(keys) > 1 else "blue: qualify")
    fig.suptitle(f"{res.base.name}: {x.shape[0]} points\n{how}; hollow: no onset up to {reach:g} kph; "
                 f"solid line: top speed, dashed: + margin; square: base; star: recommended", fontsize=9)
    fig.tight_layout()
    _save(fig, path)


def optimise_plot(o, path: Path) -> None:
    """The search's convergence: the best feasible objective against the evaluations, and each
    generation's feasible share; the base's figure and the pick's (after the final checks) marked."""
    plt = _pyplot()
    res = o.final
    k = res.ref_kph.index(res.decision_kph)
    n = np.array([g.evaluations for g in o.history], float)
    best = np.array([g.best for g in o.history], float)
    share = np.array([g.feasible_share for g in o.history], float)
    laps = o.objective == "laptime"
    label = "best quasi-static lap [s]" if laps else f"best downforce at {res.decision_kph:g} kph [N]"
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    a = ax[0]
    if np.isfinite(best).any():
        a.step(n, best, where="post", color="tab:blue", label="best feasible in the search (before the final "
               "checks)")
    base = res.laps_s[0] if laps and res.laps_s is not None else (None if laps else res.downforce_n[0, k])
    if base is not None and np.isfinite(base):
        a.axhline(base, color="k", lw=0.8, ls="--",
                  label="base setup" + ("" if res.eligible[0] else " (fails the rule)"))
    if o.best >= 0:
        pick = res.laps_s[1] if laps and res.laps_s is not None else res.downforce_n[o.best, k]
        a.plot(n[-1], pick, "w*", ms=15, mec="k", label="pick (after the final checks)")
    if o.best < 0 and np.isfinite(best).any():  # the search found points, the final checks passed none
        a.text(0.5, 0.5, "no finalist held the rule\n(see the command's finalists and why each failed)",
               transform=a.transAxes, ha="center", va="center", fontsize=11, color="tab:red",
               bbox=dict(facecolor="white", edgecolor="tab:red"))
    if not np.isfinite(best).any():
        a.text(0.5, 0.75, "no feasible point found", transform=a.transAxes, ha="center", va="center", fontsize=11,
               color="tab:red", bbox=dict(facecolor="white", edgecolor="none"))
        a.set_xlim(0, max(float(n[-1]) if n.size else 1.0, 1.0))
    a.set(xlabel="points evaluated", ylabel=label, title="convergence")
    a.grid(alpha=0.3)
    if a.get_legend_handles_labels()[0]:
        a.legend(fontsize=8, loc="best")
    b = ax[1]
    gens = np.arange(len(share))
    if len(share) <= 60:
        b.bar(gens, 100 * share, color="tab:green", width=0.8)
    else:  # too many bars to read: a line
        b.plot(gens, 100 * share, color="tab:green", lw=1.2)
    from matplotlib.ticker import MaxNLocator

    b.xaxis.set_major_locator(MaxNLocator(integer=True))
    b.set(xlabel="generation (0: the initial population)", ylabel="feasible share [%]", ylim=(0, 100),
          title="points meeting the rule's constraints")
    b.grid(alpha=0.3, axis="y")
    import textwrap

    fig.suptitle(textwrap.fill(f"{o.base.name}: optimised over {', '.join(o.keys)}", 130), fontsize=9)
    fig.tight_layout()
    _save(fig, path)


def calibration_plot(c, path: Path) -> None:
    """Logged against model ride heights over speed, before and after the calibration, at the
    samples used (the others faint)."""
    plt = _pyplot()
    axles = list(c.logged_mm)
    fig, ax = plt.subplots(1, len(axles), figsize=(5.6 * len(axles), 4.4), squeeze=False)
    v = c.speed_kph
    order = np.argsort(v[c.used])
    for a, key in zip(ax[0], axles):
        a.plot(v[~c.used], c.logged_mm[key][~c.used], ".", color="0.85", ms=2, label="logged, not used")
        a.plot(v[c.used], c.logged_mm[key][c.used], ".", color="0.45", ms=3, label="logged (steady)")
        for model, style, label in ((c.before_mm, dict(color="tab:red", ls="--"), "model before"),
                                    (c.after_mm, dict(color="tab:blue", ls="-"), "model after")):
            d = model[key][c.used] - c.logged_mm[key][c.used]
            a.plot(v[c.used][order], model[key][c.used][order], lw=1.6, **style,
                   label=f"{label} (RMS {np.sqrt(np.mean(d ** 2)):.2f} mm)")
        a.set(xlabel="speed [kph]", ylabel=f"{key.upper()} [mm]", title=key.upper())
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle(f"{c.base.name}: calibrated to {Path(c.run.file).name} ({int(c.used.sum())} steady samples)",
                 fontsize=9)
    fig.tight_layout()
    _save(fig, path)


def _gapped(x, y):
    """``x``, ``y`` with a break (NaN) where ``x`` jumps by more than 1.5 of its smallest step: a
    base height outside the grid is a point of its own, not joined to the grid by a line."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    if x.size < 3:
        return x, y
    steps = np.diff(x)
    jump = np.flatnonzero(steps > 1.5 * steps[steps > 0].min())
    return np.insert(x, jump + 1, np.nan), np.insert(y, jump + 1, np.nan)


def quarter_sweep_plot(res, path: Path) -> None:
    """A quarter car's sweep: the onset (both analyses) and the downforce against the static height,
    the top speed and the margin, the base and the pick marked."""
    plt = _pyplot()
    h = res.heights_mm
    k = res.ref_kph.index(res.decision_kph)
    reach = min(res.stab_max_kph, res.td_max_kph)
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for y, lab, style, colour, end in ((res.stab_onset_kph, "linear stability", "o-", "tab:blue", res.stab_max_kph),
                                       (res.td_onset_kph, "time domain", "s--", "tab:orange", res.td_max_kph)):
        ax[0].plot(*_gapped(h, np.where(np.isfinite(y), y, np.nan)), style, ms=4, color=colour, label=lab)
        none = ~np.isfinite(y)
        if none.any():  # none found up to the end of that analysis
            ax[0].plot(h[none], np.full(none.sum(), end), "^", mfc="none", mec=colour,
                       label=f"{lab}: no onset up to {end:g}")
    ax[0].axhline(res.top_kph, color="k", lw=0.8, label="top speed")
    ax[0].axhline(res.top_kph + res.margin_kph, color="k", lw=0.8, ls="--", label="+ margin")
    ax[1].plot(*_gapped(h, res.downforce_n[:, k]), "o-", ms=4, color="tab:green", label="downforce")
    ok = np.asarray(res.eligible, bool)
    ax[1].plot(h[~ok], res.downforce_n[~ok, k], "x", color="tab:red", ms=7, label="ruled out")
    for a, y in ((ax[0], None), (ax[1], res.downforce_n[:, k])):
        yb = res.onset_kph if y is None else y
        a.plot(h[res.base_index], np.nan_to_num(yb[res.base_index], nan=reach), "ks", mfc="none", ms=11, label="base")
        if res.best >= 0:
            a.plot(h[res.best], np.nan_to_num(yb[res.best], nan=reach), "w*", ms=15, mec="k", label="recommended")
        a.grid(alpha=0.3)
        a.legend(fontsize=8, loc="best")
    ax[0].set(xlabel="static ride height [mm]", ylabel="porpoising onset [kph]", title="onset")
    ax[1].set(xlabel="static ride height [mm]", ylabel=f"downforce at {res.decision_kph:g} kph [N]",
              title="downforce")
    fig.suptitle(f"{res.base.name}: quarter-car sweep")
    fig.tight_layout()
    _save(fig, path)


def risk_plot(r, path: Path) -> None:
    """The onset's distribution over the samples (top speed and top speed + margin marked; the
    samples with no onset up to the analysed reach as a bar past it), then each key's first-order
    and total Sobol index."""
    plt = _pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(12.5, 4.8), gridspec_kw={"width_ratios": [3, 2]})
    found = r.onset_kph[np.isfinite(r.onset_kph)]
    none = r.samples - len(found)
    if len(found):
        ax[0].hist(found, bins=min(40, max(10, int(np.sqrt(len(found))))), color="tab:blue", alpha=0.8,
                   label=f"onset ({len(found)} of {r.samples} samples)")
    if none:
        ax[0].bar([r.reach_kph + 2.5], [none], width=5, color="tab:gray",
                  label=f"no onset up to {r.reach_kph:g} kph ({none})")
    ax[0].axvline(r.top_speed_kph, color="k", ls="--", label=f"top speed {r.top_speed_kph:g} kph")
    ax[0].axvline(r.clear_kph, color="tab:red", label=f"top speed + margin {r.clear_kph:g} kph")
    lo, hi = r.ci95
    ax[0].set_title(f"P(onset < {r.clear_kph:g} kph) = {100 * r.probability:.1f} % "
                    f"(95 %: {100 * lo:.1f} to {100 * hi:.1f} %)", fontsize=10)
    ax[0].set_xlabel("linear onset [kph]")
    ax[0].set_ylabel("samples")
    ax[0].legend(fontsize=8, loc="upper left")
    names = short_names(r.keys)
    y = np.arange(len(names))
    if r.sobol_base and np.isfinite(r.sobol_total).all():
        ax[1].barh(y - 0.2, r.sobol_first, height=0.4, color="tab:blue", label="first order")
        ax[1].barh(y + 0.2, r.sobol_total, height=0.4, color="tab:orange", label="total")
        ax[1].legend(fontsize=8, loc="lower right")
    else:
        ax[1].text(0.5, 0.5, "no contributions (the onset does not vary)" if r.sobol_base else "indices not computed",
                   ha="center", va="center", transform=ax[1].transAxes)
    ax[1].set_yticks(y, names, fontsize=8)
    ax[1].invert_yaxis()
    ax[1].set_xlim(0, 1.05)
    ax[1].set_xlabel("share of the onset's variance (Sobol index)")
    ax[1].set_title("what drives the onset", fontsize=10)
    fig.suptitle(r.name, fontsize=11)
    fig.tight_layout()
    _save(fig, path)
