"""Each flag variable lists only the meanings it can take, as the glossary declares them,
and every value a sweep writes is one of them; files with every meaning stay readable."""

import numpy as np
import pytest

from granflow_cli import glossary
from granflow_cli.io.merge import _not_computed_value
from granflow_cli.io.reader import flag_counts
from granflow_cli.model.status import FLAG_MEANINGS, REGIMES, Status
from granflow_cli.sweep.config import parse_config
from granflow_cli.sweep.execute import run_sweep

from ..results import data_of
from .test_full_velocity_outputs import REGIME_MAP

FLAGS = [row for row in glossary.GLOSSARY if row.is_flag]


def test_the_glossary_declares_each_flags_meanings_as_status_words_in_code_order():
    assert [row.name for row in FLAGS] == [
        "closure_status", "phi_bvp_status", "status", "velocity_status", "flow_regime",
        "velocity_status_bvp", "flow_regime_bvp"]
    for row in FLAGS:
        codes = [int(Status[m.upper()]) for m in row.meanings]
        assert codes == sorted(set(codes)) and len(codes) < len(FLAG_MEANINGS), row.name
    # the closures are computed in the plan of every shard: never task_error or not_computed
    assert glossary.entry("closure_status").meanings == (
        "valid", "no_compressible_solution", "y_m_out_of_range", "eta_undefined")
    # the regime flags speak of the flow only
    for name in glossary.REGIME_FLAGS:
        assert [Status[m.upper()] for m in glossary.entry(name).meanings] == list(REGIMES)
        assert glossary.entry(name).fill == Status.NOT_COMPUTED


#: Sweeps that between them reach every kind and many flags: the map of both phis with
#: eta from the solved alpha*, points beyond R0 (no_root), y_m sweeps, fixed_alpha below
#: its threshold.
SWEEPS = {
    "map": REGIME_MAP,
    "eta_bvp": REGIME_MAP.replace("eta = [3.0, 300.0]", 'eta = "bvp"'),
    "points": "[sweep]\ny_m = [0.5, 0.9, 0.99]\neta = [3.0, 9.0]\nratio = [-0.01, -1.0, -1e6]\n"
              "[grid]\nn_y = 21\n",
    "fixed_alpha": "[sweep]\ntheta = [15.0, 25.0, 35.0]\n[grid]\nn_y = 21\n[phi_bvp]\n"
                   'mode = "fixed_alpha"\nl = 0.01\nalpha = 1e-8\ntol = 1e-4\n',
}


@pytest.mark.parametrize("name", sorted(SWEEPS))
def test_every_written_flag_value_is_a_declared_meaning(tmp_path, name):
    text = SWEEPS[name]
    if "[compute]" not in text:
        text += '[compute]\nscheduler = "synchronous"\n'
    config = parse_config(text, source="t.toml", output_path=tmp_path / "out.nc")
    run_sweep(config)
    ds = data_of(tmp_path / "out.nc", without_wall_time=True)
    flags = [n for n in ds.data_vars if "flag_meanings" in ds[n].attrs]
    assert flags
    for flag in flags:
        declared = glossary.entry(flag).meanings
        assert ds[flag].attrs["flag_meanings"].split() == list(declared)
        np.testing.assert_array_equal(ds[flag].attrs["flag_values"],
                                      [int(Status[m.upper()]) for m in declared])
        counts = flag_counts(ds[flag])
        assert "(not a flag value)" not in counts, (flag, counts)


def test_a_file_with_every_meaning_is_read_as_it_says():
    """Files written before the flags were narrowed list all 19 meanings: the readers
    take the file's own lists, so they count and merge those files as before."""
    import xarray as xr

    old = xr.DataArray(np.array([0, 11, 13], np.int8), dims="x", attrs={
        "flag_values": np.arange(len(FLAG_MEANINGS), dtype=np.int8),
        "flag_meanings": " ".join(FLAG_MEANINGS)})
    counts = flag_counts(old)
    assert (counts["valid"], counts["not_computed"], counts["flow_reversal"]) == (1, 1, 1)
    assert _not_computed_value(old) == 11
    narrowed = old.copy(data=np.array([0, 2, 4], np.int8))
    narrowed.attrs = {"flag_values": np.array([0, 2, 3, 4], np.int8),
                      "flag_meanings": " ".join(glossary.entry("closure_status").meanings)}
    assert _not_computed_value(narrowed) is None  # merged as the same in every shard
