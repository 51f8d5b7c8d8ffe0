"""Env steps per second of the native vector Crossing-v0 against the single env,
measured side by side in one process (issue 10: target >= 8x at 32 members).

Both run the same scenario with random actions (speed commands and entry
delays) and restart finished episodes; each is warmed up first (numba
compilation) and then timed for ``--seconds`` of wall time.  An env step of
the vector env counts ``num_envs`` member steps.  Usage::

    PYTHONPATH=. python agents/bench_closed_loop.py [--scenario S] [--members 32] [--seconds 10]
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time
from dataclasses import asdict, dataclass

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402


@dataclass(frozen=True)
class ClosedLoopBench:
    """Member steps per second of both envs and their ratio."""

    scenario: str
    members: int
    control_interval_s: float
    single_steps_per_s: float
    vector_steps_per_s: float
    ratio: float


def _rate(step, seconds: float) -> float:
    """Calls of ``step`` (returning the member steps it made) per wall second."""
    step()
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        n += step()
    return n / (time.perf_counter() - start)


def bench(scenario: str, members: int = 32, seconds: float = 10.0, control_interval: float = 0.1,
          seed: int = 0) -> ClosedLoopBench:
    from vbi_env.envs.crossing import CrossingEnv
    from vbi_env.envs.crossing_vector import CrossingVectorEnv

    rng = np.random.default_rng(seed)
    single = CrossingEnv(scenario, control_interval=control_interval, randomize=True)
    single.reset(seed=seed)

    def single_step():
        _, _, term, trunc, _ = single.step(rng.uniform(-1, 1, single.action_space.shape).astype(np.float32))
        if term or trunc:
            single.reset()
        return 1

    vector = CrossingVectorEnv(scenario, num_envs=members, control_interval=control_interval, randomize=True)
    vector.reset(seed=seed)

    def vector_step():
        vector.step(rng.uniform(-1, 1, vector.action_space.shape).astype(np.float32))
        return members

    s = _rate(single_step, seconds)
    v = _rate(vector_step, seconds)
    return ClosedLoopBench(str(scenario), members, single.control_interval, s, v, v / s)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default=str(pathlib.Path(__file__).resolve().parents[1]
                                             / "scenarios" / "asvej_beam_scania_goldhofer.toml"))
    p.add_argument("--members", type=int, default=32)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--control-interval", type=float, default=0.1)
    a = p.parse_args(argv)
    r = bench(a.scenario, a.members, a.seconds, a.control_interval)
    print(f"single env : {r.single_steps_per_s:8.0f} env steps/s")
    print(f"vector env : {r.vector_steps_per_s:8.0f} member steps/s ({r.members} members, one call per interval)")
    print(f"ratio      : {r.ratio:.1f}x (target >= 8x)")
    print(json.dumps(asdict(r)))
    return r


if __name__ == "__main__":
    main()
