r"""Velocity of the full model (4b) on a numerical phi: :func:`solve_full_velocity`.

Physics (docs/model.md section 7).  With ``w = u'`` and (1a) at ``gamma_dot = |w|``, the
shear stress is ``sigma = mu_s sgn(w) p_c - mu_s l*^2 Pi(phi) w''/|w|`` and (3b) integrates
to ``sigma(y) = sigma(1) + tan(theta) M(y)``, ``M = int_y^1 phi dy = p_c - p_c(1)``.

* Surface.  ``Q = Pi w''/w`` must vanish at ``y = 1`` (else ``y = 1`` is a regular
  singular point and ``u''(1)`` is not finite), so ``sigma(1) = mu_s sgn(w) p_c(1)``.  In
  regular mode ``p_c(1) = 0``: the surface is traction-free.  In fixed_alpha mode above the
  threshold ``p_c(1) = P > 0``; ``surface="finite_curvature"`` (the default) keeps
  ``Q(1) = 0`` and a finite ``u''(1)``, and leaves the surface shear traction ``mu_s P``
  (reported); ``surface="traction_free"`` would force ``u''(1) = 0``, so the ratio is
  undefined and nothing is solved (status NOT_COMPUTED).
* Where ``w > 0`` the P terms cancel and
  ``w'' + k^2 w = 0``, ``k^2 = kappa M/Pi``, ``kappa = (tan theta - mu_s)/(mu_s l*^2)``,
  with ``w(1) = 0``, ``w'(1) = gamma_s'``: an initial-value problem from the surface.
* Where ``w < 0`` the sign of the p_c term flips:
  ``w'' = [kappa_- M/Pi + 2P/(l*^2 Pi)] w``, ``kappa_- = (tan theta + mu_s)/(mu_s l*^2)``
  (exponential, no further zero).  ``w``, ``w'`` and ``sigma`` are continuous at the zero.
  A profile whose u' reaches zero inside (0, 1) is a flow reversal: status FLOW_REVERSAL,
  ``first_zero`` its depth, ``ratio`` NaN; u is the continuation on the w < 0 branch.

``k^2 = kappa exp(ln(M/Pi))`` is taken straight from the phi solver's third state (its C1
piecewise-cubic PPoly in ``t = ln(1 - y)``), never from separately interpolated phi and
p_c (0/0 at the surface, cancellation in the plateau).

Methods.

* ``"collocation"`` (the default): compiled (:mod:`granflow_cli.bvp.kernels`).  The same
  state in ``t = ln s`` by Hermite-Simpson on sub-steps of the phi mesh while w > 0;
  from the first zero, the w < 0 branch in the form ``(sigma = W/V, ln|V|, U/V)``, which
  is regular at the zero (V < 0 there), by 3-stage Radau IIA (order 5, L-stable) on a
  few sub-steps an interval, after a transient that resolves sigma's relaxation to
  ``~1/(s k_-)``: its steps follow how the coefficient varies, not its size
  (docs/bvp.md section 10).
* ``"fast"``: ``t = ln s``, ``s = 1 - y``, state ``(w, s dw/ds, int_0^s w ds)``:
  ``w_t = v``, ``v_t = v -+ s^2 k^2 w``, ``U_t = s w``, started at the solver's smallest
  ``s0`` from the series ``w = s - k^2(1) s^3/6``, integrated by DOP853 (the Dormand-Prince
  8(5,3) pair and 7th-order dense output of Hairer's DOP853, scipy's coefficients) in a
  scalar stepper written for this 3-state system, with the error measured against
  ``rtol * max(|y|, running max |y|)`` per component (an oscillation's relative error at
  its own zeros is meaningless); the first zero of w is located on the dense output.
  Past it, a few steps of the w < 0 branch in the same form, then its Riccati form
  ``(rho = v/w, ln|w|, U/w)``, in which the exponential growth (up to e^1500 at
  l* = 1e-3) is a log and nothing overflows; at ``max(rtol, 1e-10)``.
* ``"reference"``: the same equation in ``s`` (not t), in integral (Picard) form
  ``w(s) = w_a + w_a'(s - a) + int_a^s (s - r) c(r) w(r) dr`` collocated at
  ``N_CHEB = 24`` Chebyshev-Lobatto points on each panel of the phi solver's mesh
  (subdivided where ``k h > 1``) and solved directly per panel (a dense linear system,
  not an iteration), panels chained by their 3 x 3 transfer matrices; ``[0, s0]`` by the
  constant-k solution ``sin(k s)/k``.  It shares neither coordinate, nor state, nor
  integrator with the fast method.

Imports only numpy, scipy and granflow_cli.model.

Over 400 lines: two independent methods (the fast stepper and the Chebyshev reference)
of one equation, their surface start and reversal branch, and the comparison with (12).
"""

import bisect
import functools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from granflow_cli.model.closures import eta_from_material, matching_point
from granflow_cli.model.full_velocity import AnalyticComparison, compare_with_analytic
from granflow_cli.model.status import MESSAGES, Status

from . import kernels
from .equations import phi_from_xi

#: "collocation": the compiled Hermite-Simpson march on the phi mesh (the default with the
#: fast phi solver); "fast": DOP853 stepped in Python; "reference": piecewise Chebyshev.
METHODS = ("collocation", "fast", "reference")
SURFACES = ("finite_curvature", "traction_free")

#: Chebyshev-Lobatto points per panel of the reference method.
N_CHEB = 24
#: Reference panels are split until k h <= this (k from the larger branch coefficient).
REFERENCE_KH = 1.0
#: Collocation method: largest sqrt(s^2 k^2) h of a sub-step in t, and fewest sub-steps
#: per phi interval (docs/bvp.md section 10: the ratio falls at 4th order in the step).
COLLOCATION_KH = 0.05
COLLOCATION_SUBSTEPS = 6
#: The collocation method's ``dense.mesh`` keeps every MESH_EVERY-th point of its march
#: (10 sub-steps: sqrt(s^2 k^2) dt <= 0.5, where a 12-point Gauss rule is exact to
#: rounding for the profile), so that an L2 norm on it does not evaluate (12) 12 times
#: per sub-step.
MESH_EVERY = 10
#: ... and cuts each step of its w < 0 branch where ln|w| grows by this.
MESH_GROWTH = 0.5
#: Most steps of the fast method before it gives up (NOT_CONVERGED).
MAX_STEPS = 200_000


# --------------------------------------------------------------------------------------
# The coefficient k^2 from the phi solution
# --------------------------------------------------------------------------------------

class _Coefficient:
    """``s^2 k^2`` (w > 0 branch) and ``s^2 k_-^2`` (w < 0) as functions of ``t = ln s``.

    From the DensePhi's PPoly: ``ln(M/Pi)`` is its third state; for the surface-pressure
    term of the w < 0 branch, ``ln Pi = ln alpha* + 2 ln phi - 5 ln(phi_max - phi)`` from
    the first (the logit xi).  Beyond the last knot (t > 0) the cubic is extrapolated: only
    the DOP853 stages of the last step, within one step of t = 0, see it.
    """

    def __init__(self, dense, theta, mu_s):
        tan = math.tan(math.radians(theta))
        l2 = dense.l_star**2
        self.kappa = (tan - mu_s) / (mu_s * l2)
        self.kappa_minus = (tan + mu_s) / (mu_s * l2)
        self.pressure_term = 2.0 * dense.p_surface / l2      # 2P/l*^2, times 1/Pi
        self.dense = dense
        self.knots = dense.knots
        self.c_w = dense.c[:, :, 2]                              # ln(M/Pi): (4, m)
        self.c_xi = dense.c[:, :, 0]
        self._ln_phi_max = math.log(dense.phi_max)
        self._ln_alpha = math.log(dense.alpha_star)
        self._last = self.knots.size - 2
        self.ln_kappa = math.log(self.kappa) if self.kappa > 0 else -math.inf
        self.ln_kappa_minus = math.log(self.kappa_minus)

    # The scalar stepper's tables as Python lists, made on first use: the compiled method
    # never reads them (3 lists of a phi mesh: ~0.1 ms a solve)
    @functools.cached_property
    def _knots(self):
        return self.knots.tolist()

    @functools.cached_property
    def _cw(self):
        return [row.tolist() for row in self.c_w]

    @functools.cached_property
    def _cxi(self):
        return [row.tolist() for row in self.c_xi]

    def ln_m_over_pi(self, t):
        """ln(M/Pi) on an array of t."""
        t = np.asarray(t, float)
        i = np.clip(np.searchsorted(self.knots, t, side="right") - 1, 0, self.knots.size - 2)
        h = t - self.knots[i]
        c = self.c_w
        return ((c[0, i] * h + c[1, i]) * h + c[2, i]) * h + c[3, i]

    def _ln_pi(self, t):
        t = np.asarray(t, float)
        i = np.clip(np.searchsorted(self.knots, t, side="right") - 1, 0, self.knots.size - 2)
        h = t - self.knots[i]
        c = self.c_xi
        xi = ((c[0, i] * h + c[1, i]) * h + c[2, i]) * h + c[3, i]
        _, _, ln_phi, ln_e = phi_from_xi(xi, self.dense.phi_max)
        return math.log(self.dense.alpha_star) + 2.0 * ln_phi - 5.0 * ln_e

    def q(self, t, branch):
        """``s^2 k^2`` (branch +1) or ``s^2 k_-^2`` (branch -1) on an array of t."""
        lw = self.ln_m_over_pi(t) + 2.0 * np.asarray(t, float)
        if branch > 0:
            return np.exp(self.ln_kappa + lw)
        out = np.exp(self.ln_kappa_minus + lw)
        if self.pressure_term > 0.0:
            out = out + self.pressure_term * np.exp(2.0 * np.asarray(t, float) - self._ln_pi(t))
        return out

    def q_scalar_plus(self, t):
        """``s^2 k^2`` at one float t (the fast stepper's inner loop)."""
        i = bisect.bisect_right(self._knots, t) - 1
        i = 0 if i < 0 else (self._last if i > self._last else i)
        h = t - self._knots[i]
        c = self._cw
        return math.exp(self.ln_kappa + 2.0 * t
                        + ((c[0][i] * h + c[1][i]) * h + c[2][i]) * h + c[3][i])

    def q_scalar_minus(self, t):
        """``s^2 k_-^2`` at one float t."""
        i = bisect.bisect_right(self._knots, t) - 1
        i = 0 if i < 0 else (self._last if i > self._last else i)
        h = t - self._knots[i]
        c = self._cw
        lw = ((c[0][i] * h + c[1][i]) * h + c[2][i]) * h + c[3][i]
        out = math.exp(self.ln_kappa_minus + 2.0 * t + lw)
        if self.pressure_term > 0.0:
            c = self._cxi
            xi = ((c[0][i] * h + c[1][i]) * h + c[2][i]) * h + c[3][i]
            # ln phi = ln phi_max + ln sigmoid(xi), ln e = ln phi_max + ln sigmoid(-xi)
            ln_sig_p = -math.log1p(math.exp(-xi)) if xi > -30.0 else xi
            ln_sig_m = -math.log1p(math.exp(xi)) if xi < 30.0 else -xi
            ln_pi = self._ln_alpha - 3.0 * self._ln_phi_max + 2.0 * ln_sig_p - 5.0 * ln_sig_m
            out += self.pressure_term * math.exp(2.0 * t - ln_pi)
        return out


# --------------------------------------------------------------------------------------
# Fast method: DOP853 in t = ln s
# --------------------------------------------------------------------------------------

@functools.cache
def _tableau():
    """DOP853's coefficients (scipy's), as the stepper reads them: imported on the first
    DOP853 solve, since scipy.integrate costs start-up time that the default (compiled)
    method does not need."""
    from types import SimpleNamespace

    from scipy.integrate._ivp import dop853_coefficients as dop

    ns = dop.N_STAGES
    return SimpleNamespace(
        NS=ns, A=[row[:i].tolist() for i, row in enumerate(dop.A[:ns, :ns])],
        B=dop.B.tolist(), C=dop.C[:ns].tolist(), E3=dop.E3.tolist(), E5=dop.E5.tolist(),
        A_EXTRA=dop.A[ns + 1:], C_EXTRA=dop.C[ns + 1:], D=dop.D,
        N_STAGES_EXTENDED=dop.N_STAGES_EXTENDED, INTERPOLATOR_POWER=dop.INTERPOLATOR_POWER)


_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0
_EXPONENT = -1.0 / 8.0
#: Steps of the linear form after a first zero before the w < 0 branch switches to its
#: Riccati form (the log-derivative is singular at the zero itself).
N_LINEAR_AFTER_ZERO = 8
#: The w < 0 continuation of a reversing flow (Riccati form) runs at max(rtol, this): its
#: steps are accuracy-limited at about rho h = 0.17 at 1e-12 and twice as long at 1e-10,
#: while u(1) still agrees with the reference to ~1e-9 (docs/model.md 7.6).
REVERSED_RTOL_FLOOR = 1e-10


def _dot(a, k):
    return sum(map(float.__mul__, a, k))


class _Segment:
    """Accepted DOP853 steps of one system, with dense output (built on demand).

    ``kind`` "linear": state ``(w, v = s dw/ds, U)`` on the branch ``branch`` (+1: w > 0,
    -1: w < 0).  "riccati" (w < 0 branch only): ``(rho = v/w, ln|w|, Phi = U/w)`` with
    ``rho_t = rho + s^2 k_-^2 - rho^2``, ``(ln|w|)_t = rho``, ``Phi_t = s - rho Phi``: the
    exponential growth of w is carried in ``ln|w|``, so the steps are not limited by it
    (only by the stability of the decaying mode, about 3/rho) and nothing overflows.
    """

    def __init__(self, kind, branch, coef):
        self.kind, self.branch, self.coef = kind, branch, coef
        self.t_old, self.h, self.y_old, self.k = [], [], [], []
        self._F = None

    def append(self, t, h, y, K):
        self.t_old.append(t)
        self.h.append(h)
        self.y_old.append(y)
        self.k.append(K)
        self._F = None

    @property
    def t_end(self):
        return self.t_old[-1] + self.h[-1]

    def scalar_rhs(self):
        """The right-hand side for the stepper, on floats."""
        coef, exp = self.coef, math.exp
        qf = coef.q_scalar_plus if self.branch > 0 else coef.q_scalar_minus
        if self.kind == "riccati":
            def rhs(t, rho, lw, phi):
                return rho + qf(t) - rho * rho, rho, exp(t) - rho * phi
        else:
            sgn = float(self.branch)

            def rhs(t, w, v, U):
                return v, v - sgn * qf(t) * w, exp(t) * w
        return rhs

    def rhs_vec(self, t, Y):
        """The right-hand side on arrays: t (n,), Y (n, 3)."""
        q = self.coef.q(t, self.branch)
        a, b, c = Y[:, 0], Y[:, 1], Y[:, 2]
        if self.kind == "riccati":
            return np.stack((a + q - a * a, a, np.exp(t) - a * c), axis=1)
        return np.stack((b, b - self.branch * q * a, np.exp(t) * a), axis=1)

    def scales(self, rtol, y, yn, run, t):
        """Per-component error scales: relative to the running amplitude (linear form);
        rho relative, ln|w| absolute (relative error of w), Phi against s/rho (Riccati)."""
        if self.kind == "riccati":
            rho = max(abs(y[0]), abs(yn[0]), 1.0)
            return (rtol * rho, rtol, rtol * max(abs(y[2]), abs(yn[2]), math.exp(t) / rho))
        return tuple(rtol * max(abs(a), abs(b), r) for a, b, r in zip(y, yn, run))

    def dense(self):
        """F (n, 7, 3) of DOP853's dense output for every step (3 extra stages each)."""
        if self._F is not None:
            return self._F
        t = np.asarray(self.t_old)
        h = np.asarray(self.h)
        y = np.asarray(self.y_old)                                 # (n, 3)
        tab = _tableau()
        K = np.zeros((t.size, tab.N_STAGES_EXTENDED, 3))
        K[:, :tab.NS + 1] = np.asarray(self.k).transpose(0, 2, 1)     # stored as (3, 13)
        for s, (a, c) in enumerate(zip(tab.A_EXTRA, tab.C_EXTRA), start=tab.NS + 1):
            dy = np.einsum("nsk,s->nk", K[:, :s], a[:s]) * h[:, None]
            K[:, s] = self.rhs_vec(t + c * h, y + dy)
        f_old, f_new = K[:, 0], K[:, tab.NS]
        y_new = y + h[:, None] * np.einsum("nsk,s->nk", K[:, :tab.NS], np.asarray(tab.B))
        delta = y_new - y
        F = np.empty((t.size, tab.INTERPOLATOR_POWER, 3))
        F[:, 0] = delta
        F[:, 1] = h[:, None] * f_old - delta
        F[:, 2] = 2.0 * delta - h[:, None] * (f_new + f_old)
        F[:, 3:] = h[:, None, None] * np.einsum("ds,nsk->ndk", tab.D, K)
        self._F = F
        return F

    def evaluate(self, t):
        """The segment's own states (len(t), 3) at t (dense output)."""
        t = np.asarray(t, float)
        F = self.dense()
        t_old = np.asarray(self.t_old)
        h = np.asarray(self.h)
        j = np.clip(np.searchsorted(t_old, t, side="right") - 1, 0, t_old.size - 1)
        x = ((t - t_old[j]) / h[j])[:, None]
        y = np.zeros((t.size, 3))
        Fj = F[j]
        power = _tableau().INTERPOLATOR_POWER
        for i in range(power - 1, -1, -1):
            y += Fj[:, i]
            if (power - 1 - i) % 2 == 0:
                y *= x
            else:
                y *= 1.0 - x
        return y + np.asarray(self.y_old)[j]

    def wsU(self, t, log_scale):
        """``(w, dw/ds, U) e^{-log_scale}`` at t, shape (len(t), 3)."""
        raw = self.evaluate(t)
        s = np.exp(t)
        if self.kind == "riccati":
            w = -np.exp(raw[:, 1] - log_scale)
            return np.stack((w, raw[:, 0] * w / s, raw[:, 2] * w), axis=1)
        out = raw * math.exp(-log_scale)
        out[:, 1] /= s
        return out

    def step_points(self):
        return np.append(np.asarray(self.t_old), self.t_end)


def _dop853_segment(seg, t0, y0, t_end, rtol, h0, stats, stop_at_zero=False,
                    max_steps=MAX_STEPS):
    """Integrate ``seg``'s system from t0 towards t_end; returns (event, failure).

    event: ("zero", t_z, state) at the first sign change of w (``stop_at_zero``), or
    ("steps", t, state) after ``max_steps`` accepted steps, or None at t_end.  The error
    norm is DOP853's (err5 with the err3 correction, RMS over the components) with the
    per-component scales of :meth:`_Segment.scales`.
    """
    rhs = seg.scalar_rhs()
    t = t0
    a, b, c = y0
    f = rhs(t, a, b, c)
    stats["nfev"] += 1
    run = [abs(a), abs(b), abs(c)]
    h_abs = h0
    tab = _tableau()
    A, B, C, E3, E5, n_stages = tab.A, tab.B, tab.C, tab.E3, tab.E5, tab.NS
    n = 0
    while t < t_end:
        if n >= max_steps:
            return ("steps", t, (a, b, c)), None
        rejected = False
        while True:
            h = min(h_abs, t_end - t)
            if h <= 10.0 * abs(math.nextafter(t, math.inf) - t):
                return None, f"step size underflow at t = {t:.6g}"
            K0, K1, K2 = [f[0]], [f[1]], [f[2]]
            for s in range(1, n_stages):
                co = A[s]
                d0, d1, d2 = rhs(t + C[s] * h, a + h * _dot(co, K0), b + h * _dot(co, K1),
                                 c + h * _dot(co, K2))
                K0.append(d0)
                K1.append(d1)
                K2.append(d2)
            an = a + h * _dot(B, K0)
            bn = b + h * _dot(B, K1)
            cn = c + h * _dot(B, K2)
            fn = rhs(t + h, an, bn, cn)
            stats["nfev"] += n_stages
            K0.append(fn[0])
            K1.append(fn[1])
            K2.append(fn[2])
            sc = seg.scales(rtol, (a, b, c), (an, bn, cn), run, t)
            e5 = (_dot(E5, K0) / sc[0], _dot(E5, K1) / sc[1], _dot(E5, K2) / sc[2])
            e3 = (_dot(E3, K0) / sc[0], _dot(E3, K1) / sc[1], _dot(E3, K2) / sc[2])
            n5 = e5[0] ** 2 + e5[1] ** 2 + e5[2] ** 2
            n3 = e3[0] ** 2 + e3[1] ** 2 + e3[2] ** 2
            err = 0.0 if n5 == 0.0 and n3 == 0.0 else h * n5 / math.sqrt((n5 + 0.01 * n3) * 3.0)
            if not math.isfinite(err):
                return None, f"non-finite state at t = {t:.6g}"
            if err < 1.0:
                factor = _MAX_FACTOR if err == 0.0 else min(_MAX_FACTOR, _SAFETY * err**_EXPONENT)
                if rejected:
                    factor = min(1.0, factor)
                h_abs = h * factor
                break
            h_abs = h * max(_MIN_FACTOR, _SAFETY * err**_EXPONENT)
            rejected = True
            stats["n_rejected"] += 1
        seg.append(t, h, (a, b, c), (K0, K1, K2))
        n += 1
        stats["n_steps"] += 1
        if stop_at_zero and an <= 0.0 < a:
            from scipy.optimize import brentq   # DOP853's only (start-up time)

            tz = brentq(lambda tt: seg.evaluate(np.array([tt]))[0, 0], t, t + h,
                        xtol=1e-15, rtol=1e-15)
            return ("zero", tz, tuple(seg.evaluate(np.array([tz]))[0])), None
        t, a, b, c, f = t + h, an, bn, cn, fn
        run = [max(run[0], abs(a)), max(run[1], abs(b)), max(run[2], abs(c))]
    return None, None


def _fast(coef, s0, rtol):
    """DOP853 from s0 to the base: (segments, zero, failure, stats, k2(1)).

    Segments: the w > 0 branch (linear form) to the first zero or the base; after a zero,
    :data:`N_LINEAR_AFTER_ZERO` steps of the w < 0 branch in linear form (from w = 0 with
    w' continuous), then the rest in Riccati form at ``max(rtol, REVERSED_RTOL_FLOOR)``.
    """
    t0 = math.log(s0)
    k2 = coef.q_scalar_plus(t0) / s0**2
    y0 = (s0 - k2 * s0**3 / 6.0, s0 - k2 * s0**3 / 2.0, s0**2 / 2.0 - k2 * s0**4 / 24.0)
    stats = dict(nfev=0, n_steps=0, n_rejected=0)
    seg1 = _Segment("linear", 1, coef)
    event, failure = _dop853_segment(seg1, t0, y0, 0.0, rtol, 0.05, stats, stop_at_zero=True)
    segments, zero = [seg1], None
    if event is None or failure is not None:
        return segments, zero, failure, stats, k2
    _, tz, state = event
    zero = (tz, state)
    # the first segment ends with the step holding the zero (its dense output is used up
    # to tz only); w = 0 exactly there, v and U continuous
    seg2 = _Segment("linear", -1, coef)
    h0 = max(1e-3 * abs(seg1.h[-1]), 1e-12)
    event, failure = _dop853_segment(seg2, tz, (0.0, state[1], state[2]), 0.0, rtol, h0,
                                     stats, max_steps=N_LINEAR_AFTER_ZERO)
    segments.append(seg2)
    if event is None or failure is not None:
        return segments, zero, failure, stats, k2
    _, t1, (w1, v1, U1) = event
    seg3 = _Segment("riccati", -1, coef)
    _, failure = _dop853_segment(seg3, t1, (v1 / w1, math.log(-w1), U1 / w1), 0.0,
                                 max(rtol, REVERSED_RTOL_FLOOR), seg2.h[-1], stats)
    segments.append(seg3)
    return segments, zero, failure, stats, k2


class _FastStates:
    """``states(s, log_scale) -> (w, dw/ds, U) e^{-log_scale}`` of the fast method (a class,
    not a closure, so that a solution pickles); ``log_scale`` is ``ln|w(base)|`` of a
    Riccati segment (0 without one)."""

    def __init__(self, segments):
        self.used = [seg for seg in segments if seg.t_old]
        ends = [seg.t_end for seg in self.used[:-1]]
        if len(self.used) > 1:
            ends[0] = min(ends[0], self.used[1].t_old[0])   # the first zero
        self.ends = np.array(ends)
        last = self.used[-1]
        self.log_scale = (float(last.evaluate(np.array([0.0]))[0, 1])
                          if last.kind == "riccati" else 0.0)

    def __call__(self, s, log_scale=0.0):
        t = np.log(s)
        out = np.empty((s.size, 3))
        which = np.searchsorted(self.ends, t, side="left")
        for i, seg in enumerate(self.used):
            m = which == i
            if m.any():
                out[m] = seg.wsU(t[m], log_scale)
        return out


class DenseVelocity:
    """Continuous u(y), u'(y) and u/u(1) of a full-velocity solve (either method).

    ``u(y) = (-gamma_s') (U(1) - U(1 - y))`` with ``U(s) = int_0^s w ds`` and
    ``u'(y) = (-gamma_s') w(1 - y)``; below the solver's first point ``s0`` the series
    ``w = s - k^2(1) s^3/6``.  ``log_scale`` (``ln|w|`` at the base of a reversing flow's
    exponential branch) keeps u/u(1) finite where u itself exceeds float64; u and u' are
    NaN there.  Call it for u/u(1).
    """

    def __init__(self, states_at_s, s0, k2_surface, scale, log_scale, mesh):
        self._states_at_s = states_at_s
        self.s0 = float(s0)
        self.k2_surface = float(k2_surface)
        self.scale = float(scale)
        self.log_scale = float(log_scale)
        self._mesh = mesh

    @functools.cached_property
    def mesh(self):
        """y break points of the solve (its steps or panels and the phi solver's nodes),
        for L2 norms: made on first use (a sweep that compares with (12) at few entries
        does not pay for the others)."""
        mesh = self._mesh() if callable(self._mesh) else self._mesh
        return np.asarray(mesh, float)

    @functools.cached_property
    def U_total_scaled(self):
        """U(1) e^{-log_scale}: the u/u(1) scale."""
        return float(self._states(np.array([0.0]), self.log_scale)[0, 2])

    @property
    def log_abs_u_surface(self):
        """ln|u(1)|: finite also where u(1) exceeds float64 (a reversing flow's w < 0
        branch grows to ~e^1500 at l* = 1e-3); -inf where u(1) = 0 and NaN where it is
        NaN, never an exception (a bound made from it is then infinite or NaN)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return float(np.log(abs(self.scale)) + self.log_scale
                         + np.log(abs(self.U_total_scaled)))

    def _states(self, y, log_scale):
        compiled = getattr(self._states_at_s, "states_y", None)
        if compiled is not None:
            return compiled(np.asarray(y, float), log_scale, self.s0, self.k2_surface)
        y = np.asarray(y, float)
        s = np.clip(1.0 - y, 0.0, 1.0)
        out = np.empty((s.size, 3))
        tail = s < self.s0
        k2 = self.k2_surface
        st = s[tail]
        f = math.exp(-log_scale)
        out[tail, 0] = f * (st - k2 * st**3 / 6.0)
        out[tail, 1] = f * (1.0 - k2 * st**2 / 2.0)        # dw/ds
        out[tail, 2] = f * (st**2 / 2.0 - k2 * st**4 / 24.0)
        if (~tail).any():
            out[~tail] = self._states_at_s(s[~tail], log_scale)
        return out

    def _finite(self, v):
        return np.where(np.isfinite(v), v, np.nan)

    def u(self, y):
        """u(y) [1] at the solve's gamma_s' (NaN where it exceeds float64)."""
        y = np.ravel(y)
        with np.errstate(over="ignore", invalid="ignore"):
            st = self._states(np.append(y, 0.0), 0.0)[:, 2]
            return self._finite(self.scale * (st[-1] - st[:-1]))

    def du_dy(self, y):
        """u'(y) [1] (NaN where it exceeds float64)."""
        with np.errstate(over="ignore", invalid="ignore"):
            return self._finite(self.scale * self._states(np.ravel(y), 0.0)[:, 0])

    def __call__(self, y):
        """u(y)/u(1) [1]."""
        U = self._states(np.ravel(y), self.log_scale)[:, 2]
        return (self.U_total_scaled - U) / self.U_total_scaled

    def on_grid(self, y):
        """``(u, u/u(1), u', u(1), w(s = 1))`` on the heights y: the values of :meth:`u`,
        :meth:`__call__`, :meth:`du_dy` and the base slope, bit for bit, from one
        evaluation of the states per scale (six evaluations took ~0.3 ms a solve)."""
        y = np.ravel(y)
        with np.errstate(over="ignore", invalid="ignore"):
            st = self._states(np.concatenate((y, [1.0, 0.0])), 0.0)
            u_all = self._finite(self.scale * (st[-1, 2] - st[:-1, 2]))
            du_dy = self._finite(self.scale * st[:-2, 0])
        w_base = float(st[-1, 0])
        if self.log_scale == 0.0:
            scaled = st[np.r_[0:y.size, y.size + 1]]
        else:
            scaled = self._states(np.append(y, 0.0), self.log_scale)
        self.__dict__["U_total_scaled"] = total = float(scaled[-1, 2])
        normalized = (total - scaled[:-1, 2]) / total
        return u_all[:-1], normalized, du_dy, float(u_all[-1]), w_base


# --------------------------------------------------------------------------------------
# Collocation method: Hermite-Simpson on sub-steps of the phi mesh (compiled)
# --------------------------------------------------------------------------------------

def _collocation(coef, s0, kh_max=COLLOCATION_KH, min_substeps=COLLOCATION_SUBSTEPS):
    """(states, zero, failure, stats, k2(1)): the compiled march of
    :func:`granflow_cli.bvp.kernels.velocity_collocation` on the phi mesh."""
    t, y, logs, branch, q, t_zero, status, k2 = kernels.velocity_collocation(
        coef.dense.c, coef.knots, coef.ln_kappa, coef.ln_kappa_minus, coef.pressure_term,
        coef._ln_alpha, coef.dense.phi_max, float(s0), float(kh_max), int(min_substeps))
    stats = dict(nfev=0, n_steps=int(t.size - 1), n_rejected=0)
    zero = None
    if math.isfinite(t_zero):
        k = int(np.flatnonzero(branch == -2)[0])
        zero = (t_zero, tuple(y[k] * math.exp(logs[k])))
    failure = None
    if status == kernels.NOT_FINITE:
        failure = "a collocation step is not finite"
    elif status != kernels.OK:
        failure = "a step of the w < 0 branch did not converge"
    return _MarchStates(t, y, logs, q, branch), zero, failure, stats, float(k2)


class _MarchStates:
    """The states of the collocation method, ``(w, dw/ds, U) e^{-log_scale}`` at heights
    (:meth:`states_y`, which :class:`DenseVelocity` calls in place of a ``states(s,
    log_scale)``): through the march's points in t, the C1 cubics of W (slope V) and U
    (slope s W) on w > 0, of (W/V, ln|V|, U/V) on w < 0 (kernels.march_states)."""

    def __init__(self, t, y, logs, q, branch):
        self.t = t
        self.y = y
        self.logs = logs
        self.q = q
        self.branch = branch
        end = y[-1, 0]
        # the natural scale of a reversing flow: ln|w| at the base (0 otherwise)
        self.log_scale = (float(math.log(abs(end)) + logs[-1])
                          if branch[-1] != 1 and end != 0.0 else float(logs[-1]))

    def states_y(self, y, log_scale, s0, k2_surface):
        """The states at heights y, the surface series below s0 included, in one kernel
        (:meth:`DenseVelocity._states` in numpy: ~50 us a call)."""
        out = np.empty((y.size, 3))
        kernels.march_states_y(self.t, self.y, self.logs, self.q, self.branch, y,
                               float(log_scale), float(s0), float(k2_surface), out)
        return out

    def mesh_s(self, t_nodes):
        """s of the break points for L2 norms: every MESH_EVERY-th point of the w > 0
        march (sqrt(s^2 k^2) dt <= 0.5 between them), the w < 0 steps cut where ln|V|
        grows by MESH_GROWTH, and the phi nodes."""
        positive = self.branch != -1
        t_pos = self.t[positive][::MESH_EVERY]
        ends = np.flatnonzero(~positive)
        # ln|V| at both ends (a step's start may be the zero, stored in the linear form)
        grow = self.logs[ends] - self.logs[ends - 1] - np.log(np.abs(self.y[ends - 1, 1]))
        pieces = np.maximum(1, np.ceil(grow / MESH_GROWTH)).astype(np.int64)
        starts = self.t[ends - 1]
        steps = self.t[ends] - starts
        idx = np.repeat(np.arange(ends.size), pieces)
        within = np.arange(idx.size) - np.repeat(np.cumsum(pieces) - pieces, pieces) + 1
        t_neg = starts[idx] + steps[idx] * within / pieces[idx]
        return np.concatenate((np.exp(t_pos), np.exp(t_neg), np.exp(t_nodes)))


# --------------------------------------------------------------------------------------
# Reference method: Chebyshev collocation of the integral form, on the phi mesh panels
# --------------------------------------------------------------------------------------

_CHEB = -np.cos(np.pi * np.arange(N_CHEB) / (N_CHEB - 1))       # [-1, 1] ascending
_BARY_W = (-1.0) ** np.arange(N_CHEB) * np.where(
    (np.arange(N_CHEB) == 0) | (np.arange(N_CHEB) == N_CHEB - 1), 0.5, 1.0)


def _cumulative_matrix():
    """Q[i, j]: int_{-1}^{x_i} of the interpolant through the Chebyshev-Lobatto nodes."""
    from numpy.polynomial import chebyshev as ch
    V = ch.chebvander(_CHEB, N_CHEB - 1)
    coeffs = np.linalg.solve(V, np.eye(N_CHEB))
    return ch.chebval(_CHEB, ch.chebint(coeffs, lbnd=-1.0)).T


_QMAT = _cumulative_matrix()


def _panel_transfer(a, b, c):
    """Fundamental solutions on panels [a, b] (arrays, shape (P,)) of w'' = c w.

    ``c`` (P, N) at the nodes.  Returns W (P, N, 2) and Wp (P, N, 2), the values of w and
    dw/ds at the nodes for the starts (w, w') = (1, 0) and (0, 1), and Ui (P, N, 2), the
    cumulative integral of w from a.
    """
    half = 0.5 * (b - a)
    Q = half[:, None, None] * _QMAT                              # (P, N, N)
    S2 = Q @ Q
    M = np.eye(N_CHEB)[None] - S2 * c[:, None, :]
    rhs = np.stack((np.ones((a.size, N_CHEB)), half[:, None] * (1.0 + _CHEB)), axis=2)
    W = np.linalg.solve(M, rhs)
    Wp = np.einsum("pij,pjk->pik", Q, c[:, :, None] * W)
    Wp[:, :, 1] += 1.0
    Ui = np.einsum("pij,pjk->pik", Q, W)
    return W, Wp, Ui


class _ChebPanels:
    """Panels with node values of (w, dw/ds, U) times ``e^{-logs}`` per panel;
    evaluation by barycentric interpolation."""

    def __init__(self, a, b, vals, logs):
        self.a, self.b, self.vals, self.logs = a, b, vals, logs    # vals (P, N, 3)

    def evaluate(self, s, log_scale=0.0):
        j = np.clip(np.searchsorted(self.a, s, side="right") - 1, 0, self.a.size - 1)
        xs = (2.0 * s - self.a[j] - self.b[j]) / (self.b[j] - self.a[j])
        d = xs[:, None] - _CHEB[None, :]
        exact = d == 0.0
        q = _BARY_W / np.where(exact, 1.0, d)
        Wb = q / q.sum(axis=1, keepdims=True)
        hit = exact.any(axis=1)
        Wb[hit] = exact[hit]
        with np.errstate(over="ignore"):
            factor = np.exp(self.logs[j] - log_scale)[:, None]
        return np.einsum("mn,mnk->mk", Wb, self.vals[j]) * factor

    def log_abs_w_end(self):
        """ln|w| at the last node."""
        return float(np.log(abs(self.vals[-1, -1, 0])) + self.logs[-1])


def _reference_panels(coef, s_edges, branch):
    """Panel edges (in s) refined until k h <= REFERENCE_KH for the given branch."""
    a, b = s_edges[:-1], s_edges[1:]
    for _ in range(40):
        nodes = 0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * _CHEB
        k = np.sqrt(np.max(coef.q(np.log(nodes), branch), axis=1)) / (0.5 * (a + b))
        split = k * (b - a) > REFERENCE_KH
        if not split.any():
            return a, b, nodes
        mid = 0.5 * (a + b)
        a = np.sort(np.concatenate((a, mid[split])))
        b = np.sort(np.concatenate((b, mid[split])))
    return a, b, nodes


#: The reference chain rescales its state when it exceeds this (the w < 0 branch grows
#: exponentially), carrying the factor as a log per panel.
_RESCALE_ABOVE = 1e100


def _propagate(coef, a, b, nodes, branch, start):
    """Chain panels from the start state (w, dw/ds, U) at a[0]; node values and logs."""
    c = -branch * coef.q(np.log(nodes), branch) / nodes**2     # w'' = c w in s
    W, Wp, Ui = _panel_transfer(a, b, c)
    P = a.size
    w, wp, U = start
    log = 0.0
    # end-of-panel transfer coefficients as plain lists (the chain is sequential)
    W1, W2 = W[:, -1, 0].tolist(), W[:, -1, 1].tolist()
    P1, P2 = Wp[:, -1, 0].tolist(), Wp[:, -1, 1].tolist()
    U1, U2 = Ui[:, -1, 0].tolist(), Ui[:, -1, 1].tolist()
    starts = np.empty((P, 3))
    logs = np.empty(P)
    for p in range(P):
        starts[p] = (w, wp, U)
        logs[p] = log
        w, wp, U = W1[p] * w + W2[p] * wp, P1[p] * w + P2[p] * wp, U + U1[p] * w + U2[p] * wp
        m = max(abs(w), abs(wp), abs(U))
        if m > _RESCALE_ABOVE:
            w, wp, U, log = w / m, wp / m, U / m, log + math.log(m)
    sw, swp, sU = starts[:, 0, None], starts[:, 1, None], starts[:, 2, None]
    vals = np.empty((P, N_CHEB, 3))
    vals[:, :, 0] = W[:, :, 0] * sw + W[:, :, 1] * swp
    vals[:, :, 1] = Wp[:, :, 0] * sw + Wp[:, :, 1] * swp
    vals[:, :, 2] = sU + Ui[:, :, 0] * sw + Ui[:, :, 1] * swp
    return vals, logs


def _reference(coef, s0, s_nodes):
    """(panels list, zero, stats, k2): the reference solve on [s0, 1]."""
    k2 = coef.q(np.array([math.log(s0)]), 1)[0] / s0**2
    k = math.sqrt(k2)
    start = (math.sin(k * s0) / k, math.cos(k * s0), (1.0 - math.cos(k * s0)) / k2)
    edges = np.unique(np.concatenate(([s0, 1.0], s_nodes[(s_nodes > s0) & (s_nodes < 1.0)])))
    a, b, nodes = _reference_panels(coef, edges, 1)
    vals, logs = _propagate(coef, a, b, nodes, 1, start)
    stats = dict(n_panels=int(a.size), n_steps=0, n_rejected=0, nfev=0)
    w_nodes = vals[:, :, 0]
    neg = np.flatnonzero((w_nodes <= 0.0).any(axis=1))
    first = _ChebPanels(a, b, vals, logs)
    if neg.size == 0:
        return [first], None, stats, k2
    p = int(neg[0])
    j = int(np.flatnonzero(w_nodes[p] <= 0.0)[0])
    lo_s = a[p] + 0.5 * (b[p] - a[p]) * (1.0 + _CHEB[j - 1]) if j > 0 else a[p]
    hi_s = a[p] + 0.5 * (b[p] - a[p]) * (1.0 + _CHEB[j])
    one = _ChebPanels(a[p:p + 1], b[p:p + 1], vals[p:p + 1], logs[p:p + 1])
    from scipy.optimize import brentq   # the reference's only (start-up time)

    sz = brentq(lambda ss: one.evaluate(np.array([ss]))[0, 0], lo_s, hi_s,
                xtol=1e-16 * max(1.0, hi_s), rtol=1e-15)
    zstate = one.evaluate(np.array([sz]))[0]
    keep = np.flatnonzero(a < sz)
    first = _ChebPanels(a[keep], b[keep], vals[keep], logs[keep])
    rest = np.concatenate(([sz], edges[edges > sz]))
    if rest.size < 2:
        return [first], (math.log(sz), zstate), stats, k2
    a2, b2, nodes2 = _reference_panels(coef, rest, -1)
    vals2, logs2 = _propagate(coef, a2, b2, nodes2, -1, (0.0, zstate[1], zstate[2]))
    stats["n_panels"] += int(a2.size)
    return [first, _ChebPanels(a2, b2, vals2, logs2)], (math.log(sz), zstate), stats, k2


class _PanelStates:
    """``states(s, log_scale)`` of the reference method (picklable), with its natural log
    scale ``ln|w(base)|`` on the w < 0 branch (0 without one)."""

    def __init__(self, panels, zero):
        self.first = panels[0]
        self.second = panels[1] if len(panels) > 1 else None
        self.sz = math.exp(zero[0]) if zero is not None else None
        self.log_scale = self.second.log_abs_w_end() if self.second is not None else 0.0

    def __call__(self, s, log_scale=0.0):
        out = np.empty((s.size, 3))
        one = (np.ones(s.size, bool) if self.sz is None or self.second is None
               else s <= self.sz)
        if one.any():
            out[one] = self.first.evaluate(s[one], log_scale)
        if (~one).any():
            out[~one] = self.second.evaluate(s[~one], log_scale)
        return out



# --------------------------------------------------------------------------------------
# Public API
# --------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class FullVelocitySolution:
    """Outcome of one full-velocity solve on a numerical phi (one (theta, l*, mu_s)).

    Attributes
    ----------
    u : ndarray (n_y,) -- u* on the output y at the given gamma_s' [1] (NaN where a
        reversing flow's w < 0 branch exceeds float64)
    u_normalized : ndarray (n_y,) -- u/u(1) [1] (finite also then)
    du_dy : ndarray (n_y,) -- u' on y [1]
    ratio : float -- u'(0)/u''(1) [1]; NaN for a reversing flow
    u_surface : float -- u(1) [1]
    monotone : bool -- u' has no zero in (0, 1)
    first_zero : float -- y of the first zero of u' below the surface [1]; NaN if monotone
    surface_traction : float -- the shear stress sigma(1) = mu_s p_c(1) the surface
        condition leaves [1] (0 in regular mode)
    status : int -- :class:`Status`: VALID, FLOW_REVERSAL, NOT_CONVERGED, ETA_UNDEFINED
        (tan theta <= mu_s: no flow), NOT_COMPUTED (traction-free surface at p_c(1) > 0),
        or the phi solve's own status when it has no usable solution
    message : str
    wall_time : float -- seconds in this call (the phi solve not included)
    method, surface : str
    rtol : float -- DOP853 tolerance (fast method; NaN for the reference)
    n_steps, n_rejected, nfev : int -- DOP853 accepted and rejected steps, RHS calls
    n_panels : int -- Chebyshev panels (reference method)
    kappa, kappa_minus : float -- (tan theta -+ mu_s)/(mu_s l*^2) [1]
    k2_surface : float -- k^2 at y = 1 [1]
    dense : DenseVelocity or None -- continuous u, u', u/u(1); ``dense.mesh`` the y break
        points of the solve (its own steps or panels), for L2 norms
    """

    u: np.ndarray
    u_normalized: np.ndarray
    du_dy: np.ndarray
    ratio: float
    u_surface: float
    monotone: bool
    first_zero: float
    surface_traction: float
    status: int
    message: str
    wall_time: float
    method: str = "fast"
    surface: str = "finite_curvature"
    rtol: float = np.nan
    n_steps: int = 0
    n_rejected: int = 0
    nfev: int = 0
    n_panels: int = 0
    kappa: float = np.nan
    kappa_minus: float = np.nan
    k2_surface: float = np.nan
    dense: DenseVelocity = field(default=None, repr=False)

    @property
    def success(self):
        """True when status is VALID (0)."""
        return self.status == Status.VALID

    @property
    def log_abs_u_surface(self):
        """ln|u(1)| (:attr:`DenseVelocity.log_abs_u_surface`); NaN without a profile."""
        return np.nan if self.dense is None else self.dense.log_abs_u_surface


def _validate(solution, theta, mu_s, y, surface, gamma_s_prime, rtol, method):
    try:
        theta, mu_s, g, rtol = float(theta), float(mu_s), float(gamma_s_prime), float(rtol)
    except (TypeError, ValueError):
        raise ValueError("theta, mu_s, gamma_s_prime and rtol must be real numbers") from None
    if not (math.isfinite(theta) and 0.0 < theta < 90.0):
        raise ValueError(f"theta must be in (0, 90) degrees, got {theta!r}")
    if not (math.isfinite(mu_s) and mu_s > 0.0):
        raise ValueError(f"mu_s must be positive and finite, got {mu_s!r}")
    if not (math.isfinite(g) and g < 0.0):
        raise ValueError(f"gamma_s_prime = u''(1) must be negative, got {g!r}")
    if not 0.0 < rtol <= 1e-3:
        raise ValueError(f"rtol must be in (0, 1e-3], got {rtol!r}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if surface not in SURFACES:
        raise ValueError(f"surface must be one of {SURFACES}, got {surface!r}")
    y = np.asarray(y, float)
    if y.ndim != 1 or not np.all(np.isfinite(y)) or (y.size and (y.min() < 0 or y.max() > 1)):
        raise ValueError("y must be a 1-D array of heights in [0, 1]")
    if not hasattr(solution, "dense") or not hasattr(solution, "status"):
        raise ValueError("solution must be a PhiSolution (from solve_phi)")
    return theta, mu_s, y, g, rtol


def _empty(y, status, message, start, **kw):
    nan = np.full(y.shape, np.nan)
    fields = dict(u=nan, u_normalized=nan, du_dy=nan, ratio=np.nan, u_surface=np.nan,
                  monotone=False, first_zero=np.nan, status=int(status), message=message)
    fields.update(kw)
    return FullVelocitySolution(wall_time=time.perf_counter() - start, **fields)


def solve_full_velocity(solution, theta, mu_s, *, y, surface="finite_curvature",
                        gamma_s_prime=-1.0, rtol=1e-12, method="collocation",
                        kh_max=COLLOCATION_KH, min_substeps=COLLOCATION_SUBSTEPS):
    r"""Velocity u(y) of the full model (4b) on a numerical phi.

    .. math:: w'' + k^2(y)\,w = 0 \ (w > 0), \qquad
              k^2 = \frac{\tan\theta - \mu_s}{\mu_s\,\ell^{*2}}\,\frac{M}{\Pi(\phi)},\qquad
              w(1) = 0,\ w'(1) = \gamma_s',\qquad w = u',\ u(0) = 0

    and ``w'' = [kappa_- M/Pi + 2 p_c(1)/(l*^2 Pi)] w`` past a first zero (flow reversal).
    See the module docstring and docs/model.md section 7.

    Parameters
    ----------
    solution : PhiSolution -- from :func:`~granflow_cli.bvp.solve_phi` (regular or
        fixed_alpha mode); its l*, alpha*, phi_max, p_c(1) and continuous state are used
    theta : float -- inclination [degree]
    mu_s : float -- static friction coefficient mu_s [1]
    y : ndarray (n_y,) -- output heights in [0, 1] [1]
    surface : "finite_curvature" (default) or "traction_free" -- the surface condition
        when p_c(1) > 0 (fixed_alpha above threshold): Q(1) = 0 with a finite u''(1) and the
        traction mu_s p_c(1) left at the surface, or sigma(1) = 0, which forces u''(1) = 0
        (ratio undefined: status NOT_COMPUTED).  Identical when p_c(1) = 0.
    gamma_s_prime : float -- u''(1) [1], negative; default -1 (the velocity scale)
    rtol : float -- DOP853 relative tolerance of the fast method (default 1e-12)
    method : "collocation" (default), "fast" or "reference" -- the compiled
        Hermite-Simpson march on the phi mesh (docs/bvp.md section 10), DOP853 in Python,
        or the piecewise-Chebyshev reference
    kh_max, min_substeps : the collocation march's steps: ``sqrt(s^2 k^2) dt <= kh_max``
        and at least ``min_substeps`` per phi interval

    Returns
    -------
    FullVelocitySolution -- failures are a status and a message, never an exception.

    Raises
    ------
    ValueError -- for programmer errors (theta outside (0, 90), mu_s <= 0, y outside
        [0, 1], gamma_s_prime >= 0, unknown method or surface, not a PhiSolution).

    References
    ----------
    Eqs. (1a), (2), (3b), (4a), (4b) (corrected) of the paper; docs/model.md section 7.
    """
    start = time.perf_counter()
    theta, mu_s, y, g, rtol = _validate(solution, theta, mu_s, y, surface, gamma_s_prime,
                                        rtol, method)
    base = dict(method=method, surface=surface, rtol=rtol if method == "fast" else np.nan)
    dense = solution.dense
    if solution.status != Status.VALID or dense is None:
        st = solution.status if solution.status != Status.VALID else Status.NOT_COMPUTED
        return _empty(y, st, f"no numerical phi to solve on: {solution.message}", start,
                      surface_traction=np.nan, **base)
    traction = mu_s * dense.p_surface
    coef = _Coefficient(dense, theta, mu_s)
    base.update(kappa=coef.kappa, kappa_minus=coef.kappa_minus, surface_traction=traction)
    if not coef.kappa > 0.0:
        return _empty(y, Status.ETA_UNDEFINED, f"tan(theta) = {math.tan(math.radians(theta)):.6g}"
                      f" <= mu_s = {mu_s:.6g}: the layer does not flow", start, **base)
    if surface == "traction_free" and dense.p_surface > 0.0:
        return _empty(y, Status.NOT_COMPUTED,
                      f"traction-free surface at p_c(1) = {dense.p_surface:.6g} > 0 forces "
                      "u''(1) = 0: the ratio u'(0)/u''(1) is undefined; use "
                      f"surface='finite_curvature' (surface traction mu_s p_c(1) = "
                      f"{traction:.6g})", start, **base)
    s0 = dense.s0
    phi_s_nodes = np.exp(dense.t_nodes)
    if method == "collocation":
        states, zero, failure, stats, k2 = _collocation(coef, s0, kh_max, min_substeps)
        # what an L2 norm on the profile needs of the march's points
        mesh_s = functools.partial(states.mesh_s, dense.t_nodes)
        log_scale = states.log_scale
    elif method == "fast":
        segments, zero, failure, stats, k2 = _fast(coef, s0, rtol)
        if failure is None:
            step_s = np.exp(np.concatenate([seg.step_points() for seg in segments
                                            if seg.t_old]))
            mesh_s = np.concatenate((step_s, phi_s_nodes))
            states = _FastStates(segments)
            log_scale = states.log_scale
    else:
        panels, zero, stats, k2 = _reference(coef, s0, phi_s_nodes)
        failure = None
        mesh_s = np.concatenate([np.concatenate((p.a, p.b[-1:])) for p in panels] +
                                [phi_s_nodes])
        states = _PanelStates(panels, zero)
        log_scale = states.log_scale
    base.update(n_steps=stats["n_steps"], n_rejected=stats["n_rejected"], nfev=stats["nfev"],
                n_panels=stats.get("n_panels", 0), k2_surface=k2)
    first_zero = np.nan if zero is None else 1.0 - math.exp(zero[0])
    if failure is not None:
        if zero is None:
            return _empty(y, Status.NOT_CONVERGED, f"{MESSAGES[Status.NOT_CONVERGED]}: "
                          f"{failure} ({stats['n_steps']} steps)", start, **base)
        return _empty(y, Status.FLOW_REVERSAL, _reversal_message(
            first_zero, f"; the w < 0 branch did not converge ({failure}): u is NaN"), start,
            first_zero=first_zero, **base)
    dv = DenseVelocity(states, s0, k2, -g, log_scale, functools.partial(_y_mesh, mesh_s))
    u, u_normalized, du_dy, u_surface, w_base = dv.on_grid(y)
    if not log_scale < 700.0:
        w_base = np.nan
    if zero is not None:
        extra = ""
        if not math.isfinite(u_surface):
            extra = (f"; u exceeds float64 (|u'(0)| ~ e^{log_scale:.0f}): u and u(1) are NaN, "
                     "u/u(1) is kept")
        return FullVelocitySolution(
            u=u, u_normalized=u_normalized, du_dy=du_dy, ratio=np.nan, u_surface=u_surface,
            monotone=False, first_zero=first_zero, status=int(Status.FLOW_REVERSAL),
            message=_reversal_message(first_zero, extra), wall_time=time.perf_counter() - start,
            dense=dv, **base)
    ratio = -w_base                    # u'(0)/u''(1) = (-g) w(s=1) / g
    cond = ("" if dense.p_surface == 0.0 else
            f"; surface: Q(1) = 0 with finite u''(1) = {g:g}, shear traction mu_s p_c(1) = "
            f"{traction:.6g}")
    return FullVelocitySolution(
        u=u, u_normalized=u_normalized, du_dy=du_dy, ratio=ratio, u_surface=u_surface,
        monotone=True, first_zero=np.nan, status=int(Status.VALID),
        message=f"valid: monotone, ratio u'(0)/u''(1) = {ratio:.10g}{cond}",
        wall_time=time.perf_counter() - start, dense=dv, **base)


def _y_mesh(mesh_s):
    """The y break points of a solve from its s ones (an array, or a callable making it),
    with the ends 0 and 1."""
    mesh_s = mesh_s() if callable(mesh_s) else mesh_s
    return np.concatenate(([0.0, 1.0], np.unique(np.clip(1.0 - mesh_s, 0.0, 1.0))))


def march_steps(rtol):
    """``(kh_max, min_substeps)`` of the collocation march for a relative accuracy rtol
    (None: the defaults, COLLOCATION_KH and COLLOCATION_SUBSTEPS).

    Chosen so that the march's own error stays below rtol / 10 on the phi mesh the solver
    uses at tol = rtol (measured over 30 (theta, l*) with l* 1e-3 to 10 and theta 21 to
    50 deg, against the march with 8 times the steps: at tol 1e-3 with (0.2, 3), u/u(1)'s
    error is 1.0e-5, the ratio's 6.7e-7 and ln u(1)'s 9.9e-7; at 1e-6 with the defaults,
    1.1e-8, 2.6e-9 and 3.0e-9; docs/bvp.md section 11).  The w < 0 branch takes
    ``min_substeps // 2`` sub-steps an interval (kernels.velocity_collocation).  Looser
    steps below rtol = 1e-6 are not taken: the
    phi mesh refines with tol, and the defaults cost little there; nor looser than (0.2,
    3): with (0.4, 2) the bound's coarse march (steps of 0.8) is too far from the
    asymptotic rate, and u's bound fell to 0.6 of its error at l* = 3e-3."""
    if rtol is None or rtol <= 1e-6:
        return COLLOCATION_KH, COLLOCATION_SUBSTEPS
    decades = math.log10(rtol / 1e-6)
    kh = min(0.2, COLLOCATION_KH * 10.0 ** (decades / 3.0))
    return kh, max(3, round(COLLOCATION_SUBSTEPS - decades))


#: Bounds of the full velocity: the difference from the solve on the coarse phi (every
#: other node) with steps twice as long, over this.  A 4th-order difference is ~15 times
#: the finer error; measured on the velocity, where phi's error dominates it, 3.4-15 (u
#: at l* = 3e-3 on the coarse meshes of rtol 1e-3: 3.4; at l* = 0.01, tol 1e-6: 7.4):
#: 2 keeps the bound above the error there (docs/bvp.md section 11).
BOUND_DIVISOR = 2.0


@dataclass(frozen=True)
class VelocityBounds:
    """A-posteriori bounds of a full-velocity solve on a numerical phi (docs/bvp.md
    section 11): ``ratio`` of the relative error of the ratio (NaN for a reversing
    flow), ``u`` of max over y of |u error| / |u(1)|, and the coarse solve's verdict
    (``same_verdict``: both monotone or both reversing)."""

    ratio: float = np.nan
    u: float = np.nan
    same_verdict: bool = True


def velocity_bounds(solution, full, theta, mu_s, *, y, gamma_s_prime=-1.0,
                    kh_max=COLLOCATION_KH, min_substeps=COLLOCATION_SUBSTEPS):
    """:class:`VelocityBounds` of ``full`` (a collocation solve on ``solution``): the same
    solve on the fast phi solver's coarse solve (``solution.dense_coarse``) with
    ``2 kh_max``, compared.  Both the phi's error and the march's are in the difference:
    each halves its steps from the coarse solve to the fine one.  All NaN without a
    coarse solve or a velocity."""
    coarse_dense = getattr(solution, "dense_coarse", None)
    if coarse_dense is None or full.method != "collocation" or \
            full.status not in (Status.VALID, Status.FLOW_REVERSAL):
        return VelocityBounds()
    # the march alone (what solve_full_velocity adds, its checks and messages, is the
    # fine solve's already: 0.45 -> 0.25 ms an entry)
    coef = _Coefficient(coarse_dense, theta, mu_s)
    states, zero, failure, _, k2 = _collocation(coef, coarse_dense.s0, 2.0 * kh_max,
                                                 min_substeps)
    if failure is not None:
        return VelocityBounds(np.inf, np.inf, False)
    dense = DenseVelocity(states, coarse_dense.s0, k2, -float(gamma_s_prime),
                          states.log_scale, ())
    monotone = zero is None
    if monotone:
        _, u_normalized, _, _, w_base = dense.on_grid(np.asarray(y, float))
    else:
        # no ratio to bound: u/u(1) alone, the same bits as on_grid's without its
        # evaluation of u and u' at the solve's own scale (~30 us)
        u_normalized, w_base = dense(np.asarray(y, float)), np.nan
    same = monotone == full.monotone
    # rounding: a march of n steps loses ~n eps
    floor = full.n_steps * np.finfo(float).eps
    with np.errstate(invalid="ignore", divide="ignore"):
        # u relative to |u(1)|: its shape u/u(1), and its scale u(1) (at gamma_s')
        scale = abs(dense.log_abs_u_surface - full.log_abs_u_surface)
        u = (float(np.nanmax(np.abs(u_normalized - full.u_normalized), initial=0.0))
             + scale) / BOUND_DIVISOR + floor
        ratio = (abs(-w_base / full.ratio - 1.0) / BOUND_DIVISOR + floor
                 if full.monotone and monotone else (np.inf if full.monotone else np.nan))
    return VelocityBounds(ratio, u if same else np.inf, same)


def _reversal_message(first_zero, extra=""):
    return (f"{MESSAGES[Status.FLOW_REVERSAL]}: first zero of u' at y = {first_zero:.8g}; "
            f"u continued on the w < 0 branch{extra}")


def eta_bvp(theta, mu_s, solution, phi_bar):
    r"""eta of (10b) with the alpha* and l* of a numerical phi solve.

    .. math:: \eta^2 = \frac{(\tan\theta - \mu_s)\,\phi_{max}^3(\phi_{max} - \bar\phi)}
                            {\mu_s\,\ell^{*2}\,\alpha^*}

    Parameters
    ----------
    theta : float -- [degree]; mu_s : float -- [1]
    solution : PhiSolution -- its alpha* (solved in regular mode), l* and phi_max
    phi_bar : float -- the mean volume fraction the solve was given [1]

    Returns
    -------
    eta : float -- [1], NaN where undefined; status : int -- VALID or ETA_UNDEFINED (or
    the phi solve's status without a solution)
    """
    dense = solution.dense
    if solution.status != Status.VALID or dense is None:
        return np.nan, int(solution.status) if solution.status != Status.VALID else \
            int(Status.NOT_COMPUTED)
    eta, st = eta_from_material(theta, mu_s, dense.l_star, solution.alpha_star,
                                dense.phi_max, phi_bar)
    return float(eta), int(st)


def compare_bvp(full, theta, mu_s, solution, phi_bar):
    r"""(12) at ``eta_bvp`` and ``ratio_full_bvp`` against the full model's u on the same phi.

    The L2 norm is integrated on the full solve's own mesh (``full.dense.mesh``) plus the
    panels (12) needs; see :func:`granflow_cli.model.full_velocity.compare_with_analytic`.
    ``y_m`` is (7a) of the same (phi_max, phi_bar).

    Returns
    -------
    AnalyticComparison -- with ``eta`` and ``y_m``; status FLOW_REVERSAL (ratio NaN) when
    the full model's flow reverses, the full solve's status when it failed.
    """
    eta, st = eta_bvp(theta, mu_s, solution, phi_bar)
    y_m = float(matching_point(solution.dense.phi_max, phi_bar)) if solution.dense else np.nan
    if st != Status.VALID:
        return AnalyticComparison(np.nan, 0, np.nan, np.nan, np.nan, st, MESSAGES[Status(st)],
                                  eta=eta, y_m=y_m)
    if full.status == Status.FLOW_REVERSAL:
        return AnalyticComparison(np.nan, 0, np.nan, np.nan, eta * (1.0 - y_m),
                                  int(Status.FLOW_REVERSAL),
                                  "no ratio: the full model's flow reverses", eta=eta, y_m=y_m)
    if full.status != Status.VALID:
        return AnalyticComparison(np.nan, 0, np.nan, np.nan, np.nan, full.status,
                                  f"no full-model profile: {full.message}", eta=eta, y_m=y_m)
    return compare_with_analytic(full.dense, full.dense.mesh, eta, y_m, full.ratio)
