"""Where a study's chunks run: a real dask.distributed cluster gives the same rows as this
process, a chunk whose worker dies is run again, Ctrl-C leaves nothing queued, a bad key is
refused before any cluster starts, and a big study's rows stream to their file."""

from __future__ import annotations

import builtins
import csv
import io
import os

import numpy as np
import pytest
from conftest import CONFIGS
from typer.testing import CliRunner

from ridecalc.analysis import aeromaps, engines, study
from ridecalc.analysis import ride_height_sweep as sweepmod
from ridecalc.cli import app
from ridecalc.input.config import load_setup
from ridecalc.input.rule import Rule
from ridecalc.output import report

distributed = pytest.importorskip("distributed")
S2 = CONFIGS / "setup2_porpoising.yaml"
runner = CliRunner()
FACTORS = ["suspension.rear.spring_n_per_mm=200:400:100", "static_ride_height_mm.front=14,18"]


def _study(engine, time_domain=True, chunk_size=2):
    base = load_setup(S2)
    base = base.model_copy(update={"manoeuvre": base.manoeuvre.model_copy(update={"duration_s": 4.0,
                                                                                   "from_kph": 240.0})})
    factors = [study.parse_vary(v) for v in FACTORS]
    points = study.design(factors)
    res = study.run(base, factors, points, Rule(ref_speeds_kph=(150.0, 250.0), top_speed_kph=290.0,
                                                balance_tolerance_pct=1.0, time_domain=time_domain),
                    engine=engine, chunk_size=chunk_size)
    return report.to_csv(report.sweep_report(res))


@pytest.fixture(scope="module")
def threads_cluster():
    """Two workers in this process (threads), as the issue asks for the tests."""
    engines.quiet()
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0",
                                       silence_logs=50)
    client = distributed.Client(cluster)
    yield engines.DaskEngine(client, None, "test cluster")
    client.close()
    cluster.close()


def test_a_dask_cluster_gives_the_rows_this_process_gives_bit_for_bit(threads_cluster):
    here = _study(engines.InProcess())
    there = _study(threads_cluster)
    assert there == here  # 6 points in 3 chunks over two workers, time domain included
    assert len(here.splitlines()) == 7


def test_ctrl_c_cancels_the_queued_chunks(threads_cluster):
    client = threads_cluster.client
    seen = []

    def interrupt(done, total):
        seen.append(done)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        engines.run_chunks(threads_cluster, _slow_square, list(range(12)), 1, on_done=interrupt)
    assert seen == [1]
    client.sync(_settle, client)
    assert not any(client.processing().values())  # nothing left running or queued


def _slow_square(chunk):
    import time

    time.sleep(0.2)
    return [x * x for x in chunk]


async def _settle(client):
    import asyncio

    for _ in range(50):
        if not any((await client.scheduler.processing()).values()):
            return
        await asyncio.sleep(0.1)


def test_a_chunk_whose_worker_dies_is_run_again(tmp_path):
    """Worker processes: the first worker to take chunk 1 kills itself; the scheduler hands the
    chunk to another worker and the study's figures come out as in this process."""
    marker = str(tmp_path / "died-once")
    setups = [load_setup(S2)] * 4
    ref, speeds = [150.0, 250.0], sweepmod.stability_speeds(290.0, 10.0)
    maps = aeromaps.load(setups[0])

    def dies_once(chunk, ref, speeds, maps, td, marker=marker):
        from ridecalc.analysis import ride_height_sweep

        if chunk[0] == "second" and not os.path.exists(marker):
            open(marker, "w").close()
            os._exit(1)  # the worker process dies with the chunk
        return ride_height_sweep.chunk_figures(chunk[1:], ref, speeds, maps, td)

    items = [["first", setups[0], setups[1]], ["second", setups[2], setups[3]]]
    eng = engines.engine(workers=2)
    try:
        got = [r for _, r in sorted(eng.map(dies_once, items, ref, speeds, maps, False), key=lambda t: t[0])]
    finally:
        eng.close()
    assert os.path.exists(marker)
    want = sweepmod.chunk_figures(setups, ref, speeds, maps, False)
    np.testing.assert_array_equal(np.concatenate([g.onset_kph for g in got]), want.onset_kph)
    np.testing.assert_array_equal(np.concatenate([g.downforce_n for g in got]), want.downforce_n)


def test_a_bad_key_is_refused_before_any_cluster_starts():
    r = runner.invoke(app, ["sweep", str(S2), "--vary", "suspension.rear.spring=1:2:1", "--workers", "2"])
    assert r.exit_code == 2 and "no such key" in r.stderr and "running the points" not in r.stderr, r.output


def test_without_distributed_the_cluster_options_say_how_to_install_it(monkeypatch):
    real = builtins.__import__

    def no_distributed(name, *args, **kwargs):
        if name == "distributed" or name.startswith("distributed."):
            raise ImportError(name)
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_distributed)
    r = runner.invoke(app, ["sweep", str(S2), "--front", "0:2:2", "--rear", "0:4:4", "--no-time-domain",
                            "--workers", "2"])
    from ridecalc import install

    assert r.exit_code == 2 and f'pip install -e "{install.REPO}[cluster]"' in r.stderr, r.output
    r = runner.invoke(app, ["sweep", str(S2), "--front", "0:2:2", "--rear", "0:4:4", "--no-time-domain"])
    assert r.exit_code == 0, r.output  # in-process needs none of it


@pytest.mark.parametrize("args, says", [(["--workers", "0"], "--workers 0: expected 1 to 256"),
                                        (["--scheduler", "localhost:8786"], "expected an address such as tcp://"),
                                        (["--workers", "2", "--scheduler", "tcp://x:1"], "give one of them"),
                                        (["--chunk-size", "0"], "--chunk-size 0")])
def test_engine_options_are_checked(args, says):
    r = runner.invoke(app, ["sweep", str(S2), "--no-time-domain"] + args)
    assert r.exit_code == 2 and says in r.stderr, r.output


def test_sweep_rows_stream_to_csv_and_parquet_as_the_report_has_them(tmp_path):
    args = ["sweep", str(S2), "--vary", "suspension.rear.spring_n_per_mm=200:400:50", "--no-time-domain"]
    whole = runner.invoke(app, args + ["-f", "csv"])
    assert whole.exit_code == 0, whole.output
    out = tmp_path / "study.csv"
    r = runner.invoke(app, args + ["-o", str(out)])
    assert r.exit_code == 0 and "recommended:" in r.stderr, r.output
    assert out.read_text() == whole.stdout
    pq = pytest.importorskip("pyarrow.parquet")
    r = runner.invoke(app, args + ["-o", str(tmp_path / "study.parquet")])
    assert r.exit_code == 0, r.output
    table = pq.read_table(tmp_path / "study.parquet").to_pylist()
    rows = list(csv.DictReader(io.StringIO(whole.stdout)))
    assert len(table) == len(rows) == 5
    for t, c in zip(table, rows):
        assert t["suspension.rear.spring_n_per_mm"] == float(c["suspension.rear.spring_n_per_mm"])
        assert t["downforce_250kph_n"] == pytest.approx(float(c["downforce_250kph_n"]), rel=1e-11)
        assert str(t["recommended"]).lower() == c["recommended"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
