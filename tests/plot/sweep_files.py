"""Small result files made by the real ``granflow sweep`` (CliRunner, in a given folder)."""

import os
import shutil
from pathlib import Path

#: The quick start's sweep (``make run``): 3 theta x 2 eta x 3 ratios, 18 profiles.
DEFAULT_CONFIG = Path(__file__).resolve().parents[2] / "configs" / "default.toml"

#: theta 15: no compressible solution with the fits (flagged, must not be drawn).
PHI_CONFIG = """\
[sweep]
theta = [15.0, 25.0]
[grid]
n_y = 21
[phi_bvp]
l = 0.01
tol = 1e-3
[compute]
scheduler = "synchronous"
[output]
path = "phi.nc"
"""

#: ratio -0.05 lies between R0 (-0.072 at eta 3, y_m 0.90; -0.056 at y_m 0.93) and 0: no root.
C_CONFIG = """\
[sweep]
y_m = [0.90, 0.93]
eta = [3.0, 7.3]
ratio = [-0.05, -1.0, -100.0]
[compute]
scheduler = "synchronous"
[output]
path = "c.nc"
variables = ["C", "C_sensitivity", "n_roots", "ratio_limit"]
"""

U_CONFIG = """\
[sweep]
y_m = 0.92
eta = 7.3
ratio = [-0.1, -100.0]
[grid]
n_y = 41
[compute]
scheduler = "synchronous"
[output]
path = "u.nc"
"""



def _sweep_in(folder, configs, *options):
    """Run ``granflow sweep NAME.toml OPTIONS --quiet`` in ``folder`` for each ``(name,
    text)`` of ``configs``; ``{name: path}`` of the outputs: the text's ``[output] path``,
    or, for text None (NAME.toml already there, ``options`` giving ``-o NAME.nc``), NAME.nc."""
    from click.testing import CliRunner

    from granflow_cli.cli.main import main

    files = {}
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        for name, text in configs:
            if text is not None:
                (folder / f"{name}.toml").write_text(text)
            result = CliRunner().invoke(main, ["sweep", f"{name}.toml", *options, "--quiet"],
                                        catch_exceptions=False)
            assert result.exit_code == 0, result.output
            files[name] = folder / (f"{name}.nc" if text is None else
                                    text.split('path = "')[1].split('"')[0])
    finally:
        os.chdir(cwd)
    return files


def make_result_files(folder):
    """Run the three tiny sweeps in ``folder``; ``{"phi": path, "C": path, "u": path}``."""
    return _sweep_in(folder, (("phi", PHI_CONFIG), ("C", C_CONFIG), ("u", U_CONFIG)))


#: More values than the u figure has panels for (4 x 3) and more ratios than its legend
#: takes (8): evenly spaced panels and a colour scale.
GRID_CONFIG = """\
[sweep]
theta = {start = 21.0, stop = 31.0, num = 6}
eta = [2.0, 4.0, 6.0, 8.0]
ratio = {start = -0.1, stop = -1000.0, num = 9, spacing = "log"}
[grid]
n_y = 11
[compute]
scheduler = "synchronous"
[output]
path = "grid.nc"
"""

#: theta 15: no compressible solution (a panel without profiles); ratio -0.02 at theta 25,
#: eta 3 lies between R0 (-0.044) and 0: no root.
FLAGGED_CONFIG = """\
[sweep]
theta = [15.0, 25.0]
eta = 3.0
ratio = [-0.02, -1.0]
[grid]
n_y = 11
[compute]
scheduler = "synchronous"
[output]
path = "flagged.nc"
"""


def make_u_files(folder):
    """The u figure's cases: ``{"default": path, "grid": path, "flagged": path}``.

    ``default`` is configs/default.toml itself (run synchronously, which does not change
    the numbers), so the quick start's figure is the one tested.
    """
    shutil.copy(DEFAULT_CONFIG, folder / "default.toml")
    files = _sweep_in(folder, (("default", None),), "-o", "default.nc",
                      "--scheduler", "synchronous")
    files.update(_sweep_in(folder, (("grid", GRID_CONFIG), ("flagged", FLAGGED_CONFIG))))
    return files


#: More curves than the C figure's single axes takes (8): 8 theta x 30 eta, thinned to 24
#: eta in each of the 8 panels, on a colour scale.  theta 20 .. 30 in 8 steps gives
#: values such as 21.4286, labelled 21.4.  For the u figure: 12 panels of 8 x 30, with 24
#: of the 30 ratios in each.
C_MANY_CONFIG = """\
[sweep]
theta = {start = 20.0, stop = 30.0, num = 8}
eta = {start = 2.0, stop = 10.0, num = 30}
ratio = {start = -0.05, stop = -1000.0, num = 30, spacing = "log"}
[grid]
n_y = 11
[compute]
scheduler = "synchronous"
[output]
path = "c_many.nc"
"""

#: More inclinations than the phi figure's legend takes (8) and draws (16): 15 .. 35 deg
#: in 20 steps; 15, 16.1 and 17.1 have no compressible solution, 16 of the other 17 shown.
PHI_MANY_CONFIG = """\
[sweep]
theta = {start = 15.0, stop = 35.0, num = 20}
[grid]
n_y = 21
[phi_bvp]
l = 0.01
tol = 1e-3
[compute]
scheduler = "synchronous"
[output]
path = "phi_many.nc"
"""


def make_scaling_files(folder):
    """``{"C_many": path, "phi_many": path}``: figures past a few curves."""
    return _sweep_in(folder, (("C_many", C_MANY_CONFIG), ("phi_many", PHI_MANY_CONFIG)))


#: The full model on phi (7) at the paper's (eta, y_m): 2 x 5 = 10 entries, more than the
#: u_full figure draws (8); 201 heights, so that a trapezoid L2 on the file's y is close to
#: the file's own (on the solvers' meshes).
FULL_PAPER_CONFIG = """\
[sweep]
y_m = [0.90, 0.93]
eta = [3.0, 5.0, 7.3, 9.0, 12.0]
[grid]
n_y = 201
[velocity]
model = "full"
[compute]
scheduler = "synchronous"
"""

#: The full model on both phis over (theta, l*): 20.7 deg is below tan(theta) = mu_s (no
#: flow: eta_undefined), 21 and 21.6 deg monotone for l* >= 1 (reversing at 0.03), 22.4
#: deg reversing at every l*.  model "both" with one eta and one ratio: the asymptotic
#: side per (theta, eta) too.
FULL_MAP_CONFIG = """\
[sweep]
theta = [20.7, 21.0, 21.6, 22.4]
l = [0.03, 1.0, 30.0]
eta = [3.0]
ratio = [-1.0]
[grid]
n_y = 21
spacing = "surface"
[material]
mu_s = 0.38
[velocity]
model = "both"
[phi_bvp]
tol = 1e-6
[compute]
scheduler = "synchronous"
"""

#: An l axis but no full-model velocity (model "asymptotic"): the regime figure refuses it.
L_ONLY_CONFIG = """\
[sweep]
theta = [21.0, 25.0]
l = [0.1, 1.0]
[grid]
n_y = 11
[phi_bvp]
tol = 1e-3
[compute]
scheduler = "synchronous"
"""


def make_full_velocity_files(folder):
    """``{"full_paper": path, "full_map": path, "l_only": path}`` by ``granflow_cli.run``."""
    from granflow_cli import run

    files = {}
    for name, text in (("full_paper", FULL_PAPER_CONFIG), ("full_map", FULL_MAP_CONFIG),
                       ("l_only", L_ONLY_CONFIG)):
        files[name] = Path(folder) / f"{name}.nc"
        run(text, output=files[name], formats=["netcdf"])
    return files
