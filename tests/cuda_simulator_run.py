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


def main(names):
    out = {}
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
