"""Sweeps on Dask or Ray: ``Sweep.run(engine="dask", client=client)`` and
``Sweep.run(engine="ray")`` call :func:`run`.

The cases are cut into contiguous chunks of about a second of work (never
less than ~100 ms, so the engine's per-task overhead stays small; measured
by running case 0 once here). Each chunk travels as self-contained text
(its cases' scenarios), runs on one worker with a rayon pool of as many
threads as the engine grants the task (Dask: one per task, the worker's
thread slots giving the parallelism; Ray: the task's ``num_cpus``), and
returns its summary rows. The rows are reassembled in case order and
checked to be every case exactly once, so the table, and ``to_csv``, is
bit for bit the local run's. A chunk whose worker is lost is run again by
the engine (``retries``); its rows replace nothing, they are simply the
chunk's result. A case that fails is reported in its row, as locally.

Neither Dask nor Ray is imported until used: ``pip install
"snake_rs[dask]"`` or ``"snake_rs[ray]"``.
"""

import math
import sys
import time

from . import _native

#: Target seconds of work per chunk, and the floor.
TARGET_CHUNK_SECONDS = 1.0
MIN_CHUNK_SECONDS = 0.1


def _run_chunk(chunk, threads=1):
    """What a worker runs: the rows of one chunk (text from Sweep._chunk)."""
    return _native._run_chunk(chunk, threads)


def chunk_ranges(total, chunk_size):
    """Contiguous [start, stop) ranges of ``chunk_size`` cases covering
    0..total in order."""
    if chunk_size < 1:
        raise ValueError(f"chunk_size = {chunk_size}: must be at least 1")
    return [(s, min(s + chunk_size, total)) for s in range(0, total, chunk_size)]


def choose_chunk_size(sweep, slots):
    """Cases per chunk: about TARGET_CHUNK_SECONDS of work (at least
    MIN_CHUNK_SECONDS), but small enough to give every one of ``slots``
    parallel task slots a few chunks."""
    total = len(sweep)
    seconds = max(sweep._time_case(0), 1e-6)
    floor = math.ceil(MIN_CHUNK_SECONDS / seconds)
    target = math.ceil(TARGET_CHUNK_SECONDS / seconds)
    balanced = math.ceil(total / (4 * max(slots, 1)))
    return max(1, min(total, max(floor, min(target, balanced))))


class _Progress:
    """A one-line progress display on standard error."""

    def __init__(self, total_cases, enabled):
        self.total = total_cases
        self.enabled = enabled
        self.done = 0
        self.started = time.monotonic()
        self.last = 0.0
        try:
            self.terminal = bool(sys.stderr.isatty())
        except (AttributeError, ValueError):  # a replaced or closed stream
            self.terminal = False

    def add(self, cases):
        self.done += cases
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self.last >= 0.5 or self.done == self.total:
            self.last = now
            text = f"snake_rs: {self.done}/{self.total} cases, {now - self.started:.1f} s"
            if self.terminal:
                # One line redrawn in place, ended at the last update.
                sys.stderr.write("\r" + text + ("\n" if self.done == self.total else ""))
            else:
                # A log or a captured stream: whole lines only.
                sys.stderr.write(text + "\n")
            sys.stderr.flush()


def _dask(sweep, client, chunks, retries, progress):
    try:
        from distributed import as_completed
    except ImportError as e:  # pragma: no cover - depends on the install
        raise ImportError('engine="dask" needs dask.distributed: pip install "snake_rs[dask]"') from e
    if client is None:
        from distributed import get_client

        client = get_client()
    texts = [sweep._chunk(list(range(a, b))) for a, b in chunks]
    # pure=False: every chunk is its own task, never merged with another.
    futures = client.map(_run_chunk, texts, retries=retries, pure=False)
    order = {f.key: i for i, f in enumerate(futures)}
    results = [None] * len(futures)
    for future in as_completed(futures):
        i = order[future.key]
        results[i] = future.result()
        progress.add(chunks[i][1] - chunks[i][0])
    return results


def _dask_slots(client):
    if client is None:
        from distributed import get_client

        client = get_client()
    workers = client.scheduler_info().get("workers", {})
    return sum(w.get("nthreads", 1) for w in workers.values()) or 1


def _ray(chunks_text, sizes, retries, progress, cpus_per_task):
    try:
        import ray
    except ImportError as e:  # pragma: no cover - depends on the install
        raise ImportError('engine="ray" needs ray: pip install "snake_rs[ray]"') from e
    if not ray.is_initialized():
        raise RuntimeError('engine="ray": call ray.init(...) first (or ray.init(address=...) for a cluster)')

    @ray.remote(num_cpus=cpus_per_task, max_retries=retries, retry_exceptions=False)
    def run_chunk(chunk):
        # One rayon thread per CPU Ray granted this task.
        granted = ray.get_runtime_context().get_assigned_resources().get("CPU", 1)
        return _run_chunk(chunk, max(1, int(round(granted))))

    refs = [run_chunk.remote(text) for text in chunks_text]
    index = {ref: i for i, ref in enumerate(refs)}
    results = [None] * len(refs)
    pending = list(refs)
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        for ref in ready:
            i = index[ref]
            results[i] = ray.get(ref)
            progress.add(sizes[i])
    return results


def _ray_slots(cpus_per_task):
    import ray

    return max(1, int(ray.cluster_resources().get("CPU", 1) // cpus_per_task))


def run(sweep, engine, client=None, chunk_size=None, retries=3, progress=None, threads=None):
    """Runs ``sweep`` on ``engine`` ("dask" or "ray") and returns its
    SweepResult, equal to ``sweep.run()``.

    ``client``: a ``dask.distributed.Client`` (default: the current one).
    ``chunk_size``: cases per task (default: see :func:`choose_chunk_size`).
    ``retries``: how often a chunk whose worker is lost (or whose task
    fails) is run again. ``progress``: a progress line on standard error
    (default: when it is a terminal). ``threads``: Ray only, CPUs (and so
    rayon threads) per task (default 1).
    """
    if len(sweep) == 0:
        raise ValueError("the sweep has no cases")
    if progress is None:
        progress = sys.stderr.isatty()
    if engine == "dask":
        if threads is not None:
            raise ValueError('threads is for engine="ray"; a Dask task runs on one of its worker\'s threads')
        slots = _dask_slots(client)
    elif engine == "ray":
        if client is not None:
            raise ValueError('client is for engine="dask"; Ray uses the cluster of ray.init()')
        slots = _ray_slots(threads or 1)
    else:
        raise ValueError(f'engine = {engine!r}: must be None (local), "dask" or "ray"')
    size = chunk_size if chunk_size is not None else choose_chunk_size(sweep, slots)
    chunks = chunk_ranges(len(sweep), size)
    bar = _Progress(len(sweep), progress)
    if engine == "dask":
        parts = _dask(sweep, client, chunks, retries, bar)
    else:
        texts = [sweep._chunk(list(range(a, b))) for a, b in chunks]
        parts = _ray(texts, [b - a for a, b in chunks], retries, bar, threads or 1)
    rows = [row for part in parts for row in part]
    return sweep._result(rows)
