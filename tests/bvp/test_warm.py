"""Compiling the kernels into an empty numba cache (granflow_cli.bvp.warm).

Each test runs a fresh Python with its own empty ``NUMBA_CACHE_DIR``, so it compiles
for real (15-25 s each); the suite's own process uses the cache beside the source.
"""

import json
import os
import subprocess
import sys

import numpy as np

from granflow_cli.bvp import warm

#: Prints the sample solve's numbers as JSON: alpha* and phi of the fast solve, u and
#: the ratio of its full velocity (bits survive JSON: floats print as their repr).
SAMPLE = """
import numpy as np
from granflow_cli.bvp import solve_phi
from granflow_cli.bvp.velocity import solve_full_velocity
s = solve_phi(0.6029, 0.5872, 0.03, y=np.linspace(0.0, 1.0, 7))
f = solve_full_velocity(s, 25.0, 0.38, y=np.linspace(0.0, 1.0, 7), method="collocation")
sample = [s.alpha_star] + list(s.phi) + list(f.u) + [f.ratio]
"""


def _python(code, cache_dir):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def _sample_here():
    namespace = {}
    exec(SAMPLE, namespace)
    return [float(v) for v in namespace["sample"]]


def test_every_kernel_is_compiled_for_one_signature(tmp_path):
    """One signature a kernel: what makes the side-by-side compile safe (two processes
    that write a kernel's cache entry write the same one), and what keeps compiling
    short (numba compiles a function again for every literal argument)."""
    out = _python("""
import json
from numba.core.registry import CPUDispatcher
from granflow_cli.bvp import kernels, warm
warm.compile_kernels()
print(json.dumps({name: len(f.signatures) for name, f in vars(kernels).items()
                  if isinstance(f, CPUDispatcher) and f.signatures}))
""", tmp_path)
    assert set(out) >= {k.py_func.__name__ for k in warm.ENTRY_POINTS}
    assert {name: n for name, n in out.items() if n > 1} == {}


def test_the_side_by_side_compile_fills_the_cache_for_the_sweeps_path(tmp_path):
    """After :func:`warm.compile_side_by_side` in an empty cache, a new process finds
    every entry point there for every signature the sweep's path calls (no cache miss),
    and its solve gives the bits of this process's.  It is called from a script without
    a ``__main__`` guard, as users write them: the script runs once (a spawned pool's
    child would import it again, and run it a second time)."""
    runs = tmp_path / "runs.txt"
    script = tmp_path / "unguarded.py"
    script.write_text(f"""
from granflow_cli.bvp import warm
with open({str(runs)!r}, "a") as f:
    f.write("ran\\n")
warm.compile_side_by_side()
print(warm.cached())
""")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    done = subprocess.run([sys.executable, str(script)], env=env, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert runs.read_text().splitlines() == ["ran"]
    assert done.stdout.split() == ["True"]
    out = _python("""
import json
from granflow_cli.bvp import warm
assert warm.cached()
warm.compile_kernels()
""" + SAMPLE + """
misses = {k.py_func.__name__: len(k.stats.cache_misses) for k in warm.ENTRY_POINTS
          if k.stats.cache_misses}
print(json.dumps({"misses": misses, "sample": [float(v) for v in sample]}))
""", tmp_path / "cache")
    assert out["misses"] == {}
    np.testing.assert_array_equal(out["sample"], _sample_here())
