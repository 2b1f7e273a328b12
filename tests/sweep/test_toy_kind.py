"""A new solve is a local change: a toy kind per (theta, l*) with three outputs, declared
in one class and registered, is planned, computed, cached, written, merged and described
like the real ones (CONTRACTS.md, "Adding a solve": what a new solve touches is its kind,
its glossary rows, its availability rule, one registry entry and its task function)."""

import numpy as np
import pytest
import xarray as xr

from granflow_cli import glossary
from granflow_cli.glossary import Entry
from granflow_cli.io.merge import merge_parts
from granflow_cli.model.status import Status
from granflow_cli.sweep import kinds, tasks
from granflow_cli.sweep.config import parse_config, variables
from granflow_cli.sweep.execute import run_sweep
from granflow_cli.sweep.kinds.phi_bvp import PhiBvp

ROWS = (Entry("toy_scale", "", "1", "toy scalar", "theta times l*."),
        Entry("toy_profile", "", "1", "toy profile", "y times theta."),
        Entry("toy_status", "", "", "status of the toy", "valid.", "i1", 0, True,
              ("valid", "no_compressible_solution", "y_m_out_of_range", "task_error",
               "not_computed")))


class Toy(PhiBvp):
    """On the numerical phi's index, with its own outputs and task."""

    key = "toy"
    noun = "toy solve"
    section = ROWS
    status = "toy_status"
    trailing = {"toy_profile": ("y",)}
    code = ("granflow_cli.sweep.tasks",)
    solve = "solve_toy"

    def groups(self, config):
        return toy_groups(config)

    def enabled(self, config):
        return bool(self.wanted(config))

    def inputs(self, plan, start, stop, upstream):
        i_theta, l_star = self._entry(plan, start)
        return {"start": start, "stop": stop, "theta": float(plan.first.values[i_theta]),
                "l_star": l_star, "y": plan.y}

    def initial(self, plan):
        return {"toy_status": self.initial_status(plan)}

    def attrs(self, config):
        return {}


def toy_groups(config):
    """The toy's availability rule (in sweep/config/variables.py for a real kind)."""
    return [(tuple(r.name for r in ROWS),
             None if config.phi_bvp is not None else "needs [phi_bvp]")]


def solve_toy(inputs):
    return {"toy_scale": np.array([inputs["theta"] * inputs["l_star"]]),
            "toy_profile": (inputs["y"] * inputs["theta"])[None, :],
            "toy_status": np.array([Status.VALID], dtype=np.int8)}


@pytest.fixture
def toy(monkeypatch):
    kind = Toy()
    monkeypatch.setattr(kinds, "KINDS", kinds.KINDS + (kind,))
    monkeypatch.setitem(kinds.BY_KEY, "toy", kind)
    monkeypatch.setattr(variables, "GROUP_RULES", variables.GROUP_RULES + (toy_groups,))
    monkeypatch.setattr(glossary, "_BY_NAME", {**glossary._BY_NAME,
                                                **{r.name: r for r in ROWS}})
    monkeypatch.setattr(glossary, "STATUS_OF", {**glossary.STATUS_OF,
                                                **{r.name: "toy_status" for r in ROWS}})
    monkeypatch.setattr(tasks, "solve_toy", solve_toy, raising=False)
    return kind


TEXT = """
[sweep]
theta = [15.0, 22.0, 26.0]
l = [0.1, 1.0]
[grid]
n_y = 11
[phi_bvp]
tol = 1e-3
[compute]
scheduler = "synchronous"
[output]
variables = ["toy_scale", "toy_profile", "phi_bvp"]
"""


def test_a_toy_kind_is_planned_computed_written_and_merged(tmp_path, toy):
    config = parse_config(TEXT, source="t.toml", output_path=tmp_path / "out.nc")
    assert config.output.variables == ("phi_bvp", "phi_bvp_status", "toy_scale",
                                       "toy_profile", "toy_status")  # its flag comes along
    stats = run_sweep(config, keep_cache=True)
    assert stats.n_tasks == 4 * 2  # 4 (theta, l*) with a compressible phi, each kind's task
    with xr.open_dataset(tmp_path / "out.nc") as ds:
        assert ds.toy_scale.dims == ("theta", "l")
        assert ds.toy_profile.dims == ("theta", "l", "y")
        assert "flag_meanings" in ds.toy_status.attrs
        np.testing.assert_array_equal(ds.toy_scale.sel(theta=22.0).values, [2.2, 22.0])
        # theta 15 has no compressible solution: not solved, flagged like the phi
        assert int(ds.toy_status.sel(theta=15.0, l=0.1)) == Status.NO_COMPRESSIBLE_SOLUTION
        assert np.isnan(ds.toy_scale.sel(theta=15.0).values).all()
    again = run_sweep(config, overwrite=True)  # cached like the others
    assert again.tasks_from_cache == 8 and again.tasks_computed == 0
    parts = []
    for k in (1, 2):
        part = parse_config(TEXT, source="t.toml", output_path=tmp_path / f"p{k}.nc")
        run_sweep(part, shard=(k, 2))
        parts.append(tmp_path / f"p{k}.nc")
    merge_parts(parts, [("netcdf", tmp_path / "m.nc")])
    with xr.open_dataset(tmp_path / "out.nc") as one, xr.open_dataset(tmp_path / "m.nc") as m:
        for name in ("toy_scale", "toy_profile", "toy_status", "phi_bvp"):
            np.testing.assert_array_equal(m[name].values, one[name].values)
