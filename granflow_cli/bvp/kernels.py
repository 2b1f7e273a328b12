r"""Compiled kernels of the fast phi solve and of the full velocity on its mesh.

The public functions of :mod:`granflow_cli.bvp.collocation` prepare plain arrays and call
these ``@njit(nogil=True, cache=True)`` kernels (the STUMPY habit: no Python object inside
a kernel, outputs allocated up front).  They release the GIL, so two threads solve two
problems at once.  docs/bvp.md section 10 describes the scheme; in short:

* **phi**: Hermite-Simpson collocation (the 4th-order scheme of ``solve_bvp``) of the
  system of :mod:`granflow_cli.bvp.equations` in ``t = ln(1 - y)``, with ``q = ln alpha*``
  carried as a fourth state (``q' = 0``), so that the Newton matrix is banded with 5 sub-
  and 5 super-diagonals and one band LU (partial pivoting, LAPACK's ``dgbtf2`` order)
  solves each step.  Newton is damped by solve_bvp's affine-invariant backtracking.
* **the collocation residual** is solve_bvp's own estimate (the rms of the relative
  residual of the C1 cubic over each interval, from its midpoint and two Lobatto points),
  so that ``tol`` means what it means for the scipy solver.
* **velocity**: the linear system ``(W, V, U)_t = A(t) (W, V, U)``, ``V = s dW/ds``,
  ``U = int_0^s W ds``, marched by the same Hermite-Simpson scheme (a 3 x 3 solve a step)
  on sub-steps of the phi mesh while w > 0; past a first zero (a flow reversal), the
  exponential w < 0 branch in the form ``(W/V, ln|V|, U/V)`` by 3-stage Radau IIA, whose
  steps follow the variation of the coefficient rather than its size, and in which the
  growth is a logarithm, so that nothing overflows.

Every kernel is deterministic and works on one problem: a result does not depend on what
else is solved in the same process, batch or thread.  They use numpy's error model: a
division by zero gives inf or NaN (which the Newton and march loops check for and report
as a status) rather than raising.
"""

import math

import numpy as np
from numba import njit

#: Largest exponent passed to exp (float64 overflows at ~709.8); the same guard as
#: :data:`granflow_cli.bvp.equations._EXP_CAP`, for wild Newton iterates.
EXP_CAP = 700.0
#: Band widths of the phi Newton matrix (4 states a node, 2 boundary rows at each end).
KL = 5
KU = 5
#: Boundary-condition kinds of :func:`phi_newton`.
BC_REGULAR = 0
BC_PRESSURE = 1
#: Relative step of the finite-difference Jacobian of the two surface conditions.
BC_FD_STEP = 1e-7
#: Lobatto offset of solve_bvp's residual estimate: mid +- h/2 sqrt(3/7).
LOBATTO = 0.5 * math.sqrt(3.0 / 7.0)
#: Newton: solve_bvp's backtracking constants (sigma, tau, trials).
ARMIJO_SIGMA = 0.2
BACKTRACK_TAU = 0.5
BACKTRACK_TRIALS = 4
#: Newton stops once a step is below this in every unknown (the states are O(1-30):
#: a relative 1e-11 or better), or the quadratic rate predicts the next one is.
NEWTON_STEP_TOL = 1e-10
#: Below this step size Newton goes on with chord steps (the last LU kept) while each
#: step is at most CHORD_CONTRACTION times the one before (solve_bvp reuses its
#: Jacobian in the same way).
CHORD_BELOW = 1e-3
CHORD_CONTRACTION = 0.2
#: A step that no longer halves once below this is at the rounding floor of the residual
#: (at l* = 100 the floor is near 1e-9 in w: its terms carry 1/l*^2 e^{2t+w}).
NEWTON_STALL = 1e-7
#: Iterations before a solve is declared not converged (measured: 5-9).
NEWTON_MAX_ITER = 40
#: Rescale the velocity state when |W| or |V| exceeds this (overflow guard).
RESCALE_ABOVE = 1e100
#: Radau IIA, 3 stages (order 5, stage order 3, L-stable): the nodes and the matrix
#: (Hairer & Wanner, Solving ODEs II, table IV.5.6), for the w < 0 branch.
_R6 = math.sqrt(6.0)
RADAU_C = np.array([(4.0 - _R6) / 10.0, (4.0 + _R6) / 10.0, 1.0])
RADAU_A = np.array([
    [(88.0 - 7.0 * _R6) / 360.0, (296.0 - 169.0 * _R6) / 1800.0, (-2.0 + 3.0 * _R6) / 225.0],
    [(296.0 + 169.0 * _R6) / 1800.0, (88.0 + 7.0 * _R6) / 360.0, (-2.0 - 3.0 * _R6) / 225.0],
    [(16.0 - _R6) / 36.0, (16.0 + _R6) / 36.0, 1.0 / 9.0]])
#: Newton on the stages stops at a step below this relative to them (2-4 iterations).
RADAU_NEWTON_TOL = 1e-14
RADAU_NEWTON_MAX = 30
#: The w < 0 branch after its zero: sigma relaxes from 0 to its slow manifold (~1/sqrt(q),
#: q = s^2 k_-^2) over a few 1/sqrt(q), and the steps must resolve that.  A step taken
#: at a distance tau past the zero is at most RADAU_FIRST kh_max / sqrt(1 + q) times
#: exp(sqrt(q) tau / RADAU_RELAX): the transient's derivatives decay like
#: exp(-2 sqrt(q) tau), so this keeps each step's error at about the first one's, in ~30
#: steps (RADAU_FIRST = 2 left u(1) 6.7e-9 from the reference at theta 21 deg, l* =
#: 0.01, where the zero lies deep in the layer; 1: 2.8e-9, for ~10 steps more).  A
#: transient step that would leave less than RADAU_MERGE of itself before a sub-step's
#: end goes to it.
RADAU_FIRST = 1.0
RADAU_RELAX = 3.0
#: (the growth factor's exponent is capped here: far past the zero the sub-steps decide)
RADAU_RELAX_CAP = 50.0
RADAU_MERGE = 0.5
#: The transient's steps are at least this times the zero's sub-step, and at most
#: RADAU_TRANSIENT_STEPS of them end between sub-steps (room in the outputs).
RADAU_FIRST_FLOOR = 1e-6
RADAU_TRANSIENT_STEPS = 100

#: Relative accuracy of a mesh node's position (a node only has to be where it is, the
#: same every time: 1e-10 of t takes 2-3 Newton steps a node, 1e-13 took 4-5).
MESH_XTOL = 1e-10
#: Kernel status codes (the Python side turns them into messages).
OK = 0
NOT_CONVERGED = 1
SINGULAR = 2
NOT_FINITE = 3


# --------------------------------------------------------------------------------------
# Scalar pieces of the phi system (equations.py, one point at a time)
# --------------------------------------------------------------------------------------

@njit(cache=True, nogil=True, error_model="numpy")
def log_sigmoid(x):
    """ln(1/(1 + e^-x)) for either sign of x."""
    if x >= 0.0:
        return -math.log1p(math.exp(-x))
    return x - math.log1p(math.exp(x))


@njit(cache=True, nogil=True, error_model="numpy")
def erfcx(x):
    """The scaled complementary error function exp(x^2) erfc(x).

    exp(x^2) erfc(x) directly up to x = 26 (relative error growing like x^2 eps, from the
    rounding of x^2: 2.1e-13 measured just below 26), the asymptotic series beyond (its
    sixth term is below 2e-13 there)."""
    if x < 26.0:
        return math.exp(x * x) * math.erfc(x)
    inv2 = 1.0 / (2.0 * x * x)
    series = 1.0 - inv2 * (1.0 - 3.0 * inv2 * (1.0 - 5.0 * inv2 * (1.0 - 7.0 * inv2)))
    return series / (x * math.sqrt(math.pi))


@njit(cache=True, nogil=True, error_model="numpy")
def phi_rhs(t, y, f, jac, phi_max, l_star, ln_p):
    """f = dY/dt of the phi system at one t, Y = (xi, z, w, q); and jac = df/dY, unless
    jac is empty (a (0, 0) array).

    Whether to fill jac is read from its size, not from a bool argument: numba compiles a
    function once per literal True or False it is called with, and this one (with
    :func:`_residual` around it) took 1-2 s to compile each time.

    ``ln_p = -inf`` is the regular problem; a finite ``ln_p`` adds the surface pressure
    term ``e^{2t} P/Pi`` (fixed_alpha family members).  Transcribes
    :func:`granflow_cli.bvp.equations.rhs` and :func:`~.rhs_jacobian` term by term.
    """
    xi = y[0]
    z = y[1]
    w = y[2]
    q = y[3]
    m = phi_max
    # phi = m sigmoid(xi) and e = m sigmoid(-xi) from one exponential, without the
    # cancellation of m - phi on the plateau
    ex = math.exp(-abs(xi))
    lp = math.log1p(ex)
    ln_m = math.log(m)
    if xi >= 0.0:
        ln_phi = ln_m - lp
        ln_e = ln_m - xi - lp
        phi = m / (1.0 + ex)
        e = m * ex / (1.0 + ex)
    else:
        ln_phi = ln_m + xi - lp
        ln_e = ln_m - lp
        phi = m * ex / (1.0 + ex)
        e = m / (1.0 + ex)
    e2t = math.exp(2.0 * t)
    e2tw = math.exp(min(2.0 * t + w, EXP_CAP))
    forcing = e2t - e2tw
    surface = 0.0
    if ln_p > -np.inf:
        ln_pi = q + 2.0 * ln_phi - 5.0 * ln_e
        surface = math.exp(min(2.0 * t + ln_p - ln_pi, EXP_CAP))
        forcing -= surface
    den = l_star * l_star * (2.0 * m + 3.0 * phi)
    big_e = math.exp(min(t - ln_phi + 5.0 * ln_e - q - w, EXP_CAP))
    f[0] = z
    f[1] = z - (e - phi) / m * z * z + forcing * m / den
    f[2] = big_e - (2.0 * e + 5.0 * phi) / m * z
    f[3] = 0.0
    if jac.shape[0] > 0:
        pe = phi * e / m
        for i in range(4):
            for j in range(4):
                jac[i, j] = 0.0
        jac[0, 1] = 1.0
        jac[1, 0] = (2.0 * pe / m * z * z
                     - 3.0 * forcing * m * pe / (den * (2.0 * m + 3.0 * phi))
                     + surface * (2.0 * e + 5.0 * phi) / den)
        jac[1, 1] = 1.0 - 2.0 * (e - phi) / m * z
        jac[1, 2] = -e2tw * m / den
        jac[1, 3] = surface * m / den
        jac[2, 0] = -big_e * (e + 5.0 * phi) / m - 3.0 * pe * z / m
        jac[2, 1] = -(2.0 * e + 5.0 * phi) / m
        jac[2, 2] = -big_e
        jac[2, 3] = -big_e


@njit(cache=True, nogil=True, error_model="numpy")
def _ln_pi(xi, q, phi_max):
    """ln Pi(phi) of (2): q + 2 ln phi - 5 ln(phi_max - phi)."""
    return (q + 2.0 * (math.log(phi_max) + log_sigmoid(xi))
            - 5.0 * (math.log(phi_max) + log_sigmoid(-xi)))


@njit(cache=True, nogil=True, error_model="numpy")
def surface_conditions(ya, out, bc_kind, s0, phi_max, l_star, ln_p):
    """The two surface rows at the truncation s0 (state ``ya``), into ``out``.

    BC_REGULAR: the regular expansion ``phi = c1 s + c3 s^3``, ``p_c = c1 s^2/2 + c3 s^4/4``
    (:func:`granflow_cli.bvp.equations.surface_expansion`) on ``z`` and ``w``.
    BC_PRESSURE: the local solution of ``phi phi'' = -K`` through ``phi(1) = 0`` and the
    mass above s0 (:func:`granflow_cli.bvp.fixed.solve_given_pressure`).
    """
    xi0 = ya[0]
    z0 = ya[1]
    w0 = ya[2]
    q = ya[3]
    m = phi_max
    ln_phi0 = math.log(m) + log_sigmoid(xi0)
    ln_e0 = math.log(m) + log_sigmoid(-xi0)
    phi0 = math.exp(ln_phi0)
    e0 = math.exp(ln_e0)
    ln_pi0 = q + 2.0 * ln_phi0 - 5.0 * ln_e0
    l2 = l_star * l_star
    if bc_kind == BC_REGULAR:
        inv_a = math.exp(-q)
        c1 = (phi0 / s0 + m**5 * inv_a * s0 * s0 / (24.0 * l2)) / (1.0 + s0 * s0 / (12.0 * l2))
        c3 = (c1 / (2.0 * l2) - m**5 * inv_a / (4.0 * l2)) / 6.0
        z_exp = (c1 * s0 + 3.0 * c3 * s0**3) / phi0 * m / e0
        p0 = c1 * s0 * s0 / 2.0 + c3 * s0**4 / 4.0
        out[0] = z0 - z_exp
        out[1] = w0 - (math.log(max(p0, 1e-300)) - ln_pi0)
    else:
        mass0 = phi0 * s0 / 2.0
        p = math.exp(ln_p) + mass0
        k = (p * e0**6 / math.exp(q) - phi0 * phi0 * e0) / (l2 * (2.0 * m + 3.0 * phi0))
        k = max(k, 1e-300)
        slope = phi0 / s0 * z0 * e0 / m
        out[0] = (math.log(s0) - ln_phi0 - 0.5 * math.log(math.pi / (2.0 * k))
                  - math.log(erfcx(slope / math.sqrt(2.0 * k))))
        out[1] = w0 - (math.log(mass0) - ln_pi0)


# --------------------------------------------------------------------------------------
# Band LU with partial pivoting (LAPACK dgbtf2 / dgbtrs, no transpose)
# --------------------------------------------------------------------------------------

@njit(cache=True, nogil=True, error_model="numpy")
def band_lu(ab, kl, ku, ipiv):
    """LU of a band matrix in place; ``ab[kl + ku + i - j, j] = A[i, j]`` (LAPACK layout,
    ``2 kl + ku + 1`` rows, the first ``kl`` for the fill-in).  Returns 0, or j + 1 when
    the pivot of column j is zero."""
    n = ab.shape[1]
    kv = ku + kl
    ju = 0
    info = 0
    for j in range(n):
        km = min(kl, n - 1 - j)
        jp = 0
        best = abs(ab[kv, j])
        for r in range(1, km + 1):
            v = abs(ab[kv + r, j])
            if v > best:
                best = v
                jp = r
        ipiv[j] = j + jp
        if ab[kv + jp, j] == 0.0:
            if info == 0:
                info = j + 1
            continue
        ju = max(ju, min(j + ku + jp, n - 1))
        if jp != 0:
            for c in range(j, ju + 1):
                a = ab[kv + jp + j - c, c]
                ab[kv + jp + j - c, c] = ab[kv + j - c, c]
                ab[kv + j - c, c] = a
        if km > 0:
            inv = 1.0 / ab[kv, j]
            for r in range(1, km + 1):
                ab[kv + r, j] *= inv
            for c in range(j + 1, ju + 1):
                pivot_row = ab[kv + j - c, c]
                if pivot_row != 0.0:
                    for r in range(1, km + 1):
                        ab[kv + j + r - c, c] -= ab[kv + r, j] * pivot_row
    return info


@njit(cache=True, nogil=True, error_model="numpy")
def band_solve(ab, kl, ku, ipiv, b):
    """Solve A x = b in place with the factors of :func:`band_lu`."""
    n = ab.shape[1]
    kv = ku + kl
    for j in range(n - 1):
        lm = min(kl, n - 1 - j)
        piv = ipiv[j]
        if piv != j:
            tmp = b[piv]
            b[piv] = b[j]
            b[j] = tmp
        bj = b[j]
        if bj != 0.0:
            for r in range(1, lm + 1):
                b[j + r] -= ab[kv + r, j] * bj
    for j in range(n - 1, -1, -1):
        if b[j] != 0.0:
            b[j] /= ab[kv, j]
            bj = b[j]
            for i in range(max(0, j - kv), j):
                b[i] -= ab[kv + i - j, j] * bj


# --------------------------------------------------------------------------------------
# The phi collocation system and its Newton solve
# --------------------------------------------------------------------------------------

@njit(cache=True, nogil=True, error_model="numpy")
def _residual(t, Y, F, fn, fm, ym, bc_kind, s0, phi_max, l_star, ln_p, ln_phi_bar, ab):
    """Collocation residual F (4n) and its band Jacobian ``ab``, unless ab is empty (a
    (0, 0) array; see :func:`phi_rhs`).

    Row order: 2 surface rows, 4 rows per interval (Hermite-Simpson), 2 base rows; unknowns
    node by node (xi, z, w, q).  ``fn``/``fm``: f at the nodes and midpoints (outputs),
    ``ym``: the Hermite-Simpson midpoint states.
    """
    n = t.size
    kv = KL + KU
    want_jac = ab.shape[0] > 0
    jn = np.empty((n, 4, 4)) if want_jac else np.empty((n, 0, 0))
    jm = np.empty((4, 4)) if want_jac else np.empty((0, 0))
    tmp = np.empty(4)
    for i in range(n):
        phi_rhs(t[i], Y[i], fn[i], jn[i], phi_max, l_star, ln_p)
    if want_jac:
        ab[:, :] = 0.0
    # surface rows (0, 1): analytic in z0 and w0 would do, but one finite-difference
    # formula serves both kinds of condition
    surface_conditions(Y[0], tmp, bc_kind, s0, phi_max, l_star, ln_p)
    F[0] = tmp[0]
    F[1] = tmp[1]
    if want_jac:
        ya = Y[0].copy()
        g = np.empty(4)
        for c in range(4):
            dx = BC_FD_STEP * max(1.0, abs(ya[c]))
            ya[c] = Y[0, c] + dx
            surface_conditions(ya, g, bc_kind, s0, phi_max, l_star, ln_p)
            ya[c] = Y[0, c]
            for r in range(2):
                ab[kv + r - c, c] = (g[r] - tmp[r]) / dx
    for i in range(n - 1):
        h = t[i + 1] - t[i]
        for k in range(4):
            ym[i, k] = 0.5 * (Y[i, k] + Y[i + 1, k]) - 0.125 * h * (fn[i + 1, k] - fn[i, k])
        phi_rhs(t[i] + 0.5 * h, ym[i], fm[i], jm, phi_max, l_star, ln_p)
        row = 2 + 4 * i
        for k in range(4):
            F[row + k] = Y[i + 1, k] - Y[i, k] - h / 6.0 * (fn[i, k] + 4.0 * fm[i, k]
                                                           + fn[i + 1, k])
        if want_jac:
            c0 = 4 * i
            for r in range(4):
                for c in range(4):
                    # dR/dy_i = -I - h/6 (J_i + 2 J_m) - h^2/12 J_m J_i, and
                    # dR/dy_{i+1} = I - h/6 (J_{i+1} + 2 J_m) + h^2/12 J_m J_{i+1}
                    prod0 = 0.0
                    prod1 = 0.0
                    for k in range(4):
                        prod0 += jm[r, k] * jn[i, k, c]
                        prod1 += jm[r, k] * jn[i + 1, k, c]
                    d0 = -h / 6.0 * (jn[i, r, c] + 2.0 * jm[r, c]) - h * h / 12.0 * prod0
                    d1 = -h / 6.0 * (jn[i + 1, r, c] + 2.0 * jm[r, c]) + h * h / 12.0 * prod1
                    if r == c:
                        d0 -= 1.0
                        d1 += 1.0
                    ab[kv + row + r - (c0 + c), c0 + c] = d0
                    ab[kv + row + r - (c0 + 4 + c), c0 + 4 + c] = d1
    # base rows: phi'(0) = 0 and p_c(0) = phi_bar
    yb = Y[n - 1]
    F[4 * n - 2] = yb[1]
    F[4 * n - 1] = yb[2] - ln_phi_bar + _ln_pi(yb[0], yb[3], phi_max)
    if want_jac:
        c0 = 4 * (n - 1)
        r0 = 4 * n - 2
        ab[kv + r0 - (c0 + 1), c0 + 1] = 1.0
        ln_m = math.log(phi_max)
        phi_b = math.exp(ln_m + log_sigmoid(yb[0]))
        e_b = math.exp(ln_m + log_sigmoid(-yb[0]))
        ab[kv + r0 + 1 - c0, c0] = (2.0 * e_b + 5.0 * phi_b) / phi_max
        ab[kv + r0 + 1 - (c0 + 2), c0 + 2] = 1.0
        ab[kv + r0 + 1 - (c0 + 3), c0 + 3] = 1.0


@njit(cache=True, nogil=True, error_model="numpy")
def _all_finite(a):
    """Whether every element of the 1-D array ``a`` is finite."""
    for v in a:
        if not math.isfinite(v):
            return False
    return True


@njit(cache=True, nogil=True, error_model="numpy")
def phi_newton(t, Y, bc_kind, s0, phi_max, l_star, ln_p, ln_phi_bar):
    """Newton on the collocation equations from the guess ``Y`` (n, 4), in place.

    Returns (status, iterations, max |last step|).  Damping: the affine-invariant test of
    solve_bvp (the step of the trial point, by the same LU, must have shrunk by
    ``1 - 2 alpha sigma`` in norm squared), with up to 4 halvings.  The trial point's
    residual is assembled with its Jacobian, so an accepted trial starts the next
    iteration without another assembly.
    """
    n = t.size
    size = 4 * n
    F = np.empty(size)
    F_trial = np.empty(size)
    step = np.empty(size)
    trial_step = np.empty(size)
    fn = np.empty((n, 4))
    fm = np.empty((n - 1, 4))
    ym = np.empty((n - 1, 4))
    ab = np.zeros((2 * KL + KU + 1, size))
    ab_trial = np.zeros((2 * KL + KU + 1, size))
    no_jac = np.empty((0, 0))
    ipiv = np.empty(size, dtype=np.int64)
    trial = np.empty_like(Y)
    previous = np.inf
    last = np.inf
    _residual(t, Y, F, fn, fm, ym, bc_kind, s0, phi_max, l_star, ln_p, ln_phi_bar, ab)
    for iteration in range(1, NEWTON_MAX_ITER + 1):
        # ab as its flat view: _all_finite has one signature, 1-D
        if not (_all_finite(F) and _all_finite(ab.reshape(ab.size))):
            return NOT_FINITE, iteration, last
        if band_lu(ab, KL, KU, ipiv) != 0:
            return SINGULAR, iteration, last
        for k in range(size):
            step[k] = -F[k]
        band_solve(ab, KL, KU, ipiv, step)
        cost = 0.0
        full = 0.0
        for k in range(size):
            cost += step[k] * step[k]
            full = max(full, abs(step[k]))
        if full <= NEWTON_STEP_TOL:
            # at the tolerance already: take the step undamped (a trial at this size
            # measures only the rounding of the residual)
            for i in range(n):
                for k in range(4):
                    Y[i, k] += step[4 * i + k]
            return OK, iteration, full
        alpha = 1.0
        finite = False
        for attempt in range(BACKTRACK_TRIALS + 1):
            for i in range(n):
                for k in range(4):
                    trial[i, k] = Y[i, k] + alpha * step[4 * i + k]
            # a full step below CHORD_BELOW, if accepted, goes on with chord steps (or
            # stops): its Jacobian would never be used
            chord_next = alpha == 1.0 and full < CHORD_BELOW
            _residual(t, trial, F_trial, fn, fm, ym, bc_kind, s0, phi_max, l_star, ln_p,
                      ln_phi_bar, no_jac if chord_next else ab_trial)
            finite = _all_finite(F_trial)
            if finite:
                for k in range(size):
                    trial_step[k] = -F_trial[k]
                band_solve(ab, KL, KU, ipiv, trial_step)
                trial_cost = 0.0
                for k in range(size):
                    trial_cost += trial_step[k] * trial_step[k]
                if trial_cost < (1.0 - 2.0 * alpha * ARMIJO_SIGMA) * cost:
                    break
            if attempt < BACKTRACK_TRIALS:
                alpha *= BACKTRACK_TAU
        if not finite:
            return NOT_FINITE, iteration, last
        for i in range(n):
            for k in range(4):
                Y[i, k] = trial[i, k]
        F, F_trial = F_trial, F
        ab, ab_trial = ab_trial, ab         # ab_trial now holds the factors just used
        last = 0.0
        for k in range(size):
            last = max(last, abs(alpha * step[k]))
        if alpha == 1.0 and (
                last <= NEWTON_STEP_TOL
                # the quadratic rate predicts a next step below NEWTON_STEP_TOL
                or (last < 1e-6 and last * last <= NEWTON_STEP_TOL * previous)
                # no more progress: the step is at the rounding floor of the residual
                or (last < NEWTON_STALL and last > 0.5 * previous)):
            return OK, iteration, last
        previous = last
        if alpha == 1.0 and last < CHORD_BELOW:
            # chord steps with the factors just used while they still contract: a
            # residual and a solve each, no assembly of the Jacobian and no LU; the
            # first is the trial's own (its residual at Y, by the same factors)
            first = True
            while iteration < NEWTON_MAX_ITER:
                iteration += 1
                if not first:
                    _residual(t, Y, F_trial, fn, fm, ym, bc_kind, s0, phi_max, l_star,
                              ln_p, ln_phi_bar, no_jac)
                    if not _all_finite(F_trial):
                        return NOT_FINITE, iteration, last
                    for k in range(size):
                        trial_step[k] = -F_trial[k]
                    band_solve(ab_trial, KL, KU, ipiv, trial_step)
                first = False
                chord = 0.0
                for k in range(size):
                    chord = max(chord, abs(trial_step[k]))
                if chord > CHORD_CONTRACTION * last:
                    break           # contracting too slowly: a Newton step from here
                for i in range(n):
                    for k in range(4):
                        Y[i, k] += trial_step[4 * i + k]
                previous = last
                last = chord
                if last <= NEWTON_STEP_TOL:
                    return OK, iteration, last
            _residual(t, Y, F, fn, fm, ym, bc_kind, s0, phi_max, l_star, ln_p, ln_phi_bar,
                      ab)
    return NOT_CONVERGED, NEWTON_MAX_ITER, last


@njit(cache=True, nogil=True, error_model="numpy")
def _hermite(ya, yb, fa, fb, h, u):
    """The cubic Hermite through (ya, fa) and (yb, fb) on a step h, at fraction u: the C1
    cubic of every solution and march here (solve_bvp's interpolant)."""
    return ((1.0 + 2.0 * u) * (1.0 - u) ** 2 * ya + h * u * (1.0 - u) ** 2 * fa
            + u * u * (3.0 - 2.0 * u) * yb + h * u * u * (u - 1.0) * fb)


@njit(cache=True, nogil=True, error_model="numpy")
def _hermite_slope(ya, yb, fa, fb, h, u):
    """The derivative of :func:`_hermite` at fraction u."""
    return (6.0 * u * (u - 1.0) * (ya - yb) / h + (1.0 - u) * (1.0 - 3.0 * u) * fa
            + u * (3.0 * u - 2.0) * fb)


@njit(cache=True, nogil=True, error_model="numpy")
def phi_slopes(t, Y, phi_max, l_star, ln_p, fn):
    """f at the nodes (the slopes of the C1 cubic through a solution), into ``fn``."""
    jac = np.empty((0, 0))
    for i in range(t.size):
        phi_rhs(t[i], Y[i], fn[i], jac, phi_max, l_star, ln_p)


@njit(cache=True, nogil=True, error_model="numpy")
def phi_residuals(t, Y, phi_max, l_star, ln_p, rms, fn):
    """solve_bvp's rms residual estimate per interval of the converged ``Y``, and f at the
    nodes (``fn``, the slopes of the C1 cubic).

    For the three physical states: the relative residual ``(y' - f)/(1 + |f|)`` of the
    cubic Hermite interpolant at the midpoint and at mid +- h/2 sqrt(3/7), combined with
    Lobatto weights: ``sqrt(0.5 (32/45 r_m^2 + 49/90 (r_1^2 + r_2^2)))``.
    """
    n = t.size
    jac = np.empty((0, 0))
    f = np.empty(4)
    yy = np.empty(4)
    for i in range(n):
        phi_rhs(t[i], Y[i], fn[i], jac, phi_max, l_star, ln_p)
    for i in range(n - 1):
        h = t[i + 1] - t[i]
        total = 0.0
        for point in range(3):
            u = 0.5 if point == 0 else (0.5 + LOBATTO if point == 1 else 0.5 - LOBATTO)
            weight = 32.0 / 45.0 if point == 0 else 49.0 / 90.0
            for k in range(4):
                yy[k] = _hermite(Y[i, k], Y[i + 1, k], fn[i, k], fn[i + 1, k], h, u)
            phi_rhs(t[i] + u * h, yy, f, jac, phi_max, l_star, ln_p)
            r2 = 0.0
            for k in range(3):
                dy = _hermite_slope(Y[i, k], Y[i + 1, k], fn[i, k], fn[i + 1, k], h, u)
                r = (dy - f[k]) / (1.0 + abs(f[k]))
                r2 += r * r
            total += weight * r2
        rms[i] = math.sqrt(0.5 * total)


@njit(cache=True, nogil=True, error_model="numpy")
def _mesh_cdf(t, t0, ln_delta, l_star, w_uniform, w_gauss, gauss_width, w_y, w_base,
              base, g_lo, g_hi, b_lo):
    """The cumulative density of :func:`equidistributed_mesh` at t, and its derivative."""
    s0 = math.exp(t0)
    span = -t0
    root2w = gauss_width * math.sqrt(2.0)
    st = math.exp(t)
    arg = (t - ln_delta) / root2w
    c = w_uniform * (t - t0) / span
    d = w_uniform / span
    c += w_gauss * (math.erf(arg) - g_lo) / (g_hi - g_lo)
    d += w_gauss * 2.0 / math.sqrt(math.pi) * math.exp(-arg * arg) / root2w / (g_hi - g_lo)
    c += w_y * (st - s0) / (1.0 - s0)
    d += w_y * st / (1.0 - s0)
    if base:
        # density 1/(y + l*) in y = 1 - e^t: nodes geometric in y above the base layer
        y = 1.0 - st
        c += w_base * (b_lo - math.log(1.0 + y / l_star)) / b_lo
        d += w_base * st / ((y + l_star) * b_lo)
    return c, d


@njit(cache=True, nogil=True, error_model="numpy")
def equidistributed_mesh(t0, n, ln_delta, l_star, w_uniform, w_gauss, gauss_width, w_y,
                         w_base, base_layer_below):
    """n nodes on [t0, 0] equidistributing the density of docs/bvp.md section 10.

    The density is a sum of terms whose cumulative distributions are closed forms:
    uniform in t (mass ``w_uniform``), a Gaussian in t of width ``gauss_width`` at the
    layer estimate ``ln_delta`` (mass ``w_gauss``), uniform in y (mass ``w_y``), and, when
    ``l_star < base_layer_below``, ``1/(y + l*)`` in y (mass ``w_base``): the base layer
    of width l* and geometric spacing above it.  Each node solves cdf(t) = i/(n-1) by
    Newton from the previous node, safeguarded by bisection.
    """
    s0 = math.exp(t0)
    root2w = gauss_width * math.sqrt(2.0)
    g_lo = math.erf((t0 - ln_delta) / root2w)
    g_hi = math.erf((0.0 - ln_delta) / root2w)
    base = l_star < base_layer_below
    b_lo = math.log(1.0 + (1.0 - s0) / l_star) if base else 1.0
    total = w_uniform + w_gauss + w_y + (w_base if base else 0.0)
    out = np.empty(n)
    out[0] = t0
    out[n - 1] = 0.0
    x = t0
    d = 0.0
    for i in range(1, n - 1):
        target = total * i / (n - 1)
        lo = out[i - 1]
        hi = 0.0
        if d > 0.0:
            # predicted from the last node's density: one evaluation fewer a node
            x = lo + total / (n - 1) / d
            if not x < hi:
                x = 0.5 * (lo + hi)
        for _ in range(100):
            c, d = _mesh_cdf(x, t0, ln_delta, l_star, w_uniform, w_gauss, gauss_width, w_y,
                             w_base, base, g_lo, g_hi, b_lo)
            if c < target:
                lo = x
            else:
                hi = x
            x_new = x - (c - target) / d
            # converged on the Newton step itself: a step below the rounding of x
            # leaves x_new == x at a bracket end, which is no reason to bisect
            if abs(x_new - x) <= MESH_XTOL * (1.0 + abs(x)):
                x = x_new
                break
            if not lo < x_new < hi:
                x_new = 0.5 * (lo + hi)
            x = x_new
        out[i] = x
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def _ln_bracket(xi, phi_max):
    """ln f of the explicit l* = 0 solution and d ln f / d xi
    (:func:`granflow_cli.bvp.guess._ln_bracket`)."""
    ln_x = log_sigmoid(xi)
    x = math.exp(ln_x)
    ln_e = math.log(phi_max) + log_sigmoid(-xi)
    poly = 8.0 + x * (-10.0 + x * (10.0 + x * (-5.0 + x)))
    dpoly = -10.0 + x * (20.0 + x * (-15.0 + 4.0 * x))
    value = math.log(phi_max / 4.0) + ln_x + math.log(poly) - 5.0 * ln_e
    slope = (1.0 - x) + dpoly / poly * x * (1.0 - x) + 5.0 * x
    return value, slope


@njit(cache=True, nogil=True, error_model="numpy")
def explicit_xi(s, alpha_star, phi_max):
    """xi of the explicit l* = 0 solution at distances s (ascending) from the surface:
    Newton on ``ln f(xi) = ln(s/alpha*)`` (f increasing in xi) from the previous point,
    safeguarded by bisection in [-60, 60]; to 1e-12 in xi."""
    out = np.empty(s.size)
    x = 0.0
    for i in range(s.size):
        target = math.log(s[i]) - math.log(alpha_star)
        lo = -60.0
        hi = 60.0
        for _ in range(200):
            value, slope = _ln_bracket(x, phi_max)
            if value > target:
                hi = x
            else:
                lo = x
            x_new = x - (value - target) / slope
            # converged on the Newton step (see equidistributed_mesh)
            if abs(x_new - x) <= 1e-12:
                x = x_new
                break
            if not lo < x_new < hi:
                x_new = 0.5 * (lo + hi)
            x = x_new
        out[i] = x
    return out


# --------------------------------------------------------------------------------------
# The full velocity on the phi mesh
# --------------------------------------------------------------------------------------

#: The columns of the phi states [xi, dxi/dt, ln(M/Pi)] in the cubics, as np.int64: a
#: literal integer argument would have numba compile the callee once for each value.
XI, Z, LN_MASS = np.int64(0), np.int64(1), np.int64(2)


@njit(cache=True, nogil=True, error_model="numpy")
def _ppoly_value(c, knots, k, state, t):
    """Value of state ``state`` of a PPoly with coefficients c (4, m, n_states) on
    interval k at t."""
    h = t - knots[k]
    return ((c[0, k, state] * h + c[1, k, state]) * h + c[2, k, state]) * h + c[3, k, state]


@njit(cache=True, nogil=True, error_model="numpy")
def _sk2(c, knots, k, t, ln_kappa_b, pressure_b, ln_alpha, phi_max):
    """``s^2 k^2`` at t in phi interval k, from the phi solve's third state ln(M/Pi)
    (docs/model.md section 7): on the w > 0 branch with ``(ln_kappa_b, pressure_b) =
    (ln kappa, 0)``; on w < 0 with ``(ln kappa_-, 2 p_c(1)/l*^2)``, the surface pressure's
    term added.  (The branch is given by these floats, not by a +-1: numba compiles a
    function again for each literal integer it is called with.)"""
    h = t - knots[k]
    lw = (((c[0, k, 2] * h + c[1, k, 2]) * h + c[2, k, 2]) * h + c[3, k, 2]) + 2.0 * t
    out = math.exp(min(ln_kappa_b + lw, EXP_CAP))
    if pressure_b > 0.0:
        xi = ((c[0, k, 0] * h + c[1, k, 0]) * h + c[2, k, 0]) * h + c[3, k, 0]
        ln_pi = (ln_alpha + 2.0 * (math.log(phi_max) + log_sigmoid(xi))
                 - 5.0 * (math.log(phi_max) + log_sigmoid(-xi)))
        out += pressure_b * math.exp(min(2.0 * t - ln_pi, EXP_CAP))
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def _hs_step(y0, y1, ta, h, qa, qm, qb):
    """One Hermite-Simpson step of (W, V, U)_t = A (W, V, U), A = [[0, 1, 0], [-q, 1, 0],
    [e^t, 0, 0]], from y0 at ta to y1 at ta + h (q = s^2 k^2 at the ends and midpoint):
    the w > 0 branch.

    The scheme's linear system ``(I - h/6 A_b - h/3 A_m + h^2/12 A_m A_b) y1 =
    (I + h/6 A_a + h/3 A_m + h^2/12 A_m A_a) y0`` written out for this A: U does not feed
    back, so (W, V) is a 2 x 2 solve and U follows."""
    sa = math.exp(ta)
    sm = math.exp(ta + 0.5 * h)
    sb = math.exp(ta + h)
    h2 = h * h / 12.0
    # right-hand side
    r0 = (1.0 - h2 * qa) * y0[0] + (0.5 * h + h2) * y0[1]
    r1 = ((-h * qa / 6.0 - h * qm / 3.0 - h2 * qa) * y0[0]
          + (1.0 + 0.5 * h + h2 * (1.0 - qm)) * y0[1])
    r2 = (h * sa / 6.0 + h * sm / 3.0) * y0[0] + h2 * sm * y0[1] + y0[2]
    # left-hand side
    l00 = 1.0 - h2 * qb
    l01 = -0.5 * h + h2
    l10 = h * qb / 6.0 + h * qm / 3.0 - h2 * qb
    l11 = 1.0 - 0.5 * h + h2 * (1.0 - qm)
    l20 = -(h * sb / 6.0 + h * sm / 3.0)
    l21 = h2 * sm
    det = l00 * l11 - l01 * l10
    w1 = (r0 * l11 - l01 * r1) / det
    v1 = (l00 * r1 - l10 * r0) / det
    y1[0] = w1
    y1[1] = v1
    y1[2] = r2 - l20 * w1 - l21 * v1


@njit(cache=True, nogil=True, error_model="numpy")
def surface_sk2(c, knots, t, ln_kappa, ln_kappa_minus, pressure_term, ln_alpha, phi_max):
    """``s^2 k^2`` of the w > 0 branch at t in the first phi interval (the truncation)."""
    return _sk2(c, knots, np.int64(0), t, ln_kappa, 0.0, ln_alpha, phi_max)


@njit(cache=True, nogil=True, error_model="numpy")
def _solve3(m, b):
    """b <- m^-1 b for a 3 x 3 m, by its adjugate (m = I + h A D with Radau's A and a
    positive diagonal D: far from singular, and no pivoting to compile).  Returns False
    if m is singular."""
    c00 = m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1]
    c01 = m[0, 2] * m[2, 1] - m[0, 1] * m[2, 2]
    c02 = m[0, 1] * m[1, 2] - m[0, 2] * m[1, 1]
    det = m[0, 0] * c00 + m[1, 0] * c01 + m[2, 0] * c02
    if det == 0.0 or not math.isfinite(det):
        return False
    c10 = m[1, 2] * m[2, 0] - m[1, 0] * m[2, 2]
    c11 = m[0, 0] * m[2, 2] - m[0, 2] * m[2, 0]
    c12 = m[0, 2] * m[1, 0] - m[0, 0] * m[1, 2]
    c20 = m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0]
    c21 = m[0, 1] * m[2, 0] - m[0, 0] * m[2, 1]
    c22 = m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]
    b0, b1, b2 = b[0], b[1], b[2]
    b[0] = (c00 * b0 + c01 * b1 + c02 * b2) / det
    b[1] = (c10 * b0 + c11 * b1 + c12 * b2) / det
    b[2] = (c20 * b0 + c21 * b1 + c22 * b2) / det
    return True


@njit(cache=True, nogil=True, error_model="numpy")
def _reversed_step(ta, h, sigma, lam, zeta, qa, q, m, b, S):
    """One Radau IIA step (3 stages, order 5, L-stable) of the w < 0 branch in the form
    ``sigma = W/V``, ``lam = ln|V|``, ``zeta = U/V``:

    ``sigma_t = 1 - sigma - q sigma^2``, ``lam_t = 1 + q sigma``,
    ``zeta_t = e^t sigma - (1 + q sigma) zeta``  (q = s^2 k_-^2 at the stages, ``q``).

    sigma's stages by Newton (from the slow manifold ``1 - sigma - q sigma^2 = 0`` when the
    step is stiff, from an Euler step otherwise), then lam by the stages' quadrature and
    zeta's linear stages.  Returns (sigma, lam, zeta) at ta + h and whether Newton
    converged; ``m``, ``b``, ``S`` are work arrays (3 x 3, 3, 3)."""
    if h * (1.0 + 2.0 * qa * sigma) > 1.0:
        for i in range(3):
            S[i] = 2.0 / (1.0 + math.sqrt(1.0 + 4.0 * q[i]))
    else:
        f0 = 1.0 - sigma - qa * sigma * sigma
        for i in range(3):
            S[i] = sigma + RADAU_C[i] * h * f0
    converged = False
    last = math.inf
    for _ in range(RADAU_NEWTON_MAX):
        for i in range(3):
            acc = 0.0
            for j in range(3):
                acc += RADAU_A[i, j] * (1.0 - S[j] - q[j] * S[j] * S[j])
                m[i, j] = h * RADAU_A[i, j] * (1.0 + 2.0 * q[j] * S[j])
            m[i, i] += 1.0
            b[i] = S[i] - sigma - h * acc
        if not _solve3(m, b):
            break
        size = 0.0
        scale = 0.0
        for i in range(3):
            S[i] -= b[i]
            size = max(size, abs(b[i]))
            scale = max(scale, abs(S[i]))
        if not size <= last and size > RADAU_NEWTON_TOL * scale:
            break        # diverging (or NaN) before reaching the tolerance
        if size <= RADAU_NEWTON_TOL * scale:
            converged = True
            break
        last = size
    lam1 = lam
    for j in range(3):
        lam1 += h * RADAU_A[2, j] * (1.0 + q[j] * S[j])
    for i in range(3):
        acc = 0.0
        for j in range(3):
            g = 1.0 + q[j] * S[j]
            m[i, j] = h * RADAU_A[i, j] * g
            acc += RADAU_A[i, j] * math.exp(ta + RADAU_C[j] * h) * S[j]
        m[i, i] += 1.0
        b[i] = zeta + h * acc
    if not _solve3(m, b):
        converged = False
    return S[2], lam1, b[2], converged


@njit(cache=True, nogil=True, error_model="numpy")
def reversed_march(c, knots, k, t, sigma, lam, zeta, n_sub, h_scale, ln_kappa,
                   ln_kappa_minus, pressure_term, ln_alpha, phi_max, t_out, y_out, log_out,
                   branch_out, q_out, n_out):
    """The w < 0 branch of a reversing flow from its first zero (t in phi interval k) to
    the base, by :func:`_reversed_step` on ``n_sub`` equal sub-steps of each phi interval.

    From the zero the steps start at ``h_scale / sqrt(1 + q)`` and grow as sigma's
    relaxation from 0 to its slow manifold (``~1/sqrt(q)``) decays (RADAU_RELAX), until
    the sub-steps take over: after it the steps follow the variation of q, not sqrt(q)
    (the linear form needs ``sqrt(q) h`` small: 30 000-42 000 steps at l* = 1e-3).
    Each point is stored as ``(W, V, U) = (-sigma, -1, -zeta)`` at the scale ``exp(lam)``
    (V < 0 on this branch), with branch -1 and its q in ``q_out``.
    Returns (points used, status)."""
    m = np.empty((3, 3))
    b = np.empty(3)
    S = np.empty(3)
    q = np.empty(3)
    n_knots = knots.size
    qa = _sk2(c, knots, k, t, ln_kappa_minus, pressure_term, ln_alpha, phi_max)
    q_out[n_out - 1] = qa
    t_zero = t
    h_floor = RADAU_FIRST_FLOOR * (knots[k + 1] - knots[k]) / n_sub
    for kk in range(k, n_knots - 1):
        hk = (knots[kk + 1] - knots[kk]) / n_sub
        for j in range(n_sub):
            g = knots[kk + 1] if j == n_sub - 1 else knots[kk] + (j + 1) * hk
            while t < g:
                h = g - t
                root_q = math.sqrt(qa)
                h_trans = max(h_floor, h_scale / math.sqrt(1.0 + qa) * math.exp(
                    min(root_q * (t - t_zero) / RADAU_RELAX, RADAU_RELAX_CAP)))
                if h_trans < h and g - t - h_trans > RADAU_MERGE * h_trans:
                    h = h_trans
                for i in range(3):
                    q[i] = _sk2(c, knots, kk, t + RADAU_C[i] * h, ln_kappa_minus,
                                pressure_term, ln_alpha, phi_max)
                sigma, lam, zeta, ok = _reversed_step(t, h, sigma, lam, zeta, qa, q, m, b,
                                                      S)
                if not ok or not (math.isfinite(sigma) and math.isfinite(lam)
                                  and math.isfinite(zeta)):
                    return n_out, NOT_CONVERGED if math.isfinite(lam) else NOT_FINITE
                if n_out == t_out.size:
                    return n_out, NOT_CONVERGED
                t = g if h == g - t else t + h
                qa = q[2]
                t_out[n_out] = t
                y_out[n_out, 0] = -sigma
                y_out[n_out, 1] = -1.0
                y_out[n_out, 2] = -zeta
                log_out[n_out] = lam
                branch_out[n_out] = -1
                q_out[n_out] = qa
                n_out += 1
    return n_out, OK


@njit(cache=True, nogil=True, error_model="numpy")
def march_substeps(c, knots, ln_kappa, ln_kappa_minus, pressure_term, ln_alpha, phi_max,
                   kh_max, min_substeps):
    """Sub-steps of each phi interval for the w > 0 branch of :func:`velocity_march`: at
    least ``min_substeps``, and enough that ``sqrt(s^2 k^2)`` times the step in t stays
    below ``kh_max`` on either branch at both ends (the larger coefficient decides).

    The w < 0 branch's coefficient counts too: an error dt in the first zero's position
    is an error of about ``sqrt(s^2 k_-^2) dt`` relative in everything below it (at
    theta = 21 deg, where k_- = 14 k, u(1) was 4e-7 off with k alone at l* = 1e-3)."""
    m = knots.size - 1
    out = np.empty(m, dtype=np.int64)
    q_prev = 0.0
    for k in range(m + 1):
        j = min(k, m - 1)
        q = max(_sk2(c, knots, j, knots[k], ln_kappa, 0.0, ln_alpha, phi_max),
                _sk2(c, knots, j, knots[k], ln_kappa_minus, pressure_term, ln_alpha, phi_max))
        if k > 0:
            n = math.ceil(math.sqrt(max(q_prev, q)) * (knots[k] - knots[k - 1]) / kh_max)
            out[k - 1] = max(min_substeps, n)
        q_prev = q
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def velocity_march(c, knots, substeps, reversed_substeps, kh_max, ln_kappa,
                   ln_kappa_minus, pressure_term, ln_alpha, phi_max, s0, k2_surface, t_out,
                   y_out, log_out, branch_out, q_out):
    """March (W, V, U) from the truncation s0 to the base on sub-steps of the phi mesh.

    ``substeps[k]`` Hermite-Simpson sub-intervals of phi interval k on the w > 0 branch,
    from the series ``w = s - k^2(1) s^3/6``.  At the first sign change of W the zero is
    located on the step's cubic Hermite interpolant (bisection), the step is redone to
    it, and :func:`reversed_march` takes the w < 0 branch from there (w, w', U
    continuous) on ``reversed_substeps`` sub-steps an interval, its first step
    ``RADAU_FIRST kh_max / sqrt(1 + q)``.  On w > 0 the state is divided by its size
    whenever |W| or |V| passes RESCALE_ABOVE, the logarithm of the factor kept in
    ``log_out``.

    Outputs (allocated by the caller, one row per point): ``t_out``, ``y_out`` (W, V, U
    at the scale ``exp(log_out)``), ``branch_out`` (+1, -1, and -2 at the first zero),
    ``q_out`` (``s^2 k_-^2`` at the points of the w < 0 branch, the zero included; 0 on
    w > 0).  Returns (points used, t of the first zero or NaN, status).
    """
    y = np.empty(3)
    y1 = np.empty(3)
    t = math.log(s0)
    y[0] = s0 - k2_surface * s0**3 / 6.0
    y[1] = s0 - k2_surface * s0**3 / 2.0
    y[2] = s0 * s0 / 2.0 - k2_surface * s0**4 / 24.0
    log_scale = 0.0
    t_out[0] = t
    for j in range(3):
        y_out[0, j] = y[j]
    log_out[0] = 0.0
    branch_out[0] = 1
    q_out[0] = 0.0
    n_out = 1
    qa = 0.0
    m = knots.size - 1
    for k in range(m):
        ta_k = knots[k]
        tb_k = knots[k + 1]
        n_sub = substeps[k]
        hk = (tb_k - ta_k) / n_sub
        for j in range(n_sub):
            ta = ta_k + j * hk
            tb = tb_k if j == n_sub - 1 else ta + hk
            h = tb - ta
            if n_out == 1:
                qa = _sk2(c, knots, k, ta, ln_kappa, 0.0, ln_alpha, phi_max)
            qm = _sk2(c, knots, k, ta + 0.5 * h, ln_kappa, 0.0, ln_alpha, phi_max)
            qb = _sk2(c, knots, k, tb, ln_kappa, 0.0, ln_alpha, phi_max)
            _hs_step(y, y1, ta, h, qa, qm, qb)
            if not (math.isfinite(y1[0]) and math.isfinite(y1[1]) and math.isfinite(y1[2])):
                return n_out, np.nan, NOT_FINITE
            if y1[0] <= 0.0 < y[0]:
                # the zero of the cubic Hermite interpolant of W (W_t = V) in [ta, tb]
                lo = 0.0
                hi = 1.0
                for _ in range(60):
                    u = 0.5 * (lo + hi)
                    if _hermite(y[0], y1[0], y[1], y1[1], h, u) > 0.0:
                        lo = u
                    else:
                        hi = u
                tz = ta + 0.5 * (lo + hi) * h
                hz = tz - ta
                if hz > 0.0:
                    qz = _sk2(c, knots, k, tz, ln_kappa, 0.0, ln_alpha, phi_max)
                    qmz = _sk2(c, knots, k, ta + 0.5 * hz, ln_kappa, 0.0, ln_alpha, phi_max)
                    _hs_step(y, y1, ta, hz, qa, qmz, qz)
                else:
                    for i in range(3):
                        y1[i] = y[i]
                y1[0] = 0.0
                t_out[n_out] = tz
                for i in range(3):
                    y_out[n_out, i] = y1[i]
                log_out[n_out] = log_scale
                branch_out[n_out] = -2      # the zero: the last point of branch +1 too
                n_out += 1
                n_out, status = reversed_march(
                    c, knots, k, tz, 0.0, math.log(abs(y1[1])) + log_scale, y1[2] / y1[1],
                    reversed_substeps, RADAU_FIRST * kh_max,
                    ln_kappa, ln_kappa_minus, pressure_term, ln_alpha, phi_max, t_out,
                    y_out, log_out, branch_out, q_out, n_out)
                return n_out, tz, status
            for i in range(3):
                y[i] = y1[i]
            qa = qb
            size = max(abs(y[0]), abs(y[1]))
            if size > RESCALE_ABOVE:
                y[0] /= size
                y[1] /= size
                y[2] /= size
                log_scale += math.log(size)
            t_out[n_out] = tb
            for i in range(3):
                y_out[n_out, i] = y[i]
            log_out[n_out] = log_scale
            branch_out[n_out] = 1
            q_out[n_out] = 0.0
            n_out += 1
    return n_out, np.nan, OK


@njit(cache=True, nogil=True, error_model="numpy")
def velocity_collocation(c, knots, ln_kappa, ln_kappa_minus, pressure_term, ln_alpha,
                         phi_max, s0, kh_max, min_substeps):
    """:func:`velocity_march` on the sub-steps of :func:`march_substeps` (w > 0) and
    ``max(1, min_substeps // 2)`` sub-steps an interval on w < 0, from the surface series
    with the ``k^2(1)`` of :func:`surface_sk2`, in one call.

    Returns (t, (W, V, U), log scale, branch, q) at the points used, t of the first zero
    or NaN, status, and ``k^2(1)``.
    """
    k2 = surface_sk2(c, knots, math.log(s0), ln_kappa, ln_kappa_minus, pressure_term,
                     ln_alpha, phi_max) / s0**2
    substeps = march_substeps(c, knots, ln_kappa, ln_kappa_minus, pressure_term, ln_alpha,
                              phi_max, kh_max, min_substeps)
    reversed_substeps = max(1, min_substeps // 2)
    # w > 0 takes at least as many points an interval as w < 0; the zero, the start and
    # the transient's steps between the w < 0 sub-steps come on top
    size = substeps.sum() + 3 + RADAU_TRANSIENT_STEPS
    t_out = np.empty(size)
    y_out = np.empty((size, 3))
    log_out = np.empty(size)
    branch_out = np.empty(size, dtype=np.int64)
    q_out = np.empty(size)
    n_out, t_zero, status = velocity_march(c, knots, substeps, reversed_substeps, kh_max,
                                           ln_kappa, ln_kappa_minus, pressure_term,
                                           ln_alpha, phi_max, s0, k2, t_out, y_out,
                                           log_out, branch_out, q_out)
    return (t_out[:n_out], y_out[:n_out], log_out[:n_out], branch_out[:n_out],
            q_out[:n_out], t_zero, status, k2)


# --------------------------------------------------------------------------------------
# Quadrature and checks of a continuous phi (validate.py)
# --------------------------------------------------------------------------------------

@njit(cache=True, nogil=True, error_model="numpy")
def _phi_of_xi(xi, phi_max):
    return math.exp(math.log(phi_max) + log_sigmoid(xi))


@njit(cache=True, nogil=True, error_model="numpy")
def phi_quadrature(c, knots, phi_max, gl_x, gl_w, length, slope):
    """One pass of Gauss-Legendre over every interval of a continuous phi in t.

    ``c`` (4, m, k), ``knots`` (m + 1,): the PPoly of the states, xi first.  Returns
    (mass above the truncation, L2 numerator against (7) or NaN when ``length`` <= 0,
    min phi, max phi, largest fall of phi with t along nodes and Gauss points, whether
    every value is finite).  The L2 pass splits the interval holding the kink
    ``t = ln(length)`` of (7) (docs/bvp.md section 5); phi_asym = phi_max for
    s >= length, ``slope`` s above.
    """
    m = knots.size - 1
    mass = 0.0
    l2 = 0.0
    lo = np.inf
    hi = -np.inf
    fall = -np.inf
    finite = True
    kink = math.log(length) if length > 0.0 else np.nan
    previous = _phi_of_xi(_ppoly_value(c, knots, np.int64(0), XI, knots[0]), phi_max)
    # phi and s at the GL points of the interval: the L2 pass reuses them where the
    # interval holds no kink
    phi_g = np.empty(gl_x.size)
    s_g = np.empty(gl_x.size)
    for k in range(m):
        a = knots[k]
        b = knots[k + 1]
        # mass and the checks: GL points of the whole interval, then its right node
        half = 0.5 * (b - a)
        for g in range(gl_x.size):
            t = a + half * (1.0 + gl_x[g])
            phi = _phi_of_xi(_ppoly_value(c, knots, k, XI, t), phi_max)
            s_g[g] = math.exp(t)
            phi_g[g] = phi
            mass += half * gl_w[g] * phi * s_g[g]
            if not math.isfinite(phi):
                finite = False
            lo = min(lo, phi)
            hi = max(hi, phi)
            fall = max(fall, previous - phi)
            previous = phi
        phi = _phi_of_xi(_ppoly_value(c, knots, k, XI, b), phi_max)
        lo = min(lo, phi)
        hi = max(hi, phi)
        fall = max(fall, previous - phi)
        previous = phi
        if not math.isfinite(phi):
            finite = False
        if length > 0.0 and not a < kink < b:
            for g in range(gl_x.size):
                asym = phi_max if s_g[g] >= length else slope * s_g[g]
                l2 += half * gl_w[g] * (phi_g[g] - asym) ** 2 * s_g[g]
        elif length > 0.0:
            # the interval split at the kink
            for piece in range(2):
                pa = a if piece == 0 else kink
                pb = kink if piece == 0 else b
                ph = 0.5 * (pb - pa)
                for g in range(gl_x.size):
                    t = pa + ph * (1.0 + gl_x[g])
                    s = math.exp(t)
                    phi = _phi_of_xi(_ppoly_value(c, knots, k, XI, t), phi_max)
                    asym = phi_max if s >= length else slope * s
                    l2 += ph * gl_w[g] * (phi - asym) ** 2 * s
    if not length > 0.0:
        l2 = np.nan
    return mass, l2, lo, hi, fall, finite


@njit(cache=True, nogil=True, error_model="numpy")
def _interval(knots, x):
    """The interval k of the ascending ``knots`` that holds x, ``knots[k] <= x <
    knots[k + 1]``, clipped to [0, knots.size - 2] (extrapolation): np.searchsorted(knots,
    x, "right") - 1 by bisection, whose numba overload took 1 s to compile."""
    lo = 0
    hi = knots.size
    while lo < hi:
        mid = (lo + hi) // 2
        if knots[mid] <= x:
            lo = mid + 1
        else:
            hi = mid
    return min(max(lo - 1, 0), knots.size - 2)


@njit(cache=True, nogil=True, error_model="numpy")
def _dense_phi_at_t(c, knots, t, phi_max, ln_alpha, p_surface, out, q):
    """phi, d phi/dy and p_c at t = ln s of the C1 cubics ``c`` (4, m, 3) (PPoly's
    layout, extrapolated past its ends) into out[:, q]."""
    k = _interval(knots, t)
    xi = _ppoly_value(c, knots, k, XI, t)
    z = _ppoly_value(c, knots, k, Z, t)
    w = _ppoly_value(c, knots, k, LN_MASS, t)
    ln_m = math.log(phi_max)
    ln_phi = ln_m + log_sigmoid(xi)
    ln_e = ln_m + log_sigmoid(-xi)
    phi = math.exp(ln_phi)
    e = math.exp(ln_e)
    out[0, q] = phi
    # d phi/dy = -d phi/ds = -(phi e / phi_max) z / s
    out[1, q] = -(phi * e / phi_max) * z / math.exp(t)
    out[2, q] = p_surface + math.exp(ln_alpha + 2.0 * ln_phi - 5.0 * ln_e + w)


@njit(cache=True, nogil=True, error_model="numpy")
def dense_phi_states(c, knots, y, phi_max, ln_alpha, s0, c1, c3, p_surface, out):
    """phi, d phi/dy and p_c at heights y of a continuous solution, into ``out`` (3, n):
    its cubics (:func:`_dense_phi_at_t`) for ``s = 1 - y >= s0``, the surface expansion
    ``c1 s + c3 s^3`` below (:meth:`granflow_cli.bvp.solution.DensePhi.evaluate`)."""
    for q in range(y.size):
        s = 1.0 - y[q]
        if s >= s0:
            _dense_phi_at_t(c, knots, math.log(s), phi_max, ln_alpha, p_surface, out, q)
        else:
            st = max(s, 0.0)
            out[0, q] = c1 * st + c3 * st**3
            out[1, q] = -(c1 + 3.0 * c3 * st**2)
            out[2, q] = p_surface + c1 * st**2 / 2.0 + c3 * st**4 / 4.0


@njit(cache=True, nogil=True, error_model="numpy")
def dense_phi_states_t(c, knots, t, phi_max, ln_alpha, p_surface, out):
    """:func:`dense_phi_states` at t = ln(1 - y) >= ln s0 given directly."""
    for q in range(t.size):
        _dense_phi_at_t(c, knots, t[q], phi_max, ln_alpha, p_surface, out, q)


@njit(cache=True, nogil=True, error_model="numpy")
def half_value_t(c, knots):
    """t where xi = 0 (phi = phi_max/2) on an increasing xi, by bisection on the interval
    that brackets it; NaN when no interval does."""
    m = knots.size - 1
    for k in range(m):
        xa = _ppoly_value(c, knots, k, XI, knots[k])
        xb = _ppoly_value(c, knots, k, XI, knots[k + 1])
        if xa < 0.0 <= xb:
            lo = knots[k]
            hi = knots[k + 1]
            for _ in range(80):
                mid = 0.5 * (lo + hi)
                if _ppoly_value(c, knots, k, XI, mid) < 0.0:
                    lo = mid
                else:
                    hi = mid
                if hi - lo <= 1e-13 * max(1.0, abs(mid)):
                    break
            return 0.5 * (lo + hi)
    return np.nan


@njit(cache=True, nogil=True, error_model="numpy")
def coarse_fine_phi_difference(tc, Yc, fnc, tf, Yf, fnf, phi_max):
    """max |phi_fine - phi_coarse| over the fine nodes and midpoints, each phi through the
    C1 cubic of its own xi; the coarse mesh is every other fine node."""
    worst = 0.0
    for j in range(tf.size - 1):
        k = j // 2                      # the coarse interval holding fine interval j
        hc = tc[k + 1] - tc[k]
        hf = tf[j + 1] - tf[j]
        for u in (0.0, 0.5):
            t = tf[j] + u * hf
            fine = _hermite(Yf[j, 0], Yf[j + 1, 0], fnf[j, 0], fnf[j + 1, 0], hf, u)
            coarse = _hermite(Yc[k, 0], Yc[k + 1, 0], fnc[k, 0], fnc[k + 1, 0], hc,
                              (t - tc[k]) / hc)
            worst = max(worst, abs(_phi_of_xi(fine, phi_max) - _phi_of_xi(coarse, phi_max)))
    return worst


# --------------------------------------------------------------------------------------
# The fast phi solve: Newton levels, error bound, one refinement (collocation.py)
# --------------------------------------------------------------------------------------

#: The coarsest Newton level: every COARSEST-th node (every 4th where the node count does
#: not allow it).
COARSEST = 8
#: The error bound is the coarse-fine difference over this (see :func:`phi_error_bound`).
BOUND_DIVISOR = 8.0
#: Differences below this are at the rounding of the solves: no rate is read from them.
ROUNDING_DIFFERENCE = 1e-12
#: :func:`phi_collocation`'s outcomes beside OK: a bound above tol after the refinement,
#: a Newton that failed (its kernel status returned too), the coarse levels failed.
BOUND_ABOVE_TOL = 4
NEWTON_FAILED = 1
LEVELS_FAILED = 5


@njit(cache=True, nogil=True, error_model="numpy")
def richardson_factor(d_fine, d_coarse):
    """Bound of the finest error over ``d_fine`` (finest - middle) from ``d_coarse``
    (middle - coarsest): the rate ``rho = d_coarse / d_fine`` (16 at 4th order) gives the
    error ``d_fine / (rho - 1)``; the bound is twice it, and never below 1/BOUND_DIVISOR
    (the asymptotic bound) nor taken from rounding-level differences.  A rate below 1.5 (no
    convergence shown) gives 4."""
    if not (d_fine > ROUNDING_DIFFERENCE and d_coarse > ROUNDING_DIFFERENCE):
        return 1.0 / BOUND_DIVISOR
    rho = d_coarse / d_fine
    return max(1.0 / BOUND_DIVISOR, 2.0 / (max(rho, 1.5) - 1.0))


@njit(cache=True, nogil=True, error_model="numpy")
def phi_error_bound(tc, Yc, fnc, tf, Yf, fnf, t2, Y2, fn2, phi_max, three):
    """A posteriori error of the solve (tf, Yf, fnf) from the one on every other node
    (tc, ...), and where ``three``, from the one on every fourth too (t2, ...).

    Hermite-Simpson is 4th order in h, so the coarse error is about 16 times the fine
    one and their difference about 15 times; the bound is the difference over 8, twice
    the asymptotic estimate (measured: coarse - fine over the fine error 13-17 for
    alpha*, 8-15 for phi, docs/bvp.md section 10).  On coarse meshes the solves are not
    yet in that regime (at 61 nodes, tol 1e-3, the difference was down to 1.9 times the
    error): the difference of the two coarser solves says so, and the bound follows the
    convergence it shows (:func:`richardson_factor`).  phi is compared at every fine node
    and midpoint, through both interpolants, so the bound covers phi between the nodes.

    Returns (phi bound [1, absolute], ln alpha* bound [1, = relative error of alpha*]).
    """
    d_phi = coarse_fine_phi_difference(tc, Yc, fnc, tf, Yf, fnf, phi_max)
    d_q = abs(Yf[0, 3] - Yc[0, 3])
    if not three:
        return d_phi / BOUND_DIVISOR, d_q / BOUND_DIVISOR
    d2_phi = coarse_fine_phi_difference(t2, Y2, fn2, tc, Yc, fnc, phi_max)
    d2_q = abs(Yc[0, 3] - Y2[0, 3])
    return d_phi * richardson_factor(d_phi, d2_phi), d_q * richardson_factor(d_q, d2_q)


@njit(cache=True, nogil=True, error_model="numpy")
def _slopes_of(t, Y, phi_max, l_star, ln_p):
    fn = np.empty_like(Y)
    phi_slopes(t, Y, phi_max, l_star, ln_p, fn)
    return fn


@njit(cache=True, nogil=True, error_model="numpy")
def phi_collocation(t, Y_start, first, tol, bc_kind, s0, phi_max, l_star, ln_p, ln_phi_bar):
    """The fast phi solve on the mesh t (docs/bvp.md section 10), from ``Y_start`` (the
    guess on every ``first``-th node of t).

    ``first`` > 1: Newton on every ``first``-th node (COARSEST or 4), then on every
    fourth and every other node from that solution's cubics, then on all of t: the
    iterations far from the solution cost an eighth.  ``first`` = 1 (when those levels
    failed): Newton on all of t from the guess, then on every other node from the
    solution.  The bound (:func:`phi_error_bound`) compares the last two levels (three
    where there are); where it exceeds tol, every interval is halved once and solved again
    from the solution, which becomes the coarse solve of the new bound.

    Returns (outcome, Newton status, iterations, refined, phi bound, ln alpha* bound,
    (t, Y, fn) of the solution, (t, Y, fn) of its coarse solve (empty without one), rms
    residuals): outcome OK, BOUND_ABOVE_TOL, NEWTON_FAILED (the solution is the failed
    iterate) or LEVELS_FAILED (call again with the guess on all of t, ``first`` = 1).
    """
    niter = 0
    empty_t = np.empty(0)
    empty_y = np.empty((0, 4))
    have_coarse = False
    three = False
    tc, Yc, fnc = empty_t, empty_y, empty_y
    t2, Y2, fn2 = empty_t, empty_y, empty_y
    if first > 1:
        level_t = t[::first].copy()
        level_Y = Y_start.copy()
        step = first
        while True:
            status, more, _ = phi_newton(level_t, level_Y, bc_kind, s0, phi_max, l_star, ln_p,
                                         ln_phi_bar)
            niter += more
            if status != OK:
                return (LEVELS_FAILED, status, niter, False, np.inf, np.inf, level_t,
                        level_Y, empty_y, tc, Yc, fnc, empty_t)
            if step == 1:
                break
            fn = _slopes_of(level_t, level_Y, phi_max, l_star, ln_p)
            if step == 4:
                t2, Y2, fn2 = level_t, level_Y, fn
                three = True
            if step == 2:
                tc, Yc, fnc = level_t, level_Y, fn
                have_coarse = True
            step //= 2
            new_t = t[::step].copy()
            level_Y = hermite_states(level_t, level_Y, fn, new_t)
            level_t = new_t
        tf, Yf = level_t, level_Y
    else:
        tf, Yf = t, Y_start.copy()
        status, more, _ = phi_newton(tf, Yf, bc_kind, s0, phi_max, l_star, ln_p, ln_phi_bar)
        niter += more
        if status != OK:
            return (NEWTON_FAILED, status, niter, False, np.inf, np.inf, tf, Yf, empty_y, tc,
                    Yc, fnc, empty_t)
        t_half = t[::2].copy()
        Y_half = Yf[::2].copy()
        status_c, more, _ = phi_newton(t_half, Y_half, bc_kind, s0, phi_max, l_star, ln_p,
                                       ln_phi_bar)
        niter += more
        if status_c == OK:
            tc, Yc = t_half, Y_half
            fnc = _slopes_of(tc, Yc, phi_max, l_star, ln_p)
            have_coarse = True
    fnf = _slopes_of(tf, Yf, phi_max, l_star, ln_p)
    bound_phi = np.inf
    bound_q = np.inf
    if have_coarse:
        # bool(): a flag that is False on one path reaches the call as a literal, which
        # numba would compile the bound for separately
        bound_phi, bound_q = phi_error_bound(tc, Yc, fnc, tf, Yf, fnf, t2, Y2, fn2, phi_max,
                                             bool(three))
    refined = False
    if not max(bound_phi, bound_q) <= tol:
        # one refinement, from the first solution: it becomes the coarse solve
        tr = np.empty(2 * tf.size - 1)
        for i in range(tf.size):
            tr[2 * i] = tf[i]
        for i in range(tf.size - 1):
            tr[2 * i + 1] = 0.5 * (tf[i] + tf[i + 1])
        Yr = hermite_states(tf, Yf, fnf, tr)
        status, more, _ = phi_newton(tr, Yr, bc_kind, s0, phi_max, l_star, ln_p, ln_phi_bar)
        niter += more
        if status != OK:
            return (NEWTON_FAILED, status, niter, True, np.inf, np.inf, tr, Yr, empty_y, tc,
                    Yc, fnc, empty_t)
        fnr = _slopes_of(tr, Yr, phi_max, l_star, ln_p)
        bound_phi, bound_q = phi_error_bound(tf, Yf, fnf, tr, Yr, fnr, tc, Yc, fnc, phi_max,
                                             bool(have_coarse))
        tc, Yc, fnc = tf, Yf, fnf
        tf, Yf, fnf = tr, Yr, fnr
        refined = True
    rms = np.empty(tf.size - 1)
    scratch = np.empty_like(Yf)
    phi_residuals(tf, Yf, phi_max, l_star, ln_p, rms, scratch)
    outcome = OK if max(bound_phi, bound_q) <= tol else BOUND_ABOVE_TOL
    return (outcome, OK, niter, refined, bound_phi, bound_q, tf, Yf, fnf, tc, Yc, fnc, rms)


# --------------------------------------------------------------------------------------
# The first guess of alpha* (guess.py)
# --------------------------------------------------------------------------------------

#: Prefactor of the surface-layer thickness estimate (guess.LAYER_COEFF).
LAYER_COEFF = 112.0
#: :func:`guess_alpha`'s status where no guess holds the mass (a layer too dilute).
NO_GUESS = 1


@njit(cache=True, nogil=True, error_model="numpy")
def _guess_mismatch(ln_eb, phi_max, l_star, deficit):
    """Mass deficit of the blended guess with base deficit e^ln_eb, minus the wanted
    one (:func:`granflow_cli.bvp.guess.guess_alpha`), and its alpha*."""
    m = phi_max
    e_b = math.exp(ln_eb)
    f_b = m / e_b**5 - 0.75 / e_b**4 - 0.25 / m**4
    alpha = 1.0 / f_b
    big_f_m = -m / (4.0 * m**4) + 1.0 / (4.0 * m**3) - m / (4.0 * m**4)
    big_f_b = -m / (4.0 * e_b**4) + 1.0 / (4.0 * e_b**3) - e_b / (4.0 * m**4)
    d0 = e_b + alpha * (big_f_m - big_f_b)
    delta = (LAYER_COEFF * alpha * l_star**2 / m**4) ** (1.0 / 3.0)
    return d0 + m * delta - deficit, alpha


@njit(cache=True, nogil=True, error_model="numpy")
def _brent_mismatch(lo, hi, xtol, phi_max, l_star, deficit):
    """The root of :func:`_guess_mismatch` in [lo, hi] (a bracket), by Brent's method as
    scipy's brentq (its C source, the same steps, rtol 4 eps, 100 iterations)."""
    rtol = 4.0 * np.finfo(np.float64).eps
    xpre = lo
    xcur = hi
    xblk = 0.0
    fblk = 0.0
    spre = 0.0
    scur = 0.0
    fpre = _guess_mismatch(xpre, phi_max, l_star, deficit)[0]
    fcur = _guess_mismatch(xcur, phi_max, l_star, deficit)[0]
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    for _ in range(100):
        if fpre != 0.0 and fcur != 0.0 and (fpre < 0.0) != (fcur < 0.0):
            xblk = xpre
            fblk = fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre = xcur
            xcur = xblk
            xblk = xpre
            fpre = fcur
            fcur = fblk
            fblk = fpre
        delta = (xtol + rtol * abs(xcur)) / 2.0
        sbis = (xblk - xcur) / 2.0
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:
                stry = -fcur * (xcur - xpre) / (fcur - fpre)        # interpolate
            else:
                dpre = (fpre - fcur) / (xpre - xcur)                # extrapolate
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):
                spre = scur                                         # good short step
                scur = stry
            else:
                spre = sbis                                         # bisect
                scur = sbis
        else:
            spre = sbis
            scur = sbis
        xpre = xcur
        fpre = fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0.0 else -delta
        fcur = _guess_mismatch(xcur, phi_max, l_star, deficit)[0]
    return xcur


@njit(cache=True, nogil=True, error_model="numpy")
def guess_alpha(phi_max, phi_bar, l_star):
    """(alpha*, status) of :func:`granflow_cli.bvp.guess.guess_alpha`, compiled: the root
    in ln e_b by Brent's method (:func:`_brent_mismatch`); status NO_GUESS where no base
    deficit holds the mass."""
    deficit = phi_max - phi_bar
    lo = math.log(1e-14)
    hi = math.log(0.5 * phi_max)
    if _guess_mismatch(lo, phi_max, l_star, deficit)[0] > 0.0:
        # the layer alone holds more than the deficit (very large l*): the plateau is at
        # phi_max to float64 precision; alpha* from the layer term alone
        return (deficit / phi_max) ** 3 * phi_max**4 / (LAYER_COEFF * l_star**2), OK
    if _guess_mismatch(hi, phi_max, l_star, deficit)[0] < 0.0:
        # very dilute layers: the base deficit e_b must approach phi_max itself
        hi = math.log(phi_max * (1.0 - 1e-12))
        if _guess_mismatch(hi, phi_max, l_star, deficit)[0] < 0.0:
            return np.nan, NO_GUESS
    ln_eb = _brent_mismatch(lo, hi, 1e-10, phi_max, l_star, deficit)
    return _guess_mismatch(ln_eb, phi_max, l_star, deficit)[1], OK


@njit(cache=True, nogil=True, error_model="numpy")
def blended_guess(t, alpha_star, phi_max, delta):
    """The first guess [xi, z, w] (3, n) on the mesh t: the compiled twin of
    :func:`granflow_cli.bvp.guess.blended_guess` (the explicit l* = 0 profile times
    ``1 - exp(-s/delta)``, z by np.gradient's differences, the mass above by the trapezoid
    rule from the truncation)."""
    n = t.size
    s = np.exp(t)
    xi0 = explicit_xi(s, alpha_star, phi_max)
    out = np.empty((3, n))
    ln_phi = np.empty(n)
    phi = np.empty(n)
    for i in range(n):
        ln_phi[i] = (math.log(phi_max) + log_sigmoid(xi0[i])
                     + math.log(-math.expm1(-s[i] / delta)))
        phi[i] = math.exp(ln_phi[i])
        out[0, i] = ln_phi[i] - math.log(phi_max - phi[i])
    # np.gradient: second-order central differences inside, first-order at the ends
    out[1, 0] = (out[0, 1] - out[0, 0]) / (t[1] - t[0])
    out[1, n - 1] = (out[0, n - 1] - out[0, n - 2]) / (t[n - 1] - t[n - 2])
    for i in range(1, n - 1):
        hl = t[i] - t[i - 1]
        hr = t[i + 1] - t[i]
        out[1, i] = (hl * hl * out[0, i + 1] - hr * hr * out[0, i - 1]
                     + (hr * hr - hl * hl) * out[0, i]) / (hl * hr * (hl + hr))
    p = phi[0] * s[0] / 2.0
    ln_alpha = math.log(alpha_star)
    for i in range(n):
        if i > 0:
            p += 0.5 * (phi[i] * s[i] + phi[i - 1] * s[i - 1]) * (t[i] - t[i - 1])
        ln_e = math.log(phi_max - phi[i])
        out[2, i] = math.log(p) - (ln_alpha + 2.0 * ln_phi[i] - 5.0 * ln_e)
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def _reversed_form(y, logs, q, i, t):
    """(sigma, lam, zeta) of point i and their t-derivatives (the equations of
    :func:`_reversed_step`), from its stored (W, V, U) at the scale exp(logs[i])."""
    sigma = y[i, 0] / y[i, 1]
    lam = math.log(abs(y[i, 1])) + logs[i]
    zeta = y[i, 2] / y[i, 1]
    g = 1.0 + q[i] * sigma
    return (sigma, lam, zeta, 1.0 - sigma - q[i] * sigma * sigma, g,
            math.exp(t) * sigma - g * zeta)


@njit(cache=True, nogil=True, error_model="numpy")
def march_states(t, y, logs, q, branch, tq, log_scale, out):
    """(w, dw/ds, U) e^{-log_scale} at ``tq`` from the points of :func:`velocity_march`,
    each point's state at its own scale ``exp(logs)``.  Into ``out``.

    On the w > 0 branch: the C1 cubics of W (slope V) and U (slope s W) in t, and dw/ds
    the derivative of W's cubic over s.  On a step of the w < 0 branch (branch -1 at its
    end): the C1 cubics of sigma, lam = ln|V| and zeta (:func:`_reversed_step`), so that
    a step over which w grows by many e-folds is interpolated in the form it was marched
    in; then V = -e^lam, W = sigma V, U = zeta V and dw/ds = V/s."""
    for p in range(tq.size):
        x = tq[p]
        i = _interval(t, x)
        ta = t[i]
        tb = t[i + 1]
        h = tb - ta
        u = (x - ta) / h
        if branch[i + 1] == -1:
            sa, la, za, fsa, fla, fza = _reversed_form(y, logs, q, i, ta)
            sb, lb, zb, fsb, flb, fzb = _reversed_form(y, logs, q, i + 1, tb)
            v = -math.exp(_hermite(la, lb, fla, flb, h, u) - log_scale)
            out[p, 0] = _hermite(sa, sb, fsa, fsb, h, u) * v
            out[p, 1] = v / math.exp(x)
            out[p, 2] = _hermite(za, zb, fza, fzb, h, u) * v
            continue
        fa = math.exp(logs[i] - log_scale)
        fb = math.exp(logs[i + 1] - log_scale)
        wa, va, ua = y[i, 0] * fa, y[i, 1] * fa, y[i, 2] * fa
        wb, vb, ub = y[i + 1, 0] * fb, y[i + 1, 1] * fb, y[i + 1, 2] * fb
        out[p, 0] = _hermite(wa, wb, va, vb, h, u)
        out[p, 2] = _hermite(ua, ub, math.exp(ta) * wa, math.exp(tb) * wb, h, u)
        out[p, 1] = _hermite_slope(wa, wb, va, vb, h, u) / math.exp(x)


@njit(cache=True, nogil=True, error_model="numpy")
def march_states_y(t, y, logs, q, branch, yq, log_scale, s0, k2_surface, out):
    """:func:`march_states` at heights ``yq`` (s = 1 - y clipped to [0, 1]), with the
    surface series ``w = s - k^2(1) s^3/6`` below the march's first point s0.  Into
    ``out``."""
    f = math.exp(-log_scale)
    one = np.empty(1)
    row = np.empty((1, 3))
    for p in range(yq.size):
        s = min(max(1.0 - yq[p], 0.0), 1.0)
        if s < s0:
            out[p, 0] = f * (s - k2_surface * s**3 / 6.0)
            out[p, 1] = f * (1.0 - k2_surface * s**2 / 2.0)
            out[p, 2] = f * (s**2 / 2.0 - k2_surface * s**4 / 24.0)
        else:
            one[0] = math.log(s)
            march_states(t, y, logs, q, branch, one, log_scale, row)
            out[p, 0] = row[0, 0]
            out[p, 1] = row[0, 1]
            out[p, 2] = row[0, 2]


@njit(cache=True, nogil=True, error_model="numpy")
def hermite_coefficients(t, Y, fn, k):
    """The coefficients (4, n - 1, k), in scipy PPoly's layout for axis 1, of the C1
    cubics through the first k states of a solution (t, Y, fn): the interpolant of
    solve_bvp's ``create_spline``, whose formulas group the terms otherwise (so the last
    bits may differ from it)."""
    m = t.size - 1
    c = np.empty((4, m, k))
    for i in range(m):
        h = t[i + 1] - t[i]
        for j in range(k):
            slope = (Y[i + 1, j] - Y[i, j]) / h
            c[0, i, j] = (fn[i, j] + fn[i + 1, j] - 2.0 * slope) / h**2
            c[1, i, j] = (3.0 * slope - 2.0 * fn[i, j] - fn[i + 1, j]) / h
            c[2, i, j] = fn[i, j]
            c[3, i, j] = Y[i, j]
    return c


@njit(cache=True, nogil=True, error_model="numpy")
def hermite_states(t, Y, fn, tq):
    """Every state of a solution (t, Y, fn) at ``tq`` (ascending, inside [t0, t_end])
    through its C1 cubics: the start of a finer mesh's Newton."""
    out = np.empty((tq.size, Y.shape[1]))
    k = 0
    for q in range(tq.size):
        x = tq[q]
        while k < t.size - 2 and x > t[k + 1]:
            k += 1
        h = t[k + 1] - t[k]
        u = (x - t[k]) / h
        for j in range(Y.shape[1]):
            out[q, j] = _hermite(Y[k, j], Y[k + 1, j], fn[k, j], fn[k + 1, j], h, u)
    return out
