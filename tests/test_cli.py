"""The `vbi` command line: --json contract and exit status 2 on bad input."""
import json
import subprocess
import sys

from .conftest import SCENARIOS

RUN_KEYS = {"effects", "daf_max", "objective", "wheel_force_max_N", "wheel_force_min_N", "lift_off", "n_steps",
            "sim_time_s", "wall_time_s"}
EFFECT_KEYS = {"name", "kind", "x", "y", "static_extreme", "dynamic_extreme", "daf"}


def vbi(*args):
    return subprocess.run([sys.executable, "-m", "vbi_env.cli", *args], capture_output=True, text=True, timeout=600)


def test_run_json_keys():
    p = vbi("run", str(SCENARIOS / "asvej_beam_scania.toml"), "--json", "--set", "vehicles.0.speed_kmh=80")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert RUN_KEYS <= set(out)
    assert all(EFFECT_KEYS <= set(e) for e in out["effects"])
    assert 1.0 < out["daf_max"] < 1.5
    assert out["n_steps"] > 0 and out["wheel_force_max_N"] > out["wheel_force_min_N"] > 0


def test_bad_input_exit_2_one_line():
    p = vbi("run", str(SCENARIOS / "asvej_beam_scania.toml"), "--set", "vehicles.0.speed_kmh=-3", "--json")
    assert p.returncode == 2
    assert "Traceback" not in p.stderr and "speed_kmh = -3" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
    p = vbi("run", "does/not/exist.toml")
    assert p.returncode == 2 and "Traceback" not in p.stderr


def test_vehicle_json():
    p = vbi("vehicle", "scania-48t", "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["n_dof"] == 17
    assert {"total_mass_kg", "axle_loads_kg", "hinge_loads_kg", "frequencies_hz"} <= set(out)


def test_numpy_f2py_is_loaded_only_when_used():
    """`vbi` defers numpy.f2py, which scipy.linalg's import (made by numba) would load: it stays
    unexecuted through that import and loads in full on first use."""
    code = (
        "import sys\n"
        "from vbi_env.cli import defer_numpy_f2py\n"
        "defer_numpy_f2py()\n"
        "import scipy.linalg\n"
        "assert type(sys.modules['numpy.f2py']).__name__ == '_LazyModule'\n"
        "assert 'numpy.f2py.crackfortran' not in sys.modules\n"
        "import numpy.f2py\n"
        "assert callable(numpy.f2py.run_main)\n"
        "from numpy.f2py import crackfortran\n"
        "assert type(sys.modules['numpy.f2py']).__name__ == 'module'\n"
        "defer_numpy_f2py()\n"
        "assert type(sys.modules['numpy.f2py']).__name__ == 'module'\n"
        "print('ok')\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.strip() == "ok", p.stderr
