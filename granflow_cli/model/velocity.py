r"""Velocity profile u(y) of (12), as corrected in docs/model.md section 4, in float64.

Inner region ``0 <= y <= y_m`` (docs/model.md section 4.2, from (9)):

.. math:: u_i'(y) = w(y) = c_1 I_0(s) + c_2 K_0(s), \qquad s = C e^{-5y/2},
          \qquad u_i(y) = \int_0^y w\,dy'

Outer region ``y_m < y <= 1`` (the corrected (12b)):

.. math:: u_o(y) = u_i(y_m) + \frac{\gamma_s'}{\eta^2}[\cos(\eta L) - \cos(\eta(1 - y))]

The inner integral is a composite Clenshaw-Curtis rule (17 Chebyshev-Lobatto nodes per
panel) on the Bessel form, with panels sized to the local scale ``1/(2.5 s + 5)`` of the
integrand (graded: narrow at the base, where s = C, wider above), and barycentric
interpolation of the cumulative integral to the requested y.
Every sum is taken element-wise in a fixed order, without BLAS (a matrix product's
blocking and threads change its last bits with the number of points): a point's profile
has the same bits alone, in any batch of a sweep, and with any number of threads.
``scipy.special.it2i0k0`` is not used: it is wrong above arguments of about 12-15
(docs/model.md section 5).

Scaling: c1 is carried as a sign and ``ln|c1 e^{C*}/gamma_s'|``, c2 as
``a2 = c2 e^{-C*}/gamma_s'``, so that ``c1 I0(s) = gamma_s' sign i0e(s) e^{s - C* + ln|.|}``
neither overflows nor underflows, even at C > 700 (ratios near -1e300).

Two forms: the array kernels and ``*_one`` / ``*_scalar`` twins for one profile (numpy's
per-call cost dominates a single point; the < 0.3 ms target of one C + u).  The twins do
the same operations in the same order, so one profile has the same bits alone and in a
batch (tests/model/test_batch_invariance.py, ``test_u_profile_of_one_point_is_the_array_result``).
Over 400 lines: the panel layout, the fixed-order quadrature and the coefficients of one
profile belong together.
"""

import math

import numpy as np
from scipy.special import i0e, i1e, k0e, k1e

from .special import exp_one, is_scalar, log_one, outer_factors, outer_factors_scalar

#: Chebyshev-Lobatto nodes per panel (degree 16 interpolant of the integrand).
N_NODES = 17
#: Panel width h times the largest rate of change 2.5 C + 5 of the integrand.
PANEL_LAMBDA_H = 4.0
#: Finest panel level (C up to about 2.1e5, 48128 graded panels); above it u is NaN.
MAX_LEVEL = 17
#: Numbers per chunk of points (bounds the points x (nodes + n_y) temporaries).
_CHUNK = 400_000

_NODES = -np.cos(np.pi * np.arange(N_NODES) / (N_NODES - 1))  # ascending, -1 ... 1
_BARY = (-1.0) ** np.arange(N_NODES) * np.where(
    (np.arange(N_NODES) == 0) | (np.arange(N_NODES) == N_NODES - 1), 0.5, 1.0)


def _integration_matrix():
    """``Q[i, k] = int_{-1}^{t_i} l_k``: cumulative integral of the node interpolant.

    From the Chebyshev form of the Lagrange basis at the Lobatto nodes
    ``t_j = -cos(pi j / N)``, ``l_k = sum_n (2 / (N c_n c_k)) T_n(t_k) T_n`` (``c = 2`` at
    n = 0, N, else 1), and ``int_{-1}^x T_n``; Python floats with correctly rounded sums
    (``math.fsum``), no LAPACK or BLAS: the same bits in every process, whatever its thread
    count.
    """
    N = N_NODES - 1
    cos_tab = [math.cos(math.pi * j / N) for j in range(2 * N)]

    def T(m, i):  # T_m(t_i) = (-1)^m cos(pi m i / N)
        return (-1.0) ** m * cos_tab[(m * i) % (2 * N)]

    def J(n, i):  # int_{-1}^{t_i} T_n
        x = -cos_tab[i]
        if n == 0:
            return x + 1.0
        if n == 1:
            return 0.5 * (x * x - 1.0)
        return math.fsum((T(n + 1, i) / (2.0 * (n + 1)), -T(n - 1, i) / (2.0 * (n - 1)),
                          (-1.0) ** (n + 1) / (n * n - 1.0)))

    c = [2.0 if n in (0, N) else 1.0 for n in range(N + 1)]
    Q = [[0.0 if i == 0 else math.fsum(2.0 * T(n, k) * J(n, i) / (N * c[n] * c[k])
                                       for n in range(N + 1))
          for k in range(N + 1)] for i in range(N + 1)]
    return np.array(Q)


_Q = _integration_matrix()
#: Clenshaw-Curtis weights of a whole panel (on [-1, 1]): the last row of Q.
_CC = _Q[-1].copy()


def _coefficients_scaled(C, eta, y_m, ratio):
    """c1, c2 in scaled form on broadcast arrays.

    Returns ``(sign1, log1, a2, Cs, D, base)`` with ``c1 = gamma_s' sign1 e^{log1 - C*}``,
    ``c2 = gamma_s' a2 e^{C*}`` and ``base = gamma_b / gamma_s'``.  c1 is carried as a sign
    and a log-magnitude because at C > 700 it is below the float64 range in every linear
    scaling that also keeps c2 representable (ratio -1e300, and the roots near eta L = pi).

    The matching conditions at y_m (docs/model.md section 4.3) solved with the Wronskian
    ``I0 K1 + I1 K0 = 1/z``:  ``c1 = gamma_s' [C* Wg K1(C*) - (2/5) Dg K0(C*)]``,
    ``c2 = gamma_s' [C* Wg I1(C*) + (2/5) Dg I0(C*)]``.  With ``ratio`` given, c1 is taken
    from the base condition ``c1 I0(C) + c2 K0(C) = ratio gamma_s'`` wherever that
    subtraction cancels less than the formula's (hard cases: eta 9, y_m 0.9, ratio -0.1;
    the steep crossings, e.g. eta 12, y_m 0.85 and eta L = 3 at y_m 0.9, where the float64
    C does not carry c1 and the formula returns rounding noise for it).
    """
    _, Wg, Dg = outer_factors(eta, y_m)
    a = np.exp(-2.5 * y_m)
    Cs = C * a
    D = C - Cs
    i0s, i1s, k0s, k1s = i0e(Cs), i1e(Cs), k0e(Cs), k1e(Cs)
    i0c, k0c = i0e(C), k0e(C)
    ED = np.exp(-D)
    t1, t4 = Cs * Wg * k1s, 0.4 * Dg * k0s
    a1 = t1 - t4  # c1 e^{C*} / gamma_s'
    a2 = Cs * Wg * i1s + 0.4 * Dg * i0s  # c2 e^{-C*} / gamma_s'
    k_part = a2 * k0c * ED  # c2 K0(C) / gamma_s'
    sign1, log1 = np.sign(a1), np.log(np.abs(a1))
    if ratio is None:
        base = sign1 * np.exp(log1 + D) * i0c + k_part  # R(C): the base condition
    else:
        base = ratio
        b1 = (ratio - k_part) / i0c  # c1 e^{C} / gamma_s' from the base condition
        cond_formula = (np.abs(t1) + np.abs(t4)) / np.abs(a1)
        cond_base = (np.abs(ratio) + np.abs(k_part)) / np.abs(ratio - k_part)
        use = cond_base < cond_formula
        sign1 = np.where(use, np.sign(b1), sign1)
        log1 = np.where(use, np.log(np.abs(b1)) - D, log1)
    return sign1, log1, a2, Cs, D, base


def _coefficients_scaled_scalar(C, eta, y_m, ratio):
    """``(sign1, log1, a2, Cs)`` of :func:`_coefficients_scaled` for Python floats.

    The same formulas without numpy's per-call overhead (one profile), and the same bits:
    exp and log are numpy's (:func:`~granflow_cli.model.special.exp_one`), not ``math``'s.
    Returns None where a float operation would fail (``a1 = 0``), for the array path.
    """
    Wg, Dg = outer_factors_scalar(eta, y_m)
    Cs = C * exp_one(-2.5 * y_m)
    D = C - Cs
    i0s, i1s, k0s, k1s = float(i0e(Cs)), float(i1e(Cs)), float(k0e(Cs)), float(k1e(Cs))
    t1, t4 = Cs * Wg * k1s, 0.4 * Dg * k0s
    a1 = t1 - t4  # c1 e^{C*} / gamma_s'
    a2 = Cs * Wg * i1s + 0.4 * Dg * i0s  # c2 e^{-C*} / gamma_s'
    if not (a1 != 0.0 and math.isfinite(a1)):
        return None
    sign1, log1 = math.copysign(1.0, a1), log_one(abs(a1))
    if ratio is not None:
        i0c = float(i0e(C))
        k_part = a2 * float(k0e(C)) * exp_one(-D)  # c2 K0(C) / gamma_s'
        diff = ratio - k_part
        # The base condition where it cancels less than the formula (as in the array path;
        # NaN comparisons are False there too).
        if diff != 0.0 and ((abs(ratio) + abs(k_part)) / abs(diff)
                            < (abs(t1) + abs(t4)) / abs(a1)):
            b1 = diff / i0c
            sign1, log1 = math.copysign(1.0, b1), log_one(abs(b1)) - D
    return sign1, log1, a2, Cs


def _inputs(C, eta, y_m, gamma_s_prime, ratio):
    arrays = [np.asarray(v, float) for v in (C, eta, y_m, gamma_s_prime)]
    if ratio is not None:
        arrays.append(np.asarray(ratio, float))
    arrays = np.broadcast_arrays(*arrays)
    C, eta, y_m, g = arrays[:4]
    ratio = arrays[4] if ratio is not None else None
    bad = ~((C > 0) & np.isfinite(C) & (eta > 0) & np.isfinite(eta) & (y_m > 0) & (y_m < 1)
            & np.isfinite(g))
    return C, eta, y_m, g, ratio, bad


def velocity_coefficients(C, eta, y_m, gamma_s_prime=-1.0, ratio=None):
    r"""Coefficients c1, c2 of the inner shear rate and the base shear rate gamma_b.

    .. math::
        c_1 = \gamma_s' [C^* W_g K_1(C^*) - \tfrac{2}{5} D_g K_0(C^*)], \quad
        c_2 = \gamma_s' [C^* W_g I_1(C^*) + \tfrac{2}{5} D_g I_0(C^*)], \quad
        \gamma_b = c_1 I_0(C) + c_2 K_0(C) = R(C)\,\gamma_s'

    Parameters
    ----------
    C : float or ndarray -- constant C, a root of (13) [1]
    eta : float or ndarray -- outer parameter eta [1]
    y_m : float or ndarray -- matching point y*_m [1]
    gamma_s_prime : float or ndarray -- u''(1) [1]; default -1 (granflow's scale)
    ratio : float or ndarray, optional -- the ratio C was solved for.  Then
        ``gamma_b = ratio * gamma_s_prime`` and c1 comes from the base condition where
        that is better conditioned than the formula (docs/model.md section 5: the formula cancels at
        eta 9, y_m 0.9, ratio -0.1; at steep crossings the float64 C does not carry c1 to
        full precision).  Without it, ``gamma_b = R(C) gamma_s'``.

    Returns
    -------
    c1, c2, gamma_b : ndarray -- [1]; NaN for invalid input.  c1 underflows and c2
        overflows only for C* = C e^{-5 y_m/2} above about 700 (C ~ 7e3 at y_m = 0.9; only
        reached near eta L = pi); :func:`u_profile` works in scaled form and is unaffected.

    References
    ----------
    docs/model.md section 4.3 (the paper gives no c1, c2; its (12a) drops them).
    """
    C, eta, y_m, g, ratio, bad = _inputs(C, eta, y_m, gamma_s_prime, ratio)
    with np.errstate(all="ignore"):
        sign1, log1, a2, Cs, D, base = _coefficients_scaled(C, eta, y_m, ratio)
        c1 = g * sign1 * np.exp(log1 - Cs)
        c2 = g * a2 * np.exp(Cs)
        gamma_b = g * base
    nan = np.nan
    return np.where(bad, nan, c1), np.where(bad, nan, c2), np.where(bad, nan, gamma_b)


def _panel_level(C, lam=PANEL_LAMBDA_H):
    """Panel level k of each C: the smallest k >= 1 with ``2.5 C + 5 <= PANEL_LAMBDA_H 2**k``.

    ``2.5 s + 5`` bounds the rate of change of the integrand (``I0(s)``, ``K0(s)`` vary
    like ``e^{+-s}`` and ``ds/dy = -2.5 s``; ``e^{-5y}`` where s is small); it is largest
    at the base, s = C.  Level k's panels (:func:`_panel_edges`) resolve every C up to
    :func:`_level_c`.  k is the exact ``ceil(log2(.))`` (from the binary exponent, no
    rounded logarithm); the single-point path computes the same.
    """
    x = (2.5 * C + 5.0) / lam
    with np.errstate(invalid="ignore"):
        m, e = np.frexp(np.where(np.isfinite(x), x, 1.0))
    k = np.where(np.isfinite(x), e - (m == 0.5), 1 << 30)
    return np.where(np.isnan(x), 1, np.maximum(k, 1)).astype(np.int64)


def _panel_level_one(C, lam=PANEL_LAMBDA_H):
    """:func:`_panel_level` of one finite float."""
    m, e = math.frexp((2.5 * C + 5.0) / lam)
    return max(e - (m == 0.5), 1)


def _level_c(k, lam=PANEL_LAMBDA_H):
    """The largest C of panel level k: ``2.5 C + 5 = lam 2**k`` (``lam``: the panel width
    times the rate, :data:`PANEL_LAMBDA_H` unless an accuracy target chose another)."""
    return (lam * 2.0 ** k - 5.0) / 2.5


_EDGES = {}


def _panel_edges(k, lam=PANEL_LAMBDA_H):
    """Panel edges of level k on [0, 1], graded: each panel as wide as the local scale of
    the integrand allows at its lower end (where s, and the rate, are largest) for the
    largest C of the level, ``h_p (2.5 C_k e^{-5 x_p/2} + 5) = PANEL_LAMBDA_H``.

    Near the base the panels are those of a uniform mesh ``2**-k`` (the same criterion
    with s = C); higher up s has decayed and the panels widen, about 2.5x fewer than the
    uniform mesh for large C.  The last panel ends at 1.  Python floats, cached per level.
    """
    hit = _EDGES.get((k, lam))
    if hit is not None:
        return hit
    c_k = _level_c(k, lam)
    edges = [0.0]
    while True:
        x = edges[-1] + lam / (2.5 * c_k * math.exp(-2.5 * edges[-1]) + 5.0)
        if x >= 1.0:
            break
        edges.append(x)
    edges.append(1.0)
    _EDGES[k, lam] = np.array(edges)
    return _EDGES[k, lam]


_CACHE = {}

#: Numbers per block of the contraction of :func:`_integrate` (about 512 kB per array, in
#: the core's cache: each of the 17 passes then reads and writes cached numbers).
_BLOCK = 65_536


def _matmul_ordered(A, B):
    """``A @ B`` for 2-D A (r, n) and B (n, c), each element summed in the order 0..n-1.

    No BLAS: an element's bits do not depend on the shapes, the blocking or the threads.
    Small (the layouts are computed once per output grid).
    """
    out = A[:, 0, None] * B[0]
    for i in range(1, A.shape[1]):
        out += A[:, i, None] * B[i]
    return out


def _rows_per_group(counts):
    """Rows R of the groups that hold the y of a panel (ceil(c / R) groups of a panel with
    c points): the R of least work, ``G (2 n R + n)`` (the padded rows' 2n operations,
    and the n node values a group gathers); the smallest such R on a tie."""
    sizes, repeats = np.unique(np.asarray(counts, dtype=np.int64), return_counts=True)
    r = np.arange(1, int(sizes.max(initial=1)) + 1)
    # every candidate R at once, over the distinct panel sizes (a fine comparison grid
    # has thousands of y per panel: one pass per R took 80 ms a layout)
    groups = (-(-sizes[:, None] // r[None, :]) * repeats[:, None]).sum(axis=0)
    cost = groups * (2 * N_NODES * r + N_NODES)
    return int(r[np.argmin(cost)])


class _Layout:
    """What the profile needs of the output grid y at panel level k (see :func:`_layout`).

    ``edges`` (P + 1,): the panels of :func:`_panel_edges`; ``mid``, ``half`` (P,): their
    midpoints and half widths; ``e_nodes`` (P, n, 1): ``e^{-5 y/2}`` at their nodes.  The cumulative
    integral at y_j in panel p is ``start_p + half_p sum_k W_jk w_k`` with ``W = B Q`` (B:
    the barycentric row of y_j, Q: :data:`_Q`) and w the integrand at the nodes of panel
    p; ``start_p`` is the integral over the panels below.  W is stored in groups of R rows
    (the y of one panel, zero-padded): ``group_panel`` (G,) is the panel of each group,
    ``weights`` (n, G, R) the rows, node index first, and ``gather`` (n_y,) the position
    of y_j in the flattened (G, R) result.  For one point (no groups): ``panel`` (n_y,)
    of each y, ``panel_start`` (P + 1,) the first y of each panel (y ascending), and
    ``weights_y`` (n, n_y), the rows of W in the order of y.
    """

    __slots__ = ("edges", "mid", "half", "e_nodes", "group_panel", "weights", "gather",
                 "panel", "panel_start", "weights_y", "holds_y")

    def __init__(self, y, k, lam=PANEL_LAMBDA_H):
        edges = _panel_edges(k, lam)
        n_pan = edges.size - 1
        mid = 0.5 * (edges[:-1] + edges[1:])
        half = 0.5 * (edges[1:] - edges[:-1])
        y_nodes = mid[:, None] + half[:, None] * _NODES  # (P, n)
        # Panel of each y (y < 0 extrapolates from the first panel, y > 1 from the last).
        panel = np.clip(np.searchsorted(edges, y, side="right") - 1, 0, n_pan - 1)
        W = _matmul_ordered(_barycentric((y - mid[panel]) / half[panel]), _Q)
        occupied, slot, counts = np.unique(panel, return_inverse=True, return_counts=True)
        rows = _rows_per_group(counts)
        n_groups = -(-counts // rows)  # per occupied panel
        first_group = np.cumsum(n_groups) - n_groups
        order = np.argsort(slot, kind="stable")
        first = np.cumsum(counts) - counts  # first y of each occupied panel, in order
        pos = np.empty(y.size, np.int64)
        pos[order] = np.arange(y.size) - first[slot[order]]  # rank of y_j in its panel
        group = first_group[slot] + pos // rows
        weights = np.zeros((N_NODES, int(n_groups.sum()), rows))
        weights[:, group, pos % rows] = W.T
        self.edges = edges
        self.mid = mid
        self.half = half
        self.e_nodes = np.exp(-2.5 * y_nodes)[:, :, None]
        self.group_panel = np.repeat(occupied, n_groups)
        self.weights = weights
        self.gather = group * rows + pos % rows
        self.panel = panel
        self.panel_start = np.searchsorted(panel, np.arange(n_pan + 1))
        self.weights_y = np.ascontiguousarray(W.T)
        #: (P,) bool: the panels with a y strictly inside (there the profile is the
        #: interpolated cumulative integral; at an edge it is the sum of whole panels)
        self.holds_y = np.zeros(n_pan, bool)
        self.holds_y[panel[(y > edges[panel]) & (y < edges[panel + 1])]] = True

    def panel_of(self, y_m):
        """Panel of each y_m (array or float), as for the grid's y."""
        return np.minimum(np.searchsorted(self.edges, y_m, side="right") - 1,
                          self.half.size - 1)


def _layout(y, k, lam=PANEL_LAMBDA_H):
    """The :class:`_Layout` of (y, k, lam), cached.

    Depends only on (y, k, lam), so it is computed once per output grid and panel level
    and reused for every point of a sweep.
    """
    key = (y.tobytes(), int(k), float(lam))
    hit = _CACHE.get(key)
    if hit is not None:
        return hit
    if len(_CACHE) > 64:
        _CACHE.clear()
    _CACHE[key] = _Layout(y, k, lam)
    return _CACHE[key]


def _barycentric(t):
    """Rows of weights: the value at t of the degree-16 interpolant through the nodes.

    The normalising sum is taken in node order (not numpy's pairwise sum, whose order
    depends on the array's layout).
    """
    d = t[:, None] - _NODES
    exact = d == 0.0
    q = _BARY / np.where(exact, 1.0, d)
    if t.size < 64:  # cumsum adds in order: the same bits as the loop, in one call
        total = np.cumsum(q, axis=1)[:, -1]
    else:
        total = q[:, 0].copy()
        for k in range(1, N_NODES):
            total += q[:, k]
    B = q / total[:, None]
    hit = exact.any(axis=1)
    B[hit] = exact[hit]
    return B


def _barycentric_one(t):
    """:func:`_barycentric` of one float t, in Python floats (the same operations in the
    same order, so the same bits; no numpy overhead): a row of weights, shape (n,)."""
    nodes = _NODES_LIST
    if t in nodes:  # t on a node
        return (_NODES == t).astype(float)
    q = [b / (t - x) for b, x in zip(_BARY_LIST, nodes)]
    total = q[0]
    for v in q[1:]:
        total += v
    return np.array([v / total for v in q])


_NODES_LIST, _BARY_LIST = _NODES.tolist(), _BARY.tolist()


def _node_values(lay, n_pan, C, Cs, g, sign1, log1, a2, magnitude=False):
    """The integrand ``w = c1 I0(s) + c2 K0(s)`` at the nodes of the first ``n_pan``
    panels, shape (n_pan, n, m): the m points last (contiguous).

    The per-point inputs have shape (m,).  The panels past a point's y_m are not needed
    (the outer form replaces u there), so only those up to the largest y_m are evaluated.
    Element by element: a point's values do not depend on the others.  With
    ``magnitude``: also ``|c1 I0(s)| + |c2 K0(s)|`` (the scale of w's rounding error).
    """
    s = C * lay.e_nodes[:n_pan]  # (P, n, m)
    with np.errstate(over="ignore", invalid="ignore"):
        # c1 I0(s) + c2 K0(s) with the exponentials combined: no overflow at C > 700.
        t1 = sign1 * i0e(s) * np.exp(s - Cs + log1)
        t2 = a2 * k0e(s) * np.exp(Cs - s)
        w = g * (t1 + t2)
        if magnitude:
            return w, np.abs(g) * (np.abs(t1) + np.abs(t2))
        return w


def _tail_rows():
    """Rows ``(2/N) T_n(t_j)`` (halved at the two end nodes, and once more for n = N) that
    give the Chebyshev coefficients a_{N-2}, a_{N-1}, a_N of the degree-N interpolant
    (a_{N-1} is not used by the bounds; the row keeps the three in one pass)
    through the Lobatto nodes ``t_j = -cos(pi j / N)``: ``T_n(t_j) = (-1)^n cos(pi n j/N)``."""
    N = N_NODES - 1
    rows = []
    for n in (N - 2, N - 1, N):
        row = [(2.0 / N) * (0.5 if j in (0, N) else 1.0) * (-1.0) ** n
               * math.cos(math.pi * n * j / N) for j in range(N + 1)]
        rows.append([v * (0.5 if n == N else 1.0) for v in row])
    return np.array(rows)


_TAIL = _tail_rows()
#: Factor on the tail estimates of a panel's quadrature error (:func:`_panel_errors`):
#: they extrapolate the decay of the last coefficients, which is an estimate.
TAIL_SAFETY = 4.0
_N = N_NODES - 1
#: A whole panel's rule integrates T_{N+2} as T_{N-2} (the Lobatto nodes alias it): its
#: error is this times a_{N+2} (odd terms integrate to zero either way).
_ALIAS_FULL = abs(2.0 / (1.0 - (_N + 2) ** 2) - 2.0 / (1.0 - (_N - 2) ** 2))
#: Within a panel the interpolant's first error term is a_{N+1} (T_{N+1} - T_{N-1}), whose
#: integral from -1 is at most 1/N + 1/(N - 2) (``int T_n = T_{n+1}/(2(n+1)) - T_{n-1}/(2(n-1))``).
_ALIAS_PART = 1.0 / _N + 1.0 / (_N - 2)
#: Rounding of the integrand, relative to ``|c1 I0| + |c2 K0|``, per unit of the exponents'
#: size (``exp(s - C* + ln|c1|)`` carries the rounding of an argument of size C) and for
#: the Bessel functions, the coefficients and the sums (a few eps each).
ROUNDING_EPS = 16.0
_EPS = float(np.finfo(float).eps)


def _panel_errors(w, mag, half, C, log1):
    """Per panel, shape (P, m) each: the estimated error of its whole Clenshaw-Curtis
    integral (plus the rounding of its sum), the error of the cumulative integral within
    it, and ``int |c1 I0| + |c2 K0|`` over it.

    The last Chebyshev coefficients of w give the decay per degree,
    ``r = min(1, sqrt(|a_N| / |a_{N-2}|))`` (same parity: a symmetric w has no odd
    coefficients), so ``a_{N+k} ~ a_N r^k``: the whole
    panel's error is ``_ALIAS_FULL a_N r^2``, the cumulative one within it
    ``_ALIAS_PART a_N r``, each times TAIL_SAFETY and the half width.  Sums over the nodes
    in node order (element-wise): a point's values do not depend on the batch.
    """
    a = [_TAIL[i, 0] * w[:, 0] for i in range(3)]
    size = _CC[0] * mag[:, 0]
    for j in range(1, N_NODES):
        for i in range(3):
            a[i] = a[i] + _TAIL[i, j] * w[:, j]
        size = size + _CC[j] * mag[:, j]
    a_2, _, a_0 = (np.abs(v) for v in a)
    with np.errstate(divide="ignore", invalid="ignore"):
        decay = np.fmin(1.0, np.sqrt(a_0 / a_2))
    decay = np.where(np.isfinite(decay), decay, 1.0)
    tail = TAIL_SAFETY * a_0 * decay
    rounding = _EPS * (ROUNDING_EPS + 2.0 * C + np.abs(log1)) * size
    h = half[:, None]
    return h * (_ALIAS_FULL * tail * decay + rounding), h * (_ALIAS_PART * tail), h * size


def _node_tree_sum(p):
    """Sum of ``p`` (N_NODES, ...) over its first axis in one fixed order: a balanced tree
    over the first 16 terms, ``((p0 + p1) + (p2 + p3)) + ...``, then ``+ p16``.

    Element-wise adds only, so every element's sum is the same whatever the other axes
    hold (numpy's own ``sum`` is pairwise or sequential depending on the layout).
    :func:`_integrate` adds in the same order, term by term.
    """
    t = p[0:16:2] + p[1:16:2]
    t = t[0::2] + t[1::2]
    t = t[0::2] + t[1::2]
    return (t[0] + t[1]) + p[16]


def _integrate(lay, w, n_y, y_m, pm):
    """u_i on the first ``n_y`` points of y (shape (n_y, m)) and at each point's own y_m
    (shape (m,)), from the node values ``w`` (P', n, m) of :func:`_node_values`; ``pm``:
    the panel of each y_m.

    Every sum over the nodes of a panel is taken in a fixed order, and the sum over the
    panels in panel order, with numpy's element-wise multiply and add: no matrix product,
    whose blocking and threads (BLAS) change the last bits with the number of points.  A
    point's result is then a function of its own inputs only, bit for bit, whatever the
    batch; the single-point path (:func:`_integrate_one`) takes the same sums in the same
    order.  The n_y points lie in panels below P' (the caller's choice of P').
    """
    n_pan, _, m = w.shape
    half = lay.half[:n_pan]
    # Integral over each panel (Clenshaw-Curtis, nodes in order), then below each panel.
    tot = _CC[0] * w[:, 0]
    for k in range(1, N_NODES):
        tot += _CC[k] * w[:, k]
    below = np.zeros((n_pan, m))
    np.cumsum(half[:-1, None] * tot[:-1], axis=0, out=below[1:])  # in panel order
    # The grid: start_p + half_p sum_k W_jk w_pk for each group of y, in blocks of points
    # that keep the (G, R, block) partial sums in cache.
    n_g = int(np.searchsorted(lay.group_panel, n_pan - 1, side="right"))
    gp = lay.group_panel[:n_g]
    wt = lay.weights[:, :n_g, :, None]  # (n, G, R, 1)
    rows = wt.shape[2]
    half_g = half[gp, None, None]
    out = np.empty((n_g, rows, m))
    step = max(1, _BLOCK // max(1, n_g * rows))
    pool = [np.empty((n_g, rows, min(step, m))) for _ in range(6)]
    for lo in range(0, m, step):
        hi = min(lo + step, m)
        wb = w[gp, :, lo:hi][:, :, None, :]  # (G, n, 1, b)
        # The order of _node_tree_sum, one term at a time: a binary counter of partial
        # sums (at most four alive, plus the new term).
        free = [buf[..., :hi - lo] for buf in pool]
        stack = []  # (partial sum, log2 of its number of terms)
        for k in range(N_NODES - 1):
            term = free.pop()
            np.multiply(wt[k], wb[:, k], out=term)
            level = 0
            while stack and stack[-1][1] == level:
                left, _ = stack.pop()
                np.add(left, term, out=left)
                free.append(term)
                term, level = left, level + 1
            stack.append((term, level))
        (a, _), = stack
        term = free.pop()
        np.multiply(wt[N_NODES - 1], wb[:, N_NODES - 1], out=term)
        np.add(a, term, out=a)
        np.multiply(half_g, a, out=a)
        np.add(below[gp, None, lo:hi], a, out=out[:, :, lo:hi])
    grid = out.reshape(-1, m)[lay.gather[:n_y]]
    # u_i(y_m): the same rule at each point's own y_m, with W's row for y_m (b Q).
    ar = np.arange(m)
    bq = _matmul_rows(_barycentric((y_m - lay.mid[pm]) / lay.half[pm]), _Q)
    wp = w[pm, :, ar]  # (m, n): the nodes of the panel of y_m
    s = bq[:, 0] * wp[:, 0]
    for k in range(1, N_NODES):
        s += bq[:, k] * wp[:, k]
    return grid, below[pm, ar] + lay.half[pm] * s


def _matmul_rows(b, Q):
    """``b @ Q`` for rows b (m, n), each element summed in the order 0..n-1 (no BLAS)."""
    out = b[:, 0, None] * Q[0]
    for i in range(1, b.shape[1]):
        out += b[:, i, None] * Q[i]
    return out


def _integrate_one(lay, w, n_y, y_m, pm):
    """:func:`_integrate` for one point, ``w`` of shape (P', n): the same products and the
    same sums in the same order, so the same bits, in a few numpy calls on the y in
    their own order (``cumsum`` adds in order: its last element is the sequential sum)."""
    n_pan = w.shape[0]
    half = lay.half[:n_pan]
    tot = np.cumsum(_CC * w, axis=1)[:, -1]
    below = np.zeros(n_pan)
    np.cumsum(half[:-1] * tot[:-1], out=below[1:])
    p = lay.panel[:n_y]
    # w at each y's panel: y ascending, so repeats of each panel's nodes (a fast copy)
    w_y = np.repeat(w.T, np.diff(lay.panel_start[:n_pan + 1]), axis=1)[:, :n_y]
    part = _node_tree_sum(lay.weights_y[:, :n_y] * w_y)  # (n_y,)
    grid = below[p] + half[p] * part
    b = _barycentric_one((y_m - lay.mid[pm]) / lay.half[pm])
    bq = np.cumsum(b[:, None] * _Q, axis=0)[-1]
    s = np.cumsum(bq * w[pm])[-1]
    return grid, float(below[pm] + lay.half[pm] * s)


def _inner_profile(y, C, y_m, g, sign1, log1, a2, Cs, k_all, lam=PANEL_LAMBDA_H,
                   bound=False):
    """u_i on the grid y for N points (shape (N, n_y)), and u_i(y_m) (shape (N,)).

    Only the columns up to the largest y_m of each panel level are filled; the caller
    replaces every column past a point's own y_m by the outer form, and the columns past
    the largest y_m are left unset (``np.empty``) for it.  With ``bound``, also (N,) each:
    the estimated error of u_i on the grid's y up to y_m and at y_m (:func:`_panel_errors`:
    the whole panels' errors summed, and the largest within a panel that holds a y) and ``int_0^{y_m} |c1 I0| + |c2 K0|`` (the same panels).
    """
    n = C.size
    out = np.empty((n, y.size))
    u_ym = np.empty(n)
    q_err = np.zeros(n) if bound else None
    size = np.zeros(n) if bound else None
    for k in np.unique(k_all):
        lay = _layout(y, k, lam)
        group = np.flatnonzero(k_all == k)
        n_pan = lay.half.size
        rows = max(1, _CHUNK // (n_pan * N_NODES + y.size))
        for lo in range(0, group.size, rows):
            pts = group[lo:lo + rows]
            ym = y_m[pts]
            pm = lay.panel_of(ym)
            n_in = int(np.searchsorted(y, float(ym.max()), side="right"))  # y <= max y_m
            w = _node_values(lay, int(pm.max()) + 1, C[pts], Cs[pts], g[pts], sign1[pts],
                             log1[pts], a2[pts], magnitude=bound)
            if bound:
                w, mag = w
            with np.errstate(over="ignore", invalid="ignore"):  # inf w past a y_m
                grid, u_ym[pts] = _integrate(lay, w, n_in, ym, pm)
                if bound:
                    e_p, e_in, m_p = _panel_errors(w, mag, lay.half[:w.shape[0]], C[pts],
                                                   log1[pts])
                    # Panels past a point's own y_m are not part of its u: masked, then
                    # summed in panel order; the largest error within one panel on top.
                    # The error within a panel counts where a y of the grid lies inside it,
                    # and at y_m (the outer form starts from u_i(y_m)).
                    mine = np.arange(w.shape[0])[:, None] <= pm[None, :]
                    inside = (lay.holds_y[:w.shape[0], None] & mine) | (
                        np.arange(w.shape[0])[:, None] == pm[None, :])
                    q_err[pts] = (np.cumsum(np.where(mine, e_p, 0.0), axis=0)[-1]
                                  + np.max(np.where(inside, e_in, 0.0), axis=0))
                    size[pts] = np.cumsum(np.where(mine, m_p, 0.0), axis=0)[-1]
            out[pts, :n_in] = grid.T
    if bound:
        return out, u_ym, k_all, q_err, size
    return out, u_ym, k_all


def _u_profile_one(y, C, eta, y_m, g, ratio):
    """:func:`u_profile` for one point given as Python floats, without the per-call numpy
    overhead of the array path (coefficients in floats, no chunking or grouping), and with
    its bits: the same operations in the same order (:func:`_integrate_one`).

    Returns None for invalid input or a profile beyond MAX_LEVEL: the array path then
    gives the NaN row.
    """
    if not (0.0 < C < math.inf and 0.0 < eta < math.inf and 0.0 < y_m < 1.0
            and math.isfinite(g)):
        return None
    k = _panel_level_one(C)
    if k > MAX_LEVEL:
        return None
    coef = _coefficients_scaled_scalar(C, eta, y_m, ratio)
    if coef is None:
        return None
    sign1, log1, a2, Cs = coef
    lay = _layout(y, k)
    pm = int(lay.panel_of(y_m))
    n_in = int(np.searchsorted(y, y_m, side="right"))  # inner columns, y <= y_m
    w = _node_values(lay, pm + 1, C, Cs, g, sign1, log1, a2)[:, :, 0]
    u = np.empty(y.size)
    with np.errstate(over="ignore", invalid="ignore"):
        u[:n_in], u_ym = _integrate_one(lay, w, n_in, y_m, pm)
    # Outer region: corrected (12b) as a product of sines (see u_profile).
    yo = y[n_in:]
    u[n_in:] = u_ym - (2.0 * g / (eta * eta)) * (np.sin(0.5 * eta * (2.0 - y_m - yo))
                                                 * np.sin(0.5 * eta * (yo - y_m)))
    if n_in and y[n_in - 1] == y_m:  # a grid point at y_m itself: u_i(y_m), as u_profile
        u[n_in - 1] = u_ym
    return u


def u_profile(y, C, eta, y_m, gamma_s_prime=-1.0, ratio=None):
    r"""Velocity u(y) of the matched solution, (12) as corrected in docs/model.md section 4.

    .. math::
        u(y) = \begin{cases}
          \int_0^y [c_1 I_0(s) + c_2 K_0(s)]\,dy', \quad s = C e^{-5y'/2} & y \le y_m \\
          u_i(y_m) - \frac{2\gamma_s'}{\eta^2}
             \sin\frac{\eta(2 - y_m - y)}{2} \sin\frac{\eta(y - y_m)}{2} & y > y_m
        \end{cases}

    The outer line is ``(gamma_s'/eta^2)[cos(eta L) - cos(eta(1 - y))]`` written as a
    product of sines, which does not cancel for y just above y_m.

    Parameters
    ----------
    y : array_like, shape (n_y,) -- height y* in [0, 1], ascending (base 0, surface 1) [1]
    C : float or ndarray, shape S -- constant C, a root of (13) [1]
    eta : float or ndarray, shape S -- outer parameter eta [1]
    y_m : float or ndarray, shape S -- matching point y*_m [1]
    gamma_s_prime : float or ndarray, shape S -- u''(1) [1]; default -1
    ratio : float or ndarray, optional -- the ratio C was solved for; passed on to
        :func:`velocity_coefficients` (c1 from the base condition where better).

    Returns
    -------
    u : ndarray, shape S + (n_y,) -- u* [1]; NaN rows for invalid input or C above about
        2e5 (beyond panel level MAX_LEVEL; reached only within ~1e-4 of eta L = pi).

    References
    ----------
    (12a), (12b) of the paper as corrected in docs/model.md section 4; inner equation (9),
    outer (10a), matching (11).
    """
    y = _checked_grid(y)
    if (is_scalar(C) and is_scalar(eta) and is_scalar(y_m) and is_scalar(gamma_s_prime)
            and (ratio is None or is_scalar(ratio))):
        one = _u_profile_one(y, float(C), float(eta), float(y_m), float(gamma_s_prime),
                             None if ratio is None else float(ratio))
        if one is not None:
            return one
    return _profile_arrays(y, C, eta, y_m, gamma_s_prime, ratio)[0]


def _checked_grid(y):
    y = np.asarray(y, float)
    if y.ndim != 1:
        raise ValueError(f"y must be one-dimensional, got shape {y.shape}")
    # The inner/outer split below locates y_m by bisection of y: an unsorted grid would
    # give silently wrong values, so it is refused.
    if y.size > 1 and not (y[1:] >= y[:-1]).all():
        raise ValueError("y must be ascending (base 0 to surface 1)")
    return y


def _profile_arrays(y, C, eta, y_m, gamma_s_prime, ratio, lam=PANEL_LAMBDA_H, bound=False):
    """The array path of :func:`u_profile` at panel width ``lam``: ``(u, None)``, or with
    ``bound`` ``(u, parts)``, parts a dict of (S,) arrays: ``quadrature`` (the estimated
    error of u on [0, 1], absolute), ``size`` (``int_0^{y_m} |c1 I0| + |c2 K0|``),
    ``u_surface`` (u(1) from (12b)) and ``u_max`` (max |u| on the grid)."""
    C, eta, y_m, g, ratio, bad = _inputs(C, eta, y_m, gamma_s_prime, ratio)
    shape = C.shape
    C, eta, y_m, g = (v.ravel() for v in (C, eta, y_m, g))
    ratio = ratio.ravel() if ratio is not None else None
    bad = bad.ravel()
    level = _panel_level(np.where(bad, 1.0, C) if bad.any() else C, lam)
    bad = bad | (level > MAX_LEVEL)
    if bad.any():  # computed with harmless stand-ins, set to NaN at the end
        C, eta, g = np.where(bad, 1.0, C), np.where(bad, 1.0, eta), np.where(bad, -1.0, g)
        y_m = np.where(bad, 0.5, y_m)
        ratio = np.where(bad, -1.0, ratio) if ratio is not None else None
        level = np.where(bad, 1, level)
    with np.errstate(all="ignore"):
        sign1, log1, a2, Cs, _, _ = _coefficients_scaled(C, eta, y_m, ratio)
    inner = _inner_profile(y, C, y_m, g, sign1, log1, a2, Cs, level, lam, bound)
    u, u_ym = inner[0], inner[1]
    # Outer region (columns past the smallest y_m).  Corrected (12b), with
    # cos(eta L) - cos(eta(1-y)) = -2 sin(eta(2-y_m-y)/2) sin(eta(y-y_m)/2).
    j0 = int(np.searchsorted(y, y_m.min(), side="right"))
    if j0 < y.size:
        yo = y[j0:]
        e, ym = eta[:, None], y_m[:, None]
        u_out = u_ym[:, None] - (2.0 * g[:, None] / e**2) * (np.sin(0.5 * e * (2.0 - ym - yo))
                                                             * np.sin(0.5 * e * (yo - ym)))
        # Columns past the largest y_m are outer for every point (and unset by
        # _inner_profile): no np.where there.
        j1 = int(np.searchsorted(y, y_m.max(), side="right"))
        u[:, j0:j1] = np.where(yo[:j1 - j0] > ym, u_out[:, :j1 - j0], u[:, j0:j1])
        u[:, j1:] = u_out[:, j1 - j0:]
    # A grid point at y_m itself takes u_i(y_m), the value the outer form starts from: the
    # grid's interpolation there has the same weights, in another product (equal to
    # rounding), and u stays exactly continuous at y_m.
    at = np.searchsorted(y, y_m, side="right") - 1
    on = (at >= 0) & (y[at] == y_m) if y.size else np.zeros(y_m.shape, bool)
    if on.any():
        u[on, at[on]] = u_ym[on]
    if bad.any():
        u[bad] = np.nan
    parts = None
    if bound:
        half_l = 0.5 * eta * (1.0 - y_m)
        with np.errstate(all="ignore"):
            u_surface = u_ym - (2.0 * g / eta**2) * (np.sin(half_l) * np.sin(half_l))
            u_max = np.max(np.abs(u), axis=1) if y.size else np.zeros(C.size)
        parts = {"quadrature": inner[3], "size": inner[4], "u_surface": u_surface,
                 "u_max": u_max}
        parts = {k: np.where(bad, np.nan, v).reshape(shape) for k, v in parts.items()}
    return u.reshape(shape + (y.size,)), parts


def u_normalized(u):
    """Profile normalised by its surface value, ``u / u(1)`` (last point of the grid).

    Parameters
    ----------
    u : ndarray, shape (..., n_y) -- from :func:`u_profile` on a grid ending at y = 1

    Returns
    -------
    ndarray, shape (..., n_y) -- [1]; independent of the scale gamma_s'
    """
    u = np.asarray(u, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return u / u[..., -1:]


#: 17!: the Chebyshev coefficient a_17 of ``e^{a t}`` is about ``(a/2)^17 / 17!``.
_FACT_17 = float(math.factorial(N_NODES))
#: The widest panels an accuracy target may choose (``lam`` 16: ``e^{8 t}`` on a panel,
#: a relative quadrature error of about 5e-5 there).
PANEL_LAMBDA_MAX = 16.0


def panel_lambda(rtol):
    """The panel width times the integrand's rate, ``lam`` (:func:`_panel_edges`), for an
    accuracy target: the widest whose worst panel, ``e^{(lam/2) t}`` on [-1, 1], has its
    first neglected Chebyshev coefficient ``(lam/4)^17 / 17!`` below ``rtol / 100``, in
    steps of 0.5 and within [PANEL_LAMBDA_H, PANEL_LAMBDA_MAX].  None: PANEL_LAMBDA_H,
    the panels of every earlier version."""
    if rtol is None:
        return PANEL_LAMBDA_H
    lam = 4.0 * (_FACT_17 * 0.01 * float(rtol)) ** (1.0 / N_NODES)
    return min(max(math.floor(2.0 * lam) / 2.0, PANEL_LAMBDA_H), PANEL_LAMBDA_MAX)


#: Without an accuracy target, C's error is propagated to u by the estimate
#: ``2 (C + 2) int|w| / |u(1)|`` (``|d w / d ln C| <= (s + 1) (|c1 I0| + |c2 K0|)`` and as
#: much again through c1, c2) unless that exceeds this; then by a second profile.
PROPAGATION_ESTIMATE_MAX = 1e-12


def u_profile_bounded(y, C, eta, y_m, gamma_s_prime=-1.0, ratio=None, c_error=0.0,
                      rtol=None):
    r"""u of (12), as :func:`u_profile`, and its error bound, per point.

    .. math:: \max_y |u - u_{exact}| / |u(1)| \le
              \frac{\sum_p e_p + 16\,\epsilon \max|u|}{|u(1)|} + \delta_u(C)

    ``e_p``: each panel's quadrature error (the decay of its last Chebyshev coefficients)
    and rounding (:func:`_panel_errors`), over the panels up to y_m (the outer form is
    closed; it adds the rounding of u); ``delta_u(C)``: C's own error ``c_error``
    propagated, by the estimate of :data:`PROPAGATION_ESTIMATE_MAX` or, above it (or
    above rtol / 100), by the difference from a profile at ``C (1 + h)``,
    ``h = max(c_error, 1e-7)``, scaled by ``c_error / h``.

    Parameters
    ----------
    y, C, eta, y_m, gamma_s_prime, ratio : as :func:`u_profile` (C, eta, y_m, ratio of one
        shape S)
    c_error : float or ndarray (S) -- bound of C's relative error (``C_error_bound``)
    rtol : float, optional -- the accuracy wanted: the panels are :func:`panel_lambda`'s;
        None: those of :func:`u_profile` (the same bits)

    Returns
    -------
    u : ndarray (S + (n_y,)) -- [1]
    bound : ndarray (S) -- [1]; NaN where u is NaN or u(1) = 0

    References
    ----------
    (12a), (12b) as corrected in docs/model.md section 4; the quadrature of section 5.
    """
    y = _checked_grid(y)
    lam = panel_lambda(rtol)
    u, parts = _profile_arrays(y, C, eta, y_m, gamma_s_prime, ratio, lam, bound=True)
    shape = parts["size"].shape
    C, c_error = (np.broadcast_to(np.asarray(v, float), shape) for v in (C, c_error))
    with np.errstate(all="ignore"):
        u1 = np.abs(parts["u_surface"])
        own = (parts["quadrature"] + ROUNDING_EPS * _EPS * parts["u_max"]) / u1
        spread = c_error * 2.0 * (C + 2.0) * parts["size"] / u1
    limit = PROPAGATION_ESTIMATE_MAX if rtol is None else min(PROPAGATION_ESTIMATE_MAX,
                                                             0.01 * float(rtol))
    second = np.flatnonzero((spread > limit).ravel())
    if second.size:
        flat = [np.broadcast_to(np.asarray(v, float), shape).ravel()[second]
                for v in (C, eta, y_m, gamma_s_prime)]
        r = None if ratio is None else np.broadcast_to(
            np.asarray(ratio, float), shape).ravel()[second]
        h = np.fmax(c_error.ravel()[second], 1e-7)
        u2, _ = _profile_arrays(y, flat[0] * (1.0 + h), flat[1], flat[2], flat[3], r, lam)
        rows = u.reshape(-1, y.size)[second]
        with np.errstate(all="ignore"):
            moved = np.max(np.abs(u2 - rows), axis=1) / u1.ravel()[second]
        spread = spread.copy().ravel()
        spread[second] = c_error.ravel()[second] / h * moved
        spread = spread.reshape(shape)
    return u, own + spread
