"""Fixtures of the plot tests: small result files from the real ``granflow sweep``."""

import pytest

from .sweep_files import make_result_files


@pytest.fixture(scope="session")
def result_files(tmp_path_factory):
    """``{"phi": path, "C": path, "u": path}`` of three tiny sweeps."""
    return make_result_files(tmp_path_factory.mktemp("results"))
