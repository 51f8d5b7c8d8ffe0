"""The CUDA kernel of the GPU backend (:mod:`vbi_env.solver.cuda`).

Imported only once the backend has found numba-cuda and a device (or the
simulator), as defining the kernel imports ``numba.cuda``."""
from numba import config, cuda

from .cuda import crossing_thread


@cuda.jit(cache=not config.ENABLE_CUDASIM)
def crossing_kernel(n_threads, n_steps, dt, observe_end, tail_bridge_only, record, S, K, run, wk, mon, hist):
    """Thread ``i`` integrates one member: :func:`~vbi_env.solver.cuda.crossing_thread`."""
    i = cuda.grid(1)
    if i < n_threads:
        crossing_thread(i, n_steps, dt, observe_end, tail_bridge_only, record, S, K, run, wk, mon, hist)
