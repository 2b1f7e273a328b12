"""flat_slabs: a contiguous flat range as hyperslabs, checked against numpy's own ravel."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from granflow_cli.io.slabs import flat_slabs


@st.composite
def shape_and_range(draw):
    shape = tuple(draw(st.lists(st.integers(1, 6), min_size=1, max_size=4)))
    total = math.prod(shape)
    start = draw(st.integers(0, total))
    stop = draw(st.integers(start, total))
    return shape, start, stop


@settings(max_examples=300, deadline=None)
@given(shape_and_range())
def test_slabs_cover_the_range_in_order(case):
    shape, start, stop = case
    target = np.full(shape, -1)
    data = np.arange(start, stop)
    slabs = flat_slabs(start, stop, shape)
    for offset, slices in slabs:
        block = tuple(s.stop - s.start for s in slices)
        target[slices] = data[offset:offset + math.prod(block)].reshape(block)
    expected = np.full(math.prod(shape), -1)
    expected[start:stop] = np.arange(start, stop)
    np.testing.assert_array_equal(target.ravel(), expected)
    assert len(slabs) <= 2 * len(shape) - 1


def test_whole_rows_are_one_slab():
    assert flat_slabs(4, 12, (3, 4)) == [(0, (slice(1, 3), slice(0, 4)))]


def test_out_of_range_is_refused():
    with pytest.raises(ValueError, match="outside"):
        flat_slabs(0, 13, (3, 4))
