"""Plots: a file is written, whole, for each command that draws one (needs the plot extra)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIGS
from typer.testing import CliRunner

from ridecalc.cli import app

pytest.importorskip("matplotlib")
runner = CliRunner()
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def drawn(monkeypatch):
    """The figures the command draws, kept (each is still saved)."""
    from ridecalc.output import plots

    figs = []
    real = plots._save
    monkeypatch.setattr(plots, "_save", lambda fig, path: (figs.append(fig), real(fig, path)))
    return figs


@pytest.mark.parametrize("args", [["solve", str(CONFIGS / "setup1_baseline.yaml")],
                                  ["stability", str(CONFIGS / "setup2_porpoising.yaml")],
                                  ["simulate", str(CONFIGS / "setup2_porpoising.yaml"), "--duration", "3"],
                                  ["sweep", str(CONFIGS / "setup2_porpoising.yaml"), "--front", "0:5:5",
                                   "--rear", "0:10:10", "--no-time-domain"],
                                  ["map", str(CONFIGS / "setup_f1_scan.yaml"), "--fit", "rbf"],
                                  ["sweep", str(CONFIGS / "setup2_porpoising.yaml"), "--vary",
                                   "suspension.rear.spring_n_per_mm=200:400:100", "--vary",
                                   "static_ride_height_mm.front=14,18", "--no-time-domain"],
                                  ["map", str(CONFIGS.parent / "aero_maps" / "gp2_czs.csv")]])
def test_plot_files(tmp_path, args):
    out = tmp_path / "p.png"
    r = runner.invoke(app, args + ["--plot", str(out)])
    assert r.exit_code == 0, r.stderr
    assert out.read_bytes()[:8] == PNG and out.stat().st_size > 10_000
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_plot_needs_a_picture_format(tmp_path):
    r = runner.invoke(app, ["solve", str(CONFIGS / "setup1_baseline.yaml"), "--plot", str(tmp_path / "p.txt")])
    assert r.exit_code == 2 and ".png, .pdf or .svg" in r.stderr


def test_the_trace_names_its_ride_heights_and_has_a_grid(tmp_path, drawn):
    """Each panel of a half car's trace has a grid, and the ride-height panel says which line is
    the front and which the rear (the legend was once drawn only over a logged run)."""
    from ridecalc.output import plots  # noqa: F401 - some tests use its helpers
    r = runner.invoke(app, ["simulate", str(CONFIGS / "setup2_porpoising.yaml"), "--duration", "3", "--seeds", "1",
                            "--plot", str(tmp_path / "t.png")])
    assert r.exit_code == 0, r.stderr
    axes = [a for a in drawn[0].axes if a.get_ylabel() and "speed" not in a.get_ylabel()]
    assert [t.get_text() for t in axes[0].get_legend().get_texts()] == ["front", "rear"]
    assert all(any(line.get_visible() for line in a.get_xgridlines()) for a in axes)


@pytest.mark.parametrize("args", [["solve", str(CONFIGS / "setup2_porpoising.yaml")],
                                  ["sweep", str(CONFIGS / "setup2_porpoising.yaml"), "--front", "0:5:5",
                                   "--rear", "0:10:10", "--no-time-domain"],
                                  ["map", str(CONFIGS / "setup2_porpoising.yaml")]])
def test_every_ride_height_map_has_rrh_across_and_frh_up(tmp_path, drawn, args):
    """One orientation for every picture over FRH x RRH (solve, sweep, map), and solve's picture
    has the balance and the efficiency against speed."""
    from ridecalc.output import plots  # noqa: F401 - some tests use its helpers
    r = runner.invoke(app, args + ["--plot", str(tmp_path / "p.png")])
    assert r.exit_code == 0, r.stderr
    maps = [a for a in drawn[0].axes if "RRH" in a.get_xlabel() or "FRH" in a.get_xlabel()]
    assert maps and all("RRH" in a.get_xlabel() and "FRH" in a.get_ylabel() for a in maps)
    if args[0] == "solve":
        labels = {a.get_ylabel(): a for a in drawn[0].axes}
        assert {"front balance [%]", "efficiency [-]"} <= set(labels)
        # the twin axes, alike in shape, each in its own line's colour
        from matplotlib.colors import to_rgba
        for name in ("front balance [%]", "efficiency [-]"):
            a = labels[name]
            assert to_rgba(a.yaxis.label.get_color()) == to_rgba(a.get_lines()[0].get_color())


def test_the_lap_picture_has_its_sectors_a_track_map_and_a_fixed_acceleration_scale(tmp_path, drawn):
    from ridecalc.output import plots  # noqa: F401 - some tests use its helpers
    for extra in ([], ["--accel-scale-g", "1.5"]):
        r = runner.invoke(app, ["lap", str(CONFIGS / "setup1_baseline.yaml"), "--no-time-domain",
                                "--plot", str(tmp_path / "lap.png"), *extra])
        assert r.exit_code == 0, r.stderr
    quiet, told = drawn
    accel = [a for a in quiet.axes if a.get_ylabel() == "vertical accel. [g]"][0]
    assert accel.get_ylim() == (-3.0, 3.0)           # #1's quasi-static lap: 0 g, on the same scale as any
    assert [a for a in told.axes if a.get_ylabel() == "vertical accel. [g]"][0].get_ylim() == (-1.5, 1.5)
    speed = [a for a in quiet.axes if a.get_ylabel() == "speed [kph]"][0]
    assert [t.get_text() for t in speed.texts] == ["S1", "S2", "S3"]
    track = [a for a in quiet.axes if a.get_xlabel() == "x [m]"][0]
    assert "speed" in track.get_title() and any(a.get_ylabel() == "speed [kph]" for a in quiet.axes if a is not speed)
    import ridecalc

    x, y = plots.track_xy(ridecalc.lap(ridecalc.load_setup(CONFIGS / "setup1_baseline.yaml"),
                                       time_domain=False).data.lap.track)
    assert (x[0], y[0]) == (x[-1], y[-1])            # the lap closes


def test_stability_kerb_draws_the_kerb_figure(tmp_path, drawn):
    from ridecalc.output import plots  # noqa: F401 - some tests use its helpers
    r = runner.invoke(app, ["stability", str(CONFIGS / "quarter_stall_kerb.yaml"), "--kerb", "--plot",
                            str(tmp_path / "k.png")])
    assert r.exit_code == 0, r.stderr
    kerb = [a for a in drawn[0].axes if a.get_ylabel() == "kerb height [mm] (kerb_trigger_mm)"]
    line = [ln for ln in kerb[0].get_lines() if ln.get_label().startswith("smallest kerb")][0]
    assert max(line.get_ydata()) == 20.0   # the 20 mm kerb at 180 kph


def test_simulate_draws_every_road_and_the_plank_strikes(tmp_path, drawn):
    from ridecalc.output import plots  # noqa: F401 - some tests use its helpers
    r = runner.invoke(app, ["simulate", str(CONFIGS / "setup2_porpoising.yaml"), "--plot", str(tmp_path / "s.png")])
    assert r.exit_code == 0, r.stderr
    texts = [t.get_text() for t in drawn[0].axes[0].get_legend().get_texts()]
    assert "front: range over 5 roads" in texts and "rear: median" in texts
    assert any(t.startswith("plank strike (") for t in texts)     # #2 strikes the plank at the end of its ramp


def test_map_paints_the_fit_only_over_the_data_and_marks_the_static_point(tmp_path, drawn):
    from ridecalc.output import plots  # noqa: F401 - some tests use its helpers
    r = runner.invoke(app, ["map", str(CONFIGS / "setup_f1_scan.yaml"), "--plot", str(tmp_path / "m.png")])
    assert r.exit_code == 0, r.stderr
    fig = drawn[0]
    maps = [a for a in fig.axes if a.get_xlabel() == "RRH [mm]"]
    bars = [a.get_ylabel() for a in fig.axes if a not in maps]
    assert bars == ["CzS [m^2]", "CdS [m^2]", "front balance [%]"]   # the quantity and unit, not "as in the file"
    assert all(any(t.get_text() == "static" for t in a.texts) for a in maps)
    # the scan is scattered: its corners have no points, so the fit is not painted there
    from ridecalc.input.mapfile import read_run_list

    frh, rrh, _ = read_run_list(CONFIGS.parent / "aero_maps" / "canopy_f1_rh_scan.csv",
                                {"frh": "hRideF", "rrh": "hRideR", "v": "CLiftBodyF"}, "m")
    corners = plots.inside_hull(frh, rrh, [frh.max(), frh.min(), frh.mean()], [rrh.min(), rrh.max(), rrh.mean()])
    assert corners.tolist() == [False, False, True]


def test_a_floor_map_is_drawn_as_its_curve_with_the_static_height(tmp_path, drawn):
    from ridecalc.output import plots  # noqa: F401 - some tests use its helpers
    r = runner.invoke(app, ["map", str(CONFIGS / "quarter_dynamic.yaml"), "--plot", str(tmp_path / "f.png")])
    assert r.exit_code == 0, r.stderr
    a = drawn[0].axes[0]
    assert (a.get_xlabel(), a.get_ylabel()) == ("ride height [mm]", "floor CzS [m^2]")
    labels = [t.get_text() for t in a.get_legend().get_texts()]
    assert labels[0] == "stall side (below the peak)" and labels[-1] == "static 40 mm"


def test_a_quarter_car_refused_says_why():
    r = runner.invoke(app, ["lap", str(CONFIGS / "quarter_dynamic.yaml")])
    assert r.exit_code == 2 and "no drag" in r.stderr


def test_a_studys_panels_keep_front_and_rear_apart():
    from ridecalc.output.plots import short_names

    assert short_names(["suspension.front.spring_n_per_mm", "suspension.rear.spring_n_per_mm",
                        "static_ride_height_mm.front", "a.b.c.x", "d.b.c.x"]) == [
        "front spring_n_per_mm", "rear spring_n_per_mm", "static_ride_height_mm front", "a b c x", "d b c x"]


def test_the_lap_map_marks_the_porpoising_stretches(tmp_path, drawn):
    from ridecalc.output import plots  # noqa: F401 - some tests use its helpers
    r = runner.invoke(app, ["lap", str(CONFIGS / "setup2_porpoising.yaml"), "--seeds", "1", "--plot",
                            str(tmp_path / "lap.png")])
    assert r.exit_code == 0, r.stderr
    track = [a for a in drawn[0].axes if a.get_xlabel() == "x [m]"][0]
    red = [ln for ln in track.get_lines() if ln.get_color() == "tab:red"]
    assert len(red) >= 4   # #2 porpoises at the end of each of Sakhir's four long straights


def test_a_quarter_cars_sweep_draws_onset_and_downforce_against_its_height(tmp_path, drawn):
    r = runner.invoke(app, ["sweep", str(CONFIGS / "quarter_dynamic.yaml"), "--front", "50:60:2", "--margin-kph", "0",
                            "--no-time-domain", "--plot", str(tmp_path / "q.png")])
    assert r.exit_code == 0, r.stderr
    a, b = drawn[0].axes
    assert a.get_xlabel() == b.get_xlabel() == "static ride height [mm]"
    assert a.get_ylabel() == "porpoising onset [kph]" and b.get_ylabel().startswith("downforce at")
    # the base (40 mm) lies outside the grid 50-60: a point of its own, not joined to the grid
    line = next(ln for ln in b.get_lines() if ln.get_label() == "downforce")
    x = line.get_xdata()
    assert np.isnan(x).sum() == 1 and x[0] == 40 and np.isnan(x[1])


def test_a_vector_picture_draws_its_dense_traces_as_pixels(tmp_path, monkeypatch):
    """simulate's five roads of thousands of samples: in an SVG the traces are embedded images,
    the axes and text stay vectors; the file is much smaller than all-vector."""
    from ridecalc.output import plots

    args = ["simulate", str(CONFIGS / "setup2_porpoising.yaml"), "--duration", "6", "--plot"]
    assert runner.invoke(app, args + [str(tmp_path / "t.svg")]).exit_code == 0
    monkeypatch.setattr(plots, "DENSE_POINTS", 10 ** 9)  # everything as vectors
    assert runner.invoke(app, args + [str(tmp_path / "all.svg")]).exit_code == 0
    small, big = (tmp_path / "t.svg").read_text(), (tmp_path / "all.svg").read_text()
    assert "<image" in small and "<image" not in big
    assert "speed [kph]" in small or "time [s]" in small     # the text is still text
    assert len(small) < 0.7 * len(big)  # 196 vs 322 KB for a 6 s run; the 20 s report: 1.8 MB -> 1.0 MB
