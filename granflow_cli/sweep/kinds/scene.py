"""The analytic scene of a sweep entry: its y_m, eta and closure status.

The points (C and u of (12)) and the full model on phi (7) are both indexed by the scene
``(theta|y_m, eta)`` (or ``(theta,)``, or ``(theta[, l])`` with ``eta = "bvp"``; see
:func:`scene`), then the points by the ratio: one function gives
both their per-entry inputs.
"""

import numpy as np

from granflow_cli.model.status import Status

from .base import Kind

#: The config keys given as axes that ``eta_bvp`` (the full velocity on the numerical phi,
#: kinds.full_velocity.FullVelocityBvp) depends on: with eta = "bvp" the scene does too.
ETA_BVP_DEPENDS_ON = ("phi_bvp.tol", "phi_bvp.alpha", "material.mu_s")


def scene(config):
    """The dims of the analytic scene and where its eta comes from: ``"axis"``,
    ``"material"`` or ``"bvp"``."""
    if config.eta_from == "bvp":
        return ("theta",) + (("l",) if config.has_l_axis else ()), "bvp"
    if config.eta_from == "material":
        return (config.first.name,), "material"
    return (config.first.name, "eta"), "axis"


class SceneKind(Kind):
    """A kind indexed by the analytic scene (then ``extra_dims``): it needs the eta that
    the full velocity on the numerical phi computes when ``eta = "bvp"``."""

    extra_dims = ()

    def needs_of(self, config):
        return ("full_velocity_bvp",) if scene(config)[1] == "bvp" else ()

    def dims(self, plan):
        return scene(plan.config)[0] + self.extra_dims

    def depends_on(self, config):
        source = scene(config)[1]
        if source == "material":  # eta by (10b) with [material]: its mu_s and alpha*
            return {"material.mu_s", "material.alpha"}
        if source == "bvp":  # eta_bvp: what the full velocity on the numerical phi reads
            return set(ETA_BVP_DEPENDS_ON)
        return set()


def scene_entries(plan, flat, upstream):
    """``(y_m, eta, status)`` of the scene entries at flat indices ``flat`` (int array).

    ``upstream``: with ``eta = "bvp"``, ``{"eta_bvp": array over (theta[, l])}`` from the
    full-velocity kind on the numerical phi; where it is NaN the entry is eta_undefined.
    """
    dims, source = scene(plan.config)
    index = np.unravel_index(flat, _sizes(plan, dims))
    i_first = index[0]
    first = plan.first
    y_m = np.ascontiguousarray(first.y_m[i_first], dtype=np.float64)
    status = np.ascontiguousarray(first.status[i_first], dtype=np.int8)
    if source == "axis":
        eta = plan.config.eta.array()[index[1]]
    elif source == "material":
        eta = first.eta[i_first]
    else:
        eta = np.asarray(upstream["eta_bvp"], dtype=np.float64).ravel()[flat]
        status = np.where((status == Status.VALID) & ~np.isfinite(eta), Status.ETA_UNDEFINED,
                          status).astype(np.int8)
    return y_m, np.ascontiguousarray(eta, dtype=np.float64), status


def _sizes(plan, dims):
    sizes = {plan.first.name: len(plan.first.values), "l": len(plan.l_values)}
    if plan.config.eta is not None:
        sizes["eta"] = len(plan.config.eta)
    return tuple(sizes[d] for d in dims)
