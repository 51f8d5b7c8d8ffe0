"""The GPU backend (vbi_env.solver.cuda) against the CPU kernels, without a GPU.

* The per-thread loop (:func:`crossing_thread`) run on the host, thread by
  thread, against the CPU's block kernels: every output to the last bit.
* The kernel launched on numba-cuda's simulator (a child process with
  ``NUMBA_ENABLE_CUDASIM=1``): the same comparison through the launch, the
  transfers and the thread order; and ``vbi bench --backend cuda --quick``.
* The kernel compiled to PTX for an H100 (compute capability 9.0), no
  device needed: the physics functions type and lower for CUDA, and
  multiply-adds stay unfused.
* The errors: an unknown backend, numba-cuda missing, no device.
"""
import json
import os
import subprocess
import sys
from dataclasses import fields

import numpy as np
import pytest

from tests.conftest import ROOT
from vbi_env import load_scenario, simulate_batch, with_overrides
from vbi_env.errors import ScenarioError
from vbi_env.simulation import assemble, shared_bridge
from vbi_env.solver import cuda as vc
from vbi_env.solver.fixed_step import History, Monitor, advance

SHORT = {"road.approach_length": 5.0, "free_vibration": 0.3}
#: name: (packaged scenario, overrides per member).  Plate and beam, both
#: friction laws, rough roads (a road row per member), a speed profile, two
#: vehicles in opposite directions (both signs of the effects).
CASES = {
    "plate_rough_coulomb": ("asvej_bench", [
        {**SHORT, "solver.friction": "coulomb", "vehicles.0.speed_kmh": 55.0, "road.seed": 3},
        {**SHORT, "solver.friction": "coulomb", "vehicles.0.speed_kmh": 72.0, "road.seed": 4},
        {**SHORT, "solver.friction": "coulomb", "vehicles.1.entry_time": 0.4}]),
    "beam_rough_smooth_law": ("asvej_beam_rough", [
        {**SHORT, "vehicles.0.speed_kmh": 48.0}, {**SHORT, "vehicles.1.speed_kmh": 58.0, "road.seed": 9}]),
    "beam_braking_profile": ("asvej_beam_scania_braking", [
        {**SHORT, "solver.friction": "coulomb"}, {**SHORT, "solver.friction": "smooth"}]),
}


def case_system(name):
    base, overrides = CASES[name]
    sc = load_scenario(base)
    members = [with_overrides(sc, ov) for ov in overrides]
    return assemble(members, bridge=shared_bridge(members[0]))


def run_to_end(system, record, backend="cpu"):
    """``(y, t, steps_left, Monitor, History | None)`` of the whole batch on ``backend``."""
    B = system.batch_size
    y, t, left = system.initial_state(), system.t0_s.copy(), system.n_steps.copy()
    mon = Monitor.empty(B, len(system.effects), system.n_wheels)
    hist = History.empty(B, int(left.max()) + 1, system.n_state, system.n_wheels, len(system.effects)) if record else None
    advance(system, y, t, int(left.max()), left, mon, hist, observe_end=True, tail_bridge_only=not record,
            backend=backend)
    return y, t, left, mon, hist


def _run_threads_on_host(system, record):
    """What the kernel does, thread by thread on the host (members longest first)."""
    B = system.batch_size
    y, t, left = system.initial_state(), system.t0_s.copy(), system.n_steps.copy()
    mon = Monitor.empty(B, len(system.effects), system.n_wheels)
    hist = History.empty(B, int(left.max()) + 1 if record else 0, system.n_state, system.n_wheels,
                         len(system.effects))
    run = vc.Run(y, t, left, np.argsort(-left, kind="stable").astype(np.int64))
    work = vc.thread_work(system.tables, system.n_state, len(system.effects), B)
    for i in range(B):
        vc.crossing_thread(i, int(left.max()), float(system.dt_s), True, not record, record, system.tables,
                           system.kin, run, work, mon.arrays(), hist.arrays())
    return y, t, left, mon, hist if record else None


@pytest.mark.parametrize("record", [False, True], ids=["extremes", "history"])
@pytest.mark.parametrize("name", list(CASES))
def test_thread_loop_equals_the_cpu_kernels(name, record):
    system = case_system(name)
    cpu, gpu = run_to_end(system, record), _run_threads_on_host(system, record)
    assert system.batch_size >= 2
    np.testing.assert_array_equal(cpu[0], gpu[0])
    np.testing.assert_array_equal(cpu[1], gpu[1])
    np.testing.assert_array_equal(cpu[2], gpu[2])
    assert (cpu[2] == 0).all()
    for f in fields(Monitor):
        if f.name == "last_force" and not record:
            continue
        np.testing.assert_array_equal(getattr(cpu[3], f.name), getattr(gpu[3], f.name), err_msg=f.name)
    assert np.isfinite(cpu[3].dyn_max).all() and (cpu[3].dyn_max > cpu[3].dyn_min).all()
    if record:
        for f in fields(History):
            np.testing.assert_array_equal(getattr(cpu[4], f.name), getattr(gpu[4], f.name), err_msg=f.name)


def _simulator_env():
    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="1", PYTHONPATH=os.pathsep.join(
        [str(ROOT), os.environ.get("PYTHONPATH", "")]))
    return env


def test_simulator_launch_equals_the_cpu_kernels():
    pytest.importorskip("numba_cuda")
    proc = subprocess.run([sys.executable, "-m", "tests.cuda_simulator_run", *CASES], cwd=ROOT,
                          env=_simulator_env(), capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, proc.stderr[-3000:]
    worst = json.loads(proc.stdout.strip().splitlines()[-1])
    assert set(worst) == {f"{n}{s}" for n in CASES for s in ("", "/history")}
    for case, diffs in worst.items():
        assert len(diffs) > 10
        assert max(diffs.values()) <= 1e-12, (case, {k: v for k, v in diffs.items() if v > 1e-12})


def test_closed_loop_vector_env_on_the_simulator_equals_the_cpu():
    pytest.importorskip("numba_cuda")
    pytest.importorskip("gymnasium")
    proc = subprocess.run([sys.executable, "-m", "tests.cuda_simulator_run", "env"], cwd=ROOT,
                          env=_simulator_env(), capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, proc.stderr[-3000:]
    got = json.loads(proc.stdout.strip().splitlines()[-1])["env"]
    assert got["nonzero_rewards"] > 0
    assert got["observations"] == 0.0 and got["rewards"] == 0.0


def test_bench_backend_cuda_on_the_simulator():
    pytest.importorskip("numba_cuda")
    proc = subprocess.run([sys.executable, "-m", "vbi_env.cli", "bench", "--backend", "cuda", "--quick",
                           "--batch-sizes", "3", "--set", "free_vibration=0.1", "--json"], cwd=ROOT,
                          env=_simulator_env(), capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout)
    assert out["backend"] == "cuda" and out["device"] == "numba-cuda simulator" and out["float"] == "float64"
    assert out["max_rel_diff_vs_cpu"] <= 1e-12
    assert [r["batch_size"] for r in out["batch"]] == [3]
    assert out["cpu"]["batch_size"] == 3 and out["crossings_per_s"] > 0


def test_kernel_compiles_to_ptx_without_fused_multiply_adds():
    """The real CUDA compiler (NVVM), no device: the kernel with the
    plate's tables lowers to PTX for sm_90, and its multiplies are
    separate (``mul.rn.f64``) as on the CPU; the few FMAs left are inside
    libdevice's ``expm1``."""
    pytest.importorskip("numba_cuda")
    from types import SimpleNamespace
    from unittest import mock

    import numba
    import numba.cuda.dispatcher as dispatcher
    from numba import cuda

    try:
        from numba.cuda.cudadrv import nvvm

        nvvm.NVVM()
    except Exception as exc:          # noqa: BLE001 - the toolkit libraries are an install matter
        pytest.skip(f"NVVM not installed ({type(exc).__name__})")
    from vbi_env.solver.cuda_kernel import crossing_kernel

    system = case_system("plate_rough_coulomb")
    B = system.batch_size
    y, t, left = system.initial_state(), system.t0_s.copy(), system.n_steps.copy()
    mon = Monitor.empty(B, len(system.effects), system.n_wheels)
    hist = History.empty(B, 0, system.n_state, system.n_wheels, len(system.effects))
    args = (B, 10, 0.001, True, True, False, system.tables, system.kin, vc.Run(y, t, left, np.arange(B)),
            vc.thread_work(system.tables, system.n_state, len(system.effects), B), mon.arrays(), hist.arrays())
    signature = tuple(numba.typeof(a) for a in args)
    h100 = SimpleNamespace(compute_capability=(9, 0))
    # device functions take the current device's compute capability; there is none here
    with mock.patch.object(dispatcher, "get_current_device", lambda: h100), vc.exact_multiply_add():
        ptx, _ = cuda.compile_ptx(crossing_kernel.py_func, signature, cc=(9, 0))
    assert ".target sm_90" in ptx
    assert ptx.count("mul.rn.f64") > 500
    assert ptx.count("fma.rn.f64") < ptx.count("mul.rn.f64") / 10


def test_unknown_backend_is_one_line():
    sc = load_scenario("asvej_beam_scania")
    with pytest.raises(ScenarioError, match=r"^backend = 'gpu': expected one of 'cpu', 'cuda'$"):
        simulate_batch([sc], backend="gpu")


def test_missing_extra_names_it(monkeypatch):
    import importlib

    real = importlib.import_module

    def no_numba_cuda(name, *a, **k):
        if name == "numba_cuda":
            raise ImportError("No module named 'numba_cuda'")
        return real(name, *a, **k)

    monkeypatch.setattr("vbi_env.extras.importlib.import_module", no_numba_cuda)
    from vbi_env.extras import MissingExtraError

    with pytest.raises(MissingExtraError, match=r"backend=\"cuda\" needs the optional extra 'cuda'"):
        simulate_batch([load_scenario("asvej_beam_scania")], backend="cuda")


def _device_visible() -> bool:
    try:
        from numba import cuda

        return bool(cuda.is_available())
    except Exception:                 # noqa: BLE001
        return False


@pytest.mark.skipif(_device_visible(), reason="a CUDA device is visible here")
def test_no_device_is_one_line_and_exit_2():
    pytest.importorskip("numba_cuda")
    with pytest.raises(vc.CudaUnavailableError, match="no CUDA device is visible"):
        simulate_batch([load_scenario("asvej_beam_scania")], backend="cuda")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_ENABLE_CUDASIM"}
    for cmd in (["bench", "--backend", "cuda", "--quick"],
                ["stats", "asvej_beam_scania", "--runs", "2", "--backend", "cuda", "--no-progress"]):
        proc = subprocess.run([sys.executable, "-m", "vbi_env.cli", *cmd], cwd=ROOT, env=env, capture_output=True,
                              text=True, timeout=300)
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and "no CUDA device is visible" in lines[0], proc.stderr


def test_backend_cuda_refuses_worker_processes():
    from vbi_env.executors import make_executor

    for kind, workers in (("process", 2), ("ray", None), (None, 2)):
        with pytest.raises(ScenarioError, match="runs its batches in this process"):
            make_executor(kind, workers, backend="cuda")
    if not _device_visible():          # an in-process kind by any of its names gets as far as the device check
        for kind in (None, "inprocess", "in-process", "local"):
            with pytest.raises(vc.CudaUnavailableError):
                make_executor(kind, backend="cuda")


def test_a_batch_larger_than_the_device_memory_is_refused():
    from types import SimpleNamespace

    info = SimpleNamespace(free=2**30, total=2**31)
    fake_cuda = SimpleNamespace(current_context=lambda: SimpleNamespace(get_memory_info=lambda: info))
    vc._check_device_memory(fake_cuda, 2**29, 100)
    with pytest.raises(ScenarioError, match=r"a batch of 100 crossings needs 1\.5 GiB of device memory, 1\.0 GiB are "
                                            r"free; simulate it in smaller batches"):
        vc._check_device_memory(fake_cuda, 3 * 2**29, 100)


def test_work_arrays_give_every_thread_its_own_column():
    """Each field of the per-thread views is a distinct, non-overlapping slice."""
    system = case_system("beam_rough_smooth_law")
    work = vc.thread_work(system.tables, system.n_state, len(system.effects), 5)
    for make, full in ((vc._time_part_column, work.tp0), (vc._stage_work_column, work.sw)):
        a, b = make(full, 1), make(full, 2)
        assert a._fields == full._fields
        for name in full._fields:
            va, vb = getattr(a, name), getattr(b, name)
            assert va.size * 5 == getattr(full, name).size, name
            assert not np.shares_memory(va, vb), name
