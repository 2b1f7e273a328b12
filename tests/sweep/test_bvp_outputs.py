"""Per-theta numerical-phi outputs of a sweep: p_c_surface, p_c_surface_condition and
surface_layer next to the older ones, equal to direct solve_phi calls, NaN where there is
no solution, and the one list of names every module derives its own from."""

import numpy as np
import xarray as xr

from granflow_cli import glossary
from granflow_cli.bvp import solve_phi
from granflow_cli.io.cache import ChunkCache, cache_dir_for
from granflow_cli.model import closures
from granflow_cli.model.status import Status
from granflow_cli.sweep import tasks
from granflow_cli.sweep.kinds import kind
from granflow_cli.sweep.config import parse_config
from granflow_cli.sweep.execute import run_sweep
from granflow_cli.sweep.plan import make_plan, unit_inputs
from granflow_cli.sweep.results import entry_result, save_entry

from ..results import data_of

NEW = ("p_c_surface", "p_c_surface_condition", "surface_layer")
N_Y = 11

REGULAR = """
[sweep]
theta = [15.0, 25.0]
[grid]
n_y = 11
[phi_bvp]
[compute]
scheduler = "synchronous"
"""

# alpha*_c(l* = 0.01) is 1.02e-9 at 25 degrees and 2.09e-8 at 30 (regular solves, checked
# in the test): 5e-9 is above the threshold at 25 and below it at 30.
FIXED = """
[sweep]
theta = [25.0, 30.0]
[grid]
n_y = 11
[phi_bvp]
mode = "fixed_alpha"
alpha = 5e-9
[compute]
scheduler = "synchronous"
"""


def run(tmp_path, text, name="out.nc", **kwargs):
    config = parse_config(text, source="t.toml", output_path=tmp_path / name)
    stats = run_sweep(config, **kwargs)
    with xr.open_dataset(tmp_path / name) as ds:
        return stats, ds.load()


def direct(theta, **kwargs):
    return solve_phi(closures.phi_max(theta), closures.phi_bar(theta), 0.01,
                     y=np.linspace(0.0, 1.0, N_Y), **kwargs)


def test_the_new_outputs_are_written_with_their_attributes(tmp_path):
    _, ds = run(tmp_path, REGULAR)
    for name in NEW:
        assert ds[name].dims == ("theta",) and ds[name].dtype == np.float64
        assert ds[name].attrs["units"] == "1"
        assert ds[name].attrs["long_name"] == glossary.entry(name).long_name
        assert ds[name].attrs["description"]
    assert ds.p_c_surface.attrs["symbol"] == "p_c*(1)"
    assert ds.p_c_surface.attrs["long_name"] == \
        "surface pressure p_c*(1) carried by the numerical phi"
    assert "d ln p_c*(1) / d ln alpha*" in ds.p_c_surface_condition.attrs["description"]
    assert "phi_max / 2" in ds.surface_layer.attrs["description"]


def test_regular_mode_equals_solve_phi_and_no_solution_is_nan(tmp_path):
    _, ds = run(tmp_path, REGULAR)
    reference = direct(25.0)
    assert reference.status == Status.VALID
    at = ds.sel(theta=25.0)
    assert int(at.phi_bvp_status) == Status.VALID
    assert float(at.p_c_surface) == reference.p_c_surface  # the surface-condition residual
    assert abs(reference.p_c_surface) < 1e-20
    assert float(at.surface_layer) == reference.surface_layer
    assert 0 < reference.surface_layer < 0.01
    assert np.isnan(float(at.p_c_surface_condition))  # regular mode: NaN by definition
    assert np.isnan(reference.p_c_surface_condition)
    # theta 15: no compressible solution, nothing solved
    assert int(ds.phi_bvp_status.sel(theta=15.0)) == Status.NO_COMPRESSIBLE_SOLUTION
    for name in NEW:
        assert np.isnan(float(ds[name].sel(theta=15.0))), name


def test_fixed_alpha_above_and_below_the_threshold_equals_solve_phi(tmp_path):
    above, below = (direct(t, mode="fixed_alpha", alpha_star=5e-9) for t in (25.0, 30.0))
    assert above.alpha_star_threshold < 5e-9 < below.alpha_star_threshold
    assert above.status == Status.VALID and below.status == Status.BVP_BELOW_THRESHOLD
    _, ds = run(tmp_path, FIXED)
    assert ds.phi_bvp_status.values.tolist() == [Status.VALID, Status.BVP_BELOW_THRESHOLD]
    at = ds.sel(theta=25.0)
    assert float(at.p_c_surface) == above.p_c_surface and above.p_c_surface > 0.1
    assert float(at.p_c_surface_condition) == above.p_c_surface_condition
    assert np.isfinite(above.p_c_surface_condition)
    assert float(at.surface_layer) == above.surface_layer
    assert float(at.alpha_star) == 5e-9
    np.testing.assert_array_equal(at.phi_bvp.values, above.phi)
    # below the threshold: flagged, no numbers, the message gives alpha*_c
    at = ds.sel(theta=30.0)
    for name in NEW + ("phi_l2_error", "phi_bvp_mass_error"):
        assert np.isnan(float(at[name])), name
    assert np.isnan(at.phi_bvp.values).all()
    # the solver's message is in the messages attribute of the flag (cdo skips strings)
    assert "phi_bvp_message" not in ds
    from granflow_cli.io.reader import messages

    text = messages(ds, "phi_bvp_status")
    assert "threshold" in str(text[list(ds.theta.values).index(float(at.theta))])


def test_a_resume_writes_the_same_values_and_an_older_cache_entry_is_solved_again(tmp_path):
    run(tmp_path, FIXED, keep_cache=True)
    first = data_of(tmp_path / "out.nc")
    stats, _ = run(tmp_path, FIXED, overwrite=True, keep_cache=True)
    assert stats.tasks_from_cache == 2 and stats.tasks_computed == 0  # a solve per theta
    xr.testing.assert_identical(data_of(tmp_path / "out.nc"), first)
    # an entry written before p_c_surface existed is solved again, not a KeyError
    cache = ChunkCache(cache_dir_for(tmp_path / "out.nc"))
    path = [p for p in cache.entries() if p.name.startswith("phi_bvp-")][0]
    key = path.stem[len("phi_bvp-"):]
    arrays, texts = cache.load("phi_bvp", key)
    del arrays["p_c_surface"]
    cache.save("phi_bvp", key, arrays, texts=texts)
    stats, again = run(tmp_path, FIXED, overwrite=True)
    assert stats.tasks_computed == 1 and stats.tasks_from_cache == 1
    for name in NEW:
        np.testing.assert_array_equal(again[name].values, first[name].values)


def test_a_phi_task_writes_its_dense_solutions_beside_its_cache_entry(tmp_path):
    """The dense solutions (only tasks read them) do not travel to the writer: the task
    writes them into the cache folder and its result names them; the entry the writer
    then saves reads them back bit for bit.  Where the folder cannot be written, they
    travel in the result as before."""
    plan = make_plan(parse_config(REGULAR))
    phi = kind("phi_bvp")
    work = {"members": [("phi_bvp", tasks.solve_phi_block, unit_inputs(plan, "phi_bvp", 0))]}
    alone = tasks.run_chain(work)[0]
    names = [n for n in phi.stashed if n in alone]
    assert names == ["dense_values", "dense_coarse_values"]
    folder = tmp_path / "c"
    result = tasks.run_chain(dict(work, stash={"directory": str(folder), "keys": ["k"]}))[0]
    assert result["stashed"] == names and not set(names) & set(result)
    cache = ChunkCache(folder)
    save_entry(cache, phi, "k", result)
    back = entry_result(phi, cache.load("phi_bvp", "k"))
    for name, value in result.items():
        if isinstance(value, np.ndarray) and value.dtype != object:
            np.testing.assert_array_equal(back[name], value)
    for name in names:  # the solves are deterministic: the same bits as the first run's
        np.testing.assert_array_equal(back[name], alone[name])
    (tmp_path / "file").write_text("")
    unwritable = {"directory": str(tmp_path / "file" / "c"), "keys": ["k"]}
    kept = tasks.run_chain(dict(work, stash=unwritable))[0]
    assert "stashed" not in kept
    for name in names:
        np.testing.assert_array_equal(kept[name], alone[name])


def test_a_failed_solve_has_nan_outputs():
    plan = make_plan(parse_config(FIXED))
    one = tasks.failed_result(kind("phi_bvp"), {"start": 0, "stop": 1}, "RuntimeError: x",
                              len(plan.y))
    assert one["phi_bvp_status"][0] == Status.TASK_ERROR
    assert one["phi_bvp_message"][0] == "RuntimeError: x"
    for name in NEW:
        assert np.isnan(one[name][0])


def test_every_module_derives_its_bvp_names_from_the_glossary():
    names = glossary.NUMERICAL_PHI_NAMES
    assert set(NEW) <= set(names)
    assert kind("phi_bvp").outputs == names + ("depth",)
    assert all(glossary.status_of(name) == "phi_bvp_status" for name in names)  # merge
    plan = make_plan(parse_config(REGULAR))
    assert {spec.name: spec.dims for spec in plan.schema.variables
            if spec.name in NEW} == {name: ("theta",) for name in NEW}
