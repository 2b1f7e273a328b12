"""The result of one phi solve, its continuous form, and the implied layer depth."""

import math
import time
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from . import kernels


class HermiteCubics(NamedTuple):
    """The C1 cubics through the states ``y`` (n, 3) with slopes ``yp`` (n, 3) in t at the
    nodes ``t`` (n,): the fast solver's interpolant (solve_bvp's construction).  A solution
    travels and is cached as these values, half the bytes of the cubics' coefficients,
    which :meth:`coefficients` makes again bit for bit."""

    t: np.ndarray
    y: np.ndarray
    yp: np.ndarray

    def coefficients(self):
        """The coefficients (4, n - 1, 3), in scipy PPoly's layout for axis 1."""
        return kernels.hermite_coefficients(self.t, self.y, self.yp, 3)


class DensePhi:
    """Continuous phi(y), phi'(y) and p_c(y) of a converged solve.

    Holds the C1 cubic interpolant of the states in ``t = ln(1 - y)`` (solve_bvp's, or the
    fast solver's, the same construction) and the solver's surface treatment below the
    truncation ``s0 = 1 - y``: there phi is the regular expansion ``c1 s + c3 s^3``
    (regular mode) or the straight line to ``phi(1) = 0`` (fixed_alpha mode; ``s0 <=
    1e-9``, so this only affects evaluations within 1e-9 of the surface).

    Attributes
    ----------
    c, knots : ndarray -- the cubics of the states [xi, dxi/dt, ln(M/Pi)] against t, where
        ``M = p_c - p_surface`` is the mass above: scipy PPoly's coefficients (4, m, 3)
        and breakpoints (m + 1,)
    sol : scipy.interpolate.PPoly -- the same cubics as a callable (made on first use)
    t_nodes : ndarray -- final mesh in t
    phi_max, alpha_star, l_star, s0 : float
    c1, c3 : float -- surface expansion below s0
    p_surface : float -- p_c(1) (0 in regular mode)
    """

    def __init__(self, sol, t_nodes, phi_max, alpha_star, l_star, s0, c1, c3, p_surface=0.0):
        """``sol``: the cubics, a scipy PPoly with axis 1 (solve_bvp's), its arrays
        ``(c, x)``, or a :class:`HermiteCubics` (the fast solver's)."""
        self._hermite = None
        self._sol = None
        if isinstance(sol, HermiteCubics):
            c, x = sol.coefficients(), sol.t
            self._hermite = sol
        elif isinstance(sol, tuple):
            c, x = sol
        else:
            c, x = sol.c, sol.x
            self._sol = sol
        # the arrays, read once: a PPoly's c and x properties convert on every access
        # (~4 us each, and the kernels read them ~10 times a solve)
        self.c = np.ascontiguousarray(c, dtype=float)
        self.knots = np.ascontiguousarray(x, dtype=float)
        self.t_nodes = np.asarray(t_nodes, float)
        self.phi_max = float(phi_max)
        self.alpha_star = float(alpha_star)
        self.l_star = float(l_star)
        self.s0 = float(s0)
        self.c1 = float(c1)
        self.c3 = float(c3)
        self.p_surface = float(p_surface)

    _PARAMS = ("phi_max", "alpha_star", "l_star", "s0", "c1", "c3", "p_surface")

    @property
    def sol(self):
        """The cubics as a scipy PPoly: made when asked, so that a sweep of fast solves
        never imports scipy.interpolate (~0.25 s of start-up)."""
        if self._sol is None:
            from scipy.interpolate import PPoly

            self._sol = PPoly.construct_fast(self.c, self.knots, extrapolate=True, axis=1)
        return self._sol

    def to_arrays(self):
        """The solution as plain arrays (for a cache entry or a transfer): ``cubics``, the
        nodes' states and slopes (n, 6) of a fast solve or the coefficients (4, n - 1, 3)
        of a PPoly, whose breakpoints are the mesh ``t_nodes`` on every path; and
        ``params``, the scalars.  :meth:`from_arrays` inverts, bit for bit."""
        if not np.array_equal(self.knots, self.t_nodes):
            raise ValueError("the cubics' breakpoints are not the mesh t_nodes: to_arrays "
                             "keeps only the mesh")
        cubics = (self.c if self._hermite is None
                  else np.concatenate((self._hermite.y, self._hermite.yp), axis=1))
        return {"cubics": cubics, "t_nodes": self.t_nodes,
                "params": np.array([getattr(self, name) for name in self._PARAMS])}

    @classmethod
    def from_arrays(cls, arrays):
        """The :class:`DensePhi` of :meth:`to_arrays`' output, bit for bit."""
        params = dict(zip(cls._PARAMS, (float(v) for v in arrays["params"])))
        cubics = np.asarray(arrays["cubics"], float)
        t = np.ascontiguousarray(arrays["t_nodes"], float)
        if cubics.ndim == 2:
            sol = HermiteCubics(t, np.ascontiguousarray(cubics[:, :3]),
                                np.ascontiguousarray(cubics[:, 3:]))
        else:
            sol = (cubics, t)
        return cls(sol, t, **params)

    def states_t(self, t):
        """phi, d phi/dy and p_c at t = ln(1 - y) >= ln s0 (arrays)."""
        t = np.asarray(t, float)
        out = np.empty((3, t.size))
        kernels.dense_phi_states_t(self.c, self.knots, np.ascontiguousarray(t.ravel()),
                                   self.phi_max, math.log(self.alpha_star), self.p_surface,
                                   out)
        return tuple(row.reshape(t.shape) for row in out)

    def __call__(self, y):
        """phi at heights y in [0, 1] (array)."""
        return self.evaluate(y)[0]

    def evaluate(self, y):
        """phi, d phi/dy and p_c at heights y in [0, 1] (arrays of the shape of y), in
        one kernel (:func:`granflow_cli.bvp.kernels.dense_phi_states`)."""
        y = np.asarray(y, float)
        out = np.empty((3, y.size))
        kernels.dense_phi_states(self.c, self.knots, np.ascontiguousarray(y.ravel()),
                                 self.phi_max, math.log(self.alpha_star), self.s0, self.c1,
                                 self.c3, self.p_surface, out)
        return tuple(row.reshape(y.shape) for row in out)


@dataclass(frozen=True, eq=False)
class PhiSolution:
    """Outcome of one numerical phi solve of (4a) + (1b) + (2).

    Attributes
    ----------
    phi : ndarray (n_y,) -- volume fraction on the given y grid [1]; NaN unless status is VALID
    alpha_star : float -- alpha* [1]: solved (mode "regular") or the given one ("fixed_alpha")
    p_c_surface : float -- p_c*(1) [1]: 0 in regular mode by construction (the computed value
        is reported: the surface boundary-condition residual); in fixed_alpha the surface
        pressure the solution carries
    surface_layer : float -- distance 1 - y from the surface at which phi = phi_max / 2 [1]
    surface_slope : float -- -dphi/dy at y = 1 [1] (infinite in fixed_alpha above threshold)
    l2_error : float -- ||phi - phi_asym||_2 / ||phi_asym||_2 on [0, 1], phi_asym from (7)
    n_nodes : int -- final solve_bvp mesh size
    status : int -- :class:`granflow_cli.model.status.Status` code
    message : str -- why the solve stopped, and any validation failure
    wall_time : float -- seconds spent in this call
    mass_error : float -- int_0^1 phi dy - phi_bar by quadrature of the continuous solution
    max_residual : float -- max of solve_bvp's rms collocation residuals
    warnings : tuple of str -- warnings raised by the solver, recorded, never printed
    niter : int -- solve_bvp iterations (the paper method: total over its shooting steps)
    mode, method : str
    tol : float
    alpha_star_threshold : float -- alpha*_c(l*) (fixed_alpha mode only, NaN otherwise)
    p_c_surface_condition : float -- d ln p_c(1) / d ln alpha* (fixed_alpha above the
        threshold, NaN otherwise): p_c(1) is accurate to about this times tol, relative
    s_truncation : float -- s0: the surface end of the computational domain is y = 1 - s0
    phi_last_iterate : ndarray (n_y,) -- the solver's final iterate on y whatever the status
        (lets the benchmark measure the error of a method that never converges)
    dense : DensePhi or None -- continuous solution (None without a usable solve)
    solver : str -- "fast" or "scipy"
    phi_error_bound : float -- fast solver: a-posteriori bound of max |phi error| [1]
        (docs/bvp.md section 10); NaN for solve_bvp
    alpha_star_error_bound : float -- fast solver: bound of the relative error of alpha* [1]
    dense_coarse : DensePhi or None -- fast solver: the solve on every other node that the
        bounds compare with (the full velocity's bound solves on it too)
    """

    phi: np.ndarray
    alpha_star: float
    p_c_surface: float
    surface_layer: float
    surface_slope: float
    l2_error: float
    n_nodes: int
    status: int
    message: str
    wall_time: float
    mass_error: float
    max_residual: float
    warnings: tuple = ()
    niter: int = 0
    mode: str = "regular"
    method: str = "logit"
    tol: float = np.nan
    alpha_star_threshold: float = np.nan
    p_c_surface_condition: float = np.nan
    s_truncation: float = np.nan
    phi_last_iterate: np.ndarray = field(default=None, repr=False)
    dense: DensePhi = field(default=None, repr=False)
    solver: str = "fast"
    phi_error_bound: float = np.nan
    alpha_star_error_bound: float = np.nan
    dense_coarse: DensePhi = field(default=None, repr=False)

    @property
    def success(self):
        """True when status is VALID (0)."""
        return self.status == 0


def empty_solution(y, status, message, start, **kw):
    """A result without a profile (phi NaN), for points where no solve is attempted."""
    nan = np.full(y.shape, np.nan)
    fields = dict(phi=nan, alpha_star=np.nan, p_c_surface=np.nan, surface_layer=np.nan,
                  surface_slope=np.nan, l2_error=np.nan, n_nodes=0, status=int(status),
                  message=message, wall_time=time.perf_counter() - start, mass_error=np.nan,
                  max_residual=np.nan, warnings=(), niter=0, phi_last_iterate=nan)
    fields.update(kw)
    return PhiSolution(**fields)


def implied_depth(alpha_star, alpha, rho_s, g, theta_deg):
    r"""Layer depth implied by alpha* (the definition below (4b)).

    .. math:: \alpha^* = \frac{\alpha}{\rho_s g H \cos\theta}
              \quad\Rightarrow\quad H = \frac{\alpha}{\alpha^* \rho_s g \cos\theta}

    Parameters
    ----------
    alpha_star : float or ndarray -- alpha* [1]
    alpha : float or ndarray -- material constant alpha of (2) [Pa]
    rho_s : float or ndarray -- grain density rho_s [kg m^-3]
    g : float or ndarray -- gravitational acceleration [m s^-2]
    theta_deg : float or ndarray -- inclination theta [degree]

    Returns
    -------
    H : float or ndarray -- layer depth [m]; NaN where alpha* is not positive and finite

    References
    ----------
    Nondimensionalisation after (4b) of the paper.
    """
    alpha_star = np.asarray(alpha_star, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        depth = alpha / (alpha_star * rho_s * g * np.cos(np.deg2rad(theta_deg)))
    ok = np.isfinite(alpha_star) & (alpha_star > 0)
    depth = np.where(ok, depth, np.nan)
    return depth[()] if depth.ndim == 0 else depth
