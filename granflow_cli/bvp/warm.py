"""Compile the fast solver's kernels, or load them from numba's on-disk cache.

numba compiles :mod:`granflow_cli.bvp.kernels` on first use and caches the machine code
beside the source (``__pycache__``): about 25 s once after an install (``make setup``
does it), then well under a second for every later process.  :func:`compile_kernels`
runs one small phi solve and one velocity solve, so that every kernel and every type
signature a sweep uses is compiled (or loaded) before the first task.

``python -m granflow_cli.bvp.warm`` compiles them and prints how long it took.
"""

import time

import numpy as np

from . import kernels

#: The kernels a sweep calls from Python (the others are compiled into these).
ENTRY_POINTS = (kernels.phi_newton, kernels.phi_slopes, kernels.phi_residuals,
                kernels.equidistributed_mesh, kernels.blended_guess, kernels.hermite_states,
                kernels.hermite_coefficients, kernels.coarse_fine_phi_difference,
                kernels.phi_quadrature, kernels.half_value_t, kernels.dense_phi_states,
                kernels.dense_phi_states_t, kernels.velocity_collocation,
                kernels.march_states_y)


def cached():
    """Whether numba's cache holds every entry point for the current source.

    Reads numba's cache index (its stamp is the source file's mtime and size); where that
    private interface is not there, answers True, so that no notice is printed in vain.
    """
    try:
        return all(bool(k._cache._cache_file._load_index()) for k in ENTRY_POINTS)
    except Exception:  # a numba without this layout: compile silently
        return True


def compile_kernels():
    """Compile (or load) every kernel by one small solve of each kind; seconds taken."""
    from .api import solve_phi
    from .velocity import solve_full_velocity

    started = time.perf_counter()
    y = np.linspace(0.0, 1.0, 5)
    # theta = 25 deg with the fits (8): phi_max 0.6029, phi_bar 0.5872
    solution = solve_phi(0.6029, 0.5872, 0.01, y=y)
    solve_full_velocity(solution, 25.0, 0.38, y=y, method="collocation")
    return time.perf_counter() - started


if __name__ == "__main__":
    was_cached = cached()
    seconds = compile_kernels()
    print(f"granflow kernels {'loaded from the cache' if was_cached else 'compiled'} "
          f"in {seconds:.1f} s")
