"""A worker imports what its tasks need before the first one (``executors.WARM_MODULES``):
a first task that still imports granflow's solvers pays 30-50 ms of its worker's phase."""

import subprocess
import sys

SCRIPT = r"""
import importlib, sys
from granflow_cli.sweep.executors import WARM_MODULES
from granflow_cli.sweep.config import parse_config
from granflow_cli.sweep.plan import make_plan
from granflow_cli.sweep import execute, tasks

plans = []
for extra in ("", "mode = \"fixed_alpha\"\nalpha = 5e-4\n",
              "mode = \"fixed_alpha\"\nalpha = 5e-4\nmethod = \"paper\"\n"):
    text = ("[sweep]\ntheta = [24.0]\neta = [3.0]\nratio = [-1.0]\n[grid]\nn_y = 21\n"
            "[material]\nmu_s = 0.38\n[velocity]\nmodel = \"full\"\n[phi_bvp]\n" + extra)
    plans.append(make_plan(parse_config(text)))
works = []
for plan in plans:
    for host in plan.task_kinds():
        for index in plan.own[host.key]:
            members = execute._unit(plan, host, index, {"eta_bvp": [3.0]}, {})
            works.append({"members": [(k.key, getattr(tasks, k.solve), i)
                                      for k, i, _, _, _ in members], "host": None})
for module in WARM_MODULES:
    importlib.import_module(module)
before = set(sys.modules)
for work in works:
    tasks.run_chain(work)
print(sorted(m for m in set(sys.modules) - before if m.startswith("granflow_cli")))
"""


def test_the_warm_up_imports_every_solver_a_first_task_needs():
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True,
                         check=True).stdout.strip().splitlines()[-1]
    assert out == "[]", f"a first task imported {out}: add them to WARM_MODULES"
