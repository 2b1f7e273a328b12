"""The messages attribute of a flag: a sparse one (a line per entry that has a text) read
back by the coordinates its lines name, whichever digits tell them apart."""

import numpy as np
import pytest
import xarray as xr

from granflow_cli.io.messages import dense_lines, sparse_lines
from granflow_cli.io.reader import messages


def test_sparse_lines_read_back_by_coordinates_that_agree_to_ten_digits():
    # two ratios equal to 10 digits: the lines name them with every digit, and each line
    # reads back into its own entry
    ratio = np.array([-1.0, -1.0 - 1e-12, -2.0])
    theta = np.array([20.0, 25.0])
    ds = xr.Dataset({"status": (("theta", "ratio"), np.zeros((2, 3), np.int8))},
                    coords={"theta": theta, "ratio": ratio})
    text = sparse_lines(("theta", "ratio"), [theta, ratio], [4, 1], ["second", "first"])
    assert text.split("\n")[0] == "theta = 20, ratio = -1.000000000001: first"
    ds.status.attrs["messages"] = text
    np.testing.assert_array_equal(messages(ds, "status"),
                                  [["", "first", ""], ["", "second", ""]])
    ds.status.attrs["messages"] = "theta = 21, ratio = -1: elsewhere"
    with pytest.raises(ValueError, match="names no entry"):
        messages(ds, "status")


def test_dense_lines_read_back_by_position_with_or_without_coordinates():
    theta = np.array([20.0, 25.0])
    values = np.array(["valid: ok", "bvp_invalid: a\nsecond line"], dtype=object)
    text = dense_lines(("theta",), [theta], values)
    assert text.split("\n") == ["theta = 20: valid: ok", "theta = 25: bvp_invalid: a second line"]
    ds = xr.Dataset({"status": ("theta", np.zeros(2, np.int8)),
                     "kind": ("task_error", np.zeros(2, np.int8))}, coords={"theta": theta})
    ds.status.attrs["messages"] = text
    assert messages(ds, "status").tolist() == ["valid: ok", "bvp_invalid: a second line"]
    ds.kind.attrs["messages"] = "task_error = 0: ValueError: boom\ntask_error = 1: KeyError: x"
    assert messages(ds, "kind").tolist() == ["ValueError: boom", "KeyError: x"]
