r"""An accuracy target for C of (13) and u of (12): the float64 solve with its bounds, and
the entries whose bound exceeds the target redone by the next method, mpmath.

For each point: :func:`~granflow_cli.model.ratio.solve_c` at the target (its Newton stop)
gives C and ``C_error_bound``; :func:`~granflow_cli.model.velocity.u_profile_bounded` (its
panels) u and ``u_error_bound``.  Where a bound exceeds rtol, that entry alone is solved
again by :mod:`~granflow_cli.model.reference`: C by Newton in mpmath from the float64 root
at ``REFERENCE_DPS`` digits plus those the conditioning costs, u by the closed form of
docs/model.md 4.4.  Rounded to float64, those are good to the rounding of the result, and
their bound says so.  An entry that the reference cannot redo (its Newton failed, or C
above ``REFERENCE_C_MAX``, where the closed form takes minutes) keeps its float64 value
and bound, and is flagged ``NOT_RESOLVED`` with the reason (:func:`resolve_points`).

Pure functions on numpy arrays and mpmath numbers.
"""

import math

import numpy as np

from .ratio import solve_c
from .status import Status, is_usable
from .velocity import u_profile, u_profile_bounded

#: Digits of the mpmath redo, before those that C's conditioning costs.
REFERENCE_DPS = 30
#: Above this C the mpmath closed form of u takes seconds to minutes per profile (its
#: hypergeometric and E_K series grow like C): such entries are not redone.
REFERENCE_C_MAX = 200.0
#: The rounding of a correctly rounded float64 result, relative (unit roundoff, twice).
_ROUNDED = float(np.finfo(float).eps)


def reference_dps(sensitivity):
    """Digits of the mpmath redo of a C whose ``d ln C / d ln|R|`` is ``sensitivity``:
    :data:`REFERENCE_DPS` plus the digits the conditioning amplifies away."""
    k = abs(float(sensitivity)) if np.isfinite(sensitivity) else 1e30
    return REFERENCE_DPS + int(math.ceil(math.log10(1.0 + k)))


def c_reference(eta, y_m, ratio, C, sensitivity):
    """C of (13) redone in mpmath from the float64 root ``C``: ``(C_mp, bound)``, or
    ``(None, reason)`` when Newton in mpmath fails or lands on another root (over 1e-3
    away: the float64 bracket was the better guide)."""
    from .reference import solve_c_mp  # start-up time: mpmath, for the rare redo only

    dps = reference_dps(sensitivity)
    root = solve_c_mp(eta, y_m, ratio, C0=float(C), dps=dps)
    if not (math.isfinite(float(root)) and abs(float(root) / float(C) - 1) < 1e-3):
        return None, f"mpmath Newton at {dps} digits from C = {float(C):.17g} did not converge"
    return root, _ROUNDED


def u_reference(y, C_mp, eta, y_m, gamma_s_prime, ratio):
    """u of (12) by the mpmath closed form at the exact ``C_mp``: ``(u, bound)`` with the
    bound the rounding of each value to float64, relative to |u(1)|."""
    from .reference import u_profile_mp  # start-up time: mpmath, for the rare redo only

    u = u_profile_mp(y, C_mp, eta, y_m, gamma_s_prime, dps=REFERENCE_DPS, ratio=ratio)
    return u, _ROUNDED * float(np.max(np.abs(u))) / abs(float(u[-1]))


def resolve_points(y, eta, y_m, ratio, gamma_s_prime, rtol, computes_u=True,
                   u_bound=True):
    """C (and u) of (13), (12) for N points with their bounds, held to ``rtol``.

    Parameters
    ----------
    y : ndarray (n_y,) -- grid ending at 1 [1]
    eta, y_m, ratio : ndarray (N,) -- the points [1]
    gamma_s_prime : float or ndarray (N,) -- u''(1) [1]
    rtol : float or None -- the accuracy wanted; None: today's settings and no redo, the
        bounds only
    computes_u : bool -- u and its bound too
    u_bound : bool -- u's bound (with rtol always); False and rtol None: u is
        :func:`~granflow_cli.model.velocity.u_profile`'s alone, and its bound NaN

    Returns
    -------
    dict -- ``solution`` (the :class:`~granflow_cli.model.ratio.CSolution`, its C and
    status updated), ``C``, ``C_error_bound``, ``status``, and with u ``u`` (N, n_y),
    ``u_error_bound``; ``redone`` (N,) bool: redone in mpmath; ``reasons``: {index: text}
    of the entries flagged NOT_RESOLVED.
    """
    eta, y_m, ratio = (np.asarray(v, float) for v in (eta, y_m, ratio))
    g = np.broadcast_to(np.asarray(gamma_s_prime, float), ratio.shape)
    sol = solve_c(eta, y_m, ratio, rtol=rtol)
    C, c_bound = sol.C.copy(), sol.error_bound.copy()
    status = sol.status.copy()
    usable = is_usable(status)
    out = {"solution": sol, "C": C, "C_error_bound": c_bound, "status": status,
           "redone": np.zeros(ratio.shape, bool), "reasons": {}}
    if computes_u:
        u = np.full(ratio.shape + (y.size,), np.nan)
        bound = np.full(ratio.shape, np.nan)
        if usable.any() and (u_bound or rtol is not None):
            with np.errstate(all="ignore"):
                u[usable], bound[usable] = u_profile_bounded(
                    y, C[usable], eta[usable], y_m[usable], g[usable], ratio[usable],
                    c_bound[usable], rtol)
        elif usable.any():
            with np.errstate(all="ignore"):
                u[usable] = u_profile(y, C[usable], eta[usable], y_m[usable], g[usable],
                                      ratio=ratio[usable])
        out["u"], out["u_error_bound"] = u, bound
    if rtol is None:
        return out
    over = usable & ((c_bound > rtol) | ((out["u_error_bound"] > rtol) if computes_u
                                         else False))
    for i in np.flatnonzero(over):
        reason = _redo(i, y, eta, y_m, ratio, g, rtol, out, computes_u)
        if reason is not None:
            status[i] = Status.NOT_RESOLVED
            out["reasons"][int(i)] = reason
    return out


def _redo(i, y, eta, y_m, ratio, g, rtol, out, computes_u):
    """Entry ``i`` by mpmath, in place in ``out``; the reason it stays above rtol, or None.

    C is redone (cheap at any C); u only where its own bound is above rtol (its bound
    already carries C's error), and not above REFERENCE_C_MAX."""
    C, c_bound = out["C"], out["C_error_bound"]
    redo_u = computes_u and not out["u_error_bound"][i] <= rtol
    if redo_u and C[i] > REFERENCE_C_MAX:
        return (f"u's error bound {out['u_error_bound'][i]:.3g} is above rtol = {rtol:g} "
                f"and C = {C[i]:.6g} is above {REFERENCE_C_MAX:g}, where the mpmath closed "
                "form of u is not tried")
    C_mp, bound = c_reference(eta[i], y_m[i], ratio[i], C[i], out["solution"].sensitivity[i])
    if C_mp is None:
        return f"error bound above rtol = {rtol:g}; {bound}"
    out["redone"][i] = True
    C[i], c_bound[i] = float(C_mp), bound
    if redo_u:
        out["u"][i], out["u_error_bound"][i] = u_reference(y, C_mp, eta[i], y_m[i], g[i],
                                                           ratio[i])
        if not out["u_error_bound"][i] <= rtol:
            return (f"u's bound {out['u_error_bound'][i]:.3g} after mpmath is above rtol = "
                    f"{rtol:g} (u(1) near 0)")
    return None


def resolve_ratio_full(eta, y_m, ratio, bound, rtol):
    """ratio_full of the closed form on (7) held to ``rtol``: the entries whose bound
    (:func:`~granflow_cli.model.full_velocity.ratio_error_bound`) exceeds it redone by the
    mpmath series (:func:`~granflow_cli.model.reference_full.ratio_full_mp`), in place.
    Returns the indices redone."""
    if rtol is None:
        return np.empty(0, int)
    redo = np.flatnonzero(np.isfinite(ratio) & (bound > rtol))
    if redo.size:
        from .reference_full import ratio_full_mp  # start-up time: mpmath, rarely needed
    for i in redo:
        ratio[i] = float(ratio_full_mp(float(eta[i]), float(y_m[i]), dps=REFERENCE_DPS))
        bound[i] = _ROUNDED
    return redo
