"""Run by tests/test_cuda.py in a child process with NUMBA_ENABLE_CUDASIM=1
(the simulator is chosen when numba.cuda is first imported): the CUDA
backend's kernel launched on the simulator against the CPU kernels, one JSON
line of the largest relative differences per case on stdout."""
import json
import sys
from dataclasses import fields

import numpy as np

from tests.test_cuda import CASES, case_system, run_to_end
from vbi_env.solver.fixed_step import History, Monitor


def rel_diff(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    if same.all():
        return 0.0
    scale = np.maximum(np.abs(a), np.abs(b))
    return float(np.max(np.where(same, 0.0, np.abs(a - b) / np.where(scale > 0, scale, 1.0))))


def env_run(backend: str, steps: int = 40) -> tuple:
    """Observations and rewards of the closed-loop vector env under fixed random actions."""
    from vbi_env.envs.crossing_vector import CrossingVectorEnv

    env = CrossingVectorEnv("asvej_beam_scania", num_envs=3, backend=backend,
                            overrides={"road.approach_length": 3.0, "free_vibration": 0.2})
    rng = np.random.default_rng(7)
    obs, _ = env.reset(seed=3)
    seen, rewards = [obs], []
    for _ in range(steps):
        obs, reward, term, trunc, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
        seen.append(obs)
        rewards.append(reward)
    return np.array(seen), np.array(rewards)


def main(names):
    out = {}
    if "env" in names:
        names = [n for n in names if n != "env"]
        (o_cpu, r_cpu), (o_gpu, r_gpu) = env_run("cpu"), env_run("cuda")
        out["env"] = {"observations": rel_diff(o_cpu, o_gpu), "rewards": rel_diff(r_cpu, r_gpu),
                      "nonzero_rewards": int(np.count_nonzero(r_cpu))}
    for name in names:
        system = case_system(name)
        for record in (False, True):
            cpu, gpu = run_to_end(system, record), run_to_end(system, record, "cuda")
            worst = {"state": rel_diff(cpu[0], gpu[0]), "time": rel_diff(cpu[1], gpu[1]),
                     "steps_left": rel_diff(cpu[2], gpu[2])}
            for f in fields(Monitor):
                if f.name != "last_force" or record:         # the bridge-only tail leaves last_force behind
                    worst[f.name] = rel_diff(getattr(cpu[3], f.name), getattr(gpu[3], f.name))
            if record:
                for f in fields(History):
                    worst["history." + f.name] = rel_diff(getattr(cpu[4], f.name), getattr(gpu[4], f.name))
            out[f"{name}{'/history' if record else ''}"] = worst
    print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1:])
