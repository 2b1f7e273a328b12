"""Fixtures for the model tests."""

import mpmath as mp
import pytest


@pytest.fixture(autouse=True)
def _restore_mpmath_precision():
    """Tests may raise mpmath's global precision; restore it so no test sees another's."""
    dps = mp.mp.dps
    yield
    mp.mp.dps = dps
