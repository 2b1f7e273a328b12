"""Provenance: what code computed a result, and the attributes that say so in the file.

Cache keys hash the source of the modules a solve kind's numbers depend on
(:func:`source_hash`), so a changed solver recomputes exactly the work it changes and a
resume never mixes results of two versions of the code, whatever the version number
says.
"""

import functools
import hashlib
import importlib.metadata
import importlib.util
import os
from datetime import datetime, timezone
from pathlib import Path

from granflow_cli.version import __version__

from .config import recorded_text

#: The global ``references`` attribute: the paper, and granflow's own documents of what
#: it computes (in the granflow repository).
REFERENCES = ("Revisiting dense granular flow dynamics: Compressibility and nonlocality on "
              "inclined surfaces (the paper; equation numbers are its own). granflow's account "
              "of the model, with its corrections to the paper: docs/model.md; the numerical "
              "volume fraction phi_bvp: docs/bvp.md (both in the granflow repository).")


def _source_files(module):
    spec = importlib.util.find_spec(module)
    if spec is None:
        raise ModuleNotFoundError(module)
    if spec.submodule_search_locations:  # a package: every .py below it
        files = []
        for folder in spec.submodule_search_locations:
            files.extend(sorted(Path(folder).rglob("*.py")))
        return files
    return [Path(spec.origin)]


#: The package whose kernels numba compiles, and the compiler's packages, which the cache
#: key of its results includes.
COMPILED_PACKAGE = "granflow_cli.bvp"
COMPILERS = ("numba", "llvmlite")


@functools.lru_cache(maxsize=None)
def source_hash(modules):
    """Hex digest of the source of ``modules`` (a tuple of dotted names; packages whole)."""
    digest = hashlib.sha256()
    for module in sorted(set(modules)):
        for path in _source_files(module):
            digest.update(f"|{path.name}|".encode())
            digest.update(path.read_bytes())
    if any(m.startswith(COMPILED_PACKAGE) for m in modules):
        # the machine code of the compiled kernels depends on the compiler too
        for package in COMPILERS:
            digest.update(f"|{package} {importlib.metadata.version(package)}|".encode())
    return digest.hexdigest()[:16]


def global_attrs(config, plan, command_line):
    """Attributes known at the start: CF conventions, provenance, the config text."""
    stamp = datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    attrs = {
        "Conventions": "CF-1.10",
        "title": config.title or f"granflow sweep {os.path.basename(config.source)}",
        "history": f"{stamp}: {command_line or 'granflow sweep ' + config.source}",
        "source": f"granflow {__version__}",
        "references": REFERENCES,
        "config": recorded_text(config),
        "sweep_hash": plan.sweep_hash,
    }
    attrs.update(plan.schema.attrs)
    if plan.shard is not None:
        attrs["shard"] = f"{plan.shard[0]}/{plan.shard[1]}"
    return attrs


def run_attrs(stats):
    """Attributes of this run (timings, scheduler): ``run_*``, they differ between runs.

    Global attributes have no attributes of their own, so ``run_time_units`` gives the
    units of every timing (the ``run_*`` names with ``_time``): seconds.
    """
    return {
        "run_time_units": "s",
        "run_scheduler": stats.scheduler,
        "run_slots": stats.slots,
        "run_wall_time": round(stats.wall_time, 3),
        "run_setup_time": round(stats.setup_time, 3),
        "run_compute_time_points": round(stats.compute_time_points, 3),
        "run_compute_time_bvp": round(stats.compute_time_bvp, 3),
        "run_compute_phase_time": round(stats.compute_phase_time, 3),
        "run_wait_time": round(stats.wait_time, 3),
        "run_write_time": round(stats.write_time, 3),
        "run_tasks": stats.n_tasks,
        "run_tasks_computed": stats.tasks_computed,
        "run_tasks_from_cache": stats.tasks_from_cache,
        "run_task_errors": stats.task_errors,
        "run_lost_tasks": stats.lost_tasks,
        "run_lost_workers": stats.lost_workers,
        "run_rerun_tasks": stats.rerun_tasks,
        "run_lost_jobs": stats.lost_jobs,
        "run_replaced_jobs": stats.replaced_jobs,
    }
