"""Solve kind ``points``: C of (13) and u of (12) per (scene, ratio) point, in chunks."""

import numpy as np

from granflow_cli import glossary

from ..config import variables
from .chunks import point_layout
from .scene import SceneKind, scene_entries

#: The outputs that need the profile u: the profile itself, u / u(1) and u's error bound.
U_OUTPUTS = ("u", "u_normalized", "u_error_bound")


class Points(SceneKind):
    key = "points"
    noun = "point chunk"
    section = glossary.POINTS
    status = "status"
    trailing = {"u": ("y",), "u_normalized": ("y",)}
    derived = {"u_normalized": "u"}
    on_request = variables.ON_REQUEST
    code = ("granflow_cli.model", "granflow_cli.sweep.tasks")
    small = False
    extra_dims = ("ratio",)
    solve = "solve_point_chunk"  #: granflow_cli.sweep.tasks.solve_point_chunk


    def ranges(self, plan):
        shape = plan.spaces[self.key][1]
        n = int(np.prod(shape))
        computes_u = any(plan.config.wants(v) for v in U_OUTPUTS)
        size, storage = point_layout(shape, len(plan.y), computes_u,
                                     plan.config.compute.chunk_size)
        return tuple((s, min(s + size, n)) for s in range(0, n, size)), storage

    def cost(self, plan, start, stop):
        # ~0.1 ms per point for C and u (docs/report.md), a tenth of it for C alone
        per_point = 1e-4 if any(plan.config.wants(v) for v in U_OUTPUTS) else 1e-5
        return per_point * (stop - start)

    def inputs(self, plan, start, stop, upstream):
        config = plan.config
        shape = plan.spaces[self.key][1]
        flat = np.arange(start, stop)
        n_ratio = shape[-1]
        y_m, eta, status = scene_entries(plan, flat // n_ratio, upstream)
        velocity = config.velocity
        return {
            "start": start, "stop": stop,
            "y_m": y_m, "eta": eta,
            "ratio": np.ascontiguousarray(config.ratio.array()[flat % n_ratio]),
            "status": status,
            "y": plan.y,
            "gamma_s_prime": velocity.gamma_s_prime,
            "gamma_b": velocity.gamma_b,
            "computes_u": any(self.computes(config, v) for v in U_OUTPUTS),
            "computes_u_error_bound": config.wants("u_error_bound"),
            "rtol": config.accuracy.rtol,
            "computes_u_normalized": config.wants("u_normalized"),
        }

    def solves(self, plan):
        return [("C (13)", plan.n_c_solves, "one per (y_m, eta, ratio) with valid y_m and eta"),
                ("u (12)", plan.n_c_solves if plan.computes_u else 0, "")]

    def attrs(self, config):
        v = config.velocity
        c_text, u_text = solver_settings(config)
        return {
            "velocity_scale": (f"gamma_s' = {v.gamma_s_prime!r}" if v.gamma_b is None
                               else f"gamma_b = {v.gamma_b!r} (gamma_s' = gamma_b / ratio)"),
            "C_solver": "granflow_cli.model.ratio.solve_c (13)" + c_text,
            "velocity_solver": ("granflow_cli.model.velocity.u_profile (12), as corrected "
                                "in docs/model.md" + u_text),
        }


def solver_settings(config):
    """``(C's, u's)``: the settings the solves chose from ``[accuracy] rtol``, as text for
    the ``C_solver`` and ``velocity_solver`` attributes (empty without it)."""
    rtol = config.accuracy.rtol
    if rtol is None:
        return "", ""
    # start-up time: the model imports scipy
    from granflow_cli.model.ratio import newton_tolerance
    from granflow_cli.model.velocity import N_NODES, PANEL_LAMBDA_H, panel_lambda

    redo = (f"; an entry whose bound exceeds rtol = {rtol!r} is redone in mpmath "
            "(granflow_cli.model.accuracy), and flagged not_resolved if it stays above")
    return (f"; accuracy.rtol = {rtol!r}: Newton stops at an estimated error of "
            f"{newton_tolerance(rtol)!r} (quadratic convergence) or a bracket that narrow"
            + redo,
            f"; accuracy.rtol = {rtol!r}: panels of width x rate {panel_lambda(rtol)!r} "
            f"(without it {PANEL_LAMBDA_H!r}), {N_NODES} Chebyshev-Lobatto nodes each"
            + redo)
