"""The full model's velocity (4b) against the analytic (12) at the ratio the full model implies.

Figure 7's axes (u/u(1) across, height up, the matching point dotted), one panel per phi
the file has, side by side:

* (a) on the asymptotic phi (7): ``u_full_normalized`` (solid) and (12) at ``ratio_full``
  (dashed).  The file's ``u_normalized`` is (12) at the *swept* ratios, so it is not what
  is drawn: (12) is evaluated here, on the file's y and on points clustered at its two
  boundary layers (above the base and below y_m, thinner than a grid spacing at large C:
  see :func:`analytic_heights`), by
  :func:`~granflow_cli.model.velocity.u_profile` at ``C_at_ratio_full`` (by
  :func:`~granflow_cli.model.full_velocity.u12_layers` for C above ``C_LAYER``, where
  the inner solution is two boundary layers), and divided by its own u(1).
* (b) on the numerical phi: ``u_full_bvp_normalized`` (solid) and (12) at ``eta_bvp``,
  ``ratio_full_bvp`` and ``C_at_ratio_full_bvp``, at the y_m (7a) of the same fits
  (dashed), in the same way.

One colour per entry (a (theta or y_m, eta) or a (theta, l*)), its legend entry with the
file's L2 difference of (12) from the full model; at most :data:`MAX_CURVES` entries per
panel, evenly spaced beyond (said in the title; ``--sel`` picks others).  An entry
without a monotone full profile (a flow reversal, no solution) is not drawn, and (12) is
not drawn where it has no root at the full model's ratio or is not resolved: both are
named in the title, by reason.  (12) with ``eta L >= pi`` (flag outer_not_monotone: its
outer u' changes sign) is drawn, and the title says which entries those are.
"""

import math

import numpy as np
from matplotlib.lines import Line2D

from granflow_cli.model.status import Status

from .data import FigureDataError, require_any, require_profiles, status_words
from .labels import name_value, wrap_parts
from .scale import evenly_spaced
from .style import TEXT_WIDTH, new_figure, styled

#: Most entries (pairs of curves) drawn in one panel; more are thinned to evenly spaced ones.
MAX_CURVES = 8
#: Most entries named in a "not drawn" note; more are given as a count.
MAX_LISTED = 4
#: Visible characters of a title line per inch of figure width (8 pt text).
CHARS_PER_INCH = 14
#: Statuses with which (12) at the full model's ratio has a C and a profile to draw.
ANALYTIC_DRAWN = (Status.VALID, Status.VALID_ILL_CONDITIONED, Status.OUTER_NOT_MONOTONE)

_HINT = ('the u_full figure needs [velocity] model = "full" or "both" (and, for the '
         'numerical phi, [material] mu_s and [phi_bvp])')


class _Side:
    """The entries of one phi: full profiles, statuses and what (12) needs, flattened."""

    def __init__(self, ds, key, title):
        self.key, self.title = key, title
        suffix = "_bvp" if key == "numerical" else ""
        profile = ds[f"u_full{suffix}_normalized"]
        self.dims = [d for d in profile.dims if d != "y"]
        self.shape = tuple(ds.sizes[d] for d in self.dims)
        self.n = int(np.prod(self.shape)) if self.shape else 1
        self.u = np.asarray(profile.transpose(*self.dims, "y").values, float).reshape(self.n, -1)
        self.order = np.argsort(np.asarray(ds["y"].values, float), kind="stable")
        like = profile.isel(y=0, drop=True)

        def per_entry(name, source=None):
            source = source or name
            if source not in ds.variables:
                return np.full(self.n, np.nan)
            values = ds[source].broadcast_like(like).transpose(*self.dims).values
            return np.asarray(values, float).reshape(self.n)

        self.status = per_entry(f"velocity_status{suffix}")
        self.has_status = f"velocity_status{suffix}" in ds.variables
        self.ratio = per_entry(f"ratio_full{suffix}")
        self.C = per_entry(f"C_at_ratio_full{suffix}")
        self.has_C = f"C_at_ratio_full{suffix}" in ds.variables
        self.l2 = per_entry(f"u_l2_error{suffix}")
        self.y_m = per_entry("y_m")
        if key == "numerical":
            self.eta = per_entry("eta_bvp")
        else:  # the scene's eta: an axis, a per-theta value of [material], or eta = "bvp"
            self.eta = per_entry("eta" if "eta" in ds.variables else "eta_bvp")
        self.index = list(np.ndindex(*self.shape)) if self.shape else [()]
        self.values = {d: np.asarray(ds[d].values, float) if d in ds.coords else
                       np.arange(ds.sizes[d], dtype=float) for d in self.dims}
        self.varying = [d for d in self.dims if ds.sizes[d] > 1]
        self.fixed = [d for d in self.dims if ds.sizes[d] == 1 and d in ds.coords]

    def label(self, k):
        """``$\\theta$ = 21$^\\circ$, $\\ell^*$ = 0.1`` of entry k (its varying axes)."""
        parts = [name_value(d, self.values[d][i], self.values[d])
                 for d, i in zip(self.dims, self.index[k]) if d in self.varying]
        return ", ".join(parts) or "the file's entry"

    def fixed_label(self):
        return ", ".join(name_value(d, self.values[d][0]) for d in self.fixed)

    def reason(self, k):
        """Why entry k has no monotone full profile ('' if it has one)."""
        code = self.status[k]
        if self.has_status and np.isfinite(code) and int(code) == Status.FLOW_REVERSAL:
            return "flow reversal"
        if np.isfinite(self.ratio[k]) and np.all(np.isfinite(self.u[k])):
            return ""
        if self.has_status and np.isfinite(code) and int(code) not in ANALYTIC_DRAWN:
            return status_words([int(code)]).replace("_", " ")
        return "no profile"

    def analytic(self, k, y):
        """``((heights, u/u(1) of (12)), why not)`` of entry k at the full model's ratio."""
        if not self.has_C:
            return None, "(12) not in the file"
        code = self.status[k]
        if self.has_status and np.isfinite(code) and int(code) not in ANALYTIC_DRAWN:
            return None, status_words([int(code)]).replace("_", " ")
        if not np.isfinite(self.C[k]):
            return None, "no C"
        heights = analytic_heights(y, self.y_m[k])
        profile = analytic_profile(heights, self.C[k], self.eta[k], self.y_m[k],
                                   self.ratio[k])
        if profile is None:
            return None, "not resolved"
        return (heights, profile), ""


def analytic_heights(y, y_m):
    """The heights (12) is drawn at: the file's ``y``, 101 uniform points, and points
    clustered geometrically (down to 1e-7) above the base and below ``y_m``, where (12)'s
    boundary layers lie (width ~ 20 / C above the base: 1e-4 at C = 2e5)."""
    parts = [np.asarray(y, float), np.linspace(0.0, 1.0, 101),
             np.geomspace(1e-7, 0.2, 60)]
    if 0.0 < y_m < 1.0:
        parts.append(y_m - np.geomspace(1e-7, 0.5 * y_m, 60))
    return np.unique(np.clip(np.concatenate(parts), 0.0, 1.0))


def analytic_profile(y, C, eta, y_m, ratio):
    """u/u(1) of (12) at ``(C, eta, y_m, ratio)`` on the ascending ``y``; None if unresolved.

    :func:`~granflow_cli.model.velocity.u_profile` up to ``C_LAYER``,
    :func:`~granflow_cli.model.full_velocity.u12_layers` above (and either where the other
    gives no number), as the comparison of the sweep does.
    """
    from granflow_cli.model.full_velocity import C_LAYER, u12_layers
    from granflow_cli.model.velocity import u_profile

    y = np.asarray(y, float)
    ends = np.append(y, 1.0)
    methods = [lambda: u_profile(ends, C, eta, y_m, ratio=ratio),
               lambda: u12_layers(ends, C, eta, y_m, ratio)]
    if C > C_LAYER:
        methods.reverse()
    for method in methods:
        with np.errstate(all="ignore"):
            u = np.asarray(method(), float)
        if np.all(np.isfinite(u)) and u[-1] != 0.0:
            return u[:-1] / u[-1]
    return None


@styled
def figure_u_full(ds):
    """The full model's u/u(1) and (12) at the ratio it implies, on each phi of the file.

    Panel (a): on the asymptotic phi (7), per (theta or y_m, eta): ``u_full_normalized``
    (solid) and (12) at ``ratio_full`` (dashed, evaluated here at ``C_at_ratio_full``).
    Panel (b), where the file has the numerical phi: per (theta[, l*]),
    ``u_full_bvp_normalized`` and (12) at ``eta_bvp``, ``ratio_full_bvp``.  Legend entries
    carry the file's ``u_l2_error`` (``u_l2_error_bvp``).  Flagged entries (flow reversal,
    no solution; (12) without a root at the ratio or not resolved) are named in the title,
    not drawn.

    Parameters
    ----------
    ds : xarray.Dataset -- from ``granflow sweep`` with ``[velocity] model = "full"`` or
        ``"both"``

    Returns
    -------
    matplotlib.figure.Figure
    """
    require_any(ds, "u_full", ("u_full_normalized", "u_full_bvp_normalized"), hint=_HINT)
    require_profiles(ds, "u_full")
    sides = []
    if "u_full_normalized" in ds.variables:
        sides.append(_Side(ds, "asymptotic", r"on the asymptotic $\phi$ (7)"))
    if "u_full_bvp_normalized" in ds.variables:
        sides.append(_Side(ds, "numerical", r"on the numerical $\phi$"))
    for side in sides:
        if "y" not in ds[f"u_full{'_bvp' if side.key == 'numerical' else ''}_normalized"].dims:
            raise FigureDataError("--figure", "u_full", "the file's full-model profiles have "
                                  "no y dimension")
    y = np.asarray(ds["y"].values, float)
    y = y[np.argsort(y, kind="stable")]
    plans = [_plan(side, y, "(a)" if n == 0 else "(b)") for n, side in enumerate(sides)]
    width = TEXT_WIDTH if len(sides) > 1 else 4.4
    notes = [wrap_parts(parts, int(CHARS_PER_INCH * width))
             for plan in plans for parts in plan["notes"]]
    title = r"the full model's velocity against (12) at the ratio it implies, $u^*/u^*(1)$"
    if notes:
        title += "\n" + "\n".join(notes)
    rows = max(len(plan["shown"]) for plan in plans)
    legend_height = 0.3 + 0.125 * rows
    fig, grid = new_figure(ncols=len(sides), nrows=2, width=width,
                           height=3.0 + legend_height + 0.14 * title.count("\n"),
                           gridspec_kw={"height_ratios": [3.0, legend_height]})
    grid = np.asarray(grid).reshape(2, len(sides))
    for ax in grid[0, 1:]:  # one height axis for the panels side by side
        ax.sharey(grid[0, 0])
    for n, (side, plan) in enumerate(zip(sides, plans)):
        ax, key = grid[0, n], grid[1, n]
        _draw(ax, side, plan, y)
        ax.set_xlabel(r"normalised velocity $u^*/u^*(1)$ [-]")
        _legend_below(ax, key)
    grid[0, 0].set_ylabel(r"height above the base $y^*$ [-]")
    fig.legend(handles=[Line2D([], [], color="0.2", label="full model (4b)"),
                        Line2D([], [], color="0.2", linestyle="--",
                               label="(12) at the full model's ratio")],
               loc="outside lower center", ncols=2, fontsize=7.5)
    fig.suptitle(title, fontsize=8)
    return fig


def _plan(side, y, letter):
    """What one phi's panel draws: the entries shown, (12) of each, and the title's notes.

    ``y`` ascending.  Returns a dict: ``shown`` (entry indices), ``analytic`` (entry ->
    u/u(1) of (12) or None), ``notes`` (lists of parts), ``letter``.
    """
    reasons = [side.reason(k) for k in range(side.n)]
    drawable = [k for k in range(side.n) if not reasons[k]]
    shown = [drawable[i] for i in evenly_spaced(len(drawable), MAX_CURVES)]
    not_drawn, analytic_missing, outer, analytic = {}, {}, [], {}
    for k in range(side.n):
        if reasons[k]:
            not_drawn.setdefault(reasons[k], []).append(side.label(k))
    for k in shown:
        analytic[k], why = side.analytic(k, y)
        if analytic[k] is None:
            analytic_missing.setdefault(why, []).append(side.label(k))
        elif side.has_status and int(side.status[k]) == Status.OUTER_NOT_MONOTONE:
            outer.append(side.label(k))
    notes = []
    if len(shown) < len(drawable):
        notes.append([f"{letter} showing {len(shown)} of {len(drawable)} entries, evenly "
                      "spaced (--sel picks others)"])
    for why, labels in not_drawn.items():
        notes.append(_listed(f"{letter} not drawn ({why})", labels))
    for why, labels in analytic_missing.items():
        notes.append(_listed(f"{letter} (12) not drawn ({why})", labels))
    if outer:
        notes.append(_listed(f"{letter} (12) drawn though $\\eta L \\geq \\pi$ (its outer $u'$ "
                             "changes sign)", outer))
    return {"shown": shown, "analytic": analytic, "notes": notes, "letter": letter}


def _draw(ax, side, plan, y):
    """Draw the planned entries of one phi on ``ax``: full solid, (12) dashed, y_m dotted."""
    x_all = []
    order = side.order
    for c, k in enumerate(plan["shown"]):
        color = f"C{c % 10}"
        label = side.label(k)
        if np.isfinite(side.l2[k]):
            label += f": $L^2$ = {side.l2[k]:.3g}"
        full = side.u[k][order]
        ax.plot(full, y, color=color, label=label)
        x_all.append(full)
        if plan["analytic"][k] is not None:
            heights, analytic = plan["analytic"][k]
            ax.plot(analytic, heights, color=color, linestyle="--", label="_nolegend_")
            x_all.append(analytic)
    y_ms = sorted({round(float(side.y_m[k]), 12) for k in plan["shown"]
                   if 0 < side.y_m[k] < 1})
    for value in y_ms:
        ax.axhline(value, color="0.45", linestyle=":", linewidth=0.9)
    if len(y_ms) == 1:
        ax.text(0.02, y_ms[0] + 0.01, f"$y^*_m$ = {y_ms[0]:.3g}", fontsize=7, color="0.3",
                va="bottom", transform=ax.get_yaxis_transform())
    _limits(ax, x_all)
    fixed = side.fixed_label()
    ax.set_title(f"{plan['letter']} {side.title}" + (f"\n{fixed}" if fixed else ""),
                 loc="left", fontsize=8)
    if not plan["shown"]:
        ax.text(0.5, 0.5, "no monotone full-model profile", transform=ax.transAxes,
                ha="center", va="center", fontsize=7, color="0.25")


def _legend_below(ax, key):
    """The entries of panel ``ax`` in the blank axes ``key`` below it (profiles cross
    every corner of a panel, so no legend fits inside)."""
    key.axis("off")
    key.set_label("<legend>")
    handles = [line for line in ax.get_lines() if not line.get_label().startswith("_")]
    if handles:
        key.legend(handles=handles, loc="upper left", bbox_to_anchor=(0.0, 1.0),
                   fontsize=6.5, borderaxespad=0.0)


def _listed(head, labels):
    """The parts of one note: ``head: first``, then the other entries (or a count)."""
    if len(labels) <= MAX_LISTED:
        return [f"{head}: {labels[0]}", *labels[1:]]
    return [f"{head}: {len(labels)} entries"]


def _limits(ax, profiles):
    """u/u(1) from 0 (or the least value drawn) to a little beyond 1 (or the largest)."""
    finite = [p[np.isfinite(p)] for p in profiles if np.any(np.isfinite(p))]
    low, high = 0.0, 1.02
    if finite:
        values = np.concatenate(finite)
        low = min(low, float(values.min()) - 0.02)
        high = max(high, 1.02 * float(values.max()))
    if not (math.isfinite(low) and math.isfinite(high)):
        low, high = 0.0, 1.02
    ax.set_xlim(low, high)
    ax.set_ylim(0.0, 1.0)
