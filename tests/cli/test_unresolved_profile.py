"""A C found next to eta L = pi whose profile cannot be resolved is flagged, not 'valid'."""

import math

import numpy as np
import xarray as xr

from granflow_cli.model.status import Status


def test_profile_beyond_the_quadrature_is_flagged_u_not_resolved(cli, write_config, tmp_path):
    # y_m = 0.5: eta L = pi - 1e-5 gives C ~ 9e5, beyond the inner quadrature (~2e5);
    # eta L = pi - 1e-3 gives C ~ 9e3, which is resolved.
    eta_far, eta_near = 2 * (math.pi - 1e-3), 2 * (math.pi - 1e-5)
    config = write_config(f"""
        [sweep]
        y_m = 0.5
        eta = [{eta_far!r}, {eta_near!r}]
        ratio = -1.0
        [grid]
        n_y = 11
        """)
    out = tmp_path / "pi.nc"
    result = cli("sweep", config, "-o", out, "--quiet")
    assert result.exit_code == 0, result.output
    with xr.open_dataset(out) as ds:
        status = ds.status.values.reshape(2)
        u = ds.u.values.reshape(2, -1)
        C = ds.C.values.reshape(2)
    # C ~ 8770 so near eta L = pi has few digits (ill-conditioned), but its u is resolved
    assert status[0] == Status.VALID_ILL_CONDITIONED
    assert np.isfinite(u[0]).all()
    assert status[1] == Status.U_NOT_RESOLVED
    assert np.isnan(u[1]).all() and C[1] > 2e5
