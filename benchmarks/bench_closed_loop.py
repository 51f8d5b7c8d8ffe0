"""Env steps per second of the native vector Crossing-v0 against the single env,
measured side by side in one process; with ``--overhead``, each env against
the simulation it runs.

Both run the same scenario with random actions (speed commands and entry
delays) and restart finished episodes; each is warmed up first (numba
compilation).  Then ``--rounds`` rounds each time both envs for
``--seconds / --rounds`` of wall time, alternating which goes first: on a
shared machine whose speed drifts by tens of per cent within minutes, a ratio
of two rates taken seconds apart is steadier than one of two long runs taken
one after the other.  The reported rates and ratio are medians over the
rounds; ``ratio_per_round`` shows the spread.  An env step of the vector env
counts ``num_envs`` member steps.

``--overhead`` prices the envs' bookkeeping: each round runs whole episodes
with zero actions (constant speeds, the scenario's entry times: the open-loop
crossing) and the same crossings open loop, alternating which goes first,
each for at least ``--min-sample-seconds`` (whole episodes, repeated):

* the vector env (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``,
  ``--members`` members) against :func:`vbi_env.simulate_batch` of the same
  ``--members`` crossings;
* the single env (``gymnasium.make("vbi_env/Crossing-v0")``) against a lone
  :func:`vbi_env.simulate` (no history).

Both sides integrate the bridge alone once the last axle has left the deck, so
what separates an env from the open-loop run is its own bookkeeping.  On a
virtual machine whose hypervisor lends its CPUs to other guests, a round's
pair of samples can run at half speed for part of its time; each round's
steal share (``/proc/stat``) is reported, with the medians over the quiet
rounds (``*_ratio_quiet``).

Rates are member steps (control intervals) per second; a crossing simulated
open loop counts the intervals of its episode (its solver steps over the
steps per interval).  Usage::

    python benchmarks/bench_closed_loop.py [--scenario S] [--members 32] [--seconds 10] [--rounds 5]
    python benchmarks/bench_closed_loop.py --overhead [--members 32] [--rounds 5] [--min-sample-seconds 0.5] [--json]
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

from vbi_env.bench import QUIET_STEAL_SHARE, cpu_ticks, steal_share  # noqa: E402


@dataclass(frozen=True)
class ClosedLoopBench:
    """Member steps per second of both envs and their ratio."""

    scenario: str
    members: int
    control_interval_s: float
    single_steps_per_s: float       # median over the rounds
    vector_steps_per_s: float       # median over the rounds (member steps)
    ratio: float                    # median of the rounds' ratios
    ratio_per_round: tuple


@dataclass(frozen=True)
class OverheadBench:
    """Member steps per second of each env and of the open-loop simulation it runs."""

    scenario: str
    members: int
    control_interval_s: float
    steps_per_episode: int              # control intervals of one episode
    vector_steps_per_s: float           # medians over the rounds (member steps)
    batch_steps_per_s: float            # simulate_batch of the same crossings
    vector_ratio: float                 # median of the rounds' vector / batch
    vector_ratio_per_round: tuple
    single_steps_per_s: float
    simulate_steps_per_s: float         # lone simulate
    single_ratio: float                 # median of the rounds' single / simulate
    single_ratio_per_round: tuple
    # the share of the CPUs' time the hypervisor gave other guests in each round's pair of
    # samples (vbi_env.bench.steal_share; None off Linux), and the medians over the quiet pairs
    # (at most QUIET_STEAL_SHARE; None if fewer than three were)
    vector_steal_per_round: tuple
    single_steal_per_round: tuple
    vector_ratio_quiet: float | None
    single_ratio_quiet: float | None


def _episode_rate(run, min_seconds: float = 0.0) -> float:
    """Member steps per wall second of ``run()`` (returning the member steps it
    made), repeated until ``min_seconds`` have passed: a lone crossing takes a
    tenth of a second, about a scheduler time slice of the other processes on
    a shared machine, so a single one is a noisy sample."""
    start = time.perf_counter()
    n = 0
    while True:
        n += run()
        elapsed = time.perf_counter() - start
        if elapsed >= min_seconds:
            return n / elapsed


def overhead(scenario: str, members: int = 32, control_interval: float = 0.1, rounds: int = 5,
             min_sample_s: float = 0.5) -> OverheadBench:
    """Zero-action episodes of both envs against the same crossings simulated
    open loop, in ``rounds`` alternating rounds; each rate of a round repeats
    whole episodes (crossings) for at least ``min_sample_s``."""
    import gymnasium as gym

    import vbi_env

    sc = vbi_env.load_scenario(scenario)
    vector = gym.make_vec("vbi_env/Crossing-v0", num_envs=members, vectorization_mode="vector_entry_point",
                          scenario=sc, control_interval=control_interval)
    single = gym.make("vbi_env/Crossing-v0", scenario=sc, control_interval=control_interval)
    zeros_v = np.zeros(vector.action_space.shape, np.float32)
    zeros_s = np.zeros(single.action_space.shape, np.float32)
    per_interval = single.unwrapped.episodes.steps_per_action

    def vector_episode():
        vector.reset(seed=0)
        n = 0
        while True:
            _, _, term, trunc, _ = vector.step(zeros_v)
            n += members
            if (term | trunc).all():
                return n

    def single_episode():
        single.reset(seed=0)
        n = 0
        while True:
            _, _, term, trunc, _ = single.step(zeros_s)
            n += 1
            if term or trunc:
                return n

    def batch():
        return sum(r.n_steps for r in vbi_env.simulate_batch([sc] * members)) / per_interval

    def lone():
        return vbi_env.simulate(sc, record_history=False).n_steps / per_interval

    steps = single_episode()                          # compiled before the clock starts
    vector_episode(), batch(), lone()
    runs = {"vector": vector_episode, "batch": batch, "single": single_episode, "lone": lone}
    rates = {name: np.empty(rounds) for name in runs}
    groups = (("vector", "batch"), ("single", "lone"))
    steal = {group[0]: [None] * rounds for group in groups}
    for r in range(rounds):                           # alternate which goes first
        for group in groups:
            before = cpu_ticks()
            for name in (group if r % 2 == 0 else group[::-1]):
                rates[name][r] = _episode_rate(runs[name], min_sample_s)
            steal[group[0]][r] = steal_share(before, cpu_ticks())
    vr, sr = rates["vector"] / rates["batch"], rates["single"] / rates["lone"]
    med = {k: float(np.median(v)) for k, v in rates.items()}
    return OverheadBench(str(scenario), members, single.unwrapped.control_interval, steps, med["vector"], med["batch"],
                         float(np.median(vr)), tuple(round(float(x), 3) for x in vr), med["single"], med["lone"],
                         float(np.median(sr)), tuple(round(float(x), 3) for x in sr),
                         _rounded(steal["vector"]), _rounded(steal["single"]),
                         _quiet_median(vr, steal["vector"]), _quiet_median(sr, steal["single"]))


def _rounded(values) -> tuple:
    return tuple(None if x is None else round(float(x), 3) for x in values)


def _quiet_median(ratios, steal, least: int = 3) -> float | None:
    """Median of the ``ratios`` of the rounds whose ``steal`` share was at most
    :data:`~vbi_env.bench.QUIET_STEAL_SHARE`; None if fewer than ``least`` were."""
    quiet = [x for x, s in zip(ratios, steal) if s is not None and s <= QUIET_STEAL_SHARE]
    return float(np.median(quiet)) if len(quiet) >= least else None


def _rate(step, seconds: float) -> float:
    """Member steps per wall second: ``step`` (returning the member steps it
    made) called for ``seconds``."""
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        n += step()
    return n / (time.perf_counter() - start)


def bench(scenario: str, members: int = 32, seconds: float = 10.0, control_interval: float = 0.1,
          seed: int = 0, rounds: int = 5) -> ClosedLoopBench:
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

    single_step(), vector_step()                      # compiled before the clock starts
    chunk = seconds / rounds
    s, v = np.empty(rounds), np.empty(rounds)
    for r in range(rounds):                           # alternate which env goes first
        if r % 2 == 0:
            s[r], v[r] = _rate(single_step, chunk), _rate(vector_step, chunk)
        else:
            v[r], s[r] = _rate(vector_step, chunk), _rate(single_step, chunk)
    ratios = v / s
    return ClosedLoopBench(str(scenario), members, single.control_interval, float(np.median(s)), float(np.median(v)),
                           float(np.median(ratios)), tuple(round(float(x), 3) for x in ratios))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="asvej_beam_scania_goldhofer", help="a file or a packaged name")
    p.add_argument("--members", type=int, default=32)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--control-interval", type=float, default=0.1)
    p.add_argument("--rounds", type=int, default=5, help="alternating rounds the --seconds are split into")
    p.add_argument("--min-sample-seconds", type=float, default=0.5,
                   help="with --overhead: each rate repeats whole episodes for at least this long (default 0.5)")
    p.add_argument("--overhead", action="store_true",
                   help="each env against the open-loop simulation it runs (one episode per round)")
    p.add_argument("--json", action="store_true", help="print only the JSON result")
    a = p.parse_args(argv)
    if a.rounds < 1 or a.seconds <= 0 or a.members < 1:
        p.error("--rounds and --members must be >= 1, --seconds > 0")
    if a.overhead:
        o = overhead(a.scenario, a.members, a.control_interval, a.rounds, a.min_sample_seconds)
        if not a.json:
            print(f"vector env   : {o.vector_steps_per_s:8.0f} member steps/s, simulate_batch {o.batch_steps_per_s:8.0f}"
                  f" ({o.members} members): {o.vector_ratio:.3f}x median, per round "
                  f"{', '.join(f'{x:.3f}' for x in o.vector_ratio_per_round)} (target >= 0.9x)")
            print(f"single env   : {o.single_steps_per_s:8.0f} steps/s, lone simulate {o.simulate_steps_per_s:8.0f}: "
                  f"{o.single_ratio:.3f}x median, per round {', '.join(f'{x:.3f}' for x in o.single_ratio_per_round)}"
                  " (target >= 0.85x)")
            quiet = lambda x: "fewer than 3 quiet rounds" if x is None else f"{x:.3f}x"  # noqa: E731
            print(f"quiet rounds : vector env {quiet(o.vector_ratio_quiet)}, single env {quiet(o.single_ratio_quiet)} "
                  f"(rounds in which the hypervisor took <= {QUIET_STEAL_SHARE:.0%} of the CPUs' time; per round "
                  f"{', '.join('-' if x is None else f'{x:.0%}' for x in o.vector_steal_per_round)} and "
                  f"{', '.join('-' if x is None else f'{x:.0%}' for x in o.single_steal_per_round)})")
        print(json.dumps(asdict(o)))
        return o
    r = bench(a.scenario, a.members, a.seconds, a.control_interval, rounds=a.rounds)
    if a.json:
        print(json.dumps(asdict(r)))
        return r
    print(f"single env : {r.single_steps_per_s:8.0f} env steps/s (median of {a.rounds} rounds)")
    print(f"vector env : {r.vector_steps_per_s:8.0f} member steps/s ({r.members} members, one call per interval)")
    print(f"ratio      : {r.ratio:.1f}x median, per round {', '.join(f'{x:.1f}' for x in r.ratio_per_round)} "
          "(target >= 8x)")
    print(json.dumps(asdict(r)))
    return r


if __name__ == "__main__":
    main()
