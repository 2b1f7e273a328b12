"""Config parsing: the axis forms, the defaults, the resolved variables, overrides."""

import numpy as np
import pytest

from granflow_cli.model.closures import PHI_BAR_FIT, PHI_MAX_FIT
from granflow_cli.sweep.config import BVP_VARIABLES, ConfigError, parse_config, with_overrides
from granflow_cli.sweep.plan import make_plan

BASE = """
[sweep]
theta = [20.0, 25.0]
eta = 3.0
ratio = [-0.1, -1.0]
"""


def test_axis_forms_number_list_linear_and_log_ranges():
    config = parse_config("""
        [sweep]
        theta = 25
        eta = {start = 2.0, stop = 4.0, num = 3}
        ratio = {start = -0.1, stop = -1000.0, num = 5, spacing = "log"}
        """.replace("        ", ""))
    assert config.first.values == (25.0,) and config.first.given_as == "number"
    assert config.eta.values == (2.0, 3.0, 4.0) and config.eta.given_as == "linear range"
    # log spacing: equal ratios between neighbours, both ends included
    np.testing.assert_allclose(config.ratio.array(), [-0.1, -1.0, -10.0, -100.0, -1000.0],
                               rtol=1e-13)
    assert make_plan(config).point_dims == ("theta", "eta", "ratio")


def test_range_with_num_1_is_its_start():
    config = parse_config(BASE.replace("eta = 3.0", "eta = {start = 5.0, stop = 5.0, num = 1}"))
    assert config.eta.values == (5.0,)


def test_defaults():
    config = parse_config(BASE, source="configs/my_sweep.toml")
    assert config.n_y == 201
    assert str(config.output.path) == "outputs/my_sweep.nc"
    assert config.output.path_from == "default"
    assert config.output.formats == ("netcdf",)
    assert config.velocity.gamma_s_prime == -1.0 and config.velocity.gamma_b is None
    assert (config.closure.phi_max_slope, config.closure.phi_max_intercept) == PHI_MAX_FIT
    assert (config.closure.phi_bar_slope, config.closure.phi_bar_intercept) == PHI_BAR_FIT
    assert config.phi_bvp is None and config.material is None
    assert config.compute.chunk_size is None and config.compute.workers is None
    assert config.text == BASE


def test_all_available_variables_by_default_theta_axis():
    config = parse_config(BASE)
    assert config.output.variables == (
        "phi_max", "phi_bar", "y_m", "closure_status", "phi",
        "C", "C_error_bound", "C_sensitivity", "n_roots", "ratio_limit", "u", "u_error_bound",
        "status")


def test_u_normalized_is_written_on_request_only():
    config = parse_config(BASE + '[output]\nvariables = ["u_normalized"]\n')
    assert config.output.variables == ("u_normalized", "status")


def test_y_m_axis_has_no_phi_variables():
    config = parse_config("[sweep]\ny_m = [0.9, 0.93]\neta = 7.3\nratio = -1.0\n")
    assert config.output.variables == POINT_ONLY
    assert not config.has_theta


POINT_ONLY = ("C", "C_error_bound", "C_sensitivity", "n_roots", "ratio_limit", "u",
              "u_error_bound", "status")


def test_bvp_variables_come_with_phi_bvp_table():
    config = parse_config(BASE + "[phi_bvp]\n")
    status = next(n for n in BVP_VARIABLES if n.endswith("status"))  # phi_bvp_status
    assert "phi_bvp" in config.output.variables and status in config.output.variables
    assert config.phi_bvp.mode == "regular" and config.phi_bvp.l == 0.01
    assert config.phi_bvp.tol == 1e-6 and config.phi_bvp.method == "logit"


def test_requested_variables_get_their_status_flag():
    config = parse_config(BASE + '[output]\nvariables = ["C", "phi"]\n')
    assert config.output.variables == ("closure_status", "phi", "C", "status")


def test_phi_only_sweep_needs_no_eta_or_ratio():
    config = parse_config('[sweep]\ntheta = [20.0, 30.0]\n[phi_bvp]\n'
                          '[output]\nvariables = ["phi", "phi_bvp"]\n')
    assert config.ratio is None and make_plan(config).point_dims == ()


def test_eta_from_material():
    config = parse_config("[sweep]\ntheta = [25.0, 30.0]\nratio = -1.0\n"
                          "[material]\nmu_s = 0.38\nl = 0.01\nalpha = 1e-9\n")
    assert config.eta is None and config.eta_from_material
    assert make_plan(config).point_dims == ("theta", "ratio")
    assert "eta" in config.output.variables


def test_material_l_is_the_bvp_l_when_phi_bvp_gives_none():
    # (without material.alpha: the regular mode solves for alpha*, it takes none)
    config = parse_config("[sweep]\ntheta = 25.0\neta = 3.0\nratio = -1.0\n"
                          "[material]\nmu_s = 0.38\nl = 0.05\n[phi_bvp]\n")
    assert config.phi_bvp.l == 0.05


def test_gamma_b_fixes_the_scale():
    config = parse_config(BASE + "[velocity]\ngamma_b = 2.0\n")
    assert config.velocity.gamma_b == 2.0 and config.velocity.gamma_s_prime is None


def test_output_paths_and_hdf5_suffix():
    config = parse_config(BASE + '[output]\npath = "res/a.nc"\nformats = ["netcdf", "hdf5"]\n')
    assert [str(p) for p in config.output.paths()] == ["res/a.nc", "res/a.h5"]
    assert config.output.path_from == "output.path"


def test_overrides_are_validated_like_keys():
    config = parse_config(BASE)
    changed = with_overrides(config, output_path="x.nc", formats=("hdf5",), scheduler="threads",
                             workers=3)
    assert str(changed.output.path) == "x.nc" and changed.output.formats == ("hdf5",)
    assert changed.compute.scheduler == "threads" and changed.compute.workers == 3
    with pytest.raises(ConfigError, match="compute.address"):
        with_overrides(config, scheduler="distributed")


def test_config_is_frozen():
    config = parse_config(BASE)
    with pytest.raises(Exception):
        config.n_y = 5  # frozen dataclass


def test_error_message_is_one_line_with_key_value_and_rule():
    with pytest.raises(ConfigError) as info:
        parse_config(BASE.replace("theta = [20.0, 25.0]", "theta = [20.0, 95.0]"), source="a.toml")
    text = str(info.value)
    assert "\n" not in text
    assert text.startswith("a.toml: sweep.theta = [20.0, 95.0]: ")
    assert "(0, 90)" in text and info.value.key == "sweep.theta"


def test_nan_in_a_list_is_refused():
    with pytest.raises(ConfigError, match="finite"):
        parse_config(BASE.replace("eta = 3.0", "eta = [3.0, nan]"))


@pytest.mark.parametrize("toml, message", [
    ("[sweep]\ntheta = true\n", "sweep.theta = true: must be a number"),
    ('[sweep]\ntheta = "twenty"\n', 'sweep.theta = "twenty": must be a number'),
    ('[sweep]\ntheta = 25.0\neta = [3.0, "7"]\nratio = -1.0\n',
     'sweep.eta = [3.0, "7"]: a list must hold numbers only'),
    ("[sweep]\ntheta = 1979-05-27\n", "sweep.theta = 1979-05-27: must be a number"),
    ('[sweep]\ntheta = 25.0\n[phi_bvp]\nmode = "regulr"\n',
     'phi_bvp.mode = "regulr": did you mean "regular"? allowed: regular, fixed_alpha'),
    ("[sweep]\ntheta = 25.0\n[phi_bvp]\nalpha = 1e-9\n", "phi_bvp.alpha = 1e-9: only with"),
    ("[sweep]\ntheta = 25.0\n[phi_bvp]\ntol = -1\n", "phi_bvp.tol = -1: must be > 0"),
    ("[sweep]\ntheta = 25.0\n[grid]\nn_y = false\n", "grid.n_y = false: must be an integer"),
    ('[sweep]\ntheta = 25.0\n[output]\nvariables = ["U"]\n',
     'output.variables = ["U"]: unknown variable "U"; did you mean "u"?'),
    ("[sweep]\ntheta = 25.0\neta = 0.0\nratio = -1.0\n", "sweep.eta = 0.0: must be > 0"),
    ("[sweep]\ntheta = [25.0, 95.0]\n", "; 95.0 is not"),
    ("[sweep]\ntheta = 25.0\neta = 3.0\nratio = {start = 1.0, stop = -10.0, num = 3, "
     'spacing = "log"}\n', 'sweep.ratio.spacing = "log": needs start and stop'),
])
def test_error_messages_spell_values_as_toml(toml, message):
    """What the user typed (true, "text", 1e-9), never Python's repr (True, 'text', 1e-09)."""
    with pytest.raises(ConfigError) as info:
        parse_config(toml, source="a.toml")
    text = str(info.value)
    assert text.startswith("a.toml: ") and message in text, text
    assert "True" not in text and "False" not in text and "'" not in text.replace("gamma_s'", "")


def test_a_missing_config_file_is_a_command_line_value(tmp_path, monkeypatch):
    """Its name is shown like the other commands' arguments (FILE = 'x.nc')."""
    from granflow_cli.sweep.config import load_config

    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError, match=r"^CONFIG = 'nope\.toml': no such file$"):
        load_config("nope.toml")


def test_accuracy_rtol_is_exposed_and_sets_the_phi_tolerance():
    from granflow_cli.sweep.config import phi_tolerance

    theta = "[sweep]\ntheta = 25.0\n"
    assert parse_config(theta).accuracy.rtol is None
    assert phi_tolerance(parse_config(theta)) is None  # no [phi_bvp]
    assert phi_tolerance(parse_config(theta + "[phi_bvp]\ntol = 1e-8\n")) == 1e-8
    given = parse_config(theta + "[phi_bvp]\n[accuracy]\nrtol = 1e-5\n")
    assert given.accuracy.rtol == 1e-5 and phi_tolerance(given) == 1e-5
    assert parse_config(theta, sets=["accuracy.rtol=1e-13"]).accuracy.rtol == 1e-13
    assert parse_config(theta + "[accuracy]\nrtol = 0.1\n").accuracy.rtol == 0.1
    with pytest.raises(ConfigError, match="accuracy.rtol"):
        parse_config(theta, sets=["accuracy.rtol=9.9e-14"])
