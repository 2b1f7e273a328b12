r"""High-precision reference for C (13) and u(y) (12), in mpmath; never on the fast path.

Two evaluators of the same corrected solution (docs/model.md, section 4):

* the *closed form* :func:`u_profile_mp`, at 30+ digits, with
  :math:`F_I(s) = \ln s + (s^2/8)\,{}_2F_3(1,1;2,2,2;s^2/4)` (mpmath ``hyp2f3``) and
  :math:`E_K(z) = \int_z^\infty K_0(t)/t\,dt` summed from its convergent series
  (:func:`e_k_mp`), so the reference shares no quadrature with the float64 path;
* the *paper's route* :func:`u_profile_meijerg`, through the Meijer-G functions printed in
  (12a) and evaluated by ``mpmath.meijerg`` at 15 digits, but with the coefficients
  c1, c2 and the constant that (12a) drops.  It is the slow path the benchmark compares
  against (about 2 s per 1001-point profile).

Every function takes scalars (mpmath numbers or floats) and works at ``dps`` decimal digits
plus guard digits, raised further where a known cancellation needs it.  Functions that
return profiles return float64 arrays; the ``*_mpf`` variants return mpmath numbers for
tests.  Scalar functions follow the context precision when it is higher than ``dps``, so
``mpmath.diff`` (which raises the working precision) can differentiate them.

References
----------
Paper eqs. (9)-(13); docs/model.md section 4 for the corrected (12a), (12b) and the
reduced matching conditions.

Over 400 lines: the independent mpmath evaluation of every float64 formula of (12) and
(13), with the precision guards each needs, kept in one place so that tests compare
against one reference.
"""

import mpmath as mp
import numpy as np
from scipy.special import i0e, i1e, k0e, k1e

#: Guard digits added to every evaluation: the formulas below subtract quantities of
#: similar size (c1's two terms, F_I(C) - F_I(s)), which costs a few digits.
GUARD_DPS = 15


#: Largest number of digits :func:`_guarded` adds for a cancellation.
MAX_EXTRA_DPS = 3000


def _mpf(x):
    """An mpf from an mpf, a Python or numpy scalar or a 0-d array (``solve_c(...).C``)."""
    if isinstance(x, (np.ndarray, np.generic)):
        return mp.mpf(float(x))
    return mp.mpf(x)


def _work_dps(dps):
    """Working precision: the requested digits or the context's, whichever is higher, plus guard."""
    return max(int(dps), mp.mp.dps) + GUARD_DPS


def _lost_digits(value, scale):
    """Digits a sum loses to cancellation: ``log10(scale / |value|)``, scale = largest term."""
    if scale == 0:
        return 0
    return mp.inf if value == 0 else max(0, mp.log10(scale / abs(value)))


def _guarded(compute, dps):
    """Evaluate ``compute() -> (value, lost_digits)`` with enough digits for its cancellation.

    ``compute`` runs at the context precision and reports how many digits its sums lost
    (:func:`_lost_digits`).  If that eats the guard digits, it is run again with that many
    digits more.  This is needed where a root of (13) sits next to a zero of c1 (eta L near
    pi: at eta 25, y_m 0.9, R -1, C = 160 and the two terms of c1 cancel to 1 part in 1e62,
    and so do the terms of (13) and of u_i).
    """
    extra = 0
    while True:
        with mp.workdps(_work_dps(dps) + extra):
            value, lost = compute()
        if lost <= extra + GUARD_DPS - 3 or extra >= MAX_EXTRA_DPS:
            return value
        extra = min(MAX_EXTRA_DPS, int(lost) + 10 if mp.isfinite(lost) else 2 * extra + 50)


def _k0_mp(z):
    r"""K0(z) from its ascending series, with the digits that the series cancels added.

    .. math:: K_0(z) = -a I_0(z) + \sum_{k \ge 1} H_k \frac{(z/2)^{2k}}{(k!)^2},
              \qquad a = \ln(z/2) + \gamma_E

    (Abramowitz & Stegun 9.6.13).  The terms grow like I0(z) ~ e^z while K0 ~ e^-z, hence
    ``2 z / ln 10`` extra digits.  ``mpmath.besselk`` gives the same numbers but takes
    30-600 ms per call for 15 < z < 60 at 40-55 digits (its hypergeometric route perturbs
    the integer order); this series takes about 0.2 ms at z = 5 and 0.15 s at z = 700.
    """
    z = mp.mpf(z)
    with mp.extradps(int(2 * z / mp.log(10)) + 10):
        a = mp.log(z / 2) + mp.euler
        x = (z / 2) ** 2
        term, harmonic, total, k = mp.mpf(1), mp.mpf(0), -a, 0
        while True:
            k += 1
            term *= x / k**2  # (z/2)^{2k} / (k!)^2
            harmonic += mp.mpf(1) / k
            d = term * (harmonic - a)
            total += d
            # Stop once past the peak of the terms (k > z/2) and below the target.
            if k > z / 2 and abs(d) < mp.eps * abs(total):
                break
    return +total


def _bessel_mp(z):
    """(I0, I1, K0, K1) at z; K1 from the Wronskian ``I0 K1 + I1 K0 = 1/z``.

    The Wronskian form has no cancellation: for large z both ``1/z`` and ``I1 K0`` are
    about ``1/z`` and ``1/(2z)``; for small z ``I1 K0 -> 0``.
    """
    z = mp.mpf(z)
    i0, i1 = mp.besseli(0, z), mp.besseli(1, z)
    k0 = _k0_mp(z)
    return i0, i1, k0, (1 / z - i1 * k0) / i0


def _outer_terms_mp(eta, y_m):
    r"""Outer-solution values at the matching point that enter c1, c2 and (13).

    .. math:: W_g = -\frac{\sin x}{\eta}, \qquad D_g = \cos x - \frac{\sin x}{x},
              \qquad x = \eta (1 - y_m)

    ``W_g = u_o'(y_m)/gamma_s'`` and ``D_g = [u_o'(y_m)/L + u_o''(y_m)]/gamma_s'`` (the
    right-hand side of the reduced shear-work condition (11)).  ``D_g ~ -x^2/3`` for small x
    (the ``y_m -> 1`` hard case of docs/model.md section 5), so the caller's precision is
    raised by the number of digits that cancel, about ``2 log10(1/x)``.

    Returns
    -------
    (Wg, Dg) : mpf
    """
    eta = _mpf(eta)
    x = eta * (1 - _mpf(y_m))
    extra = int(2 * mp.log10(1 / x)) + 5 if 0 < x < 1 else 0
    with mp.extradps(extra):
        wg = -mp.sin(x) / eta
        dg = mp.cos(x) - mp.sin(x) / x
    return +wg, +dg


def ratio_of_c_mp(C, eta, y_m, dps=40):
    r"""Ratio R = gamma_b / gamma_s' as a function of C, the implicit relation (13).

    .. math::
        R = W_g C^* [I_0(C) K_1(C^*) + I_1(C^*) K_0(C)]
            + \tfrac{2}{5} D_g [I_0(C^*) K_0(C) - I_0(C) K_0(C^*)],
        \qquad C^* = C e^{-5 y_m / 2}

    This is (13) with its denominator ``5 C* eta [I0 K1 + I1 K0](C*) = 5 eta`` (Wronskian).

    Parameters
    ----------
    C : mpf or float -- inner constant C = 2 sqrt(A)/5 of w = c1 I0(s) + c2 K0(s) [1]
    eta : mpf or float -- outer parameter eta of (10a) [1]
    y_m : mpf or float -- matching point y*_m, in (0, 1) [1]
    dps : int -- decimal digits wanted

    Returns
    -------
    R : mpf

    References
    ----------
    Eq. (13) of the paper; docs/model.md section 4.3.
    """
    def compute():
        c = _mpf(C)
        wg, dg = _outer_terms_mp(eta, y_m)
        cs = c * mp.exp(-5 * _mpf(y_m) / 2)
        i0c, _, k0c, _ = _bessel_mp(c)
        i0s, i1s, k0s, k1s = _bessel_mp(cs)
        terms = (wg * cs * i0c * k1s, wg * cs * i1s * k0c,  # first line of (13) over 5 eta
                 mp.mpf(2) / 5 * dg * i0s * k0c,  # second and third lines
                 -mp.mpf(2) / 5 * dg * i0c * k0s)
        value = mp.fsum(terms)
        return value, _lost_digits(value, max(abs(t) for t in terms))

    return _guarded(compute, dps)


def _log_residual_mp(C, eta, y_m, ratio, dps):
    """ln(R(C)/ratio): the log form in which (13) is solved when |ratio| is large.

    R grows like exp(C (1 - e^{-5 y_m/2})), so R - ratio is a poor function for a secant
    step at ratio ~ -1e300; its logarithm is nearly linear in C.  NaN where R and ratio
    differ in sign.
    """
    r = ratio_of_c_mp(C, eta, y_m, dps) / ratio
    return mp.log(r) if r > 0 else mp.nan


def _scan_sign(C, eta, y_m, ratio):
    """Sign of ``(R(C) - ratio) e^{-D}``, ``D = C (1 - e^{-5 y_m/2})``, on a float64 grid.

    Only brackets the roots for :func:`roots_c_mp`: an mpmath evaluation per grid point
    would cost 1-100 ms.  Scaled Bessel functions keep it finite up to C ~ 1e3 and ratio
    ~ -1e300 (every product in (13) pairs an I at one argument with a K at the other).
    A sign that float64 gets wrong only near a root adds a bracket that the mpmath
    refinement rejects (:func:`_is_root`), or hides a pair of roots closer than ~1e-8.
    """
    x = eta * (1 - y_m)
    wg = -np.sin(x) / eta
    dg = float(_outer_terms_mp(eta, y_m)[1])  # cancels for small x: mpmath
    cs = C * np.exp(-2.5 * y_m)
    e2 = np.exp(-2 * (C - cs))
    s = (wg * cs * (i0e(C) * k1e(cs) + i1e(cs) * k0e(C) * e2)
         + 0.4 * dg * (i0e(cs) * k0e(C) * e2 - i0e(C) * k0e(cs)))
    return np.sign(s - ratio * np.exp(-(C - cs)))


def roots_c_mp(eta, y_m, ratio, c_max, dps=40, c_min=1e-3, n_scan=400):
    """Every root C in [c_min, c_max] of R(C) = ratio, by a dense scan and a bracketed refine.

    The scan evaluates the sign of ``R(C) - ratio`` at ``n_scan + 1`` points evenly spaced
    in C in float64 (:func:`_scan_sign`; the scan only brackets) and refines each sign
    change with the Anderson bracketing solver at ``dps`` digits; a refined root is kept
    only if R - ratio changes sign within 10^(5 - dps) of it (:func:`_is_root`).  Roots
    closer together than the grid step, a tangent (double) root, or a crossing that float64
    cannot see (its sums cancel below eps) can be missed: pick ``n_scan`` for the case (the
    steep crossing of docs/model.md section 5 at eta 12, y_m 0.85 is 0.04 wide near C = 27.77).

    Parameters
    ----------
    eta, y_m : mpf or float -- as in :func:`ratio_of_c_mp`
    ratio : mpf or float -- the ratio R = gamma_b / gamma_s' to reach [1]
    c_max : float -- upper end of the scan
    dps : int -- digits of the refined roots
    c_min : float -- lower end of the scan (R tends to R0 = Wg - y_m Dg as C -> 0)
    n_scan : int -- number of scan intervals

    Returns
    -------
    roots : list of mpf, ascending
    """
    ratio = _mpf(ratio)
    grid = np.linspace(float(c_min), float(c_max), int(n_scan) + 1)
    f = _scan_sign(grid, float(eta), float(y_m), float(ratio))
    roots = []
    for a, b, fa, fb in zip(grid[:-1], grid[1:], f[:-1], f[1:]):
        if fa == 0:
            roots.append(solve_c_mp(eta, y_m, ratio, C0=a, dps=dps))  # float64 hit it exactly
        elif fa * fb < 0:
            roots.append(_refine_bracket(eta, y_m, ratio, a, b, dps))
    return sorted({r for r in roots if mp.isfinite(r)})


def _residual(eta, y_m, ratio, dps, log_form):
    """The function whose zero is solved for: ln(R/ratio) (log form) or R - ratio."""
    if log_form:
        return lambda c: _log_residual_mp(c, eta, y_m, ratio, dps)
    return lambda c: ratio_of_c_mp(c, eta, y_m, dps) - ratio


def _is_root(f, c, dps):
    """True if f changes sign (or vanishes) within a relative distance 10^(5 - dps) of c.

    This, not the size of the residual, certifies a root: at a steep crossing
    (docs/model.md section 5, eta 12, y_m 0.85) |R - ratio| stays large within one ulp of C.
    """
    h = abs(c) * mp.mpf(10) ** (5 - int(dps))
    lo, hi = f(c - h), f(c + h)
    return mp.isfinite(lo) and mp.isfinite(hi) and (lo * hi <= 0)


def _refine_bracket(eta, y_m, ratio, a, b, dps):
    """One root of R(C) = ratio inside the sign-change bracket [a, b], at dps digits."""
    with mp.workdps(_work_dps(dps)):
        a, b = _mpf(a), _mpf(b)
        f = _residual(eta, y_m, ratio, dps, abs(ratio) > 1)
        if not (mp.isfinite(f(a)) and mp.isfinite(f(b))):
            # R also crosses zero inside the bracket, so ln(R/ratio) is undefined at an
            # end: the plain residual is not.
            f = _residual(eta, y_m, ratio, dps, False)
        root = mp.findroot(f, (a, b), solver="anderson", verify=False)
        if not (a <= root <= b and _is_root(f, root, dps)):
            return mp.nan
    return root


def c_scan_bound(eta, y_m, ratio):
    """Upper end of the scan for every root of (13): past the large-|R| root and the zero of c1.

    Two estimates, each only a bound, never an answer: the root for very negative ratio,
    ``C ~ ln|R| / (1 - e^{-5 y_m/2})`` (docs/model.md section 5), and the large-C zero of
    ``c1 / gamma_s' = C* Wg K1(C*) - (2/5) Dg K0(C*)``, where ``K1 ~ K0`` gives
    ``C* ~ (2/5) Dg / Wg`` (it runs to infinity as ``eta L -> pi``; R changes sign there).
    Returns ``max(60, 1.5 C_ratio + 20, 1.5 C_c1 + 20)``.
    """
    with mp.workdps(20):
        a = mp.exp(-5 * _mpf(y_m) / 2)
        bound = mp.mpf(60)
        if abs(ratio) > 1:
            bound = max(bound, 1.5 * mp.log(abs(_mpf(ratio))) / (1 - a) + 20)
        wg, dg = _outer_terms_mp(eta, y_m)
        if wg != 0 and dg / wg > 0:
            bound = max(bound, 1.5 * (mp.mpf(2) / 5 * dg / wg) / a + 20)
        return float(bound)


def solve_c_mp(eta, y_m, ratio, C0=None, dps=40, c_max=None):
    """One root C of R(C) = ratio, the implicit relation (13), at dps digits.

    With ``C0``, Newton-secant iteration from ``C0`` (in the log form ``ln(R/ratio)`` when
    |ratio| > 1, as R is exponential in C); the root returned is the one this converges to,
    which the caller should compare with ``C0``.  Without ``C0``, the **largest** root found
    by :func:`roots_c_mp` on ``[1e-3, c_max]`` (default :func:`c_scan_bound`) with a scan
    step of 0.05: the same rule as the fast path ``ratio.solve_c`` (the root on the branch
    that reaches the Bagnold limit R -> -inf).

    Parameters
    ----------
    eta, y_m, ratio : as in :func:`roots_c_mp`
    C0 : float or mpf, optional -- starting value
    dps : int -- digits wanted
    c_max : float, optional -- upper end of the scan when ``C0`` is not given

    Returns
    -------
    C : mpf -- the root, or ``mpmath.nan`` when no root was found (ratio beyond the
        small-C limit R0 with no root in the scanned range, or the iteration failed).

    References
    ----------
    Eq. (13) of the paper.
    """
    ratio = _mpf(ratio)
    if C0 is None:
        c_max = c_scan_bound(eta, y_m, ratio) if c_max is None else float(c_max)
        roots = roots_c_mp(eta, y_m, ratio, c_max, dps=dps, n_scan=max(400, int(20 * c_max)))
        return roots[-1] if roots else mp.nan
    with mp.workdps(_work_dps(dps)):
        log_form = abs(ratio) > 1 and ratio_of_c_mp(C0, eta, y_m, dps) / ratio > 0
        f = _residual(eta, y_m, ratio, dps, log_form)
        try:
            root = mp.findroot(f, _mpf(C0), verify=False)
        except (ValueError, ZeroDivisionError):
            return mp.nan
        if not (mp.isfinite(root) and mp.im(root) == 0 and root > 0 and _is_root(f, root, dps)):
            # the secant iteration wandered off or stalled: report it as "no root".
            return mp.nan
    return root


def velocity_coefficients_mp(C, eta, y_m, gamma_s_prime=-1, dps=40, ratio=None):
    r"""Coefficients of the inner shear rate w = c1 I0(s) + c2 K0(s), and gamma_b = w(0).

    .. math::
        c_1 = \gamma_s' [C^* W_g K_1(C^*) - \tfrac{2}{5} D_g K_0(C^*)], \quad
        c_2 = \gamma_s' [C^* W_g I_1(C^*) + \tfrac{2}{5} D_g I_0(C^*)], \quad
        \gamma_b = c_1 I_0(C) + c_2 K_0(C)

    from continuity of u' and the reduced shear-work condition (11) at y_m, solved with
    the Wronskian ``I0 K1 + I1 K0 = 1/z``.  The cancellation in c1 (docs/model.md section 5:
    eta 9, y_m 0.9, R -0.1; and 1 part in 1e62 at eta 25, y_m 0.9, R -1, C = 160) is met with extra
    digits (:func:`_guarded`).

    With ``ratio`` (the ratio C was solved for), ``gamma_b = ratio gamma_s'`` and c1 comes
    from the base condition ``c1 I0(C) + c2 K0(C) = gamma_b`` instead.  This matters where
    R(C) is steep: at eta 25, y_m 0.9, R -1 (C = 160.28), ``dR/dC ~ 1e62``, so a C rounded
    to 40 digits gives ``R(C) ~ 3e7`` through the formula's c1, while the base condition
    moves c1 only by ``c2' K0(C)/I0(C) dC``, negligible (K0/I0 ~ e^{-2C}).

    Parameters
    ----------
    C, eta, y_m : as in :func:`ratio_of_c_mp`
    gamma_s_prime : mpf or float -- surface curvature gamma_s' = u''(1) [1]
    dps : int -- digits wanted
    ratio : mpf or float, optional -- R = gamma_b / gamma_s' that C solves (13) for

    Returns
    -------
    (c1, c2, gamma_b) : mpf

    References
    ----------
    Paper eqs. (11)-(13); docs/model.md section 4.3.
    """
    g = _mpf(gamma_s_prime)

    def terms():
        c = _mpf(C)
        wg, dg = _outer_terms_mp(eta, y_m)
        cs = c * mp.exp(-5 * _mpf(y_m) / 2)
        i0s, i1s, k0s, k1s = _bessel_mp(cs)
        return (c, (g * cs * wg * k1s, -g * mp.mpf(2) / 5 * dg * k0s),
                (g * cs * wg * i1s, g * mp.mpf(2) / 5 * dg * i0s))

    def c1_of():
        _, t1, _ = terms()
        return t1[0] + t1[1], _lost_digits(t1[0] + t1[1], max(abs(t1[0]), abs(t1[1])))

    def c2_of():
        _, _, t2 = terms()
        return t2[0] + t2[1], _lost_digits(t2[0] + t2[1], max(abs(t2[0]), abs(t2[1])))

    c2 = _guarded(c2_of, dps)
    if ratio is not None:
        def c1_base():  # base condition: c1 = (gamma_b - c2 K0(C)) / I0(C)
            c = _mpf(C)
            gb, k_part = _mpf(ratio) * g, c2 * _k0_mp(c)
            return (gb - k_part) / mp.besseli(0, c), _lost_digits(gb - k_part,
                                                                 max(abs(gb), abs(k_part)))

        with mp.workdps(_work_dps(dps)):
            return _guarded(c1_base, dps), c2, _mpf(ratio) * g
    c1 = _guarded(c1_of, dps)

    def gamma_b_of():  # w(0), the base shear rate
        c = _mpf(C)
        t = (c1 * mp.besseli(0, c), c2 * _k0_mp(c))
        return t[0] + t[1], _lost_digits(t[0] + t[1], max(abs(t[0]), abs(t[1])))

    gamma_b = _guarded(gamma_b_of, dps)
    return c1, c2, gamma_b


def f_i_mp(s):
    r"""Antiderivative of I0(t)/t: F_I(s) = ln s + (s^2/8) 2F3(1, 1; 2, 2, 2; s^2/4).

    ``d F_I / ds = I0(s)/s``.  The series has positive terms only, so it is exact to the
    working precision for any s > 0.

    References
    ----------
    docs/model.md section 4.4.
    """
    s = mp.mpf(s)
    return mp.log(s) + s**2 / 8 * mp.hyp2f3(1, 1, 2, 2, 2, s**2 / 4)


def e_k_mp(z):
    r"""Tail integral of K0(t)/t: E_K(z) = int_z^inf K0(t)/t dt, from its convergent series.

    .. math::
        E_K(z) = \frac{\pi^2}{24} + \frac{a^2}{2}
                 - \sum_{k \ge 1} \frac{(z/2)^{2k}}{(k!)^2}
                   \left[\frac{H_k - a}{2k} + \frac{1}{4k^2}\right],
        \qquad a = \ln(z/2) + \gamma_E

    (term-by-term integral of ``K0 = -a I0 + sum H_k (t/2)^{2k} / (k!)^2``, H_k harmonic
    numbers; the constant pi^2/24 is ``lim_{z->0} E_K(z) - a^2/2``).  The terms grow like
    I0(z) ~ e^z while E_K ~ e^-z, so the sum is carried with ``2 z / ln 10`` extra digits.
    It equals ``G^{3,0}_{1,3}(z^2/4 | 1; 0,0,0) / 4`` (tested against mpmath.meijerg and
    mpmath.quad).

    References
    ----------
    docs/model.md section 4.4; Abramowitz & Stegun 9.6.13 for the series of K0.
    """
    z = mp.mpf(z)
    # Absolute target: eps times a lower bound of E_K(z) ~ sqrt(pi/2) e^-z z^-1.5.
    target = mp.eps * mp.exp(-z) / (1 + z) ** 2
    with mp.extradps(int(2 * z / mp.log(10) + 2 * mp.log10(1 + z)) + 10):
        a = mp.log(z / 2) + mp.euler
        x = (z / 2) ** 2
        term, harmonic, total, k = mp.mpf(1), mp.mpf(0), mp.mpf(0), 0
        while True:
            k += 1
            term *= x / k**2  # (z/2)^{2k} / (k!)^2
            harmonic += mp.mpf(1) / k
            d = term * ((harmonic - a) / (2 * k) + mp.mpf(1) / (4 * k * k))
            total += d
            # Stop once past the peak of the terms (k > z/2) and below the target.
            if k > z / 2 and abs(d) < target:
                break
        result = mp.pi**2 / 24 + a**2 / 2 - total
    return +result


def u_inner_mp(y, C, eta, y_m, gamma_s_prime=-1, dps=40, ratio=None):
    r"""Inner velocity u_i(y) = int_0^y w, in closed form ((12a) as corrected, docs/model.md 4.4).

    .. math::
        u_i(y) = \tfrac{2}{5} \{ c_1 [F_I(C) - F_I(s)] + c_2 [E_K(s) - E_K(C)] \},
        \qquad s = C e^{-5 y / 2}

    Valid for any y (the formula is the inner solution continued); the profile uses it on
    ``[0, y_m]``.  ``ratio``: see :func:`velocity_coefficients_mp`.

    Returns
    -------
    u_i : mpf

    References
    ----------
    Paper eq. (12a) (which prints the Meijer-G form without c1, c2 and the constant);
    docs/model.md section 4.4.
    """
    def compute():
        parts = _inner_parts(C, eta, y_m, gamma_s_prime, dps, ratio)
        return _inner_sum(y, C, parts)

    return _guarded(compute, dps)


def _inner_parts(C, eta, y_m, gamma_s_prime, dps, ratio):
    """The y-independent parts of u_i at the context precision: (c1, c2, F_I(C), E_K(C))."""
    c1, c2, _ = velocity_coefficients_mp(C, eta, y_m, gamma_s_prime, dps, ratio)
    return c1, c2, f_i_mp(C), e_k_mp(C)


def _inner_sum(y, C, parts):
    """u_i(y) from :func:`_inner_parts`, and the digits its sums lost (for :func:`_guarded`)."""
    c1, c2, f_c, e_c = parts
    if y == 0:
        return mp.mpf(0), 0  # s = C: both brackets vanish exactly (no slip)
    s = _mpf(C) * mp.exp(-5 * _mpf(y) / 2)
    f_s, e_s = f_i_mp(s), e_k_mp(s)
    value = mp.mpf(2) / 5 * (c1 * (f_c - f_s) + c2 * (e_s - e_c))
    scale = mp.mpf(2) / 5 * max(abs(c1 * f_c), abs(c1 * f_s), abs(c2 * e_s), abs(c2 * e_c))
    return value, _lost_digits(value, scale)


def u_outer_mp(y, C, eta, y_m, gamma_s_prime=-1, dps=40, u_m=None, ratio=None):
    r"""Outer velocity, (12b) as corrected in docs/model.md section 4.2.

    .. math::
        u_o(y) = u_i(y_m) + \frac{\gamma_s'}{\eta^2} [\cos(\eta L) - \cos(\eta (1 - y))],
        \qquad L = 1 - y_m

    The printed (12b) has sqrt(eta) and 1/eta: it solves ``u''' + eta u' = 0``, gives
    ``u''(1) = -gamma_s'`` and a jump of u' at y_m.

    Parameters
    ----------
    u_m : mpf, optional -- u_i(y_m) if already known (saves its evaluation)
    ratio : optional -- passed to :func:`u_inner_mp` for u_i(y_m)

    Returns
    -------
    u_o : mpf

    References
    ----------
    Paper eqs. (10a), (12b); docs/model.md section 4.2.
    """
    with mp.workdps(_work_dps(dps)):
        if u_m is None:
            u_m = u_inner_mp(y_m, C, eta, y_m, gamma_s_prime, dps, ratio)
        eta, g, y_m = _mpf(eta), _mpf(gamma_s_prime), _mpf(y_m)
        return u_m + g / eta**2 * (mp.cos(eta * (1 - y_m)) - mp.cos(eta * (1 - _mpf(y))))


def u_profile_mpf(y, C, eta, y_m, gamma_s_prime=-1, dps=40, ratio=None):
    """The corrected profile u(y) in mpmath numbers: inner on y <= y_m, outer above.

    Parameters
    ----------
    y : sequence of floats -- heights in [0, 1]
    C, eta, y_m, gamma_s_prime, dps, ratio : as in :func:`u_inner_mp`

    Returns
    -------
    u : list of mpf, one per y
    """
    y = [float(v) for v in y]

    def compute():
        parts = _inner_parts(C, eta, y_m, gamma_s_prime, dps, ratio)
        inner = [_inner_sum(v, C, parts) for v in y if v <= y_m] + [_inner_sum(y_m, C, parts)]
        u_m = inner[-1][0]
        outer = [u_outer_mp(v, C, eta, y_m, gamma_s_prime, dps, u_m=u_m) for v in y if v > y_m]
        return [u for u, _ in inner[:-1]] + outer, max(lost for _, lost in inner)

    return _guarded(compute, dps)


def u_profile_mp(y, C, eta, y_m, gamma_s_prime=-1, dps=40, ratio=None):
    r"""The corrected profile ((12a), (12b), docs/model.md section 4) at ``dps`` digits, as float64.

    Parameters
    ----------
    y : ndarray, shape (n_y,) -- heights y* in [0, 1] (base 0, surface 1) [1]
    C : float or mpf -- root of (13) [1]
    eta : float -- outer parameter of (10a) [1]
    y_m : float -- matching point y*_m [1]
    gamma_s_prime : float -- surface curvature u''(1) [1]; sets the scale of u
    dps : int -- working digits (before rounding to float64)
    ratio : float, optional -- the ratio C solves (13) for: c1 from the base condition
        (see :func:`velocity_coefficients_mp`); needed where R(C) is steep

    Returns
    -------
    u : ndarray of float64, shape (n_y,) -- u*(y) [1], in units of sqrt(g H cos theta)

    References
    ----------
    Paper eqs. (12a), (12b) as corrected in docs/model.md section 4.2.
    """
    y = np.asarray(y, float)
    return np.array([float(v) for v in u_profile_mpf(y, C, eta, y_m, gamma_s_prime, dps, ratio)])


def u_profile_meijerg(y, C, eta, y_m, gamma_s_prime=-1, dps=15, ratio=None):
    r"""The velocity profile by the paper's route: the Meijer-G functions of (12a), at 15 digits.

    .. math::
        u_i(y) = \tfrac{2}{5} \{ \tfrac{c_1}{2} \Re[G_2(s) - G_2(C)]
                 + \tfrac{c_2}{4} [G_3(s) - G_3(C)] \}

    with :math:`G_2(z) = G^{2,0}_{1,3}(-z^2/4 \,|\, 1; 0,0,0)
    = -2 F_I(z) + 2\ln 2 - 2\gamma_E - i\pi`
    and :math:`G_3(z) = G^{3,0}_{1,3}(z/2, r=1/2 \,|\, 1; 0,0,0) = 4 E_K(z)` (the generalised
    G with r = 1/2 at z/2 is the ordinary one at z^2/4), both by ``mpmath.meijerg``; the
    printed (12a) is ``G_2(s) + G_3(s)`` without c1, c2 and the constant that makes
    ``u_i(0) = 0``.  The outer part is the corrected (12b); c1, c2 are computed at the same
    ``dps``.  This path is deliberately the slow one (two Meijer-G per point).

    Parameters and returns are those of :func:`u_profile_mp`.

    References
    ----------
    Paper eq. (12a); docs/model.md section 4.4.
    """
    y = np.asarray(y, float)
    with mp.workdps(dps):
        C, eta_mp, y_m_mp, g = _mpf(C), _mpf(eta), _mpf(y_m), _mpf(gamma_s_prime)
        c1, c2, _ = velocity_coefficients_mp(C, eta, y_m, gamma_s_prime, dps, ratio)

        def g2(z):  # (12a) first function, argument -s^2/4
            return mp.re(mp.meijerg([[], [1]], [[0, 0], [0]], -z**2 / 4))

        def g3(z):  # (12a) second function, generalised form at s/2 with r = 1/2
            return mp.meijerg([[], [1]], [[0, 0, 0], []], z / 2, r=mp.mpf(1) / 2)

        g2c, g3c = g2(C), g3(C)

        def inner(yy):
            s = C * mp.exp(-5 * _mpf(yy) / 2)
            return mp.mpf(2) / 5 * (c1 / 2 * (g2(s) - g2c) + c2 / 4 * (g3(s) - g3c))

        u_m = inner(y_m_mp)
        out = []
        for yy in y:
            if yy <= y_m:
                out.append(inner(yy))
            else:  # corrected (12b)
                out.append(u_m + g / eta_mp**2 * (mp.cos(eta_mp * (1 - y_m_mp))
                                                  - mp.cos(eta_mp * (1 - _mpf(yy)))))
        return np.array([float(v) for v in out])
