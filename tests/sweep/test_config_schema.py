"""The config schema stated once (sweep/config/tables.py), the keys [sweep] l, eta = "bvp",
[grid] spacing, [velocity] model, and --set: what each gives, checked against what the user
wrote.  Their refusals (exit 2, one line, the key named) are in tests/cli/test_bad_input."""

import glob
import tomllib
from dataclasses import fields
from pathlib import Path

import pytest

from granflow_cli import glossary
from granflow_cli.sweep import config as cfg
from granflow_cli.sweep.config import ConfigError, parse_config, with_overrides
from granflow_cli.sweep.config.rules import RULES, SCENE_RULES
from granflow_cli.io.errors import dump_toml
from granflow_cli.sweep.config.schema import toml_keys
from granflow_cli.sweep.plan import make_plan

T = "[sweep]\ntheta = [25.0, 30.0]\n"
POINTS = T + "eta = [3.0, 7.3]\nratio = -1.0\n"
MU_S = "[material]\nmu_s = 0.38\n"
CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def refused(text, **options):
    with pytest.raises(ConfigError) as info:
        parse_config(text, source="c.toml", **options)
    return str(info.value)


# -- the schema ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", [n for n in cfg.TABLES if n != "sweep"])
def test_every_key_has_a_check_and_a_doc_and_is_refused_when_misspelt(name):
    cls = cfg.TABLES[name]
    for f in fields(cls):
        if f.metadata.get("toml"):
            assert f.metadata["doc"], f"{name}.{f.name} has no doc"
            # output.variables alone is checked by the variables resolution
            assert f.metadata["check"] is not None or (name, f.name) == ("output", "variables")
    first = toml_keys(cls)[0]
    message = refused(T + f"[{name}]\n{first}x = 1\n")
    assert message.startswith(f"c.toml: {name}.{first}x = 1: unknown key in [{name}]; ")
    assert f'did you mean "{first}"? allowed: {", ".join(toml_keys(cls))}' in message


def test_defaults_are_the_dataclass_defaults():
    config = parse_config(T + "[phi_bvp]\n")
    assert config.closure == cfg.Closure() and config.velocity == cfg.Velocity()
    assert config.phi_bvp == cfg.PhiBvp() and config.grid == cfg.Grid()
    assert config.compute == cfg.Compute()


def test_rules_are_named_functions_listed_once():
    rules = RULES + SCENE_RULES
    assert len({r.__name__ for r in rules}) == len(rules)
    assert all(callable(r) and not r.__name__.startswith("<") for r in rules)


def test_one_list_of_schedulers_and_formats():
    from granflow_cli.cli import options

    assert options.SCHEDULERS is cfg.SCHEDULERS and options.FORMATS is cfg.FORMATS
    assert not hasattr(options, "SCHEDULER_CHOICES")


def test_options_are_merged_into_the_table_and_checked_with_it():
    by_option = parse_config(POINTS, output_path="x.nc", formats=("hdf5",),
                             scheduler="processes", workers=2)
    by_key = parse_config(POINTS + '[compute]\nscheduler = "processes"\nworkers = 2\n'
                          '[output]\npath = "x.nc"\nformats = ["hdf5"]\n')
    assert by_option.compute == by_key.compute and by_option.output.formats == ("hdf5",)
    assert str(by_option.output.path) == "x.nc" and by_option.output.path_from == "--output"
    assert by_option.text == POINTS  # the file's text: options are in the history
    # --scheduler takes the file's keys of another scheduler with it
    slurm = POINTS + '[compute]\nscheduler = "slurm"\njobs = 3\nmemory = "4GB"\n'
    assert parse_config(slurm, scheduler="threads").compute == cfg.Compute(
        scheduler="threads", scheduler_given=True)
    assert "compute.address: missing" in refused(POINTS, scheduler="distributed")


def test_with_overrides_parses_again_with_more_options():
    config = parse_config(POINTS, source="a.toml", sets=["sweep.ratio=-2.0"])
    changed = with_overrides(config, workers=3, sets=["phi_bvp.tol=1e-8"])
    assert changed.compute.workers == 3 and changed.ratio.values == (-2.0,)
    assert changed.phi_bvp.tol == 1e-8 and changed.source == "a.toml"


def test_the_config_package_imports_no_scipy():
    """The CLI imports it for its option choices: `--help` must stay light."""
    import subprocess
    import sys

    code = ("import sys, granflow_cli.sweep.config\n"
            "print([m for m in ('scipy', 'xarray', 'dask') if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"


# -- [sweep] l ----------------------------------------------------------------------------
def test_sweep_l_is_an_axis_of_the_numerical_phi():
    config = parse_config(T + "l = {start = 0.01, stop = 10.0, num = 4, spacing = \"log\"}\n"
                          "[phi_bvp]\n")
    assert config.has_l_axis and config.l.name == "l" and len(config.l) == 4
    assert config.l_values == config.l.values
    assert config.l_values[0] == 0.01 and config.l_values[-1] == pytest.approx(10.0)
    assert config.phi_bvp.l is None  # the solves are at config.l_values


def test_phi_bvp_l_alone_is_one_value():
    config = parse_config(T + "[phi_bvp]\nl = 0.05\n")
    assert not config.has_l_axis and config.l is None and config.l_values == (0.05,)
    assert parse_config(T).l_values == ()


def test_a_material_l_that_agrees_is_accepted():
    assert parse_config(T + "l = 0.02\n[phi_bvp]\n[material]\nl = 0.02\n").l_values == (0.02,)
    assert parse_config(T + "[phi_bvp]\nl = 0.02\n[material]\nl = 0.02\n").phi_bvp.l == 0.02


# -- [sweep] eta = "bvp" ------------------------------------------------------------------
def test_eta_bvp():
    config = parse_config(T + 'eta = "bvp"\nratio = [-1.0, -10.0]\n[phi_bvp]\n' + MU_S)
    assert config.eta_bvp and config.eta is None and not config.eta_from_material
    assert make_plan(config).point_dims == ("theta", "ratio")
    assert "eta_bvp" in config.output.variables and "C" in config.output.variables
    with_l = parse_config(T + 'eta = "bvp"\nratio = -1.0\nl = [0.01, 0.1]\n[phi_bvp]\n' + MU_S)
    assert make_plan(with_l).point_dims == ("theta", "l", "ratio")


def test_eta_from_material_is_unchanged():
    config = parse_config(T + "ratio = -1.0\n[material]\nmu_s = 0.38\nl = 0.01\nalpha = 1e-9\n")
    assert config.eta_from_material and not config.eta_bvp and config.eta is None


# -- [velocity] model ---------------------------------------------------------------------
def test_velocity_model_default_keeps_todays_variables():
    assert parse_config(POINTS).velocity.model == "asymptotic"
    assert parse_config(POINTS).output.variables == parse_config(
        POINTS + '[velocity]\nmodel = "asymptotic"\n').output.variables


def test_full_model_needs_no_ratio():
    config = parse_config(T + "eta = [3.0, 7.3]\n[velocity]\nmodel = \"full\"\n")
    assert config.ratio is None and make_plan(config).point_dims == ()
    assert config.eta.values == (3.0, 7.3)  # the full model on phi (7) is per (theta, eta)
    assert config.output.variables == cfg.CLOSURE_VARIABLES + glossary.FULL_VELOCITY_NAMES
    # with a ratio, the analytic profile comes too
    assert "C" in parse_config(T + "eta = 3.0\nratio = -1.0\n[velocity]\n"
                               "model = \"full\"\n").output.variables


def test_both_models_on_both_phis():
    config = parse_config(POINTS + '[velocity]\nmodel = "both"\n[phi_bvp]\n' + MU_S)
    names = config.output.variables
    for name in ("C", "u", "ratio_full", "u_full", "u_full_normalized", "u_l2_error",
                 "C_at_ratio_full", "full_first_zero", "velocity_status", "eta_bvp",
                 "ratio_full_bvp", "u_full_bvp", "u_full_bvp_normalized", "full_first_zero_bvp",
                 "surface_traction_bvp", "u_l2_error_bvp", "C_at_ratio_full_bvp",
                 "velocity_status_bvp"):
        assert name in names, name


def test_status_variables_come_with_their_group():
    config = parse_config(POINTS + '[velocity]\nmodel = "both"\n[phi_bvp]\n' + MU_S +
                          '[output]\nvariables = ["u_full", "u_full_bvp"]\n')
    assert config.output.variables == ("u_full", "velocity_status", "flow_regime",
                                       "u_full_bvp", "velocity_status_bvp", "flow_regime_bvp")
    assert config.ratio is None  # no C/u asked for: no ratio needed


def test_available_variables_is_the_one_rule():
    config = parse_config(POINTS + '[velocity]\nmodel = "full"\n')
    # all by default, but what is written on request only (u_normalized: u / u(1))
    assert tuple(v for v in cfg.available_variables(config) if v != "u_normalized") == \
        config.output.variables


def test_the_kinds_declare_the_configs_variables_in_file_order():
    """The config states which variables exist (sweep/config/variables.py) without
    importing the kinds; each kind declares its outputs with one of those rules."""
    from granflow_cli.sweep.kinds import KINDS

    for text in (POINTS, POINTS + '[velocity]\nmodel = "both"\n[phi_bvp]\n' + MU_S, T,
                 T + "[phi_bvp]\n", "[sweep]\ny_m = 0.9\neta = 3.0\nratio = -1.0\n",
                 T + 'eta = "bvp"\nratio = -1.0\n[phi_bvp]\n' + MU_S):
        config = parse_config(text)
        assert [g for k in KINDS for g in k.groups(config)] == cfg.variable_groups(config)
        assert {n for k in KINDS for n in k.outputs} >= set(cfg.available_variables(config))
    assert {n for k in KINDS for n in k.on_request} == {"u_normalized"}


def test_old_phi_solve_names_are_refused_with_the_new_one():
    for old in ("bvp_n_nodes", "bvp_wall_time", "bvp_mass_error", "bvp_max_residual",
                "bvp_status", "bvp_message"):
        message = refused(T + f'[phi_bvp]\n[output]\nvariables = ["{old}"]\n')
        assert f'"{old}" was renamed; did you mean "phi_{old}"?' in message
        assert f"phi_{old}" in parse_config(T + "[phi_bvp]\n").output.variables


# -- [grid] -------------------------------------------------------------------------------
def test_grid_forms():
    assert parse_config(T).grid == cfg.Grid(n_y=201, spacing="uniform", y=None)
    surface = parse_config(T + '[grid]\nspacing = "surface"\nn_y = 51\n')
    assert surface.grid.spacing == "surface" and surface.n_y == 51
    explicit = parse_config(T + "[grid]\ny = [0, 0.5, 0.9, 0.99, 1]\n")
    assert explicit.grid.y == (0.0, 0.5, 0.9, 0.99, 1.0) and explicit.n_y == 5
    assert explicit.grid.spacing == "explicit"


# -- --set ----------------------------------------------------------------------------------
def test_set_values_are_toml_or_bare_strings():
    config = parse_config(POINTS, sets=["phi_bvp.tol=1e-9", "sweep.eta=[3,7.3,9]",
                                        "compute.scheduler=processes", "title=a b",
                                        "output.path=res/x.nc", "sweep.ratio={start = -1, "
                                        "stop = -100, num = 3, spacing = \"log\"}"])
    assert config.phi_bvp.tol == 1e-9 and config.eta.values == (3.0, 7.3, 9.0)
    assert config.compute.scheduler == "processes" and config.title == "a b"
    assert str(config.output.path) == "res/x.nc" and config.output.path_from == "output.path"
    assert config.ratio.values == pytest.approx((-1.0, -10.0, -100.0))


def test_set_is_recorded_and_the_text_reproduces_the_run():
    sets = ["phi_bvp.tol=1e-9", "sweep.eta=[3,7.3]", "sweep.eta=[3, 9]"]  # the last one wins
    config = parse_config(POINTS, source="a.toml", sets=sets)
    first, rest = config.text.split("\n", 1)
    assert first == "# a.toml with --set phi_bvp.tol=1e-9 --set 'sweep.eta=[3,7.3]' " \
                    "--set 'sweep.eta=[3, 9]'"
    assert tomllib.loads(config.text)["sweep"]["eta"] == [3, 9]
    again = parse_config(config.text, source="a.toml")
    for name in ("first", "eta", "ratio", "grid", "closure", "material", "velocity",
                 "phi_bvp", "compute", "output"):
        assert getattr(again, name) == getattr(config, name), name


@pytest.mark.parametrize("path", sorted(glob.glob(str(CONFIGS / "*.toml"))),
                         ids=lambda p: p.rsplit("/", 1)[-1])
def test_dump_toml_round_trips_the_shipped_configs(path):
    doc = tomllib.loads(open(path, encoding="utf-8").read())
    assert tomllib.loads(dump_toml(doc)) == doc


def test_set_a_range_key():
    config = parse_config("[sweep]\ntheta = {start = 20, stop = 30, num = 3}\n",
                          sets=["sweep.theta.num=11"])
    assert len(config.first) == 11


def test_set_on_the_command_line_is_in_the_file(cli, tmp_path):
    """`granflow sweep CONFIG --set ...`: the file's config attribute is the merged table,
    which run again gives the same sweep; the history has the command line."""
    import xarray as xr

    (tmp_path / "c.toml").write_text('[sweep]\ntheta = 25.0\neta = 3.0\nratio = -1.0\n'
                                     '[grid]\nn_y = 11\n[output]\npath = "o.nc"\n')
    result = cli("sweep", "c.toml", "--quiet", "--set", "sweep.eta=[3, 7.3]", "--set",
                 "grid.n_y=21")
    assert result.exit_code == 0, result.output
    with xr.open_dataset(tmp_path / "o.nc") as ds:
        text, history = ds.attrs["config"], ds.attrs["history"]
        assert dict(ds.sizes) == {"theta": 1, "eta": 2, "ratio": 1, "y": 21}
    assert text.startswith("# c.toml with --set 'sweep.eta=[3, 7.3]' --set grid.n_y=21\n")
    assert history.endswith("granflow sweep c.toml --quiet --set 'sweep.eta=[3, 7.3]' --set "
                            "grid.n_y=21")
    again = parse_config(text)
    assert again.eta.values == (3.0, 7.3) and again.n_y == 21


def test_plan_takes_set_too(cli, tmp_path):
    (tmp_path / "c.toml").write_text(T)
    result = cli("plan", "c.toml", "--set", "sweep.theta=[20, 25, 30]")
    assert result.exit_code == 0, result.output
    assert "3 values" in result.stdout


def test_the_file_records_the_output_it_was_written_to(cli, tmp_path):
    """`-o` (and the default path) is in the file's config attribute, which run again
    writes where this run did; a text that names its path is recorded as it is."""
    import xarray as xr

    text = '[sweep]\ntheta = 25.0\neta = 3.0\nratio = -1.0\n[grid]\nn_y = 11\n' \
           '[output]\npath = "named.nc"\n'
    (tmp_path / "c.toml").write_text(text)
    assert cli("sweep", "c.toml", "--quiet", "-o", "other.nc").exit_code == 0
    with xr.open_dataset(tmp_path / "other.nc") as ds:
        recorded = ds.attrs["config"]
    assert recorded.startswith("# c.toml with --output other.nc\n")
    assert str(parse_config(recorded).output.path) == "other.nc"
    assert cli("sweep", "c.toml", "--quiet").exit_code == 0
    with xr.open_dataset(tmp_path / "named.nc") as ds:
        assert ds.attrs["config"] == text
    default = parse_config(text.replace('[output]\npath = "named.nc"\n', ""), source="d.toml")
    recorded = cfg.recorded_text(default)
    assert recorded.startswith("# d.toml, to its default output outputs/d.nc\n")
    assert str(parse_config(recorded).output.path) == "outputs/d.nc"
