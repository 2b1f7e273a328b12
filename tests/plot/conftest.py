"""Fixtures of the plot tests: small result files from the real ``granflow sweep``."""

import pytest

from .sweep_files import (make_full_velocity_files, make_result_files, make_scaling_files,
                          make_u_files)


@pytest.fixture(scope="session")
def result_files(tmp_path_factory):
    """``{"phi": path, "C": path, "u": path}`` of three tiny sweeps."""
    return make_result_files(tmp_path_factory.mktemp("results"))


@pytest.fixture(scope="session")
def u_files(tmp_path_factory):
    """``{"default": path, "grid": path, "flagged": path}``: the u figure's cases."""
    return make_u_files(tmp_path_factory.mktemp("u-results"))


@pytest.fixture(scope="session")
def scaling_files(tmp_path_factory):
    """``{"C_many": path, "phi_many": path}``: more curves than a legend takes."""
    return make_scaling_files(tmp_path_factory.mktemp("scaling-results"))


@pytest.fixture(scope="session")
def full_files(tmp_path_factory):
    """``{"full_paper": path, "full_map": path, "l_only": path}``: the full model's velocity."""
    return make_full_velocity_files(tmp_path_factory.mktemp("full-velocity-results"))


@pytest.fixture
def any_file(result_files, u_files, scaling_files, full_files):
    """``any_file(name)``: a file of any set."""
    return lambda name: {**result_files, **u_files, **scaling_files, **full_files}[name]
