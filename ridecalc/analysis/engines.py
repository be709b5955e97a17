"""Where a study's chunks run: in this process (the default: the batched kernels use every core),
or on a Dask cluster (the ``cluster`` extra, dask.distributed): a local one of ``workers`` processes, or an
existing dask.distributed scheduler.

An engine maps a chunk function over chunks of points and yields ``(chunk index, result)`` as each
finishes, so the caller counts finished points and can write or keep results in order. Every
chunk is the same work whichever engine runs it, so the results are the same bit for bit. On
Dask, a chunk whose worker dies is run again elsewhere (the scheduler's own bookkeeping, up to
its allowed failures) and Ctrl-C cancels what is queued.
"""

from __future__ import annotations

import logging
from typing import Callable, Iterable, Iterator

from ridecalc.errors import InputError

CHUNK_RETRIES = 2  # a chunk whose task raised is tried this many more times before the study fails


class InProcess:
    """Chunks one after another in this process; the kernels inside are parallel."""

    name = "in-process"

    def map(self, fn: Callable, chunks: list, *shared) -> Iterator[tuple[int, object]]:
        for i, c in enumerate(chunks):
            yield i, fn(c, *shared)

    def close(self) -> None:
        pass


class DaskEngine:
    """Chunks as tasks on a dask.distributed cluster; the shared arguments are sent once."""

    def __init__(self, client, cluster=None, label: str = "dask"):
        self.client, self.cluster, self.name = client, cluster, label

    def map(self, fn: Callable, chunks: list, *shared) -> Iterator[tuple[int, object]]:
        from distributed import as_completed

        # fresh keys (hash=False): a second map of the same data must not get keys the first one is releasing
        sent = self.client.scatter(list(shared), broadcast=True, hash=False) if shared else []
        futures = [self.client.submit(fn, c, *sent, key=f"ridecalc-chunk-{i}-{id(chunks)}", retries=CHUNK_RETRIES,
                                      pure=False) for i, c in enumerate(chunks)]
        index = {f.key: i for i, f in enumerate(futures)}
        finished = False
        try:
            for f in as_completed(futures):
                yield index[f.key], f.result()
            finished = True
        finally:  # Ctrl-C, a failed chunk or the caller stopping: nothing left running on the cluster
            if not finished:
                self.client.cancel(futures)

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def quiet() -> None:
    """dask.distributed's INFO chatter (workers starting, comms closing) off stderr."""
    for name in ("distributed", "distributed.scheduler", "distributed.core", "distributed.worker",
                 "distributed.nanny", "distributed.http.proxy"):
        logging.getLogger(name).setLevel(logging.ERROR)


def _distributed():
    try:
        import distributed
    except ImportError:
        from ridecalc import install

        raise InputError(f"--workers and --scheduler need dask.distributed: {install.hint('cluster')}") from None
    return distributed


def check(workers: int | None = None, scheduler: str | None = None) -> None:
    """The options make sense and dask.distributed is there for them (nothing is started)."""
    if workers is None and scheduler is None:
        return
    if workers is not None and scheduler is not None:
        raise InputError("--workers starts a local cluster, --scheduler uses an existing one: give one of them")
    if scheduler is not None and not scheduler.startswith(("tcp://", "tls://", "inproc://", "ws://", "wss://")):
        raise InputError(f"--scheduler {scheduler!r}: expected an address such as tcp://HOST:8786")
    if workers is not None and not 1 <= workers <= 256:
        raise InputError(f"--workers {workers}: expected 1 to 256")
    _distributed()


def engine(workers: int | None = None, scheduler: str | None = None, threads_per_worker: int = 1,
           processes: bool = True):
    """The engine the options ask for: none of them, this process."""
    check(workers, scheduler)
    if workers is None and scheduler is None:
        return InProcess()
    distributed = _distributed()
    if scheduler is not None:
        quiet()
        try:
            client = distributed.Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise InputError(f"--scheduler {scheduler}: no scheduler answers there ({exc})") from None
        return DaskEngine(client, None, f"dask scheduler {scheduler}")
    quiet()
    # the dashboard on a free port (":0"): a fixed one clashes with any other cluster on the machine
    cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=threads_per_worker, processes=processes,
                                       dashboard_address=":0", silence_logs=logging.ERROR)
    return DaskEngine(distributed.Client(cluster), cluster, f"local dask cluster of {workers} workers")


def chunked(items: list, size: int) -> list[list]:
    return [items[i:i + size] for i in range(0, len(items), size)]


def run_chunks(eng, fn: Callable, items: list, size: int, shared: Iterable = (), on_done=None) -> list:
    """Every chunk's result in chunk order; ``on_done(points finished, points)`` after each."""
    chunks = chunked(items, size)
    out = [None] * len(chunks)
    done = 0
    results = eng.map(fn, chunks, *shared)
    try:
        for i, r in results:
            out[i] = r
            done += len(chunks[i])
            if on_done is not None:
                on_done(done, len(items))
    finally:  # Ctrl-C here, or an error: the engine cancels what is still queued
        results.close()
    return out
