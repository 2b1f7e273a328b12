"""One table of the names granflow writes: symbol, units, long name, description.

Every attribute of a coordinate or variable in a result file is built from this table
(the pvlib habit: ``pvlib/data/variables_style_rules.csv``), so that a name means the
same thing in the config, the dataset, ``granflow info`` and the docs.  Units follow
UDUNITS/CF: ``"1"`` for a dimensionless quantity, ``"degree"`` for angles, and no
units attribute on flag variables (CF) and text.

Nothing here imports physics, xarray or files; :func:`attrs` is all the writers need.
"""

from typing import NamedTuple


class Entry(NamedTuple):
    """One row of the glossary."""

    name: str          #: variable or coordinate name in the file
    symbol: str        #: the paper's symbol (LaTeX-free, as in docs/model.md)
    units: str         #: UDUNITS string; "1" for dimensionless, "" for none (flags, text)
    long_name: str     #: CF long_name
    description: str   #: one sentence: what it is and where it comes from


# The table, in sections; GLOSSARY joins them in this order.  Flag variables (the
# *status ones) have no units: CF flags are not quantities.
_COORDINATES = (
    # -- coordinates (sweep axes and the depth grid) ------------------------------------
    Entry("theta", "theta", "degree", "inclination of the incline",
          "Angle of the rough incline to the horizontal; sets phi_max and phi_bar by the fits (8a), (8b)."),
    Entry("y_m", "y*_m", "1", "matching point of the inner and outer regions",
          "Depth y*_m below which phi = phi_max, (7a); a sweep axis, or a variable over theta."),
    Entry("eta", "eta", "1", "outer-region velocity parameter",
          "Parameter of the outer velocity equation u''' + eta^2 u' = 0, (10a); from (10b) with [material]."),
    Entry("ratio", "gamma_b/gamma_s'", "1", "ratio of base shear rate to surface shear-rate slope",
          "R = gamma_b / gamma_s' = u'(0) / u''(1); negative for physical profiles."),
    Entry("y", "y*", "1", "dimensionless height above the base",
          "Uniform grid on [0, 1]: 0 at the base, 1 at the free surface."),
)
_CLOSURES = (
    # -- per-theta closures and the asymptotic volume fraction --------------------------
    Entry("phi_max", "phi_max", "1", "densest packing fraction",
          "Fit (8a): phi_max = a tan(theta) + b."),
    Entry("phi_bar", "phi_bar", "1", "mean volume fraction of the layer",
          "Fit (8b): phi_bar = a tan(theta) + b."),
    Entry("closure_status", "", "", "status of the closures at this inclination",
          "Regime of (7) and (10b): valid, no_compressible_solution (phi_bar >= phi_max), "
          "y_m_out_of_range, or eta_undefined."),
    Entry("phi", "phi", "1", "volume fraction, matched-asymptotic solution",
          "Profile (7b), (7c): phi_max below y*_m and a linear decrease to 0 above it; NaN without a "
          "compressible solution."),
)
_NUMERICAL_PHI = (
    # -- numerical phi: the per-theta results of one solve_phi call ---------------------
    Entry("phi_bvp", "phi", "1", "volume fraction, numerical solution",
          "Solution of (4a)+(1b)+(2) by granflow_cli.bvp.solve_phi, interpolated to y; NaN where the "
          "solve failed."),
    Entry("alpha_star", "alpha*", "1", "dimensionless pressure scale",
          "alpha* = alpha / (rho_s g H cos theta); the eigen-parameter in regular mode, the input in "
          "fixed_alpha mode."),
    Entry("p_c_surface", "p_c*(1)", "1", "surface pressure p_c*(1) carried by the numerical phi",
          "Contact pressure at the free surface: about 0 in regular mode (the computed residual of "
          "the surface condition), the positive pressure of the solution in fixed_alpha mode above "
          "the threshold alpha*_c; NaN where the solve failed."),
    Entry("p_c_surface_condition", "", "1", "sensitivity of the surface pressure to alpha*",
          "d ln p_c*(1) / d ln alpha*: p_c*(1) is accurate to about this times the solver "
          "tolerance, relative; NaN unless fixed_alpha mode above the threshold."),
    Entry("surface_layer", "", "1", "thickness of the surface layer of the numerical phi",
          "Distance 1 - y* from the free surface at which phi_bvp = phi_max / 2; NaN where the "
          "solve failed."),
    Entry("phi_l2_error", "", "1", "relative L2 difference between numerical and asymptotic phi",
          "||phi_bvp - phi|| / ||phi|| in the integral norm on [0, 1]."),
    Entry("bvp_n_nodes", "", "1", "mesh nodes of the numerical phi solve",
          "Number of nodes of the final solve_bvp mesh; 0 where no solve was attempted."),
    Entry("bvp_wall_time", "", "s", "wall time of the numerical phi solve",
          "Seconds spent in solve_phi for this inclination; 0 where no solve was attempted."),
    Entry("bvp_mass_error", "", "1", "mass error of the numerical phi solve",
          "int_0^1 phi_bvp dy - phi_bar."),
    Entry("bvp_max_residual", "", "1", "largest relative residual of the numerical phi solve",
          "Maximum relative residual of the collocation equations reported by solve_bvp."),
    Entry("bvp_status", "", "", "status of the numerical phi solve",
          "valid, bvp_not_converged, bvp_invalid, bvp_below_threshold, ... (flag values)."),
    Entry("bvp_message", "", "", "message of the numerical phi solve",
          "The solver's own explanation of its status, and any warnings."),
)
_DEPTH = (
    Entry("depth", "H", "m", "implied layer depth",
          "H from alpha* = alpha / (rho_s g H cos theta) with the dimensional [material] data."),
)
_POINTS = (
    # -- per point: C and the velocity ---------------------------------------------------
    Entry("C", "C", "1", "inner-region velocity constant",
          "Root of the implicit relation (13) R(C; eta, y*_m) = gamma_b / gamma_s'."),
    Entry("C_sensitivity", "", "1", "sensitivity of C to the ratio",
          "d ln C / d ln|R| at the root: large values mean C has few significant digits."),
    Entry("n_roots", "", "1", "number of real roots C of (13)",
          "How many real C solve (13) for this ratio; 0 where none (flag no_root)."),
    Entry("ratio_limit", "R0", "1", "small-C limit of the ratio",
          "R0 = Wg - y*_m Dg: ratios beyond it have no real root C."),
    Entry("u", "u", "1", "downslope velocity",
          "Velocity profile (12) as corrected in docs/model.md, with u(0) = 0 and u''(1) = gamma_s'."),
    Entry("u_normalized", "u/u(1)", "1", "velocity normalized by the surface velocity",
          "u(y) / u(1)."),
    Entry("status", "", "", "status of the sweep point",
          "Why a point has or has no value: valid, no_compressible_solution, no_root, task_error, ..."),
)
_TASK_ERRORS = (
    # -- diagnostics of failed tasks -----------------------------------------------------
    Entry("task_error_message", "", "", "error raised by a sweep task",
          "Text of the exception of a task whose points are flagged task_error."),
    Entry("task_error_first_point", "", "1", "first flattened point index of a failed task",
          "Index into the C-order flattening of the point axes; -1 for a numerical-phi task."),
    Entry("task_error_last_point", "", "1", "last flattened point index of a failed task",
          "Inclusive end of the failed block; -1 for a numerical-phi task."),
    Entry("task_error_theta", "theta", "degree", "inclination of a failed numerical-phi task",
          "NaN for a point task."),
)

#: The table.
GLOSSARY = _COORDINATES + _CLOSURES + _NUMERICAL_PHI + _DEPTH + _POINTS + _TASK_ERRORS

#: The per-theta results of one numerical phi solve, in table order: the one list of
#: them that the config, plan, tasks, executor and merge derive theirs from.
NUMERICAL_PHI_NAMES = tuple(e.name for e in _NUMERICAL_PHI)

_BY_NAME = {entry.name: entry for entry in GLOSSARY}


def entry(name):
    """The glossary row of ``name``; ``KeyError`` with the known names if absent."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise KeyError(f"{name!r} is not in the glossary; known: {', '.join(_BY_NAME)}") from None


def attrs(name):
    """CF attributes of ``name`` for a file: ``long_name``, ``units`` (if any), ``description``
    and the paper's ``symbol`` (if any)."""
    row = entry(name)
    out = {"long_name": row.long_name}
    if row.units:
        out["units"] = row.units
    if row.symbol:
        out["symbol"] = row.symbol
    out["description"] = row.description
    return out


def names():
    """All glossary names, in table order."""
    return tuple(_BY_NAME)
