"""Bookkeeping shared by every search method: evaluate candidates in batches,
record one history row per crossing, keep the best scenario on disk, resume.

Files in ``out_dir`` (all written atomically: temp file + rename):

* ``history.json`` - ``{"method", "seed", "scenario", "keys", "history": [...]}``,
  one row per crossing: ``crossings, objective, best, wall_s, daf, peak, params``
* ``history.csv``  - the same rows flat (``param:<key>`` columns)
* ``best.toml``    - the best candidate so far (replayable: ``vbi run best.toml``)
* ``best.json``    - its objective and parts

Resume: a new run on the same ``out_dir`` with the same method, seed and
search space *replays* the saved rows: as long as the method proposes the same
parameters as the saved row (within 1e-9 relative), the saved objective is
returned without simulating.  Every method here is deterministic given its
seed (random, lhs, grid, cmaes, bo with a seeded TPE sampler, and - on CPU,
single-threaded torch - ppo/sac), so a resumed run continues exactly where it
stopped.  When a proposal differs from the saved row, the rest of the saved
history is dropped (with a warning) and the search continues by simulating.
"""
from __future__ import annotations

import csv
import io
import pathlib
import sys
import time
import warnings

import numpy as np

from ..errors import ScenarioError
from ..io import atomic_write_text, strict_json
from ..scenario import dump_scenario
from ..validation import read_search_history
from .space import BudgetExhausted, SearchSpace, evaluate_params, params_to_scenario, shared_bridges


class Recorder:
    """Evaluates candidates (physical units), records history, tracks the best.

    ``__call__(X)`` simulates the rows of ``X`` (at most the remaining budget)
    in one batch and returns one info dict per simulated row.
    """

    def __init__(self, base, space: SearchSpace, budget: int, out_dir, method: str, seed: int,
                 progress: bool = True, batch_cap: int = 64, executor=None):
        self.base, self.space, self.budget = base, space, int(budget)
        self.method, self.seed = method, int(seed)
        self.out_dir = pathlib.Path(out_dir) if out_dir is not None else None
        self.history: list[dict] = []
        self.best_info: dict | None = None
        self.best_scenario_path = None
        self.bridges = shared_bridges()
        self.batch_cap = batch_cap
        self.executor = executor
        self._saved: list[dict] = []
        self.notes: dict = {}           # method-specific results, saved in history.json
        self._wall0 = 0.0
        self._start = time.perf_counter()
        if self.out_dir is not None:
            self.out_dir.mkdir(parents=True, exist_ok=True)
            self._load_saved()
        self._bar = None
        if progress:
            try:
                from tqdm import tqdm

                self._bar = tqdm(total=self.budget, desc=f"search {method}", unit="crossing", file=sys.stderr,
                                 leave=False)
            except ImportError:  # pragma: no cover
                self._bar = None

    # ------------------------------------------------------------- resume
    def _load_saved(self):
        path = self.out_dir / "history.json"
        if not path.is_file():
            return
        data = read_search_history(path)
        if (data.get("method") != self.method or data.get("seed") != self.seed
                or list(data.get("keys", [])) != list(self.space.keys)):
            raise ScenarioError(f"{path} holds a '{data.get('method')}' search with seed {data.get('seed')} over "
                                f"{data.get('keys')}; use another --out to start a new search")
        self._saved = list(data.get("history", []))

    @property
    def remaining(self) -> int:
        return self.budget - len(self.history)

    @property
    def done(self) -> bool:
        return self.remaining <= 0

    @property
    def best(self) -> float:
        return -np.inf if self.best_info is None else self.best_info["objective"]

    def _replay(self, x) -> dict | None:
        i = len(self.history)
        if i >= len(self._saved):
            return None
        row = self._saved[i]
        saved = np.array([row["params"][k] for k in self.space.keys], float)
        if np.allclose(saved, x, rtol=1e-9, atol=1e-12):
            return row
        warnings.warn(f"resume: crossing {i + 1} proposes other parameters than the saved history; "
                      f"dropping {len(self._saved) - i} saved rows and continuing by simulation")
        self._saved = self._saved[:i]
        return None

    # ----------------------------------------------------------- evaluate
    def __call__(self, X) -> list[dict]:
        X = np.atleast_2d(np.asarray(X, float))
        if self.done:
            raise BudgetExhausted()
        X = X[: self.remaining]
        infos: list = [None] * len(X)
        todo = []
        for j, x in enumerate(X):
            row = self._replay(x) if not todo else None     # replay only a saved prefix
            if row is not None:
                infos[j] = dict(row["info"], params=row["params"])
                self._record(x, infos[j], None, row["wall_s"] - (self.history[-1]["wall_s"] if self.history else 0.0),
                             replayed=True)
            else:
                todo.append(j)
        for lo in range(0, len(todo), self.batch_cap):
            idx = todo[lo:lo + self.batch_cap]
            t0 = time.perf_counter()
            got, scenarios = evaluate_params(self.base, self.space, X[idx], self.bridges, self.executor)
            dt = (time.perf_counter() - t0) / len(idx)
            for j, info, sc in zip(idx, got, scenarios):
                infos[j] = info
                self._record(X[j], info, sc, dt)
        self._flush()
        return infos

    def record_auxiliary(self, x, info: dict, wall_s: float) -> None:
        """Count a crossing that is not a candidate of the search space (the
        screen method's single-vehicle runs): a history row with ``info``
        (``objective`` -inf, ``auxiliary`` True) that never becomes the best."""
        if self.done:
            raise BudgetExhausted()
        x = np.asarray(x, float)
        row = self._replay(x)
        self._record(x, dict(info, auxiliary=True), None, wall_s if row is None else
                     row["wall_s"] - (self.history[-1]["wall_s"] if self.history else 0.0), replayed=row is not None)
        self._flush()

    def _record(self, x, info, scenario, wall_step, replayed=False):
        n = len(self.history) + 1
        self._wall0 += max(wall_step, 0.0)
        improved = info["objective"] > self.best and not info.get("auxiliary")
        if improved:
            self.best_info = dict(info)
            if scenario is None and self.out_dir is not None and replayed:
                scenario = params_to_scenario(self.base, x, self.space)
            if scenario is not None and self.out_dir is not None:
                self.best_scenario_path = dump_scenario(scenario, self.out_dir / "best.toml")
        self.history.append({
            "crossings": n, "objective": info["objective"], "best": self.best, "wall_s": self._wall0,
            "daf": info.get("daf"), "peak": info.get("peak"),
            "params": {k: float(v) for k, v in zip(self.space.keys, x)},
            "info": {k: v for k, v in info.items() if k != "params"},
        })
        if self._bar is not None:
            self._bar.update(1)
            self._bar.set_postfix(best=f"{self.best:.4f}")

    def _flush(self):
        if self.out_dir is None:
            return
        saved_tail = self._saved[len(self.history):]        # unreplayed saved rows stay on disk
        rows = self.history + saved_tail
        atomic_write_text(self.out_dir / "history.json", strict_json({
            "method": self.method, "seed": self.seed, "scenario": self.base.name,
            "objective": self.space.objective, "keys": list(self.space.keys), "budget": self.budget,
            "notes": self.notes, "history": rows}, indent=1))
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow(["crossings", "objective", "best", "wall_s", "daf", "peak"] + [f"param:{k}" for k in self.space.keys])
        for r in rows:
            w.writerow([r["crossings"], r["objective"], r["best"], f"{r['wall_s']:.6f}",
                        "" if r["daf"] is None else r["daf"], "" if r["peak"] is None else r["peak"]]
                       + [r["params"][k] for k in self.space.keys])
        atomic_write_text(self.out_dir / "history.csv", buf.getvalue())
        if self.best_info is not None:
            atomic_write_text(self.out_dir / "best.json", strict_json(
                {"objective": self.best, "method": self.method, "seed": self.seed, "info": self.best_info},
                indent=1))

    def close(self):
        self._flush()
        if self._bar is not None:
            self._bar.close()
