"""Per-point status codes shared by every layer (physics, BVP, sweep, files).

Physics functions return these codes as integer arrays rather than raising: a point
without a solution is a status with a message, never an exception (the
``scipy.integrate.solve_bvp`` habit).  The dataset writes them as a CF flag variable
(``flag_values`` / ``flag_meanings``) built from :data:`FLAG_MEANINGS`.
"""

from enum import IntEnum
from types import SimpleNamespace

import numpy as np


class Status(IntEnum):
    """Outcome of one sweep point or one solve.  ``0`` is the only fully valid value."""

    VALID = 0
    #: C was found, but ``|d ln C / d ln|R||`` is large: C has only a few digits.
    VALID_ILL_CONDITIONED = 1
    #: ``phi_bar >= phi_max`` (theta below 18.078 deg with the paper's fits): y_m >= 1.
    NO_COMPRESSIBLE_SOLUTION = 2
    #: ``y_m <= 0`` (``2 phi_bar <= phi_max``): no inner region.
    Y_M_OUT_OF_RANGE = 3
    #: eta by (10b) undefined: ``tan theta <= mu_s`` or a non-positive radicand.
    ETA_UNDEFINED = 4
    #: no real C solves (13) for this ratio (e.g. ratio beyond the small-C limit R0).
    NO_ROOT = 5
    #: the root finder did not converge.
    ROOT_NOT_CONVERGED = 6
    #: the numerical phi solve did not converge (solve_bvp status != 0).
    BVP_NOT_CONVERGED = 7
    #: the numerical phi solve converged to an unphysical branch (phi outside
    #: (0, phi_max), non-monotone, or wrong mass).
    BVP_INVALID = 8
    #: fixed_alpha mode: alpha* below the threshold alpha*_c(l*), no solution.
    BVP_BELOW_THRESHOLD = 9
    #: the task computing this point raised; the error text is in the diagnostics.
    TASK_ERROR = 10
    #: not computed (the variable was not requested, or the point was skipped).
    NOT_COMPUTED = 11
    #: C was found, but u(y) could not be resolved: C is beyond the inner quadrature's
    #: reach (above ~2e5, only within ~1e-4 of eta L = pi).
    U_NOT_RESOLVED = 12
    #: full model (4b): u' reaches zero inside (0, 1), a flow reversal; the depth of the
    #: first zero is kept, the ratio of a reversing flow is NaN (docs/model.md section 7).
    FLOW_REVERSAL = 13
    #: (12) has no real C at the ratio the full model implies (ratio_full beyond R0).
    NO_ROOT_AT_RATIO_FULL = 14
    #: (12) at eta L >= pi: its outer u' changes sign, so (12) is not a monotone profile;
    #: C and the L2 difference are kept when they exist.
    OUTER_NOT_MONOTONE = 15
    #: a profile that cannot be resolved in float64 (e.g. C of (12) so large that its
    #: boundary layers are thinner than the float64 spacing of y).
    NOT_RESOLVED = 16
    #: the full-velocity integration did not converge (step size underflow or a
    #: non-finite state).
    NOT_CONVERGED = 17
    #: full model (4b): u' > 0 in (0, 1), a monotone flow (a meaning of the flow-regime
    #: flags only: whether (12) agrees with it is the velocity status's business).
    MONOTONE = 18


#: CF ``flag_meanings`` words, one per :class:`Status` value, in value order.
FLAG_MEANINGS = tuple(s.name.lower() for s in Status)
FLAG_VALUES = np.array([int(s) for s in Status], dtype=np.int8)

#: Human-readable explanation per status, for messages and ``granflow info``.
MESSAGES = {
    Status.VALID: "valid",
    Status.VALID_ILL_CONDITIONED: "valid, but C is ill-conditioned (few significant digits)",
    Status.NO_COMPRESSIBLE_SOLUTION: "phi_bar >= phi_max: no compressible solution (y_m >= 1)",
    Status.Y_M_OUT_OF_RANGE: "y_m <= 0: no inner region",
    Status.ETA_UNDEFINED: "eta (10b) undefined: tan(theta) <= mu_s or radicand <= 0",
    Status.NO_ROOT: "no real C solves (13) for this ratio",
    Status.ROOT_NOT_CONVERGED: "root finder for C did not converge",
    Status.BVP_NOT_CONVERGED: "numerical phi solve did not converge",
    Status.BVP_INVALID: "numerical phi solve converged to an unphysical branch",
    Status.BVP_BELOW_THRESHOLD: "fixed alpha* below the threshold alpha*_c(l*): no solution",
    Status.TASK_ERROR: "the task raised an exception",
    Status.NOT_COMPUTED: "not computed",
    Status.U_NOT_RESOLVED: "C found but u(y) not resolved (C too large, eta L within ~1e-4 of pi)",
    Status.FLOW_REVERSAL: "full model: u' changes sign inside the layer (flow reversal); "
                          "ratio undefined",
    Status.NO_ROOT_AT_RATIO_FULL: "no real C solves (13) at the ratio of the full model",
    Status.OUTER_NOT_MONOTONE: "eta L >= pi: the outer u' of (12) changes sign",
    Status.NOT_RESOLVED: "profile not resolved in float64",
    Status.NOT_CONVERGED: "full-velocity integration did not converge",
    Status.MONOTONE: "full model: u' > 0 in (0, 1), a monotone flow",
}

#: Each status's code as a plain int, for numpy: an IntEnum member in an array operation
#: costs ~3 us (numpy converts it as an object), an int ~0.3 us (the helpers below and
#: closures' were ~50 us of each numerical (theta, l*) entry of a sweep).
CODE = SimpleNamespace(**{status.name: int(status) for status in Status})

#: The meanings of the flow-regime flags (``flow_regime``, ``flow_regime_bvp``): the full
#: model's own outcome, whatever (12) makes of it.
REGIMES = (Status.NOT_COMPUTED, Status.FLOW_REVERSAL, Status.NOT_RESOLVED,
           Status.NOT_CONVERGED, Status.MONOTONE)


def flow_regime(full_status, ratio):
    """The flow regime of the full model (4b) from its own solve: ``full_status`` (VALID for
    a monotone flow, FLOW_REVERSAL, NOT_CONVERGED, or the reason no flow was solved) and
    the ``ratio`` u'(0)/u''(1) it implies.  A monotone flow whose ratio is not finite in
    float64 is NOT_RESOLVED; an entry without a solve is NOT_COMPUTED (its velocity
    status says why).  Arrays of the shape of ``full_status``, int8."""
    full_status = np.asarray(full_status)
    finite = np.isfinite(np.asarray(ratio, dtype=np.float64))
    out = np.full(full_status.shape, CODE.NOT_COMPUTED, dtype=np.int8)
    solved = full_status == CODE.VALID
    out[solved & finite] = CODE.MONOTONE
    out[solved & ~finite] = CODE.NOT_RESOLVED
    for kept in (CODE.FLOW_REVERSAL, CODE.NOT_CONVERGED, CODE.NOT_RESOLVED):
        out[full_status == kept] = kept
    return out


def is_usable(status):
    """True where a status carries a number (valid or valid but ill-conditioned)."""
    status = np.asarray(status)
    return (status == CODE.VALID) | (status == CODE.VALID_ILL_CONDITIONED)
