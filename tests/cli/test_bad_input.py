"""Bad input is refused before any solve: one line naming the key, exit 2, no traceback,
and an existing output file untouched byte for byte (issue 5, item 1)."""

import subprocess
import sys

import pytest

GOOD = """\
[sweep]
theta = [22.0, 25.0]
eta = [3.0]
ratio = [-1.0]
[output]
path = "out.nc"
"""

PREVIOUS = b"previous result: must survive every refused run\n"


def edit(old, new):
    assert GOOD.count(old) == 1, old
    return GOOD.replace(old, new)


def append(text):
    return GOOD + text


Y_M = edit("theta = [22.0, 25.0]", "y_m = [0.9]")

# (id, config text, extra args, key that must be named, a fragment of the explanation)
CASES = [
    ("unknown-table", append("[sweeps]\nx = 1\n"), [], "sweeps", 'did you mean "sweep"'),
    ("typo-key", edit("theta = [", "thetta = ["), [], "sweep.thetta", 'did you mean "theta"'),
    ("theta-above-90", edit("25.0]", "95.0]"), [], "sweep.theta", "(0, 90)"),
    ("theta-zero", edit("22.0,", "0.0,"), [], "sweep.theta", "(0, 90)"),
    ("theta-negative", edit("22.0,", "-5.0,"), [], "sweep.theta", "(0, 90)"),
    ("y_m-above-1", Y_M.replace("0.9]", "1.2]"), [], "sweep.y_m", "(0, 1)"),
    ("theta-and-y_m", edit("eta = [3.0]", "y_m = 0.9\neta = [3.0]"), [], "sweep.theta", "exactly one"),
    ("eta-zero", edit("eta = [3.0]", "eta = 0.0"), [], "sweep.eta", "> 0"),
    ("eta-negative", edit("eta = [3.0]", "eta = [3.0, -1.0]"), [], "sweep.eta", "> 0"),
    ("ratio-positive", edit("ratio = [-1.0]", "ratio = [-1.0, 0.5]"), [], "sweep.ratio",
     "gamma_b / gamma_s' < 0"),
    ("ratio-zero", edit("ratio = [-1.0]", "ratio = 0"), [], "sweep.ratio", "< 0"),
    ("empty-axis", edit("ratio = [-1.0]", "ratio = []"), [], "sweep.ratio", "empty"),
    ("nan-value", edit("22.0,", "nan,"), [], "sweep.theta", "finite"),
    ("inf-value", edit("ratio = [-1.0]", "ratio = -inf"), [], "sweep.ratio", "finite"),
    ("duplicates", edit("eta = [3.0]", "eta = [3.0, 7.3, 3.0]"), [], "sweep.eta", "duplicate"),
    ("range-num-0", edit("eta = [3.0]", "eta = {start = 1.0, stop = 2.0, num = 0}"), [],
     "sweep.eta.num", ">= 1"),
    ("range-num-float", edit("eta = [3.0]", "eta = {start = 1.0, stop = 2.0, num = 2.5}"), [],
     "sweep.eta.num", "integer"),
    ("log-mixed-signs", edit("ratio = [-1.0]",
                             'ratio = {start = 1.0, stop = -10.0, num = 3, spacing = "log"}'), [],
     "sweep.ratio.spacing", "same sign"),
    ("range-bad-spacing", edit("eta = [3.0]",
                               'eta = {start = 1.0, stop = 2.0, num = 3, spacing = "lin"}'), [],
     "sweep.eta.spacing", 'did you mean "linear"'),
    ("range-missing-stop", edit("eta = [3.0]", "eta = {start = 1.0, num = 3}"), [],
     "sweep.eta.stop", "missing"),
    ("range-unknown-key", edit("eta = [3.0]", "eta = {start = 1.0, stop = 2.0, step = 0.5}"),
     [], "sweep.eta.step", "allowed: start, stop, num, spacing"),
    ("range-repeats", edit("eta = [3.0]", "eta = {start = 2.0, stop = 2.0, num = 3}"), [],
     "sweep.eta.stop", "repeat"),
    ("n_y-too-small", append("[grid]\nn_y = 2\n"), [], "grid.n_y", ">= 3"),
    ("n_y-float", append("[grid]\nn_y = 10.5\n"), [], "grid.n_y", "integer"),
    ("theta-string", edit("theta = [22.0, 25.0]", 'theta = "twenty"'), [], "sweep.theta",
     "number"),
    ("theta-bool", edit("theta = [22.0, 25.0]", "theta = true"), [], "sweep.theta", "number"),
    ("list-of-strings", edit("eta = [3.0]", 'eta = [3.0, "7"]'), [], "sweep.eta", "numbers"),
    ("missing-eta", edit("eta = [3.0]\n", ""), [], "sweep.eta", "[material]"),
    ("missing-ratio", edit("ratio = [-1.0]\n", ""), [], "sweep.ratio", "missing"),
    ("missing-sweep", "title = 'x'\n", [], "sweep", "missing"),
    ("title-not-string", "title = 5\n" + GOOD, [], "title", "string"),
    ("bvp-mode-typo", append('[phi_bvp]\nmode = "regulr"\n'), [], "phi_bvp.mode",
     'did you mean "regular"'),
    ("bvp-alpha-in-regular", append("[phi_bvp]\nalpha = 1e-9\n"), [], "phi_bvp.alpha",
     "fixed_alpha"),
    ("bvp-fixed-without-alpha", append('[phi_bvp]\nmode = "fixed_alpha"\n'), [],
     "phi_bvp.alpha", "missing"),
    ("bvp-tol-above-1", append("[phi_bvp]\ntol = 2.0\n"), [], "phi_bvp.tol", "(0, 1)"),
    ("bvp-with-y_m-axis", Y_M + "[phi_bvp]\n", [], "phi_bvp", "sweep.theta"),
    ("closure-with-y_m-axis", Y_M + "[closure]\nphi_max_slope = -0.4\n", [], "closure",
     "sweep.y_m"),
    ("closure-not-number", append('[closure]\nphi_max_slope = "steep"\n'), [],
     "closure.phi_max_slope", "number"),
    ("material-half-depth", edit("eta = [3.0]\n", "") + "[material]\nmu_s = 0.38\nl = 0.01\n"
     "alpha = 1e-9\nalpha_pa = 100.0\n", [], "material.rho_s", "alpha_pa and rho_s"),
    ("material-negative", edit("eta = [3.0]\n", "") + "[material]\nmu_s = -0.38\n", [],
     "material.mu_s", "> 0"),
    ("eta-and-material", append("[material]\nmu_s = 0.38\nl = 0.01\nalpha = 1e-9\n"), [],
     "sweep.eta", "remove one"),
    ("gamma_s_prime-positive", append("[velocity]\ngamma_s_prime = 1.0\n"), [],
     "velocity.gamma_s_prime", "< 0"),
    ("gamma-both", append("[velocity]\ngamma_s_prime = -1.0\ngamma_b = 1.0\n"), [],
     "velocity.gamma_b", "only one"),
    ("scheduler-typo", append('[compute]\nscheduler = "thread"\n'), [], "compute.scheduler",
     'did you mean "threads"'),
    ("distributed-without-address", append('[compute]\nscheduler = "distributed"\n'), [],
     "compute.address", "missing"),
    ("bad-address", append('[compute]\nscheduler = "distributed"\naddress = "nowhere"\n'), [],
     "compute.address", "tcp://"),
    ("workers-zero", append("[compute]\nworkers = 0\n"), [], "compute.workers", ">= 1"),
    ("jobqueue-key-locally", append('[compute]\nscheduler = "threads"\nmemory = "4GB"\n'), [],
     "compute.memory", "slurm"),
    ("walltime-format", append('[compute]\nscheduler = "slurm"\nwalltime = "2 hours"\n'), [],
     "compute.walltime", "01:30:00"),
    ("format-unknown", edit('path = "out.nc"', 'path = "out.nc"\nformats = ["netcdf", "zarr"]'),
     [], "output.formats", "allowed: netcdf, hdf5"),
    ("variable-typo", edit('path = "out.nc"', 'path = "out.nc"\nvariables = ["U"]'), [],
     "output.variables", 'did you mean "u"'),
    ("variable-needs-bvp", edit('path = "out.nc"', 'path = "out.nc"\nvariables = ["phi_bvp"]'),
     [], "output.variables", "[phi_bvp]"),
    ("variable-needs-theta", Y_M.replace('path = "out.nc"', 'path = "out.nc"\nvariables = '
                                         '["phi"]'), [], "output.variables", "sweep.theta"),
    ("not-toml", GOOD + "ratio = [\n", [], "TOML", "not valid TOML"),
    ("output-exists", GOOD, None, "output.path", "--overwrite"),
    ("output-folder-missing", edit('"out.nc"', '"missing/out.nc"'), [], "output.path",
     "does not exist"),
    ("output-folder-is-file", edit('"out.nc"', '"out.nc/inner.nc"'), [], "output.path",
     "not a folder"),
    ("option-folder-missing", GOOD, ["-o", "nowhere/x.nc"], "--output", "does not exist"),
    ("option-bad-shard", GOOD, ["--shard", "3/2"], "--shard", "K/N"),
    ("too-large", edit("theta = [22.0, 25.0]", "theta = {start = 20.0, stop = 30.0, num = 100}")
     .replace("eta = [3.0]", "eta = {start = 2.0, stop = 9.0, num = 100}")
     .replace("ratio = [-1.0]", "ratio = {start = -0.1, stop = -100.0, num = 100}"), [],
     "output", "--yes"),
]


def test_there_are_at_least_25_bad_inputs():
    assert len(CASES) >= 25


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_refused_with_one_line(case, cli, tmp_path):
    name, text, args, key, fragment = case
    (tmp_path / "cfg.toml").write_text(text, encoding="utf-8")
    (tmp_path / "out.nc").write_bytes(PREVIOUS)
    before = sorted(p.name for p in tmp_path.iterdir())
    extra = ["--overwrite"] + args if args is not None else []  # output-exists: no --overwrite
    result = cli("sweep", "cfg.toml", "--quiet", *extra)
    assert result.exit_code == 2, result.output
    message = result.stderr.strip()
    assert "\n" not in message, message
    assert message.startswith("Error: ")
    assert "Traceback" not in result.output
    assert key in message and fragment in message, message
    # nothing was computed or written: no cache, no partial file, the old output intact
    assert (tmp_path / "out.nc").read_bytes() == PREVIOUS
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_missing_config_file(cli):
    result = cli("sweep", "no_such.toml")
    assert result.exit_code == 2
    assert result.stderr.strip() == "Error: CONFIG = 'no_such.toml': no such file"


def test_plan_refuses_the_same_way(cli, tmp_path):
    (tmp_path / "cfg.toml").write_text(edit("25.0]", "95.0]"))
    result = cli("plan", "cfg.toml")
    assert result.exit_code == 2 and "sweep.theta" in result.stderr


def test_traceback_flag_shows_the_stack(tmp_path):
    (tmp_path / "cfg.toml").write_text(edit("25.0]", "95.0]"))
    result = subprocess.run([sys.executable, "-m", "granflow_cli.cli.main", "--traceback",
                             "sweep", "cfg.toml"], cwd=tmp_path, capture_output=True, text=True,
                            timeout=120)
    assert result.returncode != 0 and "Traceback" in result.stderr
    assert "ConfigError" in result.stderr


def test_real_process_one_line_exit_2(tmp_path):
    (tmp_path / "cfg.toml").write_text(edit("ratio = [-1.0]", "ratio = [1.0]"))
    (tmp_path / "out.nc").write_bytes(PREVIOUS)
    result = subprocess.run([sys.executable, "-m", "granflow_cli.cli.main", "sweep", "cfg.toml",
                             "--overwrite"], cwd=tmp_path, capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 2
    assert result.stdout == ""
    assert result.stderr.count("\n") == 1 and "sweep.ratio" in result.stderr
    assert (tmp_path / "out.nc").read_bytes() == PREVIOUS


def test_size_limit_refuses_without_yes_and_accepts_with_it(cli, tmp_path, monkeypatch):
    """The same sweep, above a (lowered) limit: refused before any solve, then written."""
    from granflow_cli.io import paths
    from granflow_cli.sweep.config import parse_config
    from granflow_cli.sweep.plan import make_plan

    (tmp_path / "cfg.toml").write_text(GOOD, encoding="utf-8")
    size = make_plan(parse_config(GOOD)).output_bytes
    monkeypatch.setattr(paths, "SIZE_LIMIT_BYTES", size - 1)
    refused = cli("sweep", "cfg.toml", "--quiet")
    assert refused.exit_code == 2 and "--yes" in refused.stderr and "output" in refused.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cfg.toml"]  # nothing written
    accepted = cli("sweep", "cfg.toml", "--quiet", "--yes")
    assert accepted.exit_code == 0, accepted.output
    assert (tmp_path / "out.nc").is_file() and not (tmp_path / "out.nc.cache").exists()
    monkeypatch.setattr(paths, "SIZE_LIMIT_BYTES", size)  # at the limit: no --yes needed
    assert cli("sweep", "cfg.toml", "--quiet", "--overwrite").exit_code == 0
