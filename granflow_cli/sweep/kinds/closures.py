"""Solve kind ``closures``: the per-theta closed formulas, evaluated in the plan.

(8a), (8b), (7a), the regime, eta by (10b) with [material], the asymptotic phi (7) and
the depth H implied by a given alpha*: no task, only :meth:`Closures.initial`.
"""

import numpy as np

from granflow_cli import glossary
from granflow_cli.model.phi import phi_asymptotic
from granflow_cli.model.status import Status

from ..config import variables
from .base import Kind


class Closures(Kind):
    key = "closures"
    noun = "closure"
    section = glossary.CLOSURES + (glossary.entry("y_m"), glossary.entry("eta"),
                                   glossary.entry("depth"))
    status = "closure_status"
    trailing = {"phi": ("y",)}
    code = ("granflow_cli.model",)

    def groups(self, config):
        return variables.closure_groups(config)

    def depends_on(self, config):
        # eta by (10b), and the depth H of a given alpha*
        return {"material.mu_s", "material.alpha"} if config.material is not None else set()

    def enabled(self, config):
        # its attributes (the fits, eta's source) describe every theta sweep
        return config.has_theta

    def dims(self, plan):
        return ("theta",)

    def ranges(self, plan):
        return None, None

    def initial(self, plan):
        first = plan.first
        config = plan.config
        values = {"phi_max": first.phi_max, "phi_bar": first.phi_bar, "y_m": first.y_m,
                  "closure_status": first.status,
                  "phi": phi_asymptotic(plan.y, first.phi_max, first.phi_bar)}
        if first.eta is not None:
            values["eta"] = first.eta
        if config.wants("depth") and config.phi_bvp is None:
            from granflow_cli.bvp import implied_depth

            m = config.material
            valid = first.status != Status.NO_COMPRESSIBLE_SOLUTION
            values["depth"] = np.where(valid, implied_depth(m.alpha, m.alpha_pa, m.rho_s, m.g,
                                                            first.values), np.nan)
        return {k: v for k, v in values.items() if k in self.wanted(config)}

    def solves(self, plan):
        return [("phi closures (8a, 8b, 7)", len(plan.first.values), "one per theta")]

    def attrs(self, config):
        attrs = {}
        if config.has_theta:
            fit = config.closure
            # the numbers themselves, for readers (the figures): never parsed from text
            for name, (table, key) in glossary.NUMERIC_ATTRS.items():
                source = getattr(config, table)
                value = getattr(source, key, None) if source is not None else None
                if isinstance(value, (int, float)):  # an axis is a coordinate instead
                    attrs[name] = float(value)
            attrs["closure_fits"] = (
                f"phi_max = {fit.phi_max_slope!r} tan(theta) + {fit.phi_max_intercept!r} (8a); "
                f"phi_bar = {fit.phi_bar_slope!r} tan(theta) + {fit.phi_bar_intercept!r} (8b)")
        if config.eta_from_material:
            m = config.material
            attrs["eta_from"] = f"(10b) with mu_s = {m.mu_s!r}, l* = {m.l!r}, alpha* = {m.alpha!r}"
        return attrs
