"""Solve kinds of the full model's velocity (4b): on phi (7) and on the numerical phi.

* ``full_velocity``: per scene entry ``(theta|y_m, eta)``, the closed form on the
  asymptotic phi (7), and (12) at the ratio it implies (vectorised, in chunks);
* ``full_velocity_bvp``: per (theta, l*), on the numerical phi, inside the phi solve's
  task (it needs the dense phi), and (12) at ``eta_bvp`` and the implied ratio.
"""

import numpy as np

from granflow_cli import glossary

from ..config import phi_tolerance, variables
from .base import Kind
from .chunks import point_layout
from .phi_bvp import FAST_GIL_SHARE, PhiBvp, entry_arrays, runs_full_velocity, uses_scipy
from .scene import ETA_BVP_DEPENDS_ON, SceneKind, scene_entries

#: The kind this one runs inside (its index, its entries).
_PHI = PhiBvp()


def velocity_method(config):
    """The full velocity's method on the numerical phi: the compiled collocation march
    with the fast phi solver, DOP853 with solve_bvp's (docs/bvp.md section 10)."""
    return "fast" if uses_scipy(config) else "collocation"


class FullVelocityBvp(Kind):
    key = "full_velocity_bvp"
    noun = "full-velocity solve"
    section = glossary.FULL_VELOCITY_BVP
    status = "velocity_status_bvp"
    trailing = {"u_full_bvp": ("y",), "u_full_bvp_normalized": ("y",)}
    # not derived from u_full_bvp: a reversing flow at small l* overflows u (NaN) while
    # the solver keeps u/u(1)
    inside = "phi_bvp"
    gil_share = 1.0
    shared = ("eta_bvp",)

    def gil_share_in(self, config):
        """DOP853 in Python with solve_bvp's phi; the compiled march with the fast one,
        and the Python around it (:data:`~.phi_bvp.FAST_GIL_SHARE`)."""
        return 1.0 if uses_scipy(config) else FAST_GIL_SHARE
    code = ("granflow_cli.bvp", "granflow_cli.model", "granflow_cli.sweep.tasks")
    solve = "solve_full_velocity_block"  #: granflow_cli.sweep.tasks.solve_full_velocity_block

    def groups(self, config):
        return variables.full_velocity_bvp_groups(config)

    def enabled(self, config):
        return runs_full_velocity(config)

    def depends_on(self, config):
        return set(ETA_BVP_DEPENDS_ON)

    def dims(self, plan):
        return plan.spaces["phi_bvp"][0]

    def ranges(self, plan):
        return None, None  # inside the phi solve's tasks

    def inputs(self, plan, start, stop, upstream):
        config = plan.config
        i_theta, l_star = entry_arrays(_PHI, plan, start, stop)
        out = {
            "start": start, "stop": stop,
            "theta": plan.first.values[i_theta].astype(np.float64),
            "phi_max": plan.first.phi_max[i_theta].astype(np.float64),
            "phi_bar": plan.first.phi_bar[i_theta].astype(np.float64),
            "y_m": plan.first.y_m[i_theta].astype(np.float64),
            "mu_s": float(config.material.mu_s), "l_star": l_star,
            "y": plan.y,
            "gamma_s_prime": _gamma_s_prime(config), "gamma_b": config.velocity.gamma_b,
            "compares": any(config.wants(n) for n in ("u_l2_error_bvp", "C_at_ratio_full_bvp")),
            "velocity_method": velocity_method(config),
            **march_settings(config),
        }
        # the bound's second march only where it is written or held to rtol
        out["bounds"] = out["rtol"] is not None or any(
            config.wants(n) for n in ("ratio_full_bvp_error_bound", "u_full_bvp_error_bound"))
        return out

    def initial(self, plan):
        status = _PHI.initial_status(plan)
        wanted = self.wanted(plan.config)
        return {self.status: status} if self.status in wanted else {}

    def theta_of(self, plan, start):
        return _PHI.theta_of(plan, start)

    def solves(self, plan):
        per = "(theta, l*)" if plan.config.has_l_axis else "theta"
        return [("full velocity (4b), BVP", plan.n_bvp_solves,
                 f"one per {per}, in the phi solve's task")]

    def attrs(self, config):
        steps = march_settings(config)
        rtol = config.accuracy.rtol
        return {"full_velocity_bvp_solver": (
            "granflow_cli.bvp.velocity.solve_full_velocity: (4b) on the numerical phi "
            f"(docs/model.md, the full model's velocity), method = {velocity_method(config)}"
            + (f", kh_max = {steps['kh_max']:.4g}, min_substeps = {steps['min_substeps']}"
               f" (from accuracy.rtol = {rtol!r})"
               if rtol is not None and velocity_method(config) == "collocation" else ""))}


class FullVelocity(SceneKind):
    key = "full_velocity"
    noun = "full-velocity chunk"
    section = glossary.FULL_VELOCITY
    status = "velocity_status"
    trailing = {"u_full": ("y",), "u_full_normalized": ("y",)}
    derived = {"u_full_normalized": "u_full"}
    code = ("granflow_cli.model", "granflow_cli.sweep.tasks")
    small = False
    solve = "solve_full_velocity_chunk"  #: granflow_cli.sweep.tasks.solve_full_velocity_chunk

    def groups(self, config):
        return variables.full_velocity_groups(config)

    def ranges(self, plan):
        shape = plan.spaces[self.key][1]
        n = int(np.prod(shape))
        if not n:
            return (), None
        size, storage = point_layout(shape, len(plan.y), True)
        size = min(size, 256)  # each entry is a solve with its own quadrature
        return tuple((s, min(s + size, n)) for s in range(0, n, size)), None

    def cost(self, plan, start, stop):
        return 3e-4 * (stop - start)

    def inputs(self, plan, start, stop, upstream):
        y_m, eta, status = scene_entries(plan, np.arange(start, stop), upstream)
        config = plan.config
        return {"start": start, "stop": stop, "y_m": y_m, "eta": eta, "status": status,
                "y": plan.y, "gamma_s_prime": _gamma_s_prime(config),
                "gamma_b": config.velocity.gamma_b, "rtol": config.accuracy.rtol,
                "compares": any(config.wants(n) for n in ("u_l2_error", "C_at_ratio_full"))}

    def solves(self, plan):
        n = int(np.prod(plan.spaces[self.key][1]))
        return [("full velocity (4b), (7)", n,
                 "one per (" + ", ".join(self.dims(plan)) + "), closed form")]

    def attrs(self, config):
        return {"full_velocity_solver": (
            "granflow_cli.model.full_velocity: (4b) on the asymptotic phi (7), closed form "
            "in Bessel J of order +-1/7 (docs/model.md)" + _ratio_settings(config))}


def _ratio_settings(config):
    """What ``[accuracy] rtol`` does to ratio_full (empty without it): the closed form has
    no setting to loosen; an entry whose bound exceeds rtol is redone in mpmath."""
    rtol = config.accuracy.rtol
    if rtol is None:
        return ""
    return (f"; accuracy.rtol = {rtol!r}: a ratio_full whose bound exceeds it is redone by "
            "the mpmath series (granflow_cli.model.accuracy.resolve_ratio_full)")


def march_settings(config):
    """The collocation march's steps that ``[accuracy] rtol`` chooses (none without it:
    the task's defaults), and what an entry whose bound exceeds rtol is solved again
    with: ``rtol`` (None: no escalation) and the phi solve's tolerance."""
    rtol = config.accuracy.rtol
    settings = config.phi_bvp
    escalates = rtol is not None and settings.mode == "regular" and not uses_scipy(config)
    out = {"rtol": rtol if escalates else None, "tol": phi_tolerance(config)}
    if rtol is not None:
        # start-up time only: the solver's module loads numba, which a plan without an
        # accuracy target does not need (0.6 s of `granflow plan`)
        from granflow_cli.bvp.velocity import march_steps

        out["kh_max"], out["min_substeps"] = march_steps(rtol)
    return out


def _gamma_s_prime(config):
    """u''(1) of the solve: the config's, or -1 when [velocity] fixes gamma_b instead (then
    the task rescales u so that u'(0) = gamma_b, :func:`~granflow_cli.sweep.tasks.rescaled`)."""
    v = config.velocity
    return -1.0 if v.gamma_s_prime is None else float(v.gamma_s_prime)
