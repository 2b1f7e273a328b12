"""One table of the names granflow writes: symbol, units, long name, description, storage.

Every attribute of a coordinate or variable in a result file is built from this table
(the pvlib habit: ``pvlib/data/variables_style_rules.csv``), so that a name means the
same thing in the config, the dataset, ``granflow info`` and the docs.  Units follow
UDUNITS/CF: ``"1"`` for a dimensionless quantity, ``"degree"`` for angles, and no
units attribute on flag variables (CF) and text.  The table also says how each name is
stored (dtype) and what an entry that was not solved holds (fill), so that the writers,
the solve kinds and the merge take both from here.

Nothing here imports physics, xarray or files; :func:`attrs` is all the writers need.
"""

from typing import NamedTuple


class Entry(NamedTuple):
    """One row of the glossary: what a name means, and how a file stores it."""

    name: str          #: variable or coordinate name in the file
    symbol: str        #: the paper's symbol (LaTeX-free, as in docs/model.md)
    units: str         #: UDUNITS string; "1" for dimensionless, "" for none (flags, text)
    long_name: str     #: CF long_name
    description: str   #: one sentence: what it is and where it comes from
    dtype: str = "f8"  #: storage type: "f8", "i1", "i4", "i8" or "str"
    #: value of an entry that was not solved: NaN for floats; a count or a time is 0
    fill: object = float("nan")
    #: a CF flag variable (a status): int8 codes of :class:`~granflow_cli.model.Status`
    flag: bool = False
    #: a flag's meanings: the words of the :class:`~granflow_cli.model.Status` codes it can
    #: take, in code order; its ``flag_values``/``flag_meanings`` list these and no others
    meanings: tuple = ()
    #: the variable that bounds this one's numerical error (CF ``ancillary_variables``,
    #: written when both are); "" for none
    bound: str = ""

    @property
    def is_flag(self):
        """A CF flag variable (a status): int8 codes of :class:`~granflow_cli.model.Status`."""
        return self.flag


def _flag(name, long_name, description, meanings, fill=0):
    return Entry(name, "", "", long_name, description, "i1", fill, True, tuple(meanings))


def _bound(name, long_name, description):
    """The row of an error bound: dimensionless, NaN where its variable is."""
    return Entry(name, "", "1", long_name, description + " " + _NOT_A_MODEL_DIFFERENCE)


#: What an error bound is, and what a ``*_l2_error`` is not.
_NOT_A_MODEL_DIFFERENCE = ("A numerical error of this solve; the *_l2_error variables are "
                           "differences between two models, not numerical errors.")
_MODEL_DIFFERENCE = (" A difference between two models, not a numerical error (the "
                     "*_error_bound variables are those).")


# -- the meanings each flag can take (words of granflow_cli.model.status.Status) -----------
#: Where the closures leave an inclination: the regimes of (7) and (10b).
_CLOSURE_REGIMES = ("no_compressible_solution", "y_m_out_of_range", "eta_undefined")
#: What a task adds to any solve's flag: it raised, or another shard computes the entry.
_TASK = ("task_error", "not_computed")
#: The flow-regime flags: the full model's own outcome (monotone or not), whatever (12)
#: makes of it (granflow_cli.model.status.REGIMES); an entry without a solve is
#: not_computed, and its velocity status says why.
REGIME_MEANINGS = ("not_computed", "flow_reversal", "not_resolved", "not_converged",
                   "monotone")
_NOT_COMPUTED_CODE = 11  # Status.NOT_COMPUTED: what an unsolved regime entry holds


# The table, in sections: one per solve kind (granflow_cli/sweep/kinds/), whose outputs
# are the rows of its section; GLOSSARY joins them in this order.  Flag variables (the
# *status ones) have no units: CF flags are not quantities.
COORDINATES = (
    # -- coordinates (sweep axes and the height grid) -----------------------------------
    Entry("theta", "theta", "degree", "inclination of the incline",
          "Angle of the rough incline to the horizontal; sets phi_max and phi_bar by the fits "
          "(8a), (8b)."),
    Entry("y_m", "y*_m", "1", "matching point of the inner and outer regions",
          "Height y*_m below which phi = phi_max, (7a); a sweep axis, or a coordinate over "
          "theta."),
    Entry("eta", "eta", "1", "outer-region velocity parameter",
          "Parameter of the outer velocity equation u''' + eta^2 u' = 0, (10a); from (10b) "
          "with [material]."),
    Entry("l", "l*", "1", "nonlocal length scale",
          "Dimensionless nonlocal length l* of (1a) and (4a): a sweep axis of the numerical "
          "phi."),
    Entry("mu_s", "mu_s", "1", "static friction coefficient",
          "mu_s of (1a) and (10b): an axis when [material] mu_s is a list."),
    Entry("alpha", "alpha*", "1", "dimensionless pressure scale, given",
          "alpha* of (2): an axis when [material] alpha or [phi_bvp] alpha is a list."),
    Entry("tol", "", "1", "tolerance of the numerical phi solve",
          "solve_phi's tolerance: an axis when [phi_bvp] tol is a list."),
    Entry("ratio", "gamma_b/gamma_s'", "1", "ratio of base shear rate to surface shear-rate slope",
          "R = gamma_b / gamma_s' = u'(0) / u''(1); negative for physical profiles."),
    Entry("y", "y*", "1", "dimensionless height above the base",
          "Grid on [0, 1]: 0 at the base, 1 at the free surface."),
)
CLOSURES = (
    # -- per-theta closures and the asymptotic volume fraction --------------------------
    Entry("phi_max", "phi_max", "1", "densest packing fraction",
          "Fit (8a): phi_max = a tan(theta) + b."),
    Entry("phi_bar", "phi_bar", "1", "mean volume fraction of the layer",
          "Fit (8b): phi_bar = a tan(theta) + b."),
    _flag("closure_status", "status of the closures at this inclination",
          "Regime of (7) and (10b): valid, no_compressible_solution (phi_bar >= phi_max), "
          "y_m_out_of_range, or eta_undefined.", ("valid",) + _CLOSURE_REGIMES),
    Entry("phi", "phi", "1", "volume fraction, matched-asymptotic solution",
          "Profile (7b), (7c): phi_max below y*_m and a linear decrease to 0 above it; NaN "
          "without a compressible solution."),
)
NUMERICAL_PHI = (
    # -- numerical phi: the results of one solve_phi call per (theta, l*) ----------------
    Entry("phi_bvp", "phi", "1", "volume fraction, numerical solution",
          "Solution of (4a)+(1b)+(2) by granflow_cli.bvp.solve_phi, interpolated to y; NaN "
          "where the solve failed.", bound="phi_bvp_error_bound"),
    Entry("alpha_star", "alpha*", "1", "dimensionless pressure scale",
          "alpha* = alpha / (rho_s g H cos theta); the eigen-parameter in regular mode, the "
          "input in fixed_alpha mode.", bound="alpha_star_error_bound"),
    Entry("p_c_surface", "p_c*(1)", "1", "surface pressure p_c*(1) carried by the numerical phi",
          "Contact pressure at the free surface: about 0 in regular mode (the computed residual "
          "of the surface condition), the positive pressure of the solution in fixed_alpha mode "
          "above the threshold alpha*_c; NaN where the solve failed."),
    Entry("p_c_surface_condition", "", "1", "sensitivity of the surface pressure to alpha*",
          "d ln p_c*(1) / d ln alpha*: p_c*(1) is accurate to about this times the solver "
          "tolerance, relative; NaN unless fixed_alpha mode above the threshold."),
    Entry("surface_layer", "", "1", "thickness of the surface layer of the numerical phi",
          "Distance 1 - y* from the free surface at which phi_bvp = phi_max / 2; NaN where the "
          "solve failed."),
    Entry("phi_l2_error", "", "1", "relative L2 difference between numerical and asymptotic phi",
          "||phi_bvp - phi|| / ||phi|| in the integral norm on [0, 1]." + _MODEL_DIFFERENCE),
    Entry("phi_bvp_n_nodes", "", "1", "mesh nodes of the numerical phi solve",
          "Number of nodes of the final mesh (solve_bvp's or the fast solver's); 0 where no "
          "solve was attempted.",
          "i4", 0),
    Entry("phi_bvp_wall_time", "", "s", "wall time of the numerical phi solve",
          "Seconds spent in solve_phi for this inclination; 0 where no solve was attempted.",
          "f8", 0.0),
    Entry("phi_bvp_mass_error", "", "1", "mass error of the numerical phi solve",
          "int_0^1 phi_bvp dy - phi_bar."),
    Entry("phi_bvp_max_residual", "", "1", "largest relative residual of the numerical phi solve",
          "Maximum rms relative residual of the C1 cubic over a mesh interval (solve_bvp's "
          "estimate; the fast solver computes the same estimate, but holds its error bounds "
          "to tol, not this)."),
    Entry("phi_bvp_error_bound", "", "1", "error bound of the numerical phi",
          "A-posteriori bound of max over y of |phi_bvp - exact|, absolute: the difference "
          "from a solve on every other node, over 8 (docs/bvp.md section 10); fast solver "
          "only, NaN for solve_bvp."),
    Entry("alpha_star_error_bound", "", "1", "relative error bound of alpha*",
          "A-posteriori bound of |alpha*/exact - 1|, made as phi_bvp_error_bound's; fast "
          "solver only, NaN for solve_bvp."),
    _flag("phi_bvp_status", "status of the numerical phi solve",
          "valid, bvp_not_converged, bvp_invalid, bvp_below_threshold, ... (flag values).",
          ("valid", "no_compressible_solution", "y_m_out_of_range", "bvp_not_converged",
           "bvp_invalid", "bvp_below_threshold") + _TASK + ("not_resolved",)),
    Entry("phi_bvp_message", "", "", "message of the numerical phi solve",
          "The solver's own explanation of its status, and any warnings.", "str", ""),
    Entry("depth", "H", "m", "implied layer depth",
          "H from alpha* = alpha / (rho_s g H cos theta) with the dimensional [material] data."),
)
POINTS = (
    # -- per point: C and the velocity of (12) --------------------------------------------
    Entry("C", "C", "1", "inner-region velocity constant",
          "Root of the implicit relation (13) R(C; eta, y*_m) = gamma_b / gamma_s'.",
          bound="C_error_bound"),
    _bound("C_error_bound", "relative error bound of C",
           "A-posteriori bound of |C/C_exact - 1|: the conditioning |d ln C / d ln|R|| times "
           "the rounding of (13) at the root, plus what Newton's stopping rule leaves "
           "(docs/model.md section 5); after an mpmath redo, the rounding of C."),
    Entry("C_sensitivity", "", "1", "sensitivity of C to the ratio",
          "d ln C / d ln|R| at the root: large values mean C has few significant digits."),
    Entry("n_roots", "", "1", "number of real roots C of (13)",
          "How many real C solve (13) for this ratio; 0 where none (flag no_root).", "i1", 0),
    Entry("ratio_limit", "R0", "1", "small-C limit of the ratio",
          "R0 = Wg - y*_m Dg: ratios beyond it have no real root C."),
    Entry("u", "u", "1", "downslope velocity",
          "Velocity profile (12) as corrected in docs/model.md, with u(0) = 0 and "
          "u''(1) = gamma_s'.", bound="u_error_bound"),
    _bound("u_error_bound", "error bound of u relative to |u(1)|",
           "A-posteriori bound of max over y of |u - u_exact| / |u(1)|: each quadrature "
           "panel's last Chebyshev coefficients and rounding, and C's error propagated "
           "(docs/model.md section 5)."),
    Entry("u_normalized", "u/u(1)", "1", "velocity normalized by the surface velocity",
          "u(y) / u(1); written when output.variables names it (a reader divides u by "
          "u at y = 1 for free)."),
    _flag("status", "status of the sweep point",
          "Why a point has or has no value: valid, no_compressible_solution, no_root, "
          "task_error, ...; why a point is not_resolved is its line of the messages "
          "attribute (a line per such point only).",
          ("valid", "valid_ill_conditioned") + _CLOSURE_REGIMES
          + ("no_root", "root_not_converged") + _TASK + ("u_not_resolved", "not_resolved")),
)
FULL_VELOCITY = (
    # -- the full model's velocity (4b) on the asymptotic phi (7), per (theta|y_m, eta) ----
    Entry("ratio_full", "gamma_b/gamma_s'", "1", "ratio implied by the full model on phi (7)",
          "u'(0) / u''(1) of the velocity solved from (4b) on the asymptotic phi; NaN for a "
          "reversing flow.", bound="ratio_full_error_bound"),
    _bound("ratio_full_error_bound", "relative error bound of ratio_full",
           "A-posteriori bound of |ratio_full / exact - 1|: the rounding of the closed "
           "form's series (the magnitudes of its terms) and of eta L (docs/model.md section "
           "7.4)."),
    Entry("u_full", "u", "1", "downslope velocity of the full model on phi (7)",
          "u(y) solved from (4b) on the asymptotic phi, u(0) = 0, u''(1) = gamma_s'."),
    Entry("u_full_normalized", "u/u(1)", "1", "full-model velocity on phi (7), normalized",
          "u_full(y) / u_full(1)."),
    Entry("u_l2_error", "", "1", "relative L2 difference of (12) from the full model on phi (7)",
          "||u/u(1) of (12) at ratio_full - u_full/u_full(1)|| / ||u_full/u_full(1)||, integral "
          "norm on [0, 1]." + _MODEL_DIFFERENCE),
    Entry("C_at_ratio_full", "C", "1", "C of (13) at the full model's ratio",
          "Root of (13) at R = ratio_full on the same (eta, y*_m)."),
    Entry("full_first_zero", "", "1", "height of the first zero of u' of the full model on phi (7)",
          "Where u' first vanishes inside (0, 1): a flow reversal; NaN for a monotone flow."),
    _flag("velocity_status", "status of the full-model velocity on phi (7)",
          "valid, flow_reversal, no_root_at_ratio_full, outer_not_monotone, not_resolved, ...",
          ("valid", "valid_ill_conditioned") + _CLOSURE_REGIMES + ("root_not_converged",)
          + _TASK + ("flow_reversal", "no_root_at_ratio_full", "outer_not_monotone",
                     "not_resolved")),
    _flag("flow_regime", "flow regime of the full model on phi (7)",
          "monotone (u' > 0 in (0, 1)), flow_reversal, not_converged, not_resolved, or "
          "not_computed (no flow solved: velocity_status says why); the full model's own "
          "outcome, whatever velocity_status says of (12) at its ratio.",
          REGIME_MEANINGS, _NOT_COMPUTED_CODE),
)
FULL_VELOCITY_BVP = (
    # -- the full model's velocity (4b) on the numerical phi, per (theta, l*) --------------
    Entry("eta_bvp", "eta", "1", "eta of (10b) with the solved alpha*",
          "eta from (10b) with material.mu_s, l* and the alpha* the numerical phi solved for.",
          bound="eta_bvp_error_bound"),
    Entry("ratio_full_bvp", "gamma_b/gamma_s'", "1", "ratio implied by the full model",
          "u'(0) / u''(1) of the velocity solved from (4b) on the numerical phi; NaN for a "
          "reversing flow.", bound="ratio_full_bvp_error_bound"),
    Entry("u_full_bvp", "u", "1", "downslope velocity of the full model",
          "u(y) solved from (4b) on the numerical phi, u(0) = 0, u''(1) = gamma_s'.",
          bound="u_full_bvp_error_bound"),
    Entry("u_full_bvp_normalized", "u/u(1)", "1", "full-model velocity, normalized",
          "u_full_bvp(y) / u_full_bvp(1)."),
    _bound("eta_bvp_error_bound", "relative error bound of eta_bvp",
           "A-posteriori bound of |eta_bvp/exact - 1|: half alpha_star_error_bound (eta ~ "
           "alpha*^(-1/2)) and rounding (docs/bvp.md section 11)."),
    _bound("ratio_full_bvp_error_bound", "relative error bound of ratio_full_bvp",
           "A-posteriori bound of |ratio_full_bvp/exact - 1|: the difference from the same "
           "solve on the phi solver's coarse solve with steps twice as long, over 2 "
           "(docs/bvp.md section 11); NaN for a reversing flow."),
    _bound("u_full_bvp_error_bound", "error bound of u_full_bvp relative to u(1)",
           "A-posteriori bound of max over y of |u_full_bvp - exact| / |u_full_bvp(1)|, "
           "made as ratio_full_bvp_error_bound's from the differences of u/u(1) and of "
           "ln|u(1)| (docs/bvp.md section 11)."),
    Entry("full_first_zero_bvp", "", "1", "height of the first zero of u' of the full model",
          "Where u' first vanishes inside (0, 1): a flow reversal; NaN for a monotone flow."),
    Entry("surface_traction_bvp", "", "1", "shear traction at the free surface",
          "sigma(1) of the full model: 0 for a traction-free surface, mu_s p_c(1) with a "
          "surface pressure (fixed_alpha mode)."),
    Entry("u_l2_error_bvp", "", "1", "relative L2 difference of (12) from the full model",
          "||u/u(1) of (12) at eta_bvp and ratio_full_bvp - u_full_bvp normalized|| / "
          "||u_full_bvp normalized||, integral norm on [0, 1]." + _MODEL_DIFFERENCE),
    Entry("C_at_ratio_full_bvp", "C", "1", "C of (13) at the full model's ratio and eta_bvp",
          "Root of (13) at R = ratio_full_bvp, eta = eta_bvp and the y*_m of the fits."),
    Entry("velocity_message_bvp", "", "", "message of the full-model velocity solve",
          "Why the full-model velocity solve on the numerical phi stopped, and why an entry "
          "is not_resolved (its bounds and accuracy.rtol).", "str", ""),
    _flag("velocity_status_bvp", "status of the full-model velocity on the numerical phi",
          "valid, flow_reversal, no_root_at_ratio_full, outer_not_monotone, not_resolved, ...",
          ("valid", "valid_ill_conditioned") + _CLOSURE_REGIMES
          + ("root_not_converged", "bvp_not_converged", "bvp_invalid", "bvp_below_threshold")
          + _TASK + ("flow_reversal", "no_root_at_ratio_full", "outer_not_monotone",
                     "not_resolved", "not_converged")),
    _flag("flow_regime_bvp", "flow regime of the full model on the numerical phi",
          "monotone (u' > 0 in (0, 1)), flow_reversal, not_converged, not_resolved, or "
          "not_computed (no flow solved: velocity_status_bvp says why); the full model's "
          "own outcome, whatever velocity_status_bvp says of (12) at its ratio.",
          REGIME_MEANINGS, _NOT_COMPUTED_CODE),
)
TASK_ERRORS = (
    # -- diagnostics of failed tasks -----------------------------------------------------
    Entry("task_error_kind", "", "", "solve kind of a failed task",
          "The solve kind whose task raised (a CF flag: points, phi_bvp, ...); the text of "
          "each task's exception is a line of its messages attribute.", "i1", -1),
    Entry("task_error_first_point", "", "1", "first flattened index of a failed task",
          "Index into the C-order flattening of the dims of the task's kind.", "i8", -1),
    Entry("task_error_last_point", "", "1", "last flattened index of a failed task",
          "Inclusive end of the failed block.", "i8", -1),
    Entry("task_error_theta", "theta", "degree", "inclination of a failed task",
          "NaN where the task has no single inclination."),
)

#: The table.
GLOSSARY = (COORDINATES + CLOSURES + NUMERICAL_PHI + POINTS + FULL_VELOCITY
            + FULL_VELOCITY_BVP + TASK_ERRORS)

#: The per-(theta, l*) results of one numerical phi solve, in table order.
NUMERICAL_PHI_NAMES = tuple(e.name for e in NUMERICAL_PHI if e.name != "depth")
FULL_VELOCITY_NAMES = tuple(e.name for e in FULL_VELOCITY)
FULL_VELOCITY_BVP_NAMES = tuple(e.name for e in FULL_VELOCITY_BVP)

#: Names in files written before the phi-solve diagnostics took the ``phi_bvp_`` prefix
#: (old name -> new name): ``info``, ``plot`` and ``merge`` read both.
RENAMED = {old: "phi_" + old for old in ("bvp_n_nodes", "bvp_wall_time", "bvp_mass_error",
                                          "bvp_max_residual", "bvp_status", "bvp_message")}

_BY_NAME = {entry.name: entry for entry in GLOSSARY}

#: Global attributes that carry the numbers a reader needs (the figures draw the fits and
#: the onset of flow from them): attribute -> (table, key) of the config they record.
NUMERIC_ATTRS = {
    "closure_phi_max_slope": ("closure", "phi_max_slope"),
    "closure_phi_max_intercept": ("closure", "phi_max_intercept"),
    "closure_phi_bar_slope": ("closure", "phi_bar_slope"),
    "closure_phi_bar_intercept": ("closure", "phi_bar_intercept"),
    "material_mu_s": ("material", "mu_s"),
}

#: The flow-regime flags: not validity flags (a reversing flow is a result, not a failure).
REGIME_FLAGS = ("flow_regime", "flow_regime_bvp")

#: name -> the flag variable of its section (the status of the solve that computed it: the
#: section's first flag; a regime flag is computed by the same solve).
STATUS_OF = {row.name: next(r.name for r in section if r.is_flag)
             for section in (CLOSURES, NUMERICAL_PHI, POINTS, FULL_VELOCITY, FULL_VELOCITY_BVP)
             for row in section}


def bound_of(name):
    """The name of the variable bounding ``name``'s numerical error (the row's
    :attr:`~Entry.bound`), or None."""
    return _BY_NAME[name].bound or None if name in _BY_NAME else None


def status_of(name):
    """The flag variable that says whether ``name`` was computed (old names too), or None."""
    return STATUS_OF.get(RENAMED.get(name, name))


def entry(name):
    """The glossary row of ``name`` (an old name of :data:`RENAMED` gives the new row);
    ``KeyError`` with the known names if absent."""
    try:
        return _BY_NAME[RENAMED.get(name, name)]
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
