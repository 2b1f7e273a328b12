"""Compile the fast solver's kernels, or load them from numba's on-disk cache.

numba compiles :mod:`granflow_cli.bvp.kernels` on first use and caches the machine code
beside the source (``__pycache__``): once after an install (``make setup`` does it),
then well under a second for every later process.  :func:`compile_kernels` runs one
small phi solve and one velocity solve, so that every kernel and every type signature a
sweep uses is compiled (or loaded) before the first task.

An empty cache is filled by two processes side by side (:data:`HALVES`, two fresh
interpreters): the phi solve's kernels in one, the full velocity's in the other, on
a solve_bvp phi, which needs none of the phi solve's own kernels.  numba compiles one
function at a time in a process, so this is the one way to use both cores: 14-16 s
instead of 23-24 s (docs/bvp.md section 10).  Kernels both halves reach are compiled
in both, for one signature each: every kernel has a single signature (a test checks
it), so two processes writing a kernel's cache entry write the same entry.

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

#: What each process of a side-by-side compile solves (:func:`compile_half`).
HALVES = ("phi", "velocity")

#: The sample problem: theta = 25 deg with the fits (8) (phi_max 0.6029, phi_bar
#: 0.5872), l* = 0.01, on 5 points of y.
_SAMPLE = dict(phi_max=0.6029, phi_bar=0.5872, l_star=0.01, theta=25.0, mu_s=0.38)


def cached():
    """Whether numba's cache holds every entry point for the current source.

    Reads numba's cache index (its stamp is the source file's mtime and size); where that
    private interface is not there, answers True, so that no notice is printed in vain.
    """
    try:
        return all(bool(k._cache._cache_file._load_index()) for k in ENTRY_POINTS)
    except Exception:  # a numba without this layout: compile silently
        return True


def _solve_sample(solver, velocity):
    """Solve the sample problem's phi with ``solver``, and with ``velocity`` its full
    velocity by collocation."""
    from .api import solve_phi
    from .velocity import solve_full_velocity

    y = np.linspace(0.0, 1.0, 5)
    s = _SAMPLE
    solution = solve_phi(s["phi_max"], s["phi_bar"], s["l_star"], y=y, solver=solver)
    if velocity:
        solve_full_velocity(solution, s["theta"], s["mu_s"], y=y, method="collocation")


def compile_half(half):
    """Compile (or load) one of :data:`HALVES`: ``"phi"``, the fast phi solve and its
    validation; ``"velocity"``, the full velocity by collocation on a phi from solve_bvp
    (the velocity's kernels take the same arrays from either solver)."""
    if half not in HALVES:
        raise ValueError(f"no half {half!r}: one of {HALVES}")
    _solve_sample("fast" if half == "phi" else "scipy", velocity=half == "velocity")


def compile_side_by_side():
    """Fill numba's cache with :data:`HALVES` in two fresh interpreters at once
    (``python -m granflow_cli.bvp.warm --half NAME``), and wait for both.

    Fresh interpreters, not a process pool: a pool's spawned child imports the caller's
    ``__main__`` again, and a user's script without a ``__main__`` guard would run its
    sweep a second time there.  A half that cannot start or fails costs nothing:
    :func:`compile_kernels` then compiles what is missing in this process."""
    import os
    import site
    import subprocess
    import sys
    from pathlib import Path

    # the children import this granflow_cli, wherever this process found it (a site
    # folder they search anyway is not put before the standard library)
    root = str(Path(__file__).resolve().parents[2])
    env = dict(os.environ)
    sites = {str(Path(p).resolve())
             for p in site.getsitepackages() + [site.getusersitepackages()]}
    if root not in sites:
        env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
    try:
        children = [subprocess.Popen([sys.executable, "-m", "granflow_cli.bvp.warm",
                                      "--half", half], env=env, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL) for half in HALVES]
    except OSError:  # no child processes here (a sandbox)
        return
    for child in children:
        child.wait()


def compile_kernels(side_by_side=False):
    """Compile (or load) every kernel by one small solve of each kind; seconds taken.

    ``side_by_side``: where the cache lacks an entry point, fill it first by
    :func:`compile_side_by_side` (for the main process of a sweep and for ``make setup``;
    a sweep's workers only load what the main process compiled)."""
    started = time.perf_counter()
    if side_by_side and not cached():
        compile_side_by_side()
    _solve_sample("fast", velocity=True)
    return time.perf_counter() - started


def main(argv=None):
    """``python -m granflow_cli.bvp.warm``: compile (or load) every kernel and say how long
    it took; ``--half NAME``: one of :data:`HALVES` only, silently (a child of
    :func:`compile_side_by_side`)."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m granflow_cli.bvp.warm")
    parser.add_argument("--half", choices=HALVES)
    args = parser.parse_args(argv)
    if args.half:
        compile_half(args.half)
        return
    was_cached = cached()
    seconds = compile_kernels(side_by_side=True)
    print(f"granflow kernels {'loaded from the cache' if was_cached else 'compiled'} "
          f"in {seconds:.1f} s")


if __name__ == "__main__":
    main()
