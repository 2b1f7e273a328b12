"""Scalar keys as axes (README, "Scalar keys as axes"): [material] mu_s and alpha, [phi_bvp] tol and alpha as
lists.  Each output gets the dims of the keys its numbers depend on, and no others: a
tol axis multiplies the phi solves, not the C solves; the values equal direct calls."""

import numpy as np
import pytest

from granflow_cli.bvp import solve_phi
from granflow_cli.model import closures
from granflow_cli.model.ratio import solve_c
from granflow_cli.sweep.config import ConfigError, parse_config
from granflow_cli.sweep.execute import run_sweep
from granflow_cli.sweep.plan import make_plan

from ..results import data_of


def run(tmp_path, text):
    config = parse_config(text, source="t.toml", output_path=tmp_path / "out.nc")
    stats = run_sweep(config)
    return stats, data_of(tmp_path / "out.nc", without_wall_time=True)


TOL = """
[sweep]
theta = [22.0, 25.0]
eta = 3.0
ratio = [-0.1, -10.0]
l = [0.1, 1.0]
[grid]
n_y = 21
[phi_bvp]
tol = [1e-3, 1e-6]
[compute]
scheduler = "synchronous"
"""


def test_a_tol_axis_multiplies_the_phi_solves_only(tmp_path):
    plan = make_plan(parse_config(TOL))
    assert plan.n_bvp_solves == 2 * 2 * 2 and len(plan.chunks) == 1
    stats, ds = run(tmp_path, TOL)
    assert ds.phi_bvp.dims == ("tol", "theta", "l", "y") and ds.C.dims == ("theta", "eta", "ratio")
    assert ds.tol.values.tolist() == [1e-3, 1e-6] and stats.bvp_solves == 8
    for tol in (1e-3, 1e-6):
        for theta in (22.0, 25.0):
            pm, pb = closures.phi_max(theta), closures.phi_bar(theta)
            direct = solve_phi(pm, pb, 1.0, y=ds.y.values, tol=tol)
            at = ds.sel(tol=tol, theta=theta, l=1.0)
            np.testing.assert_array_equal(at.phi_bvp.values, direct.phi)
            assert float(at.alpha_star) == direct.alpha_star


MATERIAL = """
[sweep]
theta = [22.0, 25.0, 28.0]
ratio = [-1.0, -10.0]
[grid]
n_y = 21
[material]
mu_s = [0.3, 0.35]
l = 0.01
alpha = {start = 1e-9, stop = 1e-8, num = 3, spacing = "log"}
[compute]
scheduler = "synchronous"
"""


def test_mu_s_and_alpha_axes_give_eta_and_c_per_value(tmp_path):
    _, ds = run(tmp_path, MATERIAL)
    assert ds.C.dims == ("mu_s", "alpha", "theta", "ratio")
    assert ds.eta.dims == ("mu_s", "alpha", "theta") and "eta" in ds.C.coords
    theta = ds.theta.values
    pm, pb = closures.phi_max(theta), closures.phi_bar(theta)
    y_m = closures.matching_point(pm, pb)
    for mu_s in (0.3, 0.35):
        for alpha in ds.alpha.values:
            eta, _ = closures.eta_from_material(theta, mu_s, 0.01, alpha, pm, pb)
            at = ds.sel(mu_s=mu_s, alpha=alpha)
            np.testing.assert_array_equal(at.eta.values, eta)
            direct = solve_c(np.repeat(eta, 2), np.repeat(y_m, 2), np.tile([-1.0, -10.0], 3))
            np.testing.assert_array_equal(at.C.values, direct.C.reshape(3, 2))


def test_a_fixed_alpha_axis_gives_the_surface_pressure_per_alpha(tmp_path):
    text = ("[sweep]\ntheta = [20.0, 25.0]\n[grid]\nn_y = 21\n[phi_bvp]\n"
            'mode = "fixed_alpha"\nalpha = [1e-8, 1e-7]\nl = 0.01\n'
            '[compute]\nscheduler = "synchronous"\n')
    _, ds = run(tmp_path, text)
    assert ds.p_c_surface.dims == ("alpha", "theta")
    for alpha in (1e-8, 1e-7):
        pm, pb = closures.phi_max(25.0), closures.phi_bar(25.0)
        direct = solve_phi(pm, pb, 0.01, y=ds.y.values, mode="fixed_alpha", alpha_star=alpha)
        assert float(ds.p_c_surface.sel(alpha=alpha, theta=25.0)) == direct.p_c_surface


@pytest.mark.parametrize("text,message", [
    (MATERIAL.replace("mu_s = [0.3, 0.35]", "mu_s = [0.3, -1]"),
     "material.mu_s = [0.3, -1]: every value must be > 0; -1.0 is not"),
    (TOL.replace("tol = [1e-3, 1e-6]", "tol = [1e-3, 2]"),
     "phi_bvp.tol = [0.001, 2]: every value must be in (0, 1), e.g. 1e-6; 2.0 is not"),
])
def test_unsupported_or_bad_axes_are_refused_with_one_line(text, message):
    with pytest.raises(ConfigError) as error:
        make_plan(parse_config(text))
    assert message in str(error.value) and "\n" not in str(error.value)


def test_set_makes_an_axis_from_the_command_line(tmp_path):
    config = parse_config(TOL.replace("tol = [1e-3, 1e-6]", "tol = 1e-6"), source="t.toml",
                          sets=["phi_bvp.tol=[1e-3, 1e-6]"])
    assert [axis.name for _, _, axis in config.variants] == ["tol"]


def test_a_mu_s_axis_solves_the_full_velocity_per_mu_s_on_one_phi_solve(tmp_path):
    """The full velocity runs inside the phi solve's task: a mu_s axis gives it one range per
    mu_s there, on the same dense phi, and the phi is solved once per (tol, theta, l*)."""
    from granflow_cli.bvp.velocity import compare_bvp, solve_full_velocity
    from granflow_cli.model.status import Status

    text = TOL.replace("[phi_bvp]", "[material]\nmu_s = [0.36, 0.38]\n[velocity]\n"
                       'model = "full"\n[phi_bvp]').replace("ratio = [-0.1, -10.0]\n", "")
    stats, ds = run(tmp_path, text)
    assert stats.bvp_solves == 8 and ds.phi_bvp.dims == ("tol", "theta", "l", "y")
    assert ds.u_full_bvp.dims == ("mu_s", "tol", "theta", "l", "y")  # the config's order
    pm, pb = closures.phi_max(25.0), closures.phi_bar(25.0)
    solution = solve_phi(pm, pb, 1.0, y=ds.y.values, tol=1e-6)
    for mu_s in (0.36, 0.38):
        full = solve_full_velocity(solution, 25.0, mu_s, y=ds.y.values)
        at = ds.sel(tol=1e-6, mu_s=mu_s, theta=25.0, l=1.0)
        np.testing.assert_array_equal(at.u_full_bvp_normalized.values, full.u_normalized)
        expected = compare_bvp(full, 25.0, mu_s, solution, pb).status \
            if full.status == Status.VALID else full.status
        assert int(at.velocity_status_bvp) == int(expected)


ETA_BVP = """
[sweep]
theta = [21.0, 22.0, 25.0]
eta = "bvp"
ratio = [-0.1, -10.0]
l = [0.1, 1.0]
[grid]
n_y = 21
[material]
mu_s = [0.36, 0.38]
[phi_bvp]
tol = [1e-4, 1e-6]
[compute]
scheduler = "synchronous"
"""


def _eta_and_c_direct(theta, l_star, mu_s, y, ratios, **solve):
    """eta_bvp and C of (13) at it, as a user would call them."""
    from granflow_cli.bvp.velocity import eta_bvp

    pm, pb = closures.phi_max(theta), closures.phi_bar(theta)
    solution = solve_phi(pm, pb, l_star, y=y, **solve)
    eta = eta_bvp(theta, mu_s, solution, pb)[0]
    n = len(ratios)
    c = solve_c(np.full(n, eta), np.full(n, closures.matching_point(pm, pb)), np.array(ratios))
    return eta, c.C


def test_mu_s_and_tol_axes_with_eta_bvp_equal_direct_calls(tmp_path):
    """With eta = "bvp", the analytic model takes eta_bvp at each (mu_s, tol): C and u get
    the axes eta_bvp depends on, the phi is solved once per (tol, theta, l*)."""
    stats, ds = run(tmp_path, ETA_BVP)
    assert stats.bvp_solves == 2 * 3 * 2
    assert ds.eta_bvp.dims == ("mu_s", "tol", "theta", "l")
    assert ds.C.dims == ("mu_s", "tol", "theta", "l", "ratio")
    assert ds.phi_bvp.dims == ("tol", "theta", "l", "y")
    for mu_s in (0.36, 0.38):
        for tol in (1e-4, 1e-6):
            for theta in (21.0, 22.0, 25.0):
                for l_star in (0.1, 1.0):
                    eta, c = _eta_and_c_direct(theta, l_star, mu_s, ds.y.values,
                                               [-0.1, -10.0], tol=tol)
                    at = ds.sel(mu_s=mu_s, tol=tol, theta=theta, l=l_star)
                    assert float(at.eta_bvp) == eta
                    np.testing.assert_array_equal(at.C.values, c)
    # the axes change the numbers: eta_bvp moves with mu_s (by 2.6x at 21 deg, l* = 0.1)
    at = ds.eta_bvp.sel(tol=1e-6, theta=21.0, l=0.1)
    assert float(at.sel(mu_s=0.36)) / float(at.sel(mu_s=0.38)) == pytest.approx(2.553, abs=1e-3)


def test_a_fixed_alpha_axis_with_eta_bvp_equals_direct_calls(tmp_path):
    text = ETA_BVP.replace("mu_s = [0.36, 0.38]", "mu_s = 0.38").replace(
        "tol = [1e-4, 1e-6]", 'mode = "fixed_alpha"\nalpha = [1e-8, 1e-7]\ntol = 1e-6').replace(
        "l = [0.1, 1.0]", "l = [0.01]")
    _, ds = run(tmp_path, text)
    assert ds.C.dims == ("alpha", "theta", "l", "ratio")
    for alpha in (1e-8, 1e-7):
        for theta in (21.0, 22.0, 25.0):
            eta, c = _eta_and_c_direct(theta, 0.01, 0.38, ds.y.values, [-0.1, -10.0],
                                       mode="fixed_alpha", alpha_star=alpha, tol=1e-6)
            at = ds.sel(alpha=alpha, theta=theta, l=0.01)
            np.testing.assert_array_equal(at.eta_bvp.values, eta)
            np.testing.assert_array_equal(at.C.values, c)
