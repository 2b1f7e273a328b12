"""Bad input is refused before any solve: one line naming the key, exit 2, no traceback,
and an existing output file untouched byte for byte."""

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
    ("rtol-typo", append("[accuracy]\nrtl = 1e-6\n"), [], "accuracy.rtl",
     'did you mean "rtol"'),
    ("rtol-string", append('[accuracy]\nrtol = "1e-6"\n'), [], "accuracy.rtol",
     "float in [1e-13, 0.1]"),
    ("rtol-bool", append("[accuracy]\nrtol = true\n"), [], "accuracy.rtol", "float in"),
    ("rtol-int", append("[accuracy]\nrtol = 1\n"), [], "accuracy.rtol", "float in"),
    ("rtol-zero", append("[accuracy]\nrtol = 0\n"), [], "accuracy.rtol", "float in"),
    ("rtol-too-small", append("[accuracy]\nrtol = 1e-14\n"), [], "accuracy.rtol", "float in"),
    ("rtol-too-large", append("[accuracy]\nrtol = 0.2\n"), [], "accuracy.rtol", "float in"),
    ("rtol-nan", append("[accuracy]\nrtol = nan\n"), [], "accuracy.rtol", "float in"),
    ("rtol-table-value", "accuracy = 1e-6\n" + GOOD, [], "accuracy", "must be a table"),
    ("rtol-with-bvp-tol", append("[phi_bvp]\ntol = 1e-6\n[accuracy]\nrtol = 1e-6\n"), [],
     "phi_bvp.tol", "accuracy.rtol"),
    ("not-toml", GOOD + "ratio = [\n", [], "TOML", "not valid TOML"),
    ("output-exists", GOOD, None, "output.path", "--overwrite"),
    ("output-folder-missing", edit('"out.nc"', '"missing/out.nc"'), [], "output.path",
     "does not exist"),
    ("output-folder-is-file", edit('"out.nc"', '"out.nc/inner.nc"'), [], "output.path",
     "not a folder"),
    ("option-folder-missing", GOOD, ["-o", "nowhere/x.nc"], "--output", "does not exist"),
    ("option-bad-shard", GOOD, ["--shard", "3/2"], "--shard", "K/N"),
    ("too-large", edit("theta = [22.0, 25.0]", "theta = {start = 20.0, stop = 30.0, num = 200}")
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


# ---------------------------------------------------------------------------------------
# Frozen messages: the exact line of every ConfigError that the
# config (granflow_cli/sweep/config/, once config.py) raises, as `granflow sweep` and
# `granflow plan` print it.  A message changes only together with this table, and the
# row's comment says why.
# ---------------------------------------------------------------------------------------
G = GOOD
P = "[sweep]\ntheta = 25.0\neta = 3.0\nratio = -1.0\n"   # one point
T = "[sweep]\ntheta = 25.0\n"                               # phi only
Y = "[sweep]\ny_m = 0.9\neta = 3.0\nratio = -1.0\n"      # a y_m axis

# (id, config text, extra command-line args, the message after "Error: cfg.toml: ")
FROZEN = [
    ("top-unknown", "foo = 1\n" + G, [],
     "foo = 1: unknown key in the top level; allowed: title, sweep, grid, closure, material,"
     " velocity, phi_bvp, accuracy, compute, output"),
    ("table-unknown", G + "[sweeps]\nx = 1\n", [],
     'sweeps = {x = 1}: unknown key in the top level; did you mean "sweep"? allowed: title, '
     "sweep, grid, closure, material, velocity, phi_bvp, accuracy, compute, output"),
    # changed: [sweep] has the key l (l* as an axis), so "allowed" names it
    ("key-unknown", P + "thetta = 3\n", [],
     'sweep.thetta = 3: unknown key in [sweep]; did you mean "theta"? allowed: theta, y_m, '
     "eta, ratio, l"),
    ("range-key-unknown", T + "eta = {start = 1.0, stop = 2.0, step = 0.5}\nratio = -1.0\n", [],
     'sweep.eta.step = 0.5: unknown key in the range table sweep.eta; did you mean "stop"? '
     "allowed: start, stop, num, spacing"),
    ("table-not-table", "sweep = 5\n", [],
     "sweep = 5: must be a table [sweep], not a single value"),
    ("table-not-table-grid", P.replace("[sweep]", "grid = 3\n[sweep]"), [],
     "grid = 3: must be a table [grid], not a single value"),
    ("number-string", P + '[closure]\nphi_max_slope = "steep"\n', [],
     'closure.phi_max_slope = "steep": must be a number'),
    ("number-nan", P + '[closure]\nphi_max_slope = nan\n', [],
     "closure.phi_max_slope = nan: must be a finite number (no nan or inf)"),
    ("number-positive", P + '[material]\nmu_s = -0.38\n', [],
     "material.mu_s = -0.38: must be > 0"),
    ("number-negative", P + '[velocity]\ngamma_s_prime = 1.0\n', [],
     "velocity.gamma_s_prime = 1.0: must be < 0"),
    ("gamma_b-positive", P + '[velocity]\ngamma_b = -1\n', [],
     "velocity.gamma_b = -1: must be > 0"),
    ("integer-float", P + '[grid]\nn_y = 10.5\n', [],
     "grid.n_y = 10.5: must be an integer >= 3"),
    ("integer-bool", P + '[grid]\nn_y = false\n', [],
     "grid.n_y = false: must be an integer >= 3"),
    ("integer-small", P + '[grid]\nn_y = 2\n', [],
     "grid.n_y = 2: must be an integer >= 3"),
    ("n_y-huge", P + '[grid]\nn_y = 1000001\n', [],
     "grid.n_y = 1000001: must be at most 1000000 (a uniform grid that fine resolves nothing"
     " more of the profiles)"),
    ("choice-mode", T + '[phi_bvp]\nmode = "regulr"\n', [],
     'phi_bvp.mode = "regulr": did you mean "regular"? allowed: regular, fixed_alpha'),
    ("choice-method", T + '[phi_bvp]\nmethod = 3\n', [],
     "phi_bvp.method = 3: allowed: logit, paper"),
    ("string-path", P + '[output]\npath = ""\n', [],
     'output.path = "": must be a non-empty string'),
    ("string-queue", P + '[compute]\nscheduler = "slurm"\nqueue = 5\n', [],
     "compute.queue = 5: must be a non-empty string"),
    ("axis-empty", P.replace("ratio = -1.0", "ratio = []"), [],
     "sweep.ratio = []: empty axis: give at least one value"),
    ("axis-list-strings", P.replace("eta = 3.0", 'eta = [3.0, "7"]'), [],
     'sweep.eta = [3.0, "7"]: a list must hold numbers only'),
    ("axis-string", '[sweep]\ntheta = "twenty"\n', [],
     'sweep.theta = "twenty": must be a number, a list of numbers, or a table {start, stop, '
     "num, spacing}"),
    ("axis-bool", '[sweep]\ntheta = true\n', [],
     "sweep.theta = true: must be a number, a list of numbers, or a table {start, stop, num,"
     " spacing}"),
    ("axis-date", '[sweep]\ntheta = 1979-05-27\n', [],
     "sweep.theta = 1979-05-27: must be a number, a list of numbers, or a table {start, "
     "stop, num, spacing}"),
    ("axis-nan", '[sweep]\ntheta = [22.0, nan]\n', [],
     "sweep.theta = [22.0, nan]: every value must be finite (no nan or inf)"),
    ("axis-inf", P.replace("ratio = -1.0", "ratio = -inf"), [],
     "sweep.ratio = -inf: every value must be finite (no nan or inf)"),
    ("axis-theta-one", '[sweep]\ntheta = 95\n', [],
     "sweep.theta = 95: must be an inclination in (0, 90) degrees"),
    ("axis-theta-list", '[sweep]\ntheta = [22.0, 95.0]\n', [],
     "sweep.theta = [22.0, 95.0]: every value must be an inclination in (0, 90) degrees; "
     "95.0 is not"),
    ("axis-y_m", Y.replace("0.9", "[0.9, 1.2]"), [],
     "sweep.y_m = [0.9, 1.2]: every value must be a matching point in (0, 1); 1.2 is not"),
    ("axis-eta-zero", P.replace("eta = 3.0", "eta = 0.0"), [],
     "sweep.eta = 0.0: must be > 0"),
    ("axis-ratio-list", P.replace("ratio = -1.0", "ratio = [-1.0, 0.5]"), [],
     "sweep.ratio = [-1.0, 0.5]: every value must be < 0: the model needs gamma_b / gamma_s'"
     " < 0 (a base shear rate and a surface slope of opposite signs); 0.5 is not"),
    ("axis-ratio-one", P.replace("ratio = -1.0", "ratio = 0"), [],
     "sweep.ratio = 0: must be < 0: the model needs gamma_b / gamma_s' < 0 (a base shear "
     "rate and a surface slope of opposite signs)"),
    ("axis-duplicate", P.replace("eta = 3.0", "eta = [3.0, 7.3, 3.0]"), [],
     "sweep.eta = [3.0, 7.3, 3.0]: duplicate value 3.0: every value must be distinct"),
    ("range-missing", P.replace("eta = 3.0", "eta = {start = 1.0, num = 3}"), [],
     "sweep.eta.stop: missing: a range needs start, stop and num (spacing is optional)"),
    ("range-num-0", P.replace("eta = 3.0", "eta = {start = 1.0, stop = 2.0, num = 0}"), [],
     "sweep.eta.num = 0: must be an integer >= 1"),
    ("range-num-float", P.replace("eta = 3.0", "eta = {start = 1.0, stop = 2.0, num = 2.5}"), [],
     "sweep.eta.num = 2.5: must be an integer >= 1"),
    ("range-start-string", P.replace("eta = 3.0", 'eta = {start = "a", stop = 2.0, num = 2}'), [],
     'sweep.eta.start = "a": must be a number'),
    ("range-spacing",
     P.replace("eta = 3.0", 'eta = {start = 1.0, stop = 2.0, num = 3, spacing = "lin"}'),
     [],
     'sweep.eta.spacing = "lin": did you mean "linear"? allowed: linear, log'),
    ("range-repeats", P.replace("eta = 3.0", "eta = {start = 2.0, stop = 2.0, num = 3}"), [],
     "sweep.eta.stop = 2.0: equals start with num = 3: the values would repeat; use num = 1 "
     "or a different stop"),
    ("range-log-signs",
     P.replace("ratio = -1.0", 'ratio = {start = 1.0, stop = -10.0, num = 3, spacing = "log"}'),
     [],
     'sweep.ratio.spacing = "log": needs start and stop of the same sign and nonzero (got '
     'start = 1.0, stop = -10.0); use spacing = "linear"'),
    ("range-log-zero",
     P.replace("ratio = -1.0", 'ratio = {start = 0.0, stop = -10.0, num = 3, spacing = "log"}'),
     [],
     'sweep.ratio.spacing = "log": needs start and stop of the same sign and nonzero (got '
     'start = 0.0, stop = -10.0); use spacing = "linear"'),
    ("not-toml", G + "ratio = [\n", [],
     "TOML: not valid TOML: Invalid value (at end of document)"),
    ("title-number", "title = 5\n" + G, [],
     "title = 5: must be a string"),
    ("sweep-missing", "title = 'x'\n", [],
     "sweep: missing: a [sweep] table with theta or y_m is required"),
    ("theta-and-y_m", P + "y_m = 0.9\n", [],
     "sweep.theta = 25.0: give exactly one of sweep.theta (degrees) and sweep.y_m"),
    ("neither-theta-nor-y_m", "[sweep]\neta = 3.0\n", [],
     "sweep.theta: give exactly one of sweep.theta (degrees) and sweep.y_m"),
    ("phi_bvp-with-y_m", Y + "[phi_bvp]\n", [],
     "phi_bvp: needs sweep.theta: the numerical phi is solved per inclination (a y_m axis "
     "has no phi_max, phi_bar)"),
    ("closure-with-y_m", Y + "[closure]\nphi_max_slope = -0.4\n", [],
     "closure = {phi_max_slope = -0.4}: has no effect with sweep.y_m: remove it or sweep "
     "theta instead"),
    ("material-with-y_m",
     Y.replace("eta = 3.0\n", "") + "[material]\nmu_s = 0.38\nl = 0.01\nalpha = 1e-9\n",
     [],
     "material = {mu_s = 0.38, l = 0.01, alpha = 1e-9}: eta from (10b) needs sweep.theta; "
     "with sweep.y_m give sweep.eta"),
    ("ratio-missing", "[sweep]\ntheta = 25.0\neta = 3.0\n", [],
     "sweep.ratio: missing: the ratios gamma_b / gamma_s' to sweep (or ask only for phi "
     "variables in output.variables)"),
    ("eta-and-material", P + "[material]\nmu_s = 0.38\nl = 0.01\nalpha = 1e-9\n", [],
     "sweep.eta = 3.0: given together with material.mu_s, l, alpha, which set eta by (10b); "
     "remove one of them"),
    ("eta-missing", "[sweep]\ntheta = 25.0\nratio = -1.0\n", [],
     "sweep.eta: missing: give sweep.eta, or [material] mu_s, l and alpha for eta by (10b) "
     "(material is absent)"),
    ("eta-missing-material-l",
     "[sweep]\ntheta = 25.0\nratio = -1.0\n[material]\nmu_s = 0.38\nalpha = 1e-9\n",
     [],
     "sweep.eta: missing: give sweep.eta, or [material] mu_s, l and alpha for eta by (10b) "
     "(material.l is absent)"),
    ("depth-without-alpha", P + "[material]\nalpha_pa = 100.0\nrho_s = 2500.0\n", [],
     "material.alpha_pa = 100.0: the depth H needs alpha*: give material.alpha or a "
     "[phi_bvp] table"),
    ("material-half-depth", P + "[material]\nalpha_pa = 100.0\n", [],
     "material.rho_s: missing: the depth H needs both alpha_pa and rho_s (material.alpha_pa "
     "is given)"),
    ("material-half-depth-rho", P + "[material]\nrho_s = 2500.0\n", [],
     "material.alpha_pa: missing: the depth H needs both alpha_pa and rho_s (material.rho_s "
     "is given)"),
    ("gamma-both", P + "[velocity]\ngamma_s_prime = -1.0\ngamma_b = 1.0\n", [],
     "velocity.gamma_b = 1.0: give only one of velocity.gamma_s_prime and velocity.gamma_b "
     "(the ratio fixes the other)"),
    ("bvp-tol-above-1", T + "[phi_bvp]\ntol = 2.0\n", [],
     "phi_bvp.tol = 2.0: must be in (0, 1), e.g. 1e-6"),
    ("bvp-tol-negative", T + "[phi_bvp]\ntol = -1\n", [],
     "phi_bvp.tol = -1: must be > 0"),
    ("bvp-l-zero", T + "[phi_bvp]\nl = 0\n", [],
     "phi_bvp.l = 0: must be > 0"),
    ("bvp-fixed-without-alpha", T + '[phi_bvp]\nmode = "fixed_alpha"\n', [],
     'phi_bvp.alpha: missing: mode = "fixed_alpha" needs alpha (alpha* > 0, e.g. 1e-9)'),
    ("bvp-alpha-in-regular", T + '[phi_bvp]\nalpha = 1e-9\n', [],
     'phi_bvp.alpha = 1e-9: only with mode = "fixed_alpha": in regular mode alpha* is solved'
     " for"),
    ("bvp-alpha-negative", T + '[phi_bvp]\nmode = "fixed_alpha"\nalpha = -1e-9\n', [],
     "phi_bvp.alpha = -1e-9: must be > 0"),
    ("scheduler-typo", P + '[compute]\nscheduler = "thread"\n', [],
     'compute.scheduler = "thread": did you mean "threads"? allowed: threads, processes, '
     "synchronous, distributed, slurm, pbs"),
    ("address-not-distributed", P + '[compute]\naddress = "tcp://h:1"\n', [],
     'compute.address = "tcp://h:1": only with scheduler = "distributed"'),
    ("address-bad", P + '[compute]\nscheduler = "distributed"\naddress = "nowhere"\n', [],
     'compute.address = "nowhere": must be a scheduler address like "tcp://10.0.0.5:8786"'),
    ("address-empty", P + '[compute]\nscheduler = "distributed"\naddress = ""\n', [],
     'compute.address = "": must be a non-empty string'),
    ("distributed-no-address", P + '[compute]\nscheduler = "distributed"\n', [],
     'compute.address: missing: scheduler = "distributed" needs the address of a running '
     'dask scheduler, e.g. "tcp://10.0.0.5:8786"'),
    ("workers-zero", P + '[compute]\nworkers = 0\n', [],
     "compute.workers = 0: must be an integer >= 1"),
    ("chunk-size-float", P + '[compute]\nchunk_size = 1.5\n', [],
     "compute.chunk_size = 1.5: must be an integer >= 1"),
    ("workers-synchronous", P + '[compute]\nscheduler = "synchronous"\nworkers = 2\n', [],
     'compute.workers = 2: has no effect with scheduler = "synchronous" (one process, one '
     "thread)"),
    ("jobqueue-locally", P + '[compute]\nmemory = "4GB"\n', [],
     'compute.memory = "4GB": only with scheduler = "slurm" or "pbs" (a batch-job option)'),
    ("jobs-locally", P + '[compute]\nscheduler = "processes"\njobs = 2\n', [],
     'compute.jobs = 2: only with scheduler = "slurm" or "pbs" (a batch-job option)'),
    ("memory-format", P + '[compute]\nscheduler = "pbs"\nmemory = "lots"\n', [],
     'compute.memory = "lots": must be a size like "4GB" or "16GiB"'),
    ("walltime-format", P + '[compute]\nscheduler = "slurm"\nwalltime = "2 hours"\n', [],
     'compute.walltime = "2 hours": must be a duration like "01:30:00"'),
    ("log-directory-empty", P + '[compute]\nscheduler = "slurm"\nlog_directory = ""\n', [],
     'compute.log_directory = "": must be a non-empty string'),
    ("log-directory-locally", P + '[compute]\nlog_directory = "logs"\n', [],
     'compute.log_directory = "logs": only with scheduler = "slurm" or "pbs" (a batch-job '
     'option)'),
    ("directives-not-list", P + '[compute]\nscheduler = "slurm"\njob_extra_directives = 5\n',
     [], 'compute.job_extra_directives = 5: must be a list of strings, e.g. ["--qos=short"]'),
    ("directives-prefixed",
     P + '[compute]\nscheduler = "slurm"\njob_extra_directives = ["#SBATCH --qos=short"]\n',
     [], 'compute.job_extra_directives = ["#SBATCH --qos=short"]: give each option without '
     'its #SBATCH or #PBS (dask-jobqueue writes it), e.g. ["--qos=short"]'),
    ("directives-empty-line",
     P + '[compute]\nscheduler = "pbs"\njob_extra_directives = ["-l mem=4gb", " "]\n', [],
     'compute.job_extra_directives = ["-l mem=4gb", " "]: every entry must be one non-empty '
     'line, e.g. ["--qos=short"]'),
    ("prologue-two-lines",
     P + '[compute]\nscheduler = "slurm"\njob_script_prologue = ["module load a\\nls"]\n',
     [], 'compute.job_script_prologue = ["module load a\\nls"]: every entry must be one '
     'non-empty line, e.g. ["module load python/3.11"]'),
    ("prologue-numbers", P + '[compute]\nscheduler = "slurm"\njob_script_prologue = [1]\n',
     [], 'compute.job_script_prologue = [1]: must be a list of strings, e.g. ["module load '
     'python/3.11"]'),
    ("interface-bad", P + '[compute]\nscheduler = "slurm"\ninterface = "eth 0"\n', [],
     'compute.interface = "eth 0": must be a network interface\'s name, like "ib0" or '
     '"eth0"'),
    ("interface-locally", P + '[compute]\nscheduler = "processes"\ninterface = "lo"\n', [],
     'compute.interface = "lo": only with scheduler = "slurm" or "pbs" (a batch-job option)'),
    ("variables-not-list", P + '[output]\nvariables = "C"\n', [],
     'output.variables = "C": must be a non-empty list of names from: phi_max, phi_bar, y_m,'
     " closure_status, phi, C, C_error_bound, C_sensitivity, n_roots, ratio_limit, u, u_error_bound, u_normalized, status"),
    ("variables-empty", P + '[output]\nvariables = []\n', [],
     "output.variables = []: must be a non-empty list of names from: phi_max, phi_bar, y_m, "
     "closure_status, phi, C, C_error_bound, C_sensitivity, n_roots, ratio_limit, u, u_error_bound, u_normalized, status"),
    ("variable-needs-theta", Y + '[output]\nvariables = ["phi"]\n', [],
     'output.variables = ["phi"]: "phi" needs sweep.theta; available: C, C_error_bound, C_sensitivity, '
     "n_roots, ratio_limit, u, u_error_bound, u_normalized, status"),
    ("variable-needs-bvp", P + '[output]\nvariables = ["phi_bvp"]\n', [],
     'output.variables = ["phi_bvp"]: "phi_bvp" needs a [phi_bvp] table; available: phi_max,'
     " phi_bar, y_m, closure_status, phi, C, C_error_bound, C_sensitivity, n_roots, ratio_limit, u, u_error_bound, "
     "u_normalized, status"),
    ("variable-depth", P + '[output]\nvariables = ["depth"]\n', [],
     'output.variables = ["depth"]: "depth" needs material.alpha_pa and material.rho_s with '
     "sweep.theta; available: phi_max, phi_bar, y_m, closure_status, phi, C, C_error_bound, C_sensitivity, "
     "n_roots, ratio_limit, u, u_error_bound, u_normalized, status"),
    ("variable-eta", P + '[output]\nvariables = ["eta"]\n', [],
     'output.variables = ["eta"]: "eta" is a variable only when eta comes from [material]; '
     "otherwise it is an axis; available: phi_max, phi_bar, y_m, closure_status, phi, C, C_error_bound, "
     "C_sensitivity, n_roots, ratio_limit, u, u_error_bound, u_normalized, status"),
    ("variable-unknown", P + '[output]\nvariables = ["U"]\n', [],
     'output.variables = ["U"]: unknown variable "U"; did you mean "u"? available: phi_max, '
     "phi_bar, y_m, closure_status, phi, C, C_error_bound, C_sensitivity, n_roots, ratio_limit, u, u_error_bound, "
     "u_normalized, status"),
    ("variable-twice", P + '[output]\nvariables = ["C", "C"]\n', [],
     'output.variables = ["C", "C"]: lists a variable twice'),
    ("formats-not-list", P + '[output]\nformats = 5\n', [],
     "output.formats = 5: must be a non-empty list from: netcdf, hdf5"),
    ("formats-empty", P + '[output]\nformats = []\n', [],
     "output.formats = []: must be a non-empty list from: netcdf, hdf5"),
    ("formats-unknown", P + '[output]\nformats = ["netcdf", "zarr"]\n', [],
     'output.formats = "zarr": allowed: netcdf, hdf5'),
    ("formats-string-unknown", P + '[output]\nformats = "nc"\n', [],
     'output.formats = "nc": allowed: netcdf, hdf5'),
    ("formats-twice", P + '[output]\nformats = ["hdf5", "hdf5"]\n', [],
     'output.formats = ["hdf5", "hdf5"]: lists a format twice'),
    # changed: the file's name now prefixes these two, like every other config rule, since
    # the rule runs in the one validation (it ran after it, in with_overrides, before)
    ("h5-path-both", P + '[output]\npath = "a.h5"\nformats = ["netcdf", "hdf5"]\n', [],
     'output.path = "a.h5": ends in .h5, which is where the hdf5 copy goes; use a .nc name'),
    ("option-h5-both", P, ["-o", "b.h5", "--format", "both"],
     'output.path = "b.h5": ends in .h5, which is where the hdf5 copy goes; use a .nc name'),
    ("option-distributed-no-address", P, ["--scheduler", "distributed"],
     'compute.address: missing: scheduler = "distributed" needs the address of a running '
     'dask scheduler, e.g. "tcp://10.0.0.5:8786"'),
    ("option-address-no-distributed", P, ["--address", "tcp://h:1"],
     'compute.address = "tcp://h:1": only with scheduler = "distributed"'),
    ("option-address-bad", P, ["--scheduler", "distributed", "--address", "nowhere"],
     'compute.address = "nowhere": must be a scheduler address like "tcp://10.0.0.5:8786"'),
    ("option-workers-synchronous", P, ["--scheduler", "synchronous", "--workers", "2"],
     'compute.workers = 2: has no effect with scheduler = "synchronous" (one process, one '
     "thread)"),
    ("option-workers-config-synchronous",
     P + '[compute]\nscheduler = "synchronous"\n',
     ["--workers", "2"],
     'compute.workers = 2: has no effect with scheduler = "synchronous" (one process, one '
     "thread)"),
]

MU = "[material]\nmu_s = 0.38\n"

# The keys [sweep] l, eta = "bvp", [velocity] model, [grid] spacing and --set: each with its
# bad values, (id, config text, extra args, the whole message after "Error: ").
NEW_KEYS = [
    ("l-negative", T + "l = [0.01, -0.1]\n[phi_bvp]\n", [],
     "cfg.toml: sweep.l = [0.01, -0.1]: every value must be > 0; -0.1 is not"),
    ("l-zero", T + "l = 0\n[phi_bvp]\n", [],
     "cfg.toml: sweep.l = 0: must be > 0"),
    ("l-string", T + 'l = "small"\n[phi_bvp]\n', [],
     'cfg.toml: sweep.l = "small": must be a number, a list of numbers, or a table {start, '
     "stop, num, spacing}"),
    ("l-without-phi_bvp", T + "l = [0.01, 0.1]\n", [],
     "cfg.toml: sweep.l = [0.01, 0.1]: needs a [phi_bvp] table: l* is an axis of the "
     "numerical phi solves"),
    ("l-twice", T + "l = [0.01, 0.1]\n[phi_bvp]\nl = 0.01\n", [],
     "cfg.toml: phi_bvp.l = 0.01: given together with sweep.l, which makes l* an axis; give "
     "l* in one place"),
    ("material-l-vs-sweep-l", T + "l = [0.01, 0.1]\n[phi_bvp]\n[material]\nl = 0.01\n", [],
     "cfg.toml: material.l = 0.01: disagrees with sweep.l = [0.01, 0.1]: one l* serves (10b)"
     " and the numerical phi; give it in one place"),
    ("material-l-vs-phi_bvp-l", T + "[phi_bvp]\nl = 0.02\n[material]\nl = 0.01\n", [],
     "cfg.toml: material.l = 0.01: disagrees with phi_bvp.l = 0.02: one l* serves (10b) and "
     "the numerical phi; give it in one place"),
    ("eta-bvp-typo", T + 'eta = "bvpp"\nratio = -1.0\n', [],
     'cfg.toml: sweep.eta = "bvpp": did you mean "bvp"? must be a number, a list of numbers,'
     ' a table {start, stop, num, spacing}, or "bvp"'),
    ("eta-bvp-y_m", '[sweep]\ny_m = 0.9\neta = "bvp"\nratio = -1.0\n' + MU, [],
     'cfg.toml: sweep.eta = "bvp": needs sweep.theta: alpha* is solved per inclination (with'
     " sweep.y_m give eta values)"),
    ("eta-bvp-without-phi_bvp", T + 'eta = "bvp"\nratio = -1.0\n' + MU, [],
     'cfg.toml: phi_bvp: missing: sweep.eta = "bvp" takes alpha* from the numerical phi: add'
     " a [phi_bvp] table"),
    ("eta-bvp-without-mu_s", T + 'eta = "bvp"\nratio = -1.0\n[phi_bvp]\n', [],
     'cfg.toml: material.mu_s: missing: sweep.eta = "bvp" takes eta from (10b), which needs '
     "mu_s"),
    ("eta-bvp-with-material-alpha",
     T + 'eta = "bvp"\nratio = -1.0\n[phi_bvp]\nmode = "fixed_alpha"\nalpha = 1e-8\n' + MU
     + "alpha = 1e-9\n",
     [],
     'cfg.toml: material.alpha = 1e-9: given together with sweep.eta = "bvp", which takes '
     "alpha* from the numerical phi; remove material.alpha"),
    ("material-alpha-regular-default", P + "[phi_bvp]\n[material]\nalpha = 1e-9\n", [],
     'cfg.toml: material.alpha = 1e-9: given together with phi_bvp.mode = "regular" (the '
     "default), which solves for alpha*; remove material.alpha, or use phi_bvp.mode = "
     '"fixed_alpha"'),
    ("material-alpha-regular", P + '[phi_bvp]\nmode = "regular"\n[material]\nalpha = 1e-9\n', [],
     'cfg.toml: material.alpha = 1e-9: given together with phi_bvp.mode = "regular", which '
     'solves for alpha*; remove material.alpha, or use phi_bvp.mode = "fixed_alpha"'),
    ("model-typo", P + '[velocity]\nmodel = "ful"\n', [],
     'cfg.toml: velocity.model = "ful": did you mean "full"? allowed: asymptotic, full, both'),
    ("model-not-string", P + '[velocity]\nmodel = 1\n', [],
     "cfg.toml: velocity.model = 1: allowed: asymptotic, full, both"),
    ("model-full-bvp-without-mu_s", T + '[velocity]\nmodel = "full"\n[phi_bvp]\n', [],
     'cfg.toml: material.mu_s: missing: velocity.model = "full" solves the full model on the'
     " numerical phi of [phi_bvp] too, which needs mu_s"),
    ("variable-needs-full-model", P + '[output]\nvariables = ["u_full"]\n', [],
     'cfg.toml: output.variables = ["u_full"]: "u_full" needs velocity.model = "full" or '
     '"both"; available: phi_max, phi_bar, y_m, closure_status, phi, C, C_error_bound, C_sensitivity, '
     "n_roots, ratio_limit, u, u_error_bound, u_normalized, status"),
    ("variable-needs-eta", T + '[velocity]\nmodel = "full"\n[output]\nvariables = ["u_full"]\n', [],
     'cfg.toml: output.variables = ["u_full"]: "u_full" needs an eta: sweep.eta, [material] '
     'mu_s, l and alpha, or sweep.eta = "bvp"; available: phi_max, phi_bar, y_m, '
     "closure_status, phi, C, C_error_bound, C_sensitivity, n_roots, ratio_limit, u, u_error_bound, u_normalized, status"),
    ("variable-bvp-needs-mu_s",
     T + '[velocity]\nmodel = "full"\n[phi_bvp]\nl = 0.01\n[output]\nvariables = ["u_full_bvp"]\n',
     [],
     'cfg.toml: material.mu_s: missing: velocity.model = "full" solves the full model on the'
     " numerical phi of [phi_bvp] too, which needs mu_s"),
    ("variable-old-name", T + '[phi_bvp]\n[output]\nvariables = ["bvp_status"]\n', [],
     'cfg.toml: output.variables = ["bvp_status"]: "bvp_status" was renamed; did you mean '
     '"phi_bvp_status"? available: phi_max, phi_bar, y_m, closure_status, phi, phi_bvp, '
     "alpha_star, p_c_surface, p_c_surface_condition, surface_layer, phi_l2_error, "
     "phi_bvp_n_nodes, phi_bvp_wall_time, phi_bvp_mass_error, phi_bvp_max_residual, "
     "phi_bvp_error_bound, alpha_star_error_bound, "
     "phi_bvp_status, phi_bvp_message, C, C_error_bound, C_sensitivity, n_roots, ratio_limit, u, u_error_bound, "
     "u_normalized, status"),
    ("grid-spacing-typo", P + '[grid]\nspacing = "surfac"\n', [],
     'cfg.toml: grid.spacing = "surfac": did you mean "surface"? allowed: uniform, surface'),
    ("grid-y-short", P + '[grid]\ny = [0.0, 1.0]\n', [],
     "cfg.toml: grid.y = [0.0, 1.0]: must be a list of at least 3 numbers"),
    ("grid-y-strings", P + '[grid]\ny = [0.0, "half", 1.0]\n', [],
     'cfg.toml: grid.y = [0.0, "half", 1.0]: must be a list of at least 3 numbers'),
    ("grid-y-decreasing", P + '[grid]\ny = [0.0, 0.6, 0.5, 1.0]\n', [],
     "cfg.toml: grid.y = [0.0, 0.6, 0.5, 1.0]: must be strictly increasing"),
    ("grid-y-outside", P + '[grid]\ny = [0.0, 0.5, 1.5]\n', [],
     "cfg.toml: grid.y = [0.0, 0.5, 1.5]: every value must be in [0, 1] (0 at the base, 1 at"
     " the free surface)"),
    ("grid-y-below-surface", P + '[grid]\ny = [0.0, 0.5, 0.9]\n', [],
     "cfg.toml: grid.y = [0.0, 0.5, 0.9]: must end at 1 (the free surface): profiles are "
     "normalised by their value there"),
    ("grid-y-and-n_y", P + '[grid]\ny = [0.0, 0.5, 1.0]\nn_y = 3\n', [],
     "cfg.toml: grid.y = [0.0, 0.5, 1.0]: given together with grid.n_y; give either the "
     "nodes y or n_y (and spacing)"),
    ("grid-y-and-spacing", P + '[grid]\ny = [0.0, 0.5, 1.0]\nspacing = "surface"\n', [],
     "cfg.toml: grid.y = [0.0, 0.5, 1.0]: given together with grid.spacing; give either the "
     "nodes y or n_y (and spacing)"),
    ("compression-unknown", Y + '[output]\ncompression = "gzip"\n', [],
     'cfg.toml: output.compression.default = "gzip": allowed: none, zlib1, zlib4, zlib9, '
     "shuffle+zlib1, shuffle+zlib4, shuffle+zlib9"),
    ("compression-variable", Y + '[output]\ncompression = {uu = "none"}\n', [],
     'cfg.toml: output.compression.uu = "none": unknown variable; did you mean "u"? give a '
     "variable name or default"),
    ("compression-not-a-name", Y + "[output]\ncompression = 1\n", [],
     "cfg.toml: output.compression = 1: must be one of none, zlib1, zlib4, zlib9, "
     "shuffle+zlib1, shuffle+zlib4, shuffle+zlib9, or a table of them by variable, e.g. "
     '{u = "shuffle+zlib1", default = "none"}'),
    ("cache-policy", Y + '[output]\ncache = "kept"\n', [],
     'cfg.toml: output.cache = "kept": did you mean "keep"? allowed: clear, keep'),
    ("cache-limit", Y + '[output]\ncache_limit = "lots"\n', [],
     'cfg.toml: output.cache_limit = "lots": must be a size like "500MB" or "2GiB"'),
    ("set-no-equals", P, ["--set", "phi_bvp.tol"],
     "--set = 'phi_bvp.tol': must be KEY=VALUE with a dotted KEY, e.g. --set "
     "phi_bvp.tol=1e-9"),
    ("set-unknown-key", P, ["--set", "phi_bvp.tols=1e-9"],
     '--set phi_bvp.tols = 1e-9: unknown key in [phi_bvp]; did you mean "tol"? allowed: '
     "mode, l, alpha, tol, method, solver"),
    ("set-unknown-table", P, ["--set", "phi_bvps.tol=1e-9"],
     '--set phi_bvps.tol = 1e-9: unknown key in the top level; did you mean "phi_bvp"? '
     "allowed: title, sweep, grid, closure, material, velocity, phi_bvp, accuracy, compute, output"),
    ("set-bare-key", P, ["--set", "theta=25"],
     '--set theta = 25: unknown key in the top level; did you mean "sweep.theta"? allowed: '
     "title, sweep, grid, closure, material, velocity, phi_bvp, accuracy, compute, output"),
    ("set-a-table", P, ["--set", "phi_bvp=1"],
     "--set phi_bvp = 1: [phi_bvp] is a table: set one of its keys, e.g. --set "
     "phi_bvp.mode=..."),
    ("set-title-table", P, ["--set", "title.x=1"],
     "--set title.x = 1: title is a value, not a table: --set title=..."),
    ("set-bad-value", P, ["--set", "phi_bvp.tol=2"],
     "--set phi_bvp.tol = 2: must be in (0, 1), e.g. 1e-6"),
    ("set-bad-axis", P, ["--set", "sweep.eta=[3, -1]"],
     "--set sweep.eta = [3, -1]: every value must be > 0; -1.0 is not"),
    ("set-into-a-number", P, ["--set", "sweep.eta.num=3"],
     "--set sweep.eta.num = 3: sweep.eta is not a table in the config: set it whole"),
    ("set-range-key",
     "[sweep]\ntheta = 25.0\neta = {start = 1, stop = 2, num = 2}\nratio = -1.0\n",
     ["--set", "sweep.eta.nu=3"],
     '--set sweep.eta.nu = 3: unknown key in the range table sweep.eta; did you mean "num"? '
     "allowed: start, stop, num, spacing"),
]
FROZEN += [(name, text, args, message.removeprefix("cfg.toml: "))
           for name, text, args, message in NEW_KEYS if message.startswith("cfg.toml: ")]
#: Rows about a command-line value: their message names the option, not the file.
FROM_THE_COMMAND_LINE = {c[0] for c in NEW_KEYS if not c[3].startswith("cfg.toml: ")}
FROZEN += [c for c in NEW_KEYS if c[0] in FROM_THE_COMMAND_LINE]


def _expected(name, message):
    if name in FROM_THE_COMMAND_LINE:
        return f"Error: {message}"
    return f"Error: cfg.toml: {message}"


@pytest.mark.parametrize("case", FROZEN, ids=[c[0] for c in FROZEN])
def test_frozen_message_of_sweep(case, cli, tmp_path):
    name, text, args, message = case
    (tmp_path / "cfg.toml").write_text(text, encoding="utf-8")
    (tmp_path / "out.nc").write_bytes(PREVIOUS)
    result = cli("sweep", "cfg.toml", "--quiet", "--overwrite", *args)
    assert (result.exit_code, result.stderr.strip()) == (2, _expected(name, message))
    assert result.stdout == ""
    # nothing was computed or written
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cfg.toml", "out.nc"]
    assert (tmp_path / "out.nc").read_bytes() == PREVIOUS


@pytest.mark.parametrize("case", [c for c in FROZEN if "--address" not in c[2]],
                         ids=[c[0] for c in FROZEN if "--address" not in c[2]])
def test_frozen_message_of_plan(case, cli, tmp_path):
    """`plan` refuses what `sweep` refuses, with the same line."""
    name, text, args, message = case
    (tmp_path / "cfg.toml").write_text(text, encoding="utf-8")
    result = cli("plan", "cfg.toml", *args)
    assert (result.exit_code, result.stderr.strip()) == (2, _expected(name, message))


def test_frozen_message_of_an_unreadable_config(cli, tmp_path):
    (tmp_path / "cfg.toml").write_bytes(b"title = '\xff'\n")
    result = cli("sweep", "cfg.toml")
    assert result.exit_code == 2
    assert result.stderr.strip() == (
        "Error: CONFIG = 'cfg.toml': cannot be read: 'utf-8' codec can't decode byte 0xff in "
        "position 9: invalid start byte")


def test_every_raise_site_of_config_is_frozen():
    """The table covers the raise sites: it has at least one row per ConfigError raised in
    the config package (counted in its source), so a new rule comes with a new frozen row."""
    import inspect
    import pkgutil

    import granflow_cli.sweep.config as package

    modules = [package]
    if hasattr(package, "__path__"):  # a package: count every module of it
        modules += [__import__(f"{package.__name__}.{m.name}", fromlist=["_"])
                    for m in pkgutil.iter_modules(package.__path__)]
    sites = sum(inspect.getsource(m).count("raise ConfigError") for m in modules)
    assert len(FROZEN) >= sites, (len(FROZEN), sites)
