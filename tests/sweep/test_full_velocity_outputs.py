"""The full model's velocity in a sweep: the files equal direct calls of the physics, on
both phis, with and without l as an axis, whatever the scheduler; eta = "bvp"."""

import numpy as np
import pytest
import xarray as xr

from granflow_cli.bvp import solve_phi
from granflow_cli.bvp.velocity import compare_bvp, eta_bvp, solve_full_velocity
from granflow_cli.model import closures
from granflow_cli.model.full_velocity import full_velocity_asymptotic
from granflow_cli.model.status import Status
from granflow_cli.sweep.config import parse_config
from granflow_cli.sweep.execute import run_sweep
from granflow_cli.sweep.plan import make_plan

from ..results import assert_same_bytes, data_of

BOTH = """
[sweep]
theta = [21.0, 24.0]
eta = [3.0, 7.3]
ratio = [-0.1, -10.0]
L_AXIS
[grid]
n_y = 41
[material]
mu_s = 0.38
[velocity]
model = "both"
[phi_bvp]
L_TABLE
[compute]
scheduler = "SCHEDULER"
"""


def both(l_axis=True, scheduler="synchronous"):
    text = BOTH.replace("SCHEDULER", scheduler)
    if l_axis:
        return text.replace("L_AXIS", "l = [0.3, 3.0]").replace("L_TABLE", "")
    return text.replace("L_AXIS", "").replace("L_TABLE", "l = 3.0")


def run(tmp_path, text, name="out.nc", **kwargs):
    config = parse_config(text, source="t.toml", output_path=tmp_path / name)
    stats = run_sweep(config, **kwargs)
    return stats, data_of(tmp_path / name, without_wall_time=True)


@pytest.mark.parametrize("l_axis", [True, False])
def test_model_both_equals_direct_calls(tmp_path, l_axis):
    stats, ds = run(tmp_path, both(l_axis))
    plan = make_plan(parse_config(both(l_axis)))
    y = plan.y
    ls = [0.3, 3.0] if l_axis else [3.0]
    # one phi solve and one full-velocity solve per (theta, l*), never per ratio or eta
    assert plan.n_bvp_solves == 2 * len(ls) and stats.bvp_solves == 2 * len(ls)
    for theta in (21.0, 24.0):
        phi_max, phi_bar = closures.phi_max(theta), closures.phi_bar(theta)
        y_m = closures.matching_point(phi_max, phi_bar)
        for l_star in ls:
            at = ds.sel(theta=theta, l=l_star) if l_axis else ds.sel(theta=theta)
            solution = solve_phi(phi_max, phi_bar, l_star, y=y)
            full = solve_full_velocity(solution, theta, 0.38, y=y)
            np.testing.assert_array_equal(at.u_full_bvp.values, full.u)
            np.testing.assert_array_equal(at.ratio_full_bvp.values, full.ratio)
            np.testing.assert_array_equal(at.full_first_zero_bvp.values, full.first_zero)
            eta, _ = eta_bvp(theta, 0.38, solution, phi_bar)
            np.testing.assert_array_equal(at.eta_bvp.values, eta)
            expected = int(full.status)
            if full.status == Status.VALID:
                comparison = compare_bvp(full, theta, 0.38, solution, phi_bar)
                np.testing.assert_array_equal(at.u_l2_error_bvp.values, comparison.u_l2_error)
                np.testing.assert_array_equal(at.C_at_ratio_full_bvp.values, comparison.C)
                expected = comparison.status
            assert int(at.velocity_status_bvp) == expected
        # on phi (7): per (theta, eta), independent of l*
        direct = full_velocity_asymptotic(y, np.array([3.0, 7.3]), y_m)
        sel = ds.sel(theta=theta)
        np.testing.assert_array_equal(sel.ratio_full.values, direct.ratio_full)
        np.testing.assert_array_equal(sel.u_full.values, direct.u_full)
        np.testing.assert_array_equal(sel.u_l2_error.values, direct.u_l2_error)
        np.testing.assert_array_equal(sel.velocity_status.values, direct.status)
    # every entry is valid or flagged with a reason, none silently NaN
    for name, flag in (("ratio_full_bvp", "velocity_status_bvp"), ("ratio_full", "velocity_status")):
        silent = np.isnan(ds[name].values) & (ds[flag].values == Status.VALID)
        assert not silent.any(), name


def test_eta_bvp_sweeps_the_analytic_model_at_the_solved_eta(tmp_path):
    text = both(True).replace("eta = [3.0, 7.3]", 'eta = "bvp"')
    _, ds = run(tmp_path, text)
    assert ds.C.dims == ("theta", "l", "ratio") and ds.u_full.dims == ("theta", "l", "y")
    from granflow_cli.model.ratio import solve_c

    for theta in (21.0, 24.0):
        y_m = closures.matching_point(closures.phi_max(theta), closures.phi_bar(theta))
        for l_star in (0.3, 3.0):
            at = ds.sel(theta=theta, l=l_star)
            eta = float(at.eta_bvp)
            direct = solve_c(np.full(2, eta), np.full(2, y_m), np.array([-0.1, -10.0]))
            np.testing.assert_array_equal(at.C.values, direct.C)


def test_schedulers_give_identical_files(tmp_path):
    _, reference = run(tmp_path, both(True, "synchronous"), "sync.nc")
    for scheduler in ("threads", "processes"):
        _, other = run(tmp_path, both(True, scheduler), f"{scheduler}.nc")
        assert_same_bytes(reference, other, scheduler)


def test_a_resume_finds_the_phi_and_solves_only_the_velocity(tmp_path):
    """The dense phi is cached with the phi solve: a config that adds the full model later
    reads the phi back and runs the velocity on it, equal to a run from scratch."""
    phi_only = both(True).replace('model = "both"', 'model = "asymptotic"')
    run(tmp_path, phi_only, keep_cache=True)
    stats, resumed = run(tmp_path, both(True), overwrite=True)
    # the C/u chunk is unchanged: from the cache; the 4 phi solves too (bvp_solves 0), and
    # their tasks run the velocity only; the chunk of the full model on phi (7) is new
    assert (stats.tasks_from_cache, stats.tasks_computed, stats.bvp_solves) == (1, 5, 0)
    _, scratch = run(tmp_path, both(True), "scratch.nc")
    xr.testing.assert_identical(resumed.drop_attrs(), scratch.drop_attrs())


def test_chunk_size_and_shards_do_not_change_a_bit(tmp_path):
    """A point's values are the same bytes whatever chunk it was computed in
    (chunk_size 7 against the automatic one) and whichever shard computed it."""
    from granflow_cli.io.merge import merge_parts

    text = ("[sweep]\ny_m = {start = 0.88, stop = 0.95, num = 4}\n"
            "eta = {start = 2.0, stop = 9.0, num = 5}\n"
            "ratio = {start = -0.1, stop = -1000.0, num = 30, spacing = \"log\"}\n"
            "[grid]\nn_y = 51\n[velocity]\nmodel = \"both\"\n"
            "[compute]\nscheduler = \"synchronous\"\n")
    _, reference = run(tmp_path, text, "auto.nc")
    _, small = run(tmp_path, text + "chunk_size = 7\n", "small.nc")
    sharded = text + "chunk_size = 150\n"  # 4 point chunks, dealt to 3 shards
    for k in (1, 2, 3):
        config = parse_config(sharded, source="t.toml", output_path=tmp_path / f"p{k}.nc")
        run_sweep(config, shard=(k, 3))
    merge_parts([tmp_path / f"p{k}.nc" for k in (1, 2, 3)], [("netcdf", tmp_path / "m.nc")])
    merged = data_of(tmp_path / "m.nc", without_wall_time=True)
    for other in (small, merged):
        assert_same_bytes(reference, other)


def test_gamma_b_sets_the_full_models_scale():
    """[velocity] gamma_b fixes u'(0): the full model's u is the gamma_s' = -1 solution
    times gamma_b / u'(0), u'(0) = ratio_full * gamma_s'; u/u(1) does not change."""
    import granflow_cli as gf

    base = {"sweep": {"y_m": [0.9, 0.93], "eta": [3.0, 7.3]}, "grid": {"n_y": 41},
            "velocity": {"model": "full"}}
    a = gf.run(base)
    b = gf.run({**base, "velocity": {"model": "full", "gamma_b": 2.0}})
    factor = 2.0 / (a.ratio_full.values * -1.0)
    np.testing.assert_allclose(b.u_full.values, a.u_full.values * factor[..., None],
                               rtol=1e-15)
    # u/u(1) of the rescaled u: equal up to the rounding of the rescaling (a few ulp)
    np.testing.assert_allclose(b.u_full_normalized.values, a.u_full_normalized.values,
                               rtol=1e-15, atol=0)


REGIME_MAP = """
[sweep]
theta = [20.5, 21.0, 21.6, 22.4, 24.0]
l = [0.03, 1.0, 30.0]
eta = [3.0, 300.0]
ratio = [-1.0]
[grid]
n_y = 21
[material]
mu_s = 0.38
[velocity]
model = "both"
[phi_bvp]
tol = 1e-6
[compute]
scheduler = "synchronous"
"""


def test_the_flow_regime_on_every_entry_of_a_map(tmp_path):
    """flow_regime(_bvp) is monotone exactly where the ratio is finite, a flow reversal
    exactly where u' has a first zero, and agrees with direct calls' ``monotone``."""
    _, ds = run(tmp_path, REGIME_MAP)
    regime = ds["flow_regime_bvp"].transpose("theta", "l").values
    ratio = ds["ratio_full_bvp"].transpose("theta", "l").values
    zero = ds["full_first_zero_bvp"].transpose("theta", "l").values
    status = ds["velocity_status_bvp"].transpose("theta", "l").values
    np.testing.assert_array_equal(regime == Status.MONOTONE, np.isfinite(ratio))
    np.testing.assert_array_equal(regime == Status.FLOW_REVERSAL, np.isfinite(zero))
    # 20.5 deg: tan(theta) < mu_s, no flow solved, and velocity_status_bvp says why
    np.testing.assert_array_equal(regime[0], Status.NOT_COMPUTED)
    np.testing.assert_array_equal(status[0], Status.ETA_UNDEFINED)
    for i, theta in enumerate(ds["theta"].values):
        for j, l_star in enumerate(ds["l"].values):
            if i == 0:
                continue
            solution = solve_phi(closures.phi_max(theta), closures.phi_bar(theta), l_star,
                                 y=np.linspace(0.0, 1.0, 3), tol=1e-6)
            full = solve_full_velocity(solution, theta, 0.38, y=np.linspace(0.0, 1.0, 3))
            assert (regime[i, j] == Status.MONOTONE) == bool(full.monotone), (theta, l_star)
    # the map holds both regimes: 4 monotone, 8 reversing of the 12 solved (l* >= 1 at 21
    # and 21.6 deg flows monotonically; the direct calls above agree entry by entry)
    assert (regime == Status.MONOTONE).sum() == 4 and (regime == Status.FLOW_REVERSAL).sum() == 8
    # whatever (12) makes of a monotone flow, velocity_status_bvp is never flow_reversal there
    assert not np.any((regime == Status.MONOTONE) & (status == Status.FLOW_REVERSAL))
    # on phi (7), per (theta, eta)
    regime7 = ds["flow_regime"].transpose("theta", "eta").values
    ratio7 = ds["ratio_full"].transpose("theta", "eta").values
    np.testing.assert_array_equal(regime7 == Status.MONOTONE, np.isfinite(ratio7))
    np.testing.assert_array_equal(regime7 == Status.FLOW_REVERSAL,
                                  np.isfinite(ds["full_first_zero"].transpose("theta", "eta")))
    y_m = np.repeat(ds["y_m"].values, 2)
    direct = full_velocity_asymptotic(np.linspace(0.0, 1.0, 3), np.tile([3.0, 300.0], 5), y_m)
    solved = ds["closure_status"].values.repeat(2) == Status.VALID
    np.testing.assert_array_equal((regime7.ravel() == Status.MONOTONE)[solved],
                                  direct.monotone[solved])
    # eta = 3 flows monotonically on phi (7) at every theta; eta = 300 reverses from 22.4
    # deg on (eta (1 - y_m) grows with theta)
    np.testing.assert_array_equal(regime7[:, 0], Status.MONOTONE)
    np.testing.assert_array_equal(regime7[:, 1], [Status.MONOTONE] * 3 + [Status.FLOW_REVERSAL] * 2)
