"""Solve kind ``phi_bvp``: the numerical phi of (4a)+(1b)+(2), one solve per (theta, l*).

Only inclinations with a compressible solution are solved (the others carry the closure
regime as their flag).  The task makes the dense solution too (``dense_*`` arrays), so
that the full velocity on this phi can run in the same task, or later from the cache: the
task writes those beside its cache entry itself (``stashed``), and they do not travel to
the single writer.
"""

import math

import numpy as np

from granflow_cli import glossary
from granflow_cli.model import closures
from granflow_cli.model.status import MESSAGES, Status

from ..config import phi_tolerance, variables
from .base import Kind


def uses_scipy(config):
    """Whether the phi solves of ``config`` run solve_bvp (solver "scipy", or the paper's
    method, which is solve_bvp's by construction)."""
    settings = config.phi_bvp
    return settings is not None and (settings.solver == "scipy" or settings.method == "paper")


class PhiBvp(Kind):
    key = "phi_bvp"
    noun = "numerical phi solve"
    section = glossary.NUMERICAL_PHI
    status = "phi_bvp_status"
    gil_share = 1.0
    trailing = {"phi_bvp": ("y",)}
    #: the packed dense solutions, fine and coarse (tasks.packed_dense): ~21 kB an entry
    stashed = ("dense_values", "dense_coarse_values")
    code = ("granflow_cli.bvp", "granflow_cli.model.closures", "granflow_cli.model.phi",
            "granflow_cli.model.status", "granflow_cli.sweep.tasks")
    solve = "solve_phi_block"  #: granflow_cli.sweep.tasks.solve_phi_block

    def gil_share_in(self, config):
        """solve_bvp (and the paper's method) run in Python; the fast solver's kernels
        release the GIL, the Python around them does not (:data:`FAST_GIL_SHARE`)."""
        return 1.0 if uses_scipy(config) else FAST_GIL_SHARE

    def groups(self, config):
        return variables.phi_bvp_groups(config)

    def enabled(self, config):
        return bool(self.wanted(config)) or runs_full_velocity(config)

    def depends_on(self, config):
        return {"phi_bvp.tol", "phi_bvp.alpha"}

    def dims(self, plan):
        return ("theta",) + (("l",) if plan.config.has_l_axis else ())

    def _shape(self, plan):
        return plan.spaces[self.key][1]

    def ranges(self, plan):
        """Blocks of consecutive entries with a compressible solution, each of about
        :data:`BLOCK_SECONDS` of solving (one entry per task for solve_bvp's solves)."""
        # eta_undefined concerns the velocity only: the numerical phi exists there.
        regime = closures.phi_regime(plan.first.phi_max, plan.first.phi_bar)
        n_l = len(plan.l_values) if len(self._shape(plan)) > 1 else 1
        valid = [i for i in range(len(regime) * n_l) if regime[i // n_l] == Status.VALID]
        if not valid:
            return (), None
        size = self._block_size(plan, valid)
        out = []
        run_start = valid[0]
        for previous, i in zip(valid, valid[1:] + [None]):
            if i == previous + 1:
                continue
            out += [(s, min(s + size, previous + 1)) for s in range(run_start, previous + 1, size)]
            run_start = i
        return tuple(out), None

    def _block_size(self, plan, valid):
        """Entries per task: :data:`BLOCK_SECONDS` of estimated solving, at most
        :data:`MAX_BLOCK`, and at least 8 tasks where there are that many entries (so
        that every worker has several to take, and the progress bar moves)."""
        cost = max(self.cost(plan, valid[0], valid[0] + 1), 1e-6)
        return max(1, min(MAX_BLOCK, int(BLOCK_SECONDS / cost), len(valid) // 8))

    def _entry(self, plan, start):
        shape = self._shape(plan)
        index = np.unravel_index(start, shape)
        i_theta = int(index[0])
        l_star = float(plan.l_values[index[1]]) if len(shape) > 1 else float(plan.l_values[0])
        return i_theta, l_star

    def theta_of(self, plan, start):
        return float(plan.first.values[self._entry(plan, start)[0]])

    def cost(self, plan, start, stop):
        """Seconds.  solve_bvp: ~20 ms at l* = 0.01, tol 1e-6, growing as l* falls and tol
        tightens, and the full velocity (DOP853) about as much again (12 theta x 8 l* in
        0.01..10, synchronous: 19 ms the phi, 20 ms the velocity).  The fast solver:
        ~1.1 ms, its node count growing like tol^(-1/4), and ~0.9 ms for the velocity with
        its bound and (12)'s comparison (a 30 x 20 map, l* 0.01..10, in one process),
        about the same at l* = 1e-3 (a reversed flow's w < 0 branch takes steps that follow
        its coefficient's variation, not its size).  fixed_alpha is a search over ~6
        solves (docs/bvp.md sections 7, 8, 10)."""
        return sum(self._entry_cost(plan, i) for i in range(start, stop))

    def _entry_cost(self, plan, index):
        _, l_star = self._entry(plan, index)
        settings = plan.config.phi_bvp
        small_l = max(1.0, (0.01 / l_star) ** 0.5)
        full = runs_full_velocity(plan.config)
        if uses_scipy(plan.config):
            cost = 0.02 * small_l * (1e-6 / settings.tol) ** 0.1 * (2.0 if full else 1.0)
        else:
            tol = phi_tolerance(plan.config)
            cost = 0.0011 * (1e-6 / tol) ** 0.25 + (0.0009 if full else 0.0)
        return cost * (6.0 if settings.mode == "fixed_alpha" else 1.0)

    def inputs(self, plan, start, stop, upstream):
        config = plan.config
        settings = config.phi_bvp
        material = config.material
        i_theta, l_star = entry_arrays(self, plan, start, stop)
        return {
            "start": start, "stop": stop,
            "theta": plan.first.values[i_theta].astype(np.float64),
            "phi_max": plan.first.phi_max[i_theta].astype(np.float64),
            "phi_bar": plan.first.phi_bar[i_theta].astype(np.float64),
            "l_star": l_star, "mode": settings.mode, "alpha_star": settings.alpha,
            "tol": phi_tolerance(config), "method": settings.method, "solver": settings.solver,
            "y": plan.y,
            "depth": ({"alpha": material.alpha_pa, "rho_s": material.rho_s, "g": material.g}
                      if material is not None and material.gives_depth else None),
        }

    def initial_status(self, plan):
        """Entries without a solve carry the closure regime; those to solve not_computed
        until their task writes them (and stay so when another shard solves them)."""
        shape = self._shape(plan)
        regime = np.array(plan.first.status)
        regime[regime == Status.ETA_UNDEFINED] = Status.VALID
        per_entry = np.repeat(regime, math.prod(shape) // len(regime))
        return np.where(per_entry == Status.VALID, Status.NOT_COMPUTED,
                        per_entry).astype(np.int8).reshape(shape)

    def initial(self, plan):
        shape = self._shape(plan)
        status = self.initial_status(plan).ravel()
        wanted = self.wanted(plan.config)
        out = {}
        for name in wanted:
            row = glossary.entry(name)
            if name == self.status:
                out[name] = status.reshape(shape)
            elif name == "phi_bvp_message":
                solved = {start for start, _ in plan.ranges.get(self.key, ())}
                out[name] = np.array([MESSAGES[Status(s)] if i not in solved else ""
                                      for i, s in enumerate(status)],
                                     dtype=object).reshape(shape)
            elif row.dtype != "f8" or not np.isnan(row.fill):
                out[name] = np.full(shape, row.fill)
        return out

    def solves(self, plan):
        per = "(theta, l*)" if plan.config.has_l_axis else "theta"
        return [("numerical phi (BVP)", plan.n_bvp_solves,
                 f"one per {per} with a compressible solution")]

    def attrs(self, config):
        if config.phi_bvp is None:
            return {}
        b = config.phi_bvp
        ls = config.l_values
        l_text = repr(ls[0]) if len(ls) == 1 else "the l axis"
        return {"phi_bvp_solver": (
            f"granflow_cli.bvp.solve_phi mode = {b.mode}, l* = {l_text}, "
            + (f"alpha* = {b.alpha!r}, " if b.alpha is not None else "")
            + f"tol = {phi_tolerance(config)!r}, method = {b.method}, solver = {b.solver}"
            + ("" if config.accuracy.rtol is None else
               f" (tol from accuracy.rtol = {config.accuracy.rtol!r})"))}


#: Share of a fast solve's time (the phi and its full velocity) in the Python around the
#: compiled kernels, which holds the GIL: ~1.2 of 2.9 ms an entry on a 60 x 60 map (the
#: kernels' own time by cProfile of a 30 x 20 map: ~1.7 ms an entry).  Two threads then
#: reached 50-64 % of two cores, two processes 80-87 % (docs/report.md, `map 60x60 full`;
#: docs/bvp.md section 10).
FAST_GIL_SHARE = 0.4

#: Estimated seconds of solving per task of the fast solver (~2 ms an entry by the cost
#: model with the full velocity: MAX_BLOCK entries a task), so that the single writer
#: caches and writes once per block, not once per solve: each task's dask round trip and
#: cache file cost the main process ~10 ms, which two worker processes on two cores
#: share the cores with (at 0.03 s a task, 64 % of two cores on a 60 x 60 map; at 0.15 s,
#: 80-87 %, docs/bvp.md section 10).
BLOCK_SECONDS = 0.15
#: Most entries per task (and at least 8 tasks where there are that many entries).
MAX_BLOCK = 64


def entry_arrays(kind, plan, start, stop):
    """(theta index, l*) of the entries ``[start, stop)`` of a block, as arrays."""
    entries = [kind._entry(plan, i) for i in range(start, stop)]
    return (np.array([i for i, _ in entries], dtype=np.int64),
            np.array([l for _, l in entries], dtype=np.float64))


def runs_full_velocity(config):
    """Whether the full velocity on the numerical phi (the ``full_velocity_bvp`` kind) runs
    in this kind's tasks: its outputs are asked for, or ``eta = "bvp"`` needs its eta."""
    ((names, why),) = variables.full_velocity_bvp_groups(config)
    return why is None and (config.eta_bvp or any(config.wants(n) for n in names))
