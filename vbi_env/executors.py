"""Where crossings run: in this process (batched), on local worker processes,
or on a Ray cluster - one interface for sweeps and searches.

>>> ex = make_executor("process", workers=4)
>>> rows = ex.map(scenarios)          # list of result dicts, in input order
>>> ex.close()

Every executor cuts the scenario list into chunks and runs each chunk through
:func:`vbi_env.simulate_batch` (compatible scenarios in a chunk are integrated
in one batched call).  A crossing's result does not depend on which other
crossings share its batch, so the same list gives identical results with any
executor, worker count or chunk size.

Results are the ``vbi run --json`` dicts (:meth:`Result.to_dict`), which are
small and pickle cheaply; ``wall_time_s`` is the only entry that differs
between runs.  :meth:`InProcessExecutor.map_results` returns the full
:class:`~vbi_env.simulation.Result` objects when they are wanted in-process.

Ray is an optional extra (``pip install vbi_env[distributed]``);
:class:`RayExecutor` starts a local Ray instance when none is running (or
connects to ``address``).
"""
from __future__ import annotations

import math
import os
from typing import Protocol, Sequence, runtime_checkable

__all__ = ["blas_env", "Executor", "InProcessExecutor", "ProcessExecutor", "RayExecutor", "make_executor", "run_chunk",
           "EXECUTOR_KINDS"]

EXECUTOR_KINDS = ("inprocess", "process", "ray")

def run_chunk(scenarios: Sequence) -> list[dict]:
    """Simulate a chunk of scenarios in this process; result dicts in order.

    The worker function of every executor (it must stay importable at module
    level so process pools and Ray can pickle it by reference).
    """
    from .cache import bridge_store
    from .simulation import simulate_batch

    if not scenarios:
        return []
    bridges = bridge_store()       # per process: a bridge and its tables are built once
    return [r.to_dict() for r in simulate_batch(list(scenarios), record_history=False, bridges=bridges)]


def blas_env() -> dict:
    """Environment that gives worker processes the driver's BLAS thread count.

    Assembly (bridge modes, vehicle matrices) uses LAPACK/BLAS, whose last
    bits depend on the thread count; Ray pins ``OMP_NUM_THREADS=1`` in its
    workers by default.  Passing these variables keeps results bit-identical
    between this process, local workers and Ray workers.
    """
    n = None
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        if os.environ.get(var):
            n = os.environ[var]
            break
    n = n or str(os.cpu_count() or 1)
    return {"OPENBLAS_NUM_THREADS": n, "OMP_NUM_THREADS": n, "MKL_NUM_THREADS": n}


def _chunks(items: list, size: int) -> list[list]:
    size = max(1, int(size))
    return [items[i:i + size] for i in range(0, len(items), size)]


def _chunk_size(n: int, workers: int, chunk_size: int | None) -> int:
    if chunk_size:
        return int(chunk_size)
    # a few chunks per worker so a slow chunk does not leave the others idle
    return max(1, math.ceil(n / (max(1, workers) * 2)))


@runtime_checkable
class Executor(Protocol):
    """Maps a list of scenarios to their result dicts, in input order."""

    kind: str

    def map(self, scenarios: Sequence) -> list[dict]:
        ...

    def close(self) -> None:
        ...


class _Base:
    kind = "base"

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


class InProcessExecutor(_Base):
    """Batched integration in this process (the default): chunks of
    ``batch_size`` scenarios per :func:`simulate_batch` call (numba's threads
    share a batch's members between the cores)."""

    kind = "inprocess"

    def __init__(self, batch_size: int = 256, backend: str = "cpu"):
        from .solver.fixed_step import check_backend

        if int(batch_size) < 1:
            raise ValueError(f"batch_size = {batch_size} must be >= 1")
        self.batch_size = int(batch_size)
        self.backend = check_backend(backend, available=True)
        self.bridges: dict = {}

    def map_results(self, scenarios: Sequence) -> list:
        from .simulation import simulate_batch

        out = []
        for chunk in _chunks(list(scenarios), self.batch_size):
            out.extend(simulate_batch(chunk, record_history=False, bridges=self.bridges, backend=self.backend))
        return out

    def map(self, scenarios: Sequence) -> list[dict]:
        return [r.to_dict() for r in self.map_results(scenarios)]


def _init_worker(threads: int) -> None:
    """Process-pool initializer: one numba thread per worker (no oversubscription)."""
    os.environ.setdefault("NUMBA_NUM_THREADS", str(threads))
    try:
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    except Exception:  # pragma: no cover - numba always there, but never fail a worker on this
        pass


class ProcessExecutor(_Base):
    """Local worker processes (``concurrent.futures.ProcessPoolExecutor``,
    spawn start method: safe with numba's thread pool).  Each worker gets
    chunks of scenarios and calls :func:`simulate_batch` on them with one
    numba thread.  The pool starts on first use and is reused until
    :meth:`close`."""

    kind = "process"

    def __init__(self, workers: int | None = None, chunk_size: int | None = None, threads_per_worker: int = 1):
        self.workers = int(workers or os.cpu_count() or 1)
        if self.workers < 1:
            raise ValueError(f"workers = {workers} must be >= 1")
        self.chunk_size = chunk_size
        self.threads_per_worker = int(threads_per_worker)
        self._pool = None

    def _get_pool(self):
        if self._pool is None:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor

            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=mp.get_context("spawn"),
                                             initializer=_init_worker, initargs=(self.threads_per_worker,))
        return self._pool

    def map(self, scenarios: Sequence) -> list[dict]:
        items = list(scenarios)
        if not items:
            return []
        chunks = _chunks(items, _chunk_size(len(items), self.workers, self.chunk_size))
        out: list[dict] = []
        for part in self._get_pool().map(run_chunk, chunks):
            out.extend(part)
        return out

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class RayExecutor(_Base):
    """Ray tasks, one per chunk.  Connects to ``address`` (e.g. ``"auto"``) or
    starts a local instance with ``workers`` CPUs when Ray is not yet
    initialised; :meth:`close` shuts down only an instance it started."""

    kind = "ray"

    def __init__(self, workers: int | None = None, chunk_size: int | None = None, address: str | None = None,
                 init_kwargs: dict | None = None):
        from .extras import require

        ray = require("distributed", "ray", "the Ray executor")
        self._ray = ray
        self._started = False
        if not ray.is_initialized():
            kw = dict(init_kwargs or {})
            if address is not None:
                kw["address"] = address
            elif workers:
                kw.setdefault("num_cpus", int(workers))
            kw.setdefault("include_dashboard", False)
            kw.setdefault("log_to_driver", False)
            # workers import vbi_env from the driver's path (works for source checkouts too)
            pkg_root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
            env = dict(kw.pop("runtime_env", {}) or {})
            env_vars = dict(env.get("env_vars", {}))
            env_vars.setdefault("PYTHONPATH", os.pathsep.join(
                p for p in (pkg_root, os.environ.get("PYTHONPATH", "")) if p))
            env_vars.setdefault("NUMBA_NUM_THREADS", "1")
            for k, v in blas_env().items():
                env_vars.setdefault(k, v)
            env["env_vars"] = env_vars
            ray.init(runtime_env=env, **kw)
            self._started = True
        self.workers = int(workers or ray.cluster_resources().get("CPU", 1))
        self.chunk_size = chunk_size
        # per-task env as well: also right when someone else called ray.init
        self._task = ray.remote(num_cpus=1, runtime_env={"env_vars": {**blas_env(), "NUMBA_NUM_THREADS": "1"}})(
            run_chunk)

    def map(self, scenarios: Sequence) -> list[dict]:
        items = list(scenarios)
        if not items:
            return []
        chunks = _chunks(items, _chunk_size(len(items), self.workers, self.chunk_size))
        refs = [self._task.remote(c) for c in chunks]
        out: list[dict] = []
        for part in self._ray.get(refs):
            out.extend(part)
        return out

    def close(self) -> None:
        if self._started and self._ray.is_initialized():
            self._ray.shutdown()
        self._started = False


def make_executor(kind: str = "inprocess", workers: int | None = None, *, batch_size: int = 256,
                  chunk_size: int | None = None, backend: str = "cpu", **kwargs) -> Executor:
    """``"inprocess"`` (default; also chosen for ``kind=None``), ``"process"``
    or ``"ray"``.  ``workers`` > 1 with ``kind=None`` means local processes
    (what ``--workers N`` on the command line does).  ``backend="cuda"``
    (in-process only): the batches integrate on the GPU."""
    from .errors import ScenarioError

    if kind is None:
        kind = "process" if workers and int(workers) > 1 else "inprocess"
    kind = str(kind).lower().replace("-", "").replace("_", "")
    in_process = kind in ("inprocess", "local", "batched")
    if backend != "cpu" and not in_process:
        raise ScenarioError(f"backend {backend!r} runs its batches in this process: leave out --executor and "
                            "--workers")
    if in_process:
        return InProcessExecutor(batch_size=batch_size, backend=backend)
    if kind in ("process", "processes"):
        return ProcessExecutor(workers=workers, chunk_size=chunk_size, **kwargs)
    if kind == "ray":
        return RayExecutor(workers=workers, chunk_size=chunk_size, **kwargs)
    raise ScenarioError(f"executor {kind!r} must be one of {', '.join(EXECUTOR_KINDS)}")
