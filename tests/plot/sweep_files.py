"""Small result files made by the real ``granflow sweep`` (CliRunner, in a given folder)."""

import os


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



def make_result_files(folder):
    """Run the three tiny sweeps in ``folder``; ``{"phi": path, "C": path, "u": path}``."""
    from click.testing import CliRunner

    from granflow_cli.cli.main import main

    files = {}
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        for name, text in (("phi", PHI_CONFIG), ("C", C_CONFIG), ("u", U_CONFIG)):
            (folder / f"{name}.toml").write_text(text)
            result = CliRunner().invoke(main, ["sweep", f"{name}.toml", "--quiet"],
                                        catch_exceptions=False)
            assert result.exit_code == 0, result.output
            files[name] = folder / text.split('path = "')[1].split('"')[0]
    finally:
        os.chdir(cwd)
    return files
