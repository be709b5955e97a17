"""Command line: parse options, call the computation, render, write. Nothing is computed here.

Results go to stdout, messages to stderr. Exit codes: 0 ok, 1 a requested check failed, 2 bad
usage or input, 3 a solver did not converge, 70 an internal error. ``--debug`` shows tracebacks.
"""

from __future__ import annotations

import functools
import os
import sys
from enum import Enum
from pathlib import Path
from typing import Optional

import typer

from ridecalc.install import VERSION as __version__
from ridecalc.errors import (
    EXIT_INTERNAL,
    CheckFailed,
    ConvergenceError,
    InputError,
    RidecalcError,
    install_interrupt_handler,
    interrupted,
    raise_if_interrupted,
)

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False, rich_markup_mode=None,
                  help="Ride heights, aero balance and porpoising of ground-effect race cars.",
                  context_settings={"help_option_names": ["-h", "--help"]})

STATE = {"debug": False, "quiet": False, "scenario": None}


class Format(str, Enum):
    table = "table"
    csv = "csv"
    json = "json"


class DesignKind(str, Enum):
    lhs = "lhs"
    random = "random"


class Objective(str, Enum):
    downforce = "downforce"
    laptime = "laptime"


def _err(msg: str) -> None:
    sys.stderr.write(msg.rstrip("\n") + "\n")


def info(msg: str) -> None:
    if not STATE["quiet"]:
        _err(msg)


def _one_line(text: str) -> str:
    """``text`` with its control characters (a newline in a file name) written as escapes."""
    return "".join(c if c.isprintable() or c == " " else repr(c)[1:-1] for c in text)


def _color() -> bool:
    return sys.stdout.isatty() and "NO_COLOR" not in os.environ


def _interrupted(exc: BaseException) -> bool:
    """Whether a KeyboardInterrupt is somewhere in the exception's chain of causes."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def guarded(fn):
    """Turn ridecalc's errors into one message and an exit code; anything else is an internal error."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            out = fn(*args, **kwargs)
            raise_if_interrupted()  # a Ctrl-C a library swallowed is still an interrupt
            return out
        except typer.Exit as exc:
            if exc.exit_code != 130 and interrupted():
                _err("interrupted")
                raise typer.Exit(130) from None
            raise
        except RidecalcError as exc:
            if STATE["debug"]:
                raise
            # one problem, one line: a newline or control character from a file name or a value is shown
            problems = [_one_line(p) for p in (getattr(exc, "problems", None) or [str(exc)])]
            # a check the user asked for that holds is its answer, not an error of ridecalc's
            lead = "fail" if isinstance(exc, CheckFailed) else "error"
            if len(problems) > 1:
                _err(f"{lead}: {_one_line(str(exc))}")
            for p in problems:
                _err(f"{lead}: {p}" if len(problems) == 1 else f"  {p}")
            raise typer.Exit(exc.exit_code) from None
        except KeyboardInterrupt:
            _err("interrupted")
            raise typer.Exit(130) from None
        except Exception as exc:  # noqa: BLE001 - the last line of defence
            if _interrupted(exc):  # Ctrl-C inside a library that wrapped it (pydantic's class set-up)
                _err("interrupted")
                raise typer.Exit(130) from None
            if STATE["debug"]:
                raise
            _err(f"internal error: {type(exc).__name__}: {exc} (run with --debug for the traceback)")
            raise typer.Exit(EXIT_INTERNAL) from None

    return wrapper


def _version(value: bool):
    if value:
        typer.echo(f"ridecalc {__version__}")
        raise typer.Exit()


@app.callback()
def main_options(
    ctx: typer.Context,
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="Print the version."),
    debug: bool = typer.Option(False, "--debug", help="Show Python tracebacks on errors (also after the command)."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress and no messages on stderr (also after "
                                                             "the command)."),
    scenario: Optional[str] = typer.Option(None, "--scenario", metavar="NAME",
                                           help="Run the command in one of the setup's scenarios (also "
                                                "accepted after the command)."),
):
    STATE["debug"] = debug
    STATE["quiet"] = quiet
    STATE["scenario"] = scenario
    sub = ctx.invoked_subcommand
    if sub not in (None, "cache", "examples") and "--help" not in sys.argv:
        from ridecalc import KERNEL_CACHE_DIR, kernel_cache

        if kernel_cache.is_cold(KERNEL_CACHE_DIR):
            info("first run of this version: compiling the numerical kernels once (15-20 s on 2 cores, up to a "
                 f"minute on a busy machine); they are kept in {KERNEL_CACHE_DIR}")
            if sub in TIME_DOMAIN_COMMANDS and "--no-time-domain" not in sys.argv:
                kernel_cache.compile_aside()


TIME_DOMAIN_COMMANDS = ("sweep", "simulate", "lap", "compare")


def out_path(text: str) -> Path:
    """An output option's path (``-`` is stdout); one ending in ``/`` names a folder, and an output is a file."""
    if text == "-":
        return Path("/dev/stdout")
    if text.endswith(("/", os.sep)) or text in ("", ".", ".."):
        where = "an existing folder" if os.path.isdir(text or ".") else "a folder that does not exist"
        raise typer.BadParameter(f"{text!r} names {where}; expected a file name (e.g. {text.rstrip('/') or '.'}"
                                 "/results.csv)")
    return Path(text)


FormatOpt = typer.Option(None, "--format", "-f", help="table | csv | json (default: table, or from -o's extension)")
OutOpt = typer.Option(None, "--output", "-o", parser=out_path, metavar="FILE",
                      help="Write the results to this file (whole or not at all).")
SpeedsOpt = typer.Option(None, "--speeds", metavar="A:B:S|LIST", help="START:STOP:STEP or a list, kph.")
PlotOpt = typer.Option(None, "--plot", parser=out_path, metavar="FILE",
                       help="Also draw a picture to this .png/.pdf/.svg (needs the plot extra).")
TABLE_SUFFIXES = ("", ".txt", ".csv", ".json")  # what -o of a command's results can be


def _fmt(fmt: Optional[Format], out: Optional[Path]) -> str:
    if fmt is not None:
        return fmt.value
    if out is not None and out.suffix.lower() in (".csv", ".json"):
        return out.suffix.lower()[1:]
    return "table"


def outputs(fmt: Optional[Format], out: Optional[Path] = None, plot: Optional[Path] = None,
            suffixes: tuple[str, ...] = TABLE_SUFFIXES) -> None:
    """Check, before any work, that the output file and the picture can be written (and that
    matplotlib is there for the picture); refuse a format that contradicts the file's extension."""
    from ridecalc.output import outfile

    if out is not None:
        if out.suffix.lower() not in suffixes and not outfile.streamed(out):
            kinds = ", ".join(x for x in suffixes if x not in ("", ".txt"))
            raise InputError(f"{out}: this command writes a table (.txt or no extension), {kinds}; not {out.suffix}")
        outfile.check_target(out)
        ext = out.suffix.lower().lstrip(".")
        if fmt is not None and ext in ("csv", "json", "txt") and ext != ("txt" if fmt.value == "table" else fmt.value):
            raise InputError(f"-f {fmt.value} -o {out}: the format contradicts the file's extension "
                             f"(.{ext}); drop -f or name the file .{'txt' if fmt.value == 'table' else fmt.value}")
    if plot is not None:
        from ridecalc.output import plots

        plots.check(plot)


def emit(rep, fmt: Optional[Format], out: Optional[Path]) -> None:
    from ridecalc.output import report

    kind = _fmt(fmt, out)
    for w in rep.warnings:
        info(f"warning: {w}")
    if out is not None:
        report.write_atomic(out, report.render(rep, kind, color=False))
        info(f"wrote {out} ({len(rep.rows)} rows, {kind})")
        return
    width = None
    if sys.stdout.isatty():
        import shutil

        width = shutil.get_terminal_size().columns
    sys.stdout.write(report.render(rep, kind, color=_color(), width=width))


def draw(picture: str, path: Path, *args, **kwargs) -> None:
    """Write the picture ``picture`` of :mod:`ridecalc.output.plots` (imported, with numpy and matplotlib,
    only then) to ``path``."""
    from ridecalc.output import plots

    getattr(plots, picture)(*args, path, **kwargs)
    info(f"wrote {path}")


def bounded(value, name: str, lo: float, hi: float, *, lo_open: bool = False):
    """An option's number, checked finite and within [lo, hi] (or (lo, hi]); None passes."""
    if value is None:
        return None
    import math

    low_ok = value > lo if lo_open else value >= lo
    if not (math.isfinite(value) and low_ok and value <= hi):
        raise InputError(f"{name} {value:g}: expected a number {'>' if lo_open else '>='} {lo:g} and <= {hi:g}")
    return value


def _numbers(text: str, name: str, sep: str, what: str) -> list[float]:
    import math

    try:
        vals = [float(x) for x in text.split(sep) if x.strip()]
    except ValueError:
        raise InputError(f"{name} {text!r}: expected {what}") from None
    if not vals:
        raise InputError(f"{name} {text!r}: expected {what}")
    if not all(math.isfinite(v) for v in vals):
        raise InputError(f"{name} {text!r}: expected finite numbers ({what})")
    return vals


def parse_speeds(text: Optional[str], setup) -> list[float]:
    """``START:STOP:STEP`` or a comma list, in kph; default from the setup."""
    from ridecalc.input.config import MAX_KPH, MAX_SPEED_POINTS, speed_range, speeds_of

    if text is None:
        return speeds_of(setup)
    what = "START:STOP:STEP or a comma-separated list of speeds in kph"
    if ":" in text:
        parts = _numbers(text, "--speeds", ":", what)
        if len(parts) != 3:
            raise InputError(f"--speeds {text!r}: expected START:STOP:STEP (three numbers, kph)")
        start, stop, step = parts
        if step <= 0:
            raise InputError(f"--speeds {text!r}: STEP must be > 0 (found {step:g})")
        if stop < start:
            raise InputError(f"--speeds {text!r}: STOP ({stop:g}) is below START ({start:g}); speeds run upwards")
        if start < 0 or stop > MAX_KPH:
            raise InputError(f"--speeds {text!r}: speeds must lie within 0 to {MAX_KPH:g} kph")
        if (stop - start) / step + 1 > MAX_SPEED_POINTS:
            raise InputError(f"--speeds {text!r}: at most {MAX_SPEED_POINTS} speeds; take a larger STEP")
        return speed_range(start, stop, step)
    vals = sorted(_numbers(text, "--speeds", ",", what))
    if min(vals) < 0 or max(vals) > MAX_KPH:
        raise InputError(f"--speeds {text!r}: speeds must lie within 0 to {MAX_KPH:g} kph")
    if len(vals) > MAX_SPEED_POINTS:
        raise InputError(f"--speeds: at most {MAX_SPEED_POINTS} speeds")
    return vals


def _load(path: Path, *targets: Optional[Path], also: tuple = (), in_scenario: bool = True):
    """The setup at ``path``; then, before any work, no output among ``targets`` may be one of its
    inputs (the setup, its car: chain, every file it names, and the files in ``also``). With
    ``--scenario`` it is the setup in that scenario (``in_scenario=False``: the command applies it
    itself, point by point: sweep, target)."""
    from ridecalc import api
    from ridecalc.input.config import input_paths
    from ridecalc.output import outfile

    setup = api.load_setup(path)
    outfile.refuse_inputs(targets, [path, *input_paths(setup), *(a for a in also if a is not None)])
    if STATE["scenario"] is not None and in_scenario:
        from ridecalc.input import keys

        name = STATE["scenario"]
        changed = keys.scenario_changes(setup, name) if name in setup.scenarios else []
        setup = api.scenario(setup, name)  # says which scenarios there are when there is no such one
        info(f"scenario {name}: " + (", ".join(f"{k} = {v:g}" for k, v in changed) or "no changes"))
    return setup


SeedOpt = typer.Option(None, "--road-seed", help="Road roughness seed (default: the setup's).")
OldSeedOpt = typer.Option(None, "--seed", hidden=True, help="The old name of --road-seed (this release still takes it).")


def _renamed(new_value, old_value, old: str, new: str):
    """An option under its new name, or its old one with a note (one release takes both)."""
    if old_value is None:
        return new_value
    if new_value is not None:
        raise InputError(f"{old} and {new} are one option ({old} is its old name): give {new} once")
    info(f"note: {old} is now {new} (the old name works in this release)")
    return old_value
SeedsOpt = typer.Option(None, "--seeds", metavar="N",
                        help="Roads in the ensemble: the seed and the next N-1 (default: the setup's, 5).")
RoughOpt = typer.Option(None, "--roughness", help="Road roughness scale on its ISO 8608 class (0 = smooth).")



# the sweep's rule, shared by sweep and optimise
RefOpt = typer.Option(None, "--ref-speeds", metavar="LIST", help="Reference speeds, kph, comma-separated.")
TopOpt = typer.Option(None, "--top-speed", help="Top speed, kph (default: the setup's).")
AtOpt = typer.Option(None, "--at", metavar="KPH", help="Decision speed, kph (default: last reference).")
ToleranceOpt = typer.Option(None, "--balance-tolerance", help="Balance tolerance, % points.")
NoTimeDomainOpt = typer.Option(False, "--no-time-domain", help="Stability only (fast).")
MarginOpt = typer.Option(None, "--margin-kph", help="Onset must clear the top speed by this, kph (default: "
                                                      "sweep.margin_kph, 10).")
RhToleranceOpt = typer.Option(None, "--rh-tolerance-mm",
    help="The pick must hold with both static heights this far either way, mm (default: sweep.rh_tolerance_mm, 1).")
ClearanceOpt = typer.Option(None, "--min-clearance-mm",
    help="The floor must stay above this, quasi-static and in the time domain, "
    "mm (default: sweep.min_clearance_mm, 0: no plank contact).")
ObjectiveOpt = typer.Option(None, "--objective",
    help="Best point: most downforce at --at (default), or shortest lap (lap.track).")
MaxRiskOpt = typer.Option(None, "--max-risk", metavar="P",
                          help="With an uncertainty: section, the pick's probability of an onset below top speed + "
                               "margin at most P (0 to 1; default: the sweep: section's max_risk, else off).")
WorkersOpt = typer.Option(None, "--workers", metavar="N",
                          help="Run the points on a local Dask cluster of N worker processes (the cluster "
                               "extra: dask.distributed).")
SchedulerOpt = typer.Option(None, "--scheduler", metavar="tcp://HOST:PORT",
    help="Run the points on an existing dask.distributed cluster.")


def _road_options(seed: Optional[int], scale: Optional[float], seeds: Optional[int] = None) -> None:
    """--road-seed, --roughness and --seeds checked before any work, by the Rule's bounds (the API
    applies them)."""
    _rule(road_seed=seed, seeds=seeds, roughness=scale)


def draw_result(r, path: Path) -> None:
    """A result's picture (:meth:`ridecalc.api.Result.plot`) to ``path``."""
    r.plot(path)
    info(f"wrote {path}")


def WrittenOpt(what: str):
    return typer.Option(None, "--output", "-o", parser=out_path, metavar="NEW.yaml|FILE.json",
                        help=f"Write {what} (.yaml: it names SETUP and sets only what changed; only if it holds the "
                             "rule) and/or the results (.csv, .json, .txt) by extension; repeatable.")


def split_outputs(paths, what: str, write_failing: bool = False) -> tuple[Optional[Path], Optional[Path]]:
    """A writing command's -o files by extension: the new setup (.yaml) and the results (.csv, .json,
    .txt or none), at most one of each, checked before any work (--write-failing needs the setup's)."""
    from ridecalc.output import outfile

    setup_out = results_out = None
    for p in paths or []:
        if p.suffix.lower() in (".yaml", ".yml"):
            if setup_out is not None:
                raise InputError(f"-o {p}: one setup file at a time ({setup_out} is one already)")
            outfile.check_target(p, (".yaml", ".yml"), what)
            setup_out = p
        else:
            if results_out is not None:
                raise InputError(f"-o {p}: one results file at a time ({results_out} is one already)")
            results_out = p
    if write_failing and setup_out is None:
        raise InputError(f"--write-failing writes {what}: it needs -o NEW.yaml")
    return setup_out, results_out


WriteFailingOpt = typer.Option(False, "--write-failing",
                               help="Write the setup (-o) even when it fails the rule; the exit code is 1 all the same.")


def shown_after(write, show) -> None:
    """Files first, then what goes to stdout: a file that cannot be written (a full disk) is an error
    with no results printed as if all went well; a check that fails (exit 1) still shows them."""
    try:
        write()
    except CheckFailed:
        show()
        raise
    show()


def write_judged(output: Path, original: Path, new, keys: list[str], command: str, verdict, write_failing: bool,
                 also: str = "", gate: bool = True) -> None:
    """Write a setup of changes (-o of target, optimise, calibrate) with its verdict in its comment,
    only when it holds the rule or ``write_failing`` says so; one that fails is exit 1 either way.
    ``gate=False``: the verdict is said and written, not a reason to refuse (calibrate: the car as
    logged, not a choice)."""
    from ridecalc.output import setupfile

    fails = gate and verdict is not None and not verdict.holds
    if fails and not write_failing:
        info(f"not written: {output} (it fails the rule; --write-failing writes it all the same)")
    else:
        lines = [command] + ([f"verdict: {verdict.line()}"] if verdict is not None else []) + ([also] if also else [])
        setupfile.write_changes(output, original, new, keys, "\n".join(lines))
        info(f"wrote {output} (names {original}, sets {', '.join(keys) if keys else 'nothing'})")
    if fails:
        raise CheckFailed(f"the setup fails the rule: {verdict.why}")


@app.command(short_help="Ride heights, loads, balance, efficiency vs speed.")
@guarded
def solve(setup: Path = typer.Argument(..., metavar="SETUP", help="Setup YAML."),
          speeds: Optional[str] = SpeedsOpt,
          fmt: Optional[Format] = FormatOpt, output: Optional[Path] = OutOpt,
          plot: Optional[Path] = PlotOpt,
          partial: bool = typer.Option(False, "--partial", help="On a failed solve, still write the converged rows.")):
    """Quasi-static ride heights, loads, balance and efficiency vs speed (against the logged ride
    heights when the manoeuvre is a log that has them)."""
    from ridecalc import api

    outputs(fmt, output, plot)
    s = _load(setup, output, plot)
    sp = parse_speeds(speeds, s)
    if plot is not None:
        api.half_car(s, "solve --plot")
    r = api.solve(s, sp, partial=True)
    if r.failure:
        # only the speeds that converged, and no file unless asked: a table of unconverged rows misleads
        if output is not None and not partial:
            output = None
            _err("error: no file written (the solve failed at some speeds); --partial writes the converged rows")
        elif output is None:
            _err("note: the table holds only the speeds that converged")
    emit(r.report, fmt, output)
    _log_table(r.extra.get("vs_log"), _fmt(fmt, output), output)
    if plot is not None and not r.failure:
        draw_result(r, plot)
    if r.failure:
        raise ConvergenceError(r.failure)


@app.command(short_help="Modes vs speed, the porpoising onset, kerbs.")
@guarded
def stability(setup: Path = typer.Argument(..., metavar="SETUP", help="Setup YAML."),
              speeds: Optional[str] = SpeedsOpt,
              kerb: bool = typer.Option(False, "--kerb", help="Also the smallest kerb that sets off porpoising, "
                                                               "per speed (time-domain runs)."),
              fmt: Optional[Format] = FormatOpt, output: Optional[Path] = OutOpt,
              plot: Optional[Path] = PlotOpt):
    """Modes (frequency, damping ratio) vs speed and the predicted porpoising onset."""
    from ridecalc import api

    outputs(fmt, output, plot)
    s = _load(setup, output, plot)
    r = api.stability(s, parse_speeds(speeds, s), kerb=kerb)
    emit(r.report, fmt, output)
    if plot is not None:
        draw_result(r, plot)


@app.command(short_help="Time-domain run: porpoising or bump response.")
@guarded
def simulate(setup: Path = typer.Argument(..., metavar="SETUP", help="Setup YAML."),
             output: Optional[Path] = typer.Option(None, "--output", "-o", parser=out_path, metavar="FILE",
                                                   help="Write the time histories (CSV)."),
             fmt: Optional[Format] = typer.Option(None, "--format", "-f", help="Verdict as table | csv | json."),
             fail_on_porpoising: bool = typer.Option(False, "--fail-on-porpoising",
                                                     help="Exit 1 when the run porpoises."),
             duration: Optional[float] = typer.Option(None, "--duration", help="Stop after this many seconds."),
             seed: Optional[int] = SeedOpt, old_seed: Optional[int] = OldSeedOpt, seeds: Optional[int] = SeedsOpt,
             roughness: Optional[float] = RoughOpt, plot: Optional[Path] = PlotOpt):
    """Time-domain run of the setup's manoeuvre: porpoising verdict, onset, frequency, driver metrics."""

    from ridecalc import api
    from ridecalc.input.config import MAX_DURATION_S, MIN_DURATION_S
    from ridecalc.output import outfile, report

    outputs(None, None, plot)
    if output is not None:
        outfile.check_target(output, (".csv", ".json"), "the trace")
    bounded(duration, "--duration", MIN_DURATION_S, MAX_DURATION_S)
    seed = _renamed(seed, old_seed, "--seed", "--road-seed")
    _road_options(seed, roughness, seeds)
    r = api.simulate(_load(setup, output, plot), duration_s=duration, seed=seed, seeds=seeds, roughness=roughness)
    kind = fmt.value if fmt else "table"
    for w in r.report.warnings:
        info(f"warning: {w}")
    if plot is not None:
        draw_result(r, plot)
    if output is not None:  # the file first: a failed write prints no verdict as if all went well
        _write_trace(output, r, "samples")
    sys.stdout.write(report.render(r.report, kind, color=_color()))
    _log_table(r.extra.get("vs_log"), kind, None)
    if fail_on_porpoising and r.data.verdicts[0].porpoising:
        raise CheckFailed("porpoising detected")


def _write_trace(output: Path, r, what: str) -> None:
    """A result's trace (``-o`` of simulate and lap) as CSV, or JSON by the file's extension."""
    from ridecalc.output import report

    tr = r.extra["trace"]
    report.write_atomic(output, report.render(tr, "json" if output.suffix.lower() == ".json" else "csv"))
    info(f"wrote {output} ({len(tr.rows)} {what})")


def _log_table(vs, kind: str, output) -> None:
    """The comparison as a second table under the command's own; its figures on stderr otherwise."""
    from ridecalc.output import report

    if vs is None or kind == "json":
        return
    if kind == "table" and output is None:
        sys.stdout.write("\n" + report.render(vs, "table", color=_color()))
    else:
        for line in vs.notes:
            info(f"vs the log: {line}")


@app.command(short_help="Lap time, porpoising's cost included.")
@guarded
def lap(setup: Path = typer.Argument(..., metavar="SETUP", help="Setup YAML (half car)."),
        track: Optional[Path] = typer.Option(None, "--track", help="Track CSV: x_m,y_m race line or "
                                                                   "distance_m,curvature_1_per_m (default: lap.track)."),
        no_time_domain: bool = typer.Option(False, "--no-time-domain",
                                            help="Quasi-static aero only: no porpoising cost (fast)."),
        seed: Optional[int] = SeedOpt, old_seed: Optional[int] = OldSeedOpt, seeds: Optional[int] = SeedsOpt,
        roughness: Optional[float] = RoughOpt, fmt: Optional[Format] = FormatOpt,
        output: Optional[Path] = typer.Option(None, "--output", "-o", parser=out_path, metavar="FILE",
                                              help="Write the trace vs distance (CSV/JSON)."),
        plot: Optional[Path] = PlotOpt,
        accel_scale: Optional[float] = typer.Option(None, "--accel-scale-g", metavar="G",
                                                    help="The picture's vertical acceleration axis, +-G (default "
                                                         "+-3 g, or what the lap reaches)."),):
    """Lap time on a track: point-mass lap on the setup's aero, porpoising's cost from the time domain."""
    from ridecalc import api
    from ridecalc.output import outfile

    outputs(None, None, plot)
    if output is not None:
        outfile.check_target(output, (".csv", ".json"), "the lap trace")
    seed = _renamed(seed, old_seed, "--seed", "--road-seed")
    _road_options(seed, roughness, seeds)
    bounded(accel_scale, "--accel-scale-g", 0.0, 100.0, lo_open=True)
    r = api.lap(_load(setup, output, plot, also=(track,)), track=track, time_domain=not no_time_domain, seed=seed, seeds=seeds,
                roughness=roughness, accel_scale_g=accel_scale)
    emit(r.report, fmt, None)
    if plot is not None:
        draw_result(r, plot)
    if output is not None:
        _write_trace(output, r, "points")


@app.command(short_help="Static heights (or any keys): the safe best pick.")
@guarded
def sweep(setup: Path = typer.Argument(..., metavar="SETUP", help="Setup YAML (its sweep: section gives the defaults)."),
          front: Optional[str] = typer.Option(None, "--front", metavar="A:B:S", help="Front offsets START:STOP:STEP, mm."),
          rear: Optional[str] = typer.Option(None, "--rear", metavar="A:B:S", help="Rear offsets START:STOP:STEP, mm."),
          absolute: bool = typer.Option(False, "--absolute", help="--front/--rear are static heights, not offsets."),
          ref: Optional[str] = RefOpt,
          top: Optional[float] = TopOpt,
          at: Optional[float] = AtOpt,
          tolerance: Optional[float] = ToleranceOpt,
          no_time_domain: bool = NoTimeDomainOpt,
          margin: Optional[float] = MarginOpt,
          rh_tolerance: Optional[float] = RhToleranceOpt,
          clearance: Optional[float] = ClearanceOpt,
          max_risk: Optional[float] = MaxRiskOpt,
          vary: Optional[list[str]] = typer.Option(None, "--vary", metavar="KEY=A:B:S|KEY=a,b,c",
                                                   help="Vary any numeric key instead of the static heights "
                                                        "(repeatable; dotted as in the YAML)."),
          samples: Optional[int] = typer.Option(None, "--samples", metavar="N",
                                                help="With --vary: N sampled points instead of the full grid."),
          design_kind: DesignKind = typer.Option("lhs", "--design", help="With --samples: lhs | random."),
          design_seed: int = typer.Option(0, "--design-seed", help="With --samples: the design's seed."),
          objective: Optional[Objective] = ObjectiveOpt,
          workers: Optional[int] = WorkersOpt,
          scheduler: Optional[str] = SchedulerOpt,
          chunk_size: int = typer.Option(1000, "--chunk-size", metavar="N",
                                         help="Points per chunk (a task on a cluster)."),
          seed: Optional[int] = SeedOpt, old_seed: Optional[int] = OldSeedOpt, seeds: Optional[int] = SeedsOpt,
          roughness: Optional[float] = RoughOpt,
          wide: bool = typer.Option(False, "--wide", help="The table with every figure column (CSV and JSON carry "
                                                          "all of them anyway)."),
          fmt: Optional[Format] = FormatOpt, output: Optional[Path] = OutOpt,
          plot: Optional[Path] = PlotOpt):
    """Sweep static front x rear ride heights: downforce and balance bought, porpoising risked, best pick."""
    from ridecalc import api
    from ridecalc.output import report

    outputs(fmt, output, plot, TABLE_SUFFIXES + (".parquet",))
    seed = _renamed(seed, old_seed, "--seed", "--road-seed")
    rule = _rule(top=top, at=at, tolerance=tolerance, margin=margin, rh_tolerance=rh_tolerance, clearance=clearance,
                 ref=ref, objective=objective, time_domain=not no_time_domain, road_seed=seed, seeds=seeds,
                 roughness=roughness, max_risk=max_risk)
    if not 1 <= chunk_size <= 100_000:
        raise InputError(f"--chunk-size {chunk_size}: expected 1 to 100000")
    s = _load(setup, output, plot, in_scenario=False)
    if api.is_quarter(s):  # a quarter car: its one static height, --front START:STOP:STEP
        if rear is not None or vary or samples is not None or STATE["scenario"]:
            raise InputError("sweep of a quarter car: its one static height (--front START:STOP:STEP, absolute mm); "
                             "no --rear, --vary, --samples or --scenario")
        with _progress("quarter-car sweep") as tick:
            r = api.sweep(s, front_mm=_triple(front, "--front") if front else None, rule=rule, progress=tick)
        emit(r.report, fmt, output)
        if plot is not None:
            draw_result(r, plot)
        return
    fa = _triple(front, "--front") if front else None
    ra = _triple(rear, "--rear") if rear else None
    size = api.sweep_size(s, fa, ra, vary, samples, rule.time_domain)
    what = f"study of {size} setups" if vary else f"sweep of {size} setups"
    _cluster_note(workers, scheduler)
    with _progress(what) as tick:
        r = api.sweep(s, front_mm=fa, rear_mm=ra, absolute=True if absolute else (None if vary else s.sweep.absolute),
                      rule=rule, vary=vary, samples=samples, design=design_kind.value, design_seed=design_seed,
                      workers=workers, scheduler=scheduler, chunk_size=chunk_size, progress=tick,
                      scenario=STATE["scenario"])
    kind = _fmt(fmt, output)
    if output is not None and (kind == "csv" or output.suffix.lower() == ".parquet"):
        rep = report.sweep_report(r.data, rows=False)  # the notes; the rows are streamed to the file
        n = report.write_sweep_rows(output, r.data)
        for w in rep.warnings:
            info(f"warning: {w}")
        info(f"wrote {output} ({n} rows, {output.suffix.lower().lstrip('.')})")
        for line in rep.notes:
            if line.startswith(("recommended", "sensitivity", "analysed")):
                info(line)
    else:
        emit(report.sweep_report(r.data, wide=True) if wide else r.report, fmt, output)
    if plot is not None:
        draw_result(r, plot)


def _rule(*, top=None, at=None, tolerance=None, margin=None, rh_tolerance=None, clearance=None, ref=None,
          objective=None, time_domain=True, road_seed=None, seeds=None, roughness=None, max_risk=None):
    """The rule's options as one Rule, checked before any work (its bounds are the Rule's)."""
    from ridecalc.input.rule import Rule

    return Rule.build(top_speed_kph=top, decision_kph=at, balance_tolerance_pct=tolerance, margin_kph=margin,
                      rh_tolerance_mm=rh_tolerance, min_clearance_mm=clearance,
                      ref_speeds_kph=None if ref is None else _floats(ref, "--ref-speeds"),
                      objective=None if objective is None else objective.value, time_domain=time_domain,
                      road_seed=road_seed, seeds=seeds, roughness=roughness, max_risk=max_risk, flags=True)


def _cluster_note(workers, scheduler) -> None:
    """Options and dask checked before any work, and the engine said."""
    from ridecalc import api

    said = api.cluster(workers, scheduler)
    if said:
        info(said)


@app.command(short_help="The best setup over many keys under the sweep's rule.")
@guarded
def optimise(setup: Path = typer.Argument(..., metavar="SETUP", help="Setup YAML (half car; its sweep: section "
                                                                    "gives the defaults)."),
             vary: list[str] = typer.Option(..., "--vary", metavar="KEY=LO:HI[:STEP]|KEY=a,b,c",
                                            help="A key to choose (repeatable; dotted as in the YAML): a range with "
                                                 "or without a step, or a catalogue of values."),
             objective: Optional[Objective] = ObjectiveOpt, at: Optional[float] = AtOpt,
             budget: int = typer.Option(2000, "--budget", metavar="N",
                                        help="At most this many distinct points evaluated in the search."),
             search_seed: Optional[int] = typer.Option(None, "--search-seed", metavar="S",
                                                       help="The search's seed (default 0; same seed, same "
                                                                            "answer)."),
             ref: Optional[str] = RefOpt, top: Optional[float] = TopOpt, tolerance: Optional[float] = ToleranceOpt,
             no_time_domain: bool = NoTimeDomainOpt, margin: Optional[float] = MarginOpt,
             rh_tolerance: Optional[float] = RhToleranceOpt, clearance: Optional[float] = ClearanceOpt,
             max_risk: Optional[float] = MaxRiskOpt,
             workers: Optional[int] = WorkersOpt, scheduler: Optional[str] = SchedulerOpt,
             road_seed: Optional[int] = typer.Option(None, "--road-seed", help="Road roughness seed (default: the "
                                                                              "setup's)."),
             seeds: Optional[int] = SeedsOpt, roughness: Optional[float] = RoughOpt,
             fmt: Optional[Format] = FormatOpt,
             output: Optional[list[Path]] = WrittenOpt("the best setup"),
             old_seed: Optional[int] = typer.Option(None, "--seed", hidden=True,
                                                    help="The old name of --search-seed (this release still takes it)."),
             write_failing: bool = WriteFailingOpt,
             plot: Optional[Path] = PlotOpt):
    """Search many keys at once (scipy's differential evolution, stepped and listed values as
    catalogues) for the most downforce or the shortest lap under the sweep's rule; the time
    domain, the height tolerance, the scenarios and the road seeds on the finalists."""
    from ridecalc import api

    output, results = split_outputs(output, "the best setup", write_failing)
    outputs(fmt, results, plot)
    search_seed = _renamed(search_seed, old_seed, "--seed", "--search-seed")
    search_seed = 0 if search_seed is None else search_seed
    rule = _rule(top=top, at=at, tolerance=tolerance, margin=margin, rh_tolerance=rh_tolerance, clearance=clearance,
                 ref=ref, objective=objective, time_domain=not no_time_domain, road_seed=road_seed, seeds=seeds,
                 roughness=roughness, max_risk=max_risk)
    api.optimise_search(budget, search_seed)
    s = api.half_car(_load(setup, output, results, plot, in_scenario=False), "optimise")
    if STATE["scenario"]:
        raise InputError("optimise --scenario: the pick must hold in every scenario of the setup already; write "
                         "the scenario's keys into a setup of its own to optimise the car in it")
    api.sweep_size(s, vary=vary, samples=budget, time_domain=rule.time_domain)  # keys checked before a cluster
    _cluster_note(workers, scheduler)
    with _progress(f"optimising {len(vary)} keys") as tick:
        r = api.optimise(s, vary, rule=rule, budget=budget, seed=search_seed, workers=workers, scheduler=scheduler,
                         progress=tick)
    o = r.data
    if plot is not None:
        draw_result(r, plot)
    shown_after(lambda: _write_optimised(output, setup, s, o, r, rule, vary, budget, search_seed, no_time_domain,
                                         write_failing), lambda: emit(r.report, fmt, results))


def _write_optimised(output, setup, s, o, r, rule, vary, budget, search_seed, no_time_domain, write_failing):
    """optimise -o NEW.yaml: the pick (or with --write-failing the best finalist) with its verdict."""
    from ridecalc.input.rule import FLAGS

    if output is not None:
        v = o.verdict
        if v is None:
            info(f"not written: {output} (no finalist to write)")
            raise CheckFailed("no setup found holds the rule")
        keys = o.changed(o.shown)
        given = {k: v for k, v in rule.model_dump(exclude_unset=True).items() if k != "time_domain"}
        said = "".join(f" {FLAGS[k]} " + (",".join(f"{x:g}" for x in v) if isinstance(v, tuple) else
                                          v if isinstance(v, str) else f"{v:g}") for k, v in given.items())
        write_judged(output, setup, o.setup(failing=True).model_copy(update={"name": f"{s.name}, optimised"}), keys,
                     f"ridecalc optimise {setup} " + " ".join(f"--vary {x}" for x in vary)
                     + f" --budget {budget} --search-seed {search_seed}{said}"
                     + (" --no-time-domain" if no_time_domain else "") + f": {r.notes[0]}", v, write_failing)


@app.command(short_help="A debrief in one HTML file: inputs, tables, pictures, the sweep's pick, the lap.")
@guarded
def report(setup: Path = typer.Argument(..., metavar="SETUP", help="Setup YAML."),
           output: Path = typer.Option(..., "--output", "-o", parser=out_path, metavar="REPORT.html",
                                       help="The HTML file to write (- for stdout)."),
           track: Optional[Path] = typer.Option(None, "--track", metavar="FILE",
                                                help="The lap's track (default: the setup's lap.track)."),
           no_time_domain: bool = typer.Option(False, "--no-time-domain", help="Without the time domain (fast).")):
    """One self-contained HTML page for a debrief or an email: the setup's inputs, the quasi-static
    table, the stability modes, the time-domain verdict, the sweep with its pick and the lap, each
    picture inline (no network; prints to PDF)."""
    from ridecalc import api
    from ridecalc.input.config import setup_files
    from ridecalc.output import outfile

    outfile.check_target(output, (".html", ".htm"), "the report")
    s = _load(setup, output, also=(track,) if track is not None else ())
    with _progress("debrief") as tick:
        r = api.report(s, track=track, time_domain=not no_time_domain, progress=tick,
                       files=setup_files(setup))
    outfile.write_text(output, r.extra["html"])
    if str(output) != "-":
        info(f"wrote {output} ({len(r.extra['html']) // 1024} KB: {', '.join(r.summary['sections'])})")


@app.command(short_help="Fit keys and the logger's offsets to a logged run, with intervals.")
@guarded
def calibrate(setup: Path = typer.Argument(..., metavar="SETUP", help="Setup YAML (half car)."),
              fit: Optional[list[str]] = typer.Option(None, "--fit", metavar="KEY[=LO:HI]",
                                                      help="A key to fit (repeatable): a numeric key of the setup "
                                                           "(e.g. aero.correlation.czs_scale) or log.frh_offset_mm / "
                                                           "log.rrh_offset_mm."),
              porpoising: bool = typer.Option(False, "--porpoising",
                                              help="Fit one or two keys (--fit; default aero.decay.exponent and "
                                                   "aero.unsteady.time_constant_s) to the logged porpoising onset "
                                                   "and frequency."),
              log: Optional[Path] = typer.Option(None, "--log", metavar="FILE",
                                                 help="A logger export (default: the setup's manoeuvre: {type: log})."),
              speed: Optional[str] = typer.Option(None, "--speed", metavar="CHANNEL", help="--log's speed channel."),
              frh: Optional[str] = typer.Option(None, "--frh", metavar="CHANNEL", help="--log's front ride height."),
              rrh: Optional[str] = typer.Option(None, "--rrh", metavar="CHANNEL", help="--log's rear ride height."),
              fmt: Optional[Format] = FormatOpt,
              output: Optional[list[Path]] = typer.Option(
                  None, "--output", "-o", parser=out_path, metavar="NEW.yaml|FILE.json",
                  help="Write the calibrated setup (.yaml: it names SETUP and sets only the fitted keys; only when "
                       "every key was determined) and/or the results (.csv, .json, .txt) by extension; repeatable."),
              write_failing: bool = typer.Option(False, "--write-failing",
                                                 help="Write the setup (-o) even when the fit determined too little; "
                                                      "the exit code is 1 all the same."),
              plot: Optional[Path] = PlotOpt):
    """Make the model agree with a logged run: bounded least squares of the chosen keys and the
    logger's offsets to the logged ride heights at steady speed, each with a 95 % interval."""
    from ridecalc import api

    output, results = split_outputs(output, "the calibrated setup", write_failing)
    if porpoising and plot is not None:
        raise InputError("--plot draws the quasi-static calibration; with --porpoising, simulate --plot the "
                         "calibrated setup (-o) instead")
    outputs(fmt, results, plot)
    s = api.half_car(_load(setup, output, results, plot, also=(log,) if log is not None else ()), "calibrate")
    channels = (f" --log {log}" if log else "") + "".join(f" --{n} '{v}'" for n, v in (("speed", speed), ("frh", frh),
                                                                                      ("rrh", rrh)) if v)
    with _progress("calibrating") as tick:
        r = api.calibrate(s, fit or [], log=log, speed=speed, frh=frh, rrh=rrh, porpoising=porpoising, progress=tick)
    if plot is not None and not porpoising:
        draw_result(r, plot)

    def show():
        emit(r.report, fmt, results)
        if _fmt(fmt, results) != "table" or results is not None:  # the table shows them; stderr says them otherwise
            for note in r.report.notes:
                if note.startswith("warning: "):
                    info(note)

    command = f"ridecalc calibrate {setup} " + " ".join(f"--fit {f}" for f in fit or []) + channels
    shown_after(lambda: _write_calibrated(output, setup, r, command, log, porpoising, write_failing), show)


def _write_calibrated(output, setup, r, command: str, log, porpoising: bool, write_failing: bool) -> None:
    """calibrate -o NEW.yaml: the fitted keys (offsets into the manoeuvre) with the verdict, unless the
    fit determined too little (then only with --write-failing)."""
    import os

    if porpoising:
        if output is not None:
            write_judged(output, setup, r.extra["setup"], r.data["keys"], command + " --porpoising",
                         r.extra["verdict"], write_failing, gate=False)
        return
    c = r.data
    if output is not None:
        unfit = r.extra["unfit"]
        if unfit and not write_failing:
            info(f"not written: {output} (the fit determined too little: {'; '.join(unfit)}; --write-failing writes "
                 "it all the same)")
            raise CheckFailed("the fit is not a setup to write: " + "; ".join(unfit))
        keys = [k for k in c.fitted if not k.startswith("log.")]
        new = r.extra["setup"]
        offsets = [k for k in c.fitted if k.startswith("log.")]
        if offsets and log is None:
            keys += [f"manoeuvre.{k.split('.', 1)[1]}" for k in offsets]
        elif offsets:  # the log given here: the whole manoeuvre (its file made relative to the file written)
            m = new.manoeuvre.model_copy(update={k.split(".", 1)[1]: c.value[k] for k in offsets}
                                         | {"file": os.path.abspath(log)})
            new = new.model_copy(update={"manoeuvre": m})
            keys.append("manoeuvre")
        write_judged(output, setup, new, keys, command, r.extra["verdict"], write_failing, gate=False,
                     also=("written with --write-failing although " + "; ".join(unfit)) if unfit else "")
        if unfit:
            raise CheckFailed("the fit is not a setup to write: " + "; ".join(unfit))


def _triple(text: str, name: str) -> list[float]:
    vals = _numbers(text.replace(":", ","), name, ",", "START:STOP:STEP in mm")
    if len(vals) != 3:
        raise InputError(f"{name} {text!r}: expected START:STOP:STEP in mm")
    return vals


def _ref_speeds(text: Optional[str]) -> Optional[list[float]]:
    """--ref-speeds: speeds above 0 kph, comma-separated (None: the setup's)."""
    from ridecalc.input.config import MAX_KPH

    return None if text is None else [bounded(v, "--ref-speeds", 0.0, MAX_KPH, lo_open=True)
                                      for v in _floats(text, "--ref-speeds")]


def _floats(text: str, name: str) -> list[float]:
    return _numbers(text, name, ",", "numbers separated by commas")


class _progress:
    """A rich progress bar on stderr, on a TTY only and never with --quiet."""

    def __init__(self, label: str):
        self.label = label
        self.bar = None

    def __enter__(self):
        if sys.stderr.isatty() and not STATE["quiet"]:
            from rich.console import Console
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            self.bar = Progress(TextColumn("{task.description}"), BarColumn(), TimeElapsedColumn(),
                                console=Console(stderr=True), transient=True)
            self.bar.start()
            self.task = self.bar.add_task(self.label, total=1.0)
        return self.tick

    def tick(self, stage: str, frac: float) -> None:
        if self.bar is not None:
            self.bar.update(self.task, completed=frac, description=f"{self.label}: {stage}")

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.stop()
        return False


@app.command(short_help="The probability of porpoising over the setup's uncertainty: section.")
@guarded
def risk(setup: Path = typer.Argument(..., metavar="SETUP", help="Setup YAML with an uncertainty: section (or its car)."),
         samples: int = typer.Option(1024, "--samples", metavar="N", help="Quasi-Monte Carlo samples (Sobol, "
                                     "1 to 100000; a power of two keeps its balance)."),
         seed: int = typer.Option(0, "--seed", metavar="S", help="The samples' seed (0 to 4294967295)."),
         top: Optional[float] = TopOpt, margin: Optional[float] = MarginOpt,
         fmt: Optional[Format] = FormatOpt, output: Optional[Path] = OutOpt, plot: Optional[Path] = PlotOpt):
    """P(linear onset < top speed + margin) with its 95 % interval, the onset's quantiles and what
    drives it (Sobol indices); CSV and JSON carry every sample."""
    from ridecalc import api
    from ridecalc.analysis.risk import check_samples

    outputs(fmt, output, plot)
    check_samples(samples)  # before any work
    rule = _rule(top=top, margin=margin)
    s = _load(setup, output, plot)
    r = api.risk(s, samples=samples, seed=seed, rule=rule)
    emit(r.report, fmt, output)
    if plot is not None:
        draw_result(r, plot)


@app.command(short_help="Setups side by side against the first; --fail-if for CI.")
@guarded
def compare(a: Path = typer.Argument(..., metavar="A", help="Setup A (the reference)."),
            b: Path = typer.Argument(..., metavar="B", help="Setup B."),
            more: Optional[list[Path]] = typer.Argument(None, metavar="[C ...]", help="More setups (c, d, ...)."),
            speeds: Optional[str] = typer.Option(None, "--speeds", help="Speeds for the quasi-static figures, kph "
                                                 "(default: A's reference speeds and top speed)."),
            time_domain: bool = typer.Option(True, "--time-domain/--no-time-domain", help="Include the time domain."),
            fail_if: Optional[list[str]] = typer.Option(None, "--fail-if", metavar="COND", help="e.g. 'delta.downforce_250kph_n < -100'; "
                                                       "exit 1 when one holds (repeatable)."),
            margin: Optional[float] = MarginOpt,
            fmt: Optional[Format] = FormatOpt, output: Optional[Path] = OutOpt):
    """Side-by-side figures of setups and their deltas against A (b - a, c - a, ...), what differs
    in their inputs first; --fail-if for CI (WHICH: a, b, c, ..., delta = b - a, delta_c = c - a)."""
    from ridecalc import api

    outputs(fmt, output)
    conditions = api.fail_if_conditions(fail_if or [], setups=2 + len(more or []))  # bad usage, before any work
    setups = [_load(p, output) for p in [a, b, *(more or [])]]
    sp = None if speeds is None else parse_speeds(speeds, setups[0])
    r = api.compare(*setups, speeds_kph=sp, time_domain=time_domain, rule=_rule(margin=margin, time_domain=time_domain),
                    fail_if=conditions)
    emit(r.report, fmt, output)
    if r.extra["held"]:
        raise CheckFailed("; ".join(f"--fail-if holds: {h}" for h in r.extra["held"]))


@app.command(short_help="Static heights (or keys) that give target ride heights and balance at a speed.")
@guarded
def target(setup: Path = typer.Argument(..., metavar="SETUP", help="Setup YAML (half car)."),
           at: float = typer.Option(..., "--at", metavar="KPH", help="The speed of the targets, kph."),
           frh: Optional[float] = typer.Option(None, "--frh", metavar="MM", help="Dynamic FRH to reach, mm."),
           rrh: Optional[float] = typer.Option(None, "--rrh", metavar="MM", help="Dynamic RRH to reach, mm."),
           balance: Optional[float] = typer.Option(None, "--balance", metavar="PCT",
                                                   help="Front aero balance to reach, % (needs --by)."),
           by: Optional[list[str]] = typer.Option(None, "--by", metavar="KEY",
                                                  help="A key to solve for (repeatable; dotted as in the YAML, e.g. "
                                                       "aero.wings.0.angle_deg); the static heights take the "
                                                       "ride-height targets the --by keys leave."),
           fmt: Optional[Format] = FormatOpt,
           output: Optional[list[Path]] = WrittenOpt("the new setup (rounded to the crew's steps)"),
           write_failing: bool = WriteFailingOpt):
    """The inverse of solve: the static heights (and --by keys) that give the dynamic ride heights and
    balance asked at a speed, solved jointly; the changes, in the crew's units with adjusters:."""
    from ridecalc import api
    from ridecalc.input.config import MAX_KPH

    output, results = split_outputs(output, "the new setup", write_failing)
    outputs(fmt, results)
    bounded(at, "--at", 0.0, MAX_KPH, lo_open=True)
    for value, name in ((frh, "--frh"), (rrh, "--rrh")):
        bounded(value, name, -500.0, 500.0)
    bounded(balance, "--balance", 0.0, 100.0)
    s = api.half_car(_load(setup, output, results, in_scenario=False), "target")
    r = api.target(s, at, frh_mm=frh, rrh_mm=rrh, balance_pct=balance, by=by or [], scenario=STATE["scenario"])

    def write():
        if output is not None:
            where = f" in scenario {STATE['scenario']}" if STATE["scenario"] else ""
            new = r.extra["setup"].model_copy(update={"name": f"{s.name}, target at {at:g} kph{where}"})
            write_judged(output, setup, new, r.data.keys, f"ridecalc target {setup} --at {at:g}: {r.notes[1]}",
                         r.extra["verdict"], write_failing)

    shown_after(write, lambda: emit(r.report, fmt, results))


def _run_columns(text: str | None, unit: str) -> dict | None:
    """``--columns frh=A,rrh=B,czs=C``: the run list's columns by role, checked."""
    if unit not in ("mm", "m"):
        raise InputError(f"--ride-height-unit {unit!r}: expected mm or m")
    if text is None:
        if unit != "mm":
            raise InputError("--ride-height-unit belongs to --columns (a run list)")
        return None
    out = {}
    for part in text.split(","):
        name, eq, col = part.partition("=")
        if not eq or not name.strip() or not col.strip() or name.strip() in out:
            raise InputError(f"--columns {text!r}: expected frh=COL,rrh=COL,NAME=COL (each name once)")
        out[name.strip()] = col.strip()
    if "frh" not in out or "rrh" not in out or len(out) < 3:
        raise InputError(f"--columns {text!r}: name the frh and rrh columns and at least one value (NAME=COL)")
    return out


@app.command(name="map", short_help="What an aero or floor map holds.")
@guarded
def map_cmd(source: Path = typer.Argument(..., metavar="FILE", help="An aero-map or floor-map CSV, or a setup YAML "
                                                                   "(its three maps, or a quarter car's floor)."),
            at: Optional[list[str]] = typer.Option(None, "--at", metavar="FRH,RRH", help="FRH,RRH in mm to evaluate (repeatable)."),
            fit: Optional[str] = typer.Option(None, "--fit", help="polynomial | cubic | linear | rbf (default: "
                                                                   "the setup's aero.fit, or polynomial for a file)."),
            kernel: Optional[str] = typer.Option(None, "--kernel", help="The rbf fit's kernel: thin_plate_spline "
                                                                         "| cubic | quintic | linear."),
            smoothing: Optional[float] = typer.Option(None, "--smoothing", help="The rbf fit's smoothing "
                                                                                 "(0 interpolates every point)."),
            export: Optional[Path] = typer.Option(None, "--export", metavar="GRID.csv", parser=out_path,
                                                  help="A setup's fitted maps on a 1 mm grid, as a CSV ridecalc "
                                                       "reads back."),
            plot: Optional[Path] = typer.Option(None, "--plot", metavar="PNG", parser=out_path, help="The fitted maps with "
                                                                                   "their points."),
            columns: Optional[str] = typer.Option(None, "--columns", metavar="frh=COL,rrh=COL,NAME=COL[,...]",
                                                  help="A run list (a CFD or rig export) in its own column names: "
                                                       "which hold FRH, RRH and the values to fit."),
            rh_unit: str = typer.Option("mm", "--ride-height-unit", metavar="mm|m",
                                        help="With --columns: the unit of the ride-height columns."),
            fmt: Optional[Format] = FormatOpt, output: Optional[Path] = OutOpt):
    """What an aero map holds: domain, missing cells, fit residuals, held-out errors of the
    polynomial and rbf fits, values at chosen points."""
    from ridecalc import api
    from ridecalc.output import outfile, report

    outputs(fmt, output, plot)
    if export is not None:
        outfile.check_target(export, (".csv",), "the exported grid")
        if source.suffix.lower() not in (".yaml", ".yml"):
            raise InputError("--export takes a setup (its fitted maps), not a map file")
    points = []
    for item in at or []:
        vals = _numbers(item, "--at", ",", "FRH,RRH in mm, e.g. --at 10,30 (a floor map: RH, e.g. --at 12)")
        if len(vals) not in (1, 2):
            raise InputError(f"--at {item!r}: expected FRH,RRH in mm, e.g. --at 10,30 (a floor map: RH, e.g. --at 12)")
        if any(abs(v) > 500 for v in vals):
            raise InputError(f"--at {item!r}: ride heights must lie within -500 to 500 mm")
        points.append(tuple(vals))
    if source.suffix.lower() in (".yaml", ".yml"):
        r = api.map_info(_load(source, output, plot, export), points, fit, kernel, smoothing, export=export is not None)
    else:
        outfile.refuse_inputs([output, plot], [source])
        r = api.map_info(str(source), points, fit, kernel, smoothing, _run_columns(columns, rh_unit), rh_unit)
    if r.extra.get("grid") is not None:
        grid = r.extra["grid"]
        report.write_atomic(export, report.render(grid, "csv"))
        info(f"wrote {export} ({len(grid.rows)} points)")
    emit(r.report, fmt, output)
    if plot is not None:
        draw_result(r, plot)


@app.command(short_help="Validate a setup; the configuration it resolves to.")
@guarded
def check(setup: Path = typer.Argument(..., metavar="SETUP", help="Setup YAML."),
          fmt: Optional[Format] = FormatOpt, output: Optional[Path] = OutOpt):
    """Validate the car, setup and maps; print the resolved configuration."""
    from ridecalc import api

    outputs(fmt, output)
    r = api.check(_load(setup, output))
    for w in r.extra["warnings"]:
        info(f"warning: {w}")
    emit(r.report, fmt, output)
    info(f"{setup}: ok")


@app.command(short_help="Copy the bundled files to start from.")
@guarded
def examples(dest: Path = typer.Argument(..., metavar="DEST", help="Folder to copy the examples into."),
             force: bool = typer.Option(False, "--force", help="Overwrite files that are already there.")):
    """Copy the bundled car, setups, aero maps and a CI recipe into DEST."""
    from ridecalc import examples as examplesmod

    files = examplesmod.copy(dest, force)
    info(f"copied {len(files)} files into {dest}; try: ridecalc sweep {dest / 'configs' / 'setup2_porpoising.yaml'}")


cache_app = typer.Typer(help="The compiled-kernel cache.", no_args_is_help=True)
app.add_typer(cache_app, name="cache")


@cache_app.command("clear")
@guarded
def cache_clear():
    """Remove every cached kernel of this user (they compile again on the next run)."""
    from ridecalc import kernel_cache

    root, n = kernel_cache.clear()
    info(f"removed {n} files from {root}")


@cache_app.command("path")
@guarded
def cache_path():
    """Print the folder this installation's kernels are cached in."""
    from ridecalc import KERNEL_CACHE_DIR

    typer.echo(str(KERNEL_CACHE_DIR))


@app.command("serve")
@guarded
def serve(idle_minutes: float = typer.Option(60.0, "--idle-minutes", min=0.1,
                                             help="Stop after this long without a command."),
          verbose: bool = typer.Option(False, "--verbose", help="Log every command it is handed (stderr)."),
          stop: bool = typer.Option(False, "--stop", help="Stop the server of this installation."),
          status: bool = typer.Option(False, "--status", help="Say whether one runs (exit 1 if not).")):
    """Keep ridecalc loaded so that this user's commands start warm (about 0.7 s sooner each); they
    run as before, each in a fresh worker. Stop with Ctrl-C or --stop. RIDECALC_NO_SERVER=1
    bypasses it."""
    from ridecalc import server

    if not server.SUPPORTED:
        raise InputError("serve: needs Unix sockets that pass file descriptors and tell the peer's user (Linux)")
    if stop or status:
        pid = server.control("pid")
        if pid is None:
            info("no ridecalc server runs for this installation")
            return 1 if status else 0
        if stop:
            server.control("stop")
            info(f"stopped the ridecalc server (pid {pid})")
        else:
            typer.echo(f"a ridecalc server runs for this installation: pid {pid}, {server.address()}")
        return 0
    return server.serve(idle_minutes, log=info, log_requests=verbose, run=main)


GLOBAL_FLAGS = ("--quiet", "-q", "--debug")
GLOBAL_OPTIONS = ("--scenario",)  # global options that take a value


def hoist_global_flags(args: list[str]) -> list[str]:
    """``ridecalc check SETUP --quiet`` as well as ``ridecalc --quiet check SETUP``: the global
    flags (and ``--scenario NAME``) are moved before the subcommand wherever they were typed (no
    subcommand has an option of the same name). After ``--`` nothing is moved."""
    head = args[: args.index("--")] if "--" in args else args
    flags, rest, i = [], [], 0
    while i < len(head):
        a = head[i]
        if a in GLOBAL_FLAGS or a.startswith(tuple(o + "=" for o in GLOBAL_OPTIONS)):
            flags.append(a)
        elif a in GLOBAL_OPTIONS and i + 1 < len(head):
            flags += [a, head[i + 1]]
            i += 1
        else:
            rest.append(a)
        i += 1
    if not flags:
        return args
    return flags + rest + args[len(head):]


def main(argv: Optional[list[str]] = None) -> int:
    """The console command: usage errors as one line and exit 2, like every other bad input."""
    try:  # newer typer carries its own copy of click
        from typer._click import exceptions as click
    except ImportError:  # pragma: no cover - older typer on plain click
        from click import exceptions as click

    install_interrupt_handler()
    try:
        rv = app(args=hoist_global_flags(sys.argv[1:] if argv is None else list(argv)), prog_name="ridecalc",
                 standalone_mode=False)
    except click.UsageError as exc:
        where = exc.ctx.command_path if exc.ctx is not None else "ridecalc"
        _err(f"error: {exc.format_message()} (see '{where} --help')")
        return exc.exit_code
    except click.ClickException as exc:
        _err(f"error: {exc.format_message()}")
        return exc.exit_code
    except (typer.Abort, KeyboardInterrupt):
        _err("interrupted")
        return 130
    return rv if isinstance(rv, int) else 0
