"""`granflow plot`, `granflow bench`, `granflow report` end to end on small real files."""

import re

import pytest

from granflow_cli.report import claims, full_claims
from granflow_cli.sweep.config import Closure
from tests.plot.sweep_files import (C_CONFIG, PHI_CONFIG, U_CONFIG, make_full_velocity_files,
                                    make_result_files)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    return make_result_files(tmp_path_factory.mktemp("cli-results"))


@pytest.fixture(scope="module")
def full_files(tmp_path_factory):
    return make_full_velocity_files(tmp_path_factory.mktemp("cli-full-results"))


MAGIC = {".png": b"\x89PNG", ".pdf": b"%PDF", ".svg": b"<?xml"}


@pytest.mark.parametrize("figure, source, suffix", [("closures", "phi", ".png"),
                                                    ("phi", "phi", ".pdf"),
                                                    ("C", "C", ".svg"), ("u", "u", ".pdf")])
def test_plot_writes_a_non_empty_image(cli, files, tmp_path, figure, source, suffix):
    out = tmp_path / f"figure{suffix}"
    result = cli("plot", files[source], "--figure", figure, "-o", out)
    assert result.exit_code == 0, result.output
    assert result.output.strip() == f"wrote {out}"
    data = out.read_bytes()
    assert len(data) > 5000
    assert data.startswith(MAGIC[suffix])
    if suffix == ".svg":
        assert b"<svg" in data[:2000]


@pytest.mark.parametrize("figure, source, selections", [
    ("regime", "full_map", ["--sel", "theta=20.7:22"]),
    ("regime", "full_map", ["--sel", "l=1"]),
    ("u_full", "full_map", ["--sel", "l=1,30", "--sel", "theta=21"]),
    ("u_full", "full_paper", []),
])
def test_plot_draws_the_full_models_figures_with_a_selection(cli, full_files, tmp_path,
                                                             figure, source, selections):
    out = tmp_path / f"{figure}.png"
    result = cli("plot", full_files[source], "--figure", figure, *selections, "-o", out)
    assert result.exit_code == 0, result.output
    assert result.stdout.strip() == f"wrote {out}"
    assert out.read_bytes().startswith(MAGIC[".png"]) and out.stat().st_size > 5000


def test_plot_regime_of_a_file_without_l_is_one_line_exit_2(cli, files):
    result = cli("plot", files["phi"], "--figure", "regime")
    assert result.exit_code == 2
    assert result.output.startswith("Error: --figure = 'regime': the file has no dimension "
                                    "'l'")
    assert len(result.output.strip().splitlines()) == 1


def test_plot_svg_and_pdf_of_the_same_figure_are_the_same_file(cli, files, tmp_path):
    for suffix in (".svg", ".pdf"):
        first, second = tmp_path / f"a{suffix}", tmp_path / f"b{suffix}"
        for out in (first, second):
            assert cli("plot", files["C"], "--figure", "C", "-o", out).exit_code == 0
        assert first.read_bytes() == second.read_bytes()


def test_plot_sel_restricts_the_file_and_says_the_nearest_values(cli, files, tmp_path):
    # the C file: y_m 0.90, 0.93; eta 3, 7.3
    out = tmp_path / "sel.png"
    result = cli("plot", files["C"], "--figure", "C", "--sel", "y_m=0.92", "--sel", "eta=7",
                 "-o", out)
    assert result.exit_code == 0, result.output
    assert result.stdout.strip() == f"wrote {out}"
    assert result.stderr.splitlines() == ["--sel: y_m = 0.93 (nearest to 0.92)",
                                          "--sel: eta = 7.3 (nearest to 7)"]
    assert out.stat().st_size > 5000


def test_plot_help_shows_every_figure_and_the_new_options_with_examples(cli):
    from granflow_cli.plot import FIGURES

    result = cli("plot", "--help")
    assert result.exit_code == 0
    text = " ".join(result.output.split())
    for name in FIGURES:
        assert f"{name}: {FIGURES.description(name)}" in text
    assert "--sel DIM=VALUES" in text
    assert "granflow plot outputs/large.nc --figure u --sel theta=25 --sel eta=3,7.3" in text
    assert "--sel ratio=-10:-0.1" in text
    assert ".png, .pdf or .svg" in text and "-o fig6_two.svg" in text


def test_plot_default_output_is_next_to_the_file(cli, files):
    result = cli("plot", files["C"], "--figure", "C")
    assert result.exit_code == 0, result.output
    assert (files["C"].parent / "c_C.png").stat().st_size > 5000


@pytest.mark.parametrize("args, message", [
    (["--figure", "phi"], "Error: --figure = 'phi': the file has no dimension 'theta'"),
    (["--figure", "C", "-o", "x.jpg"], "Error: --output = 'x.jpg': must end in .png, .pdf or "
                                       ".svg"),
    (["--figure", "C", "-o", "no/such/x.png"], "does not exist"),
    (["--figure", "C", "--sel", "eta"], "Error: --sel = 'eta': must be DIM=VALUE[,VALUE...] "
                                        "or DIM=LOW:HIGH; e.g. --sel theta=25"),
    (["--figure", "C", "--sel", "eta=three"], "Error: --sel = 'eta=three': 'three' is not a "
                                              "number"),
    (["--figure", "C", "--sel", "theta=25"], "Error: --sel = 'theta=25': this file is swept "
                                             "over y_m, not theta (its dimensions: y_m(2), "
                                             "eta(2), ratio(3)); e.g. --sel y_m=0.9"),
    (["--figure", "C", "--sel", "phi=0.5"], "Error: --sel = 'phi=0.5': the file has no "
                                            "dimension 'phi' (its dimensions: y_m(2), eta(2), "
                                            "ratio(3)); e.g. --sel theta=25"),
    (["--figure", "C", "--sel", "etta=3"], "(did you mean eta?"),
    (["--figure", "C", "--sel", "eta=30"], "Error: --sel = 'eta=30': outside the file's eta: "
                                           "3, 7.3"),
    (["--figure", "C", "--sel", "ratio=1:2"], "no ratio value of the file lies in 1 .. 2"),
    (["--figure", "C", "--sel", "eta=3", "--sel", "eta=7.3"], "eta is selected twice"),
    (["--figure", "C", "-o", "x.svg", "--sel", "eta="], "must be DIM=VALUE"),
])
def test_plot_user_errors_are_one_line_and_exit_2(cli, files, args, message):
    result = cli("plot", files["C"], *args)
    assert result.exit_code == 2
    assert message in result.output
    assert len(result.output.strip().splitlines()) == 1
    assert "Traceback" not in result.output
    assert not list(files["C"].parent.glob("c_C.svg"))  # nothing written


def test_plot_missing_file(cli):
    result = cli("plot", "missing.nc", "--figure", "u")
    assert result.exit_code == 2
    assert result.output.strip() == "Error: FILE = 'missing.nc': no such file"


def test_bench_part_writes_csv_plot_and_table(cli, tmp_path):
    out = tmp_path / "bench"
    result = cli("bench", "--quick", "--part", "bvp", "-o", out)
    assert result.exit_code == 0, result.output
    csv = (out / "bench_bvp.csv").read_text().splitlines()
    assert csv[0].startswith("theta,l_star,method,tol")
    # the reference, three tolerances on each of the two solvers, the paper's method
    assert len(csv) == 1 + 8
    assert sum(",fast," in line for line in csv) == 3
    assert (out / "bench.png").stat().st_size > 5000
    md = (out / "bench.md").read_text()
    assert "| theta | l_star | method |" in md and "--quick" in md
    assert "logit" in result.output


def test_bench_reports_a_missing_part_and_keeps_going():
    from granflow_cli.bench.suite import run_part, run_suite

    part = run_part("no_such_part", quick=True)
    assert part.rows == [] and "not available" in part.note
    result = run_suite(quick=True, parts=("no_such_part",))
    assert result.parts[0].note == part.note


def _small_full_velocity_report(monkeypatch):
    """The report's full-model sweeps and root-finding on small grids (the real ones take
    a minute): a 4 x 3 map, one band inclination, one favourable l*."""
    from granflow_cli.report import build
    from tests.plot.sweep_files import FULL_MAP_CONFIG, FULL_PAPER_CONFIG

    paper = FULL_PAPER_CONFIG.replace("eta = [3.0, 5.0, 7.3, 9.0, 12.0]", "eta = [3.0, 9.0]")
    monkeypatch.setattr(full_claims, "FULL_SWEEPS", {"full_paper": paper,
                                                "full_map": FULL_MAP_CONFIG})
    monkeypatch.setattr(full_claims, "BAND_FRACTIONS", (0.5,))
    monkeypatch.setattr(full_claims, "L_FAVOURABLE", (1000.0,))
    monkeypatch.setattr(full_claims, "L_SCAN", (0.03, 1.0))
    monkeypatch.setattr(full_claims, "EDGE_SCAN", (21.5, 22.5))
    monkeypatch.setattr(build, "FULL_FIGURES", {
        "full_paper": (("u_full", "u_full", None),),
        "full_map": (("regime", "regime", {"theta": (20.6, 24.0)}),
                     ("u_full_bvp", "u_full", {"theta": [21.0, 21.6], "l": [1.0]}))})


def test_report_writes_markdown_with_figures_and_computed_claims(cli, tmp_path, monkeypatch):
    _small_full_velocity_report(monkeypatch)
    configs = tmp_path / "configs"
    configs.mkdir()
    # the phi config with shifted closure coefficients: the y_m row must follow them
    shifted = PHI_CONFIG.replace("[phi_bvp]", "[closure]\nphi_bar_intercept = 0.99\n[phi_bvp]")
    (configs / "fig4_5_phi.toml").write_text(shifted)
    (configs / "fig6_C.toml").write_text(C_CONFIG)
    (configs / "fig7_u.toml").write_text(U_CONFIG)
    (tmp_path / "docs").mkdir()
    result = cli("report", "--no-bench", "--configs", configs, "-o", "docs/report.md")
    assert result.exit_code == 0, result.output
    text = (tmp_path / "docs" / "report.md").read_text()
    for name in ("closures", "phi", "C", "u", "regime", "u_full", "u_full_bvp"):
        assert f"](figures/{name}.png)" in text
        assert (tmp_path / "docs" / "figures" / f"{name}.png").stat().st_size > 5000
    rows = [line for line in text.splitlines() if re.match(r"\| \d+ \|", line)]
    assert len(rows) == 18
    # the full model's rows, numbered and explained; mu_s said with its source
    assert "(rows 14-18; mu_s = 0.38, Jop, Forterre & Pouliquen 2006" in text
    assert rows[13].startswith("| 14 | eta of (10b) with the solved alpha* (mu_s = 0.38)")
    assert "--figure u_full --sel theta=21,21.6 --sel l=1" in text
    verdicts = [re.search(r"\*\*(.+?)\*\*", row).group(1) for row in rows]
    assert set(verdicts) <= {"reproduced", "not reproduced", "corrected"}
    (with_shift,) = claims.claim_y_m_band(closure=Closure(phi_bar_intercept=0.99))
    (default,) = claims.claim_y_m_band()
    assert with_shift.granflow in text and default.granflow not in text
    assert "granflow report --no-bench" in text  # the command that regenerates it
    assert "benchmark was left out" in text


def test_report_bench_caption_says_what_the_bench_figure_draws():
    from granflow_cli.report.build import CAPTIONS

    assert "one panel per problem, a line per method" in CAPTIONS["bench"]
    assert "marker per method and setting" not in CAPTIONS["bench"]


def test_report_refuses_a_missing_config(cli, tmp_path):
    (tmp_path / "empty").mkdir()
    result = cli("report", "--no-bench", "--configs", tmp_path / "empty", "-o", "r.md")
    assert result.exit_code == 2
    assert "has no fig4_5_phi.toml" in result.output


# ---------------------------------------------------------------------------------------
# bench.png: one panel per problem, a line per method through its tolerances
# ---------------------------------------------------------------------------------------
def _model_rows():
    rows = []
    for method, t, err, dps in (("fast single", 1.5e-4, 3.9e-14, None),
                                ("fast vectorised", 4.5e-5, 3.9e-14, None),
                                ("meijer-g", 3.4, 2.1e-15, 15), ("mpmath", 0.7, 5.2e-17, 30)):
        for case, factor in (("C", 0.3), ("u 1001", 0.7), ("C + u 1001", 1.0)):
            row = dict(method=method, case=case, time_per_solve_s=t * factor,
                       max_rel_error=err, n_cases=2)
            if dps:
                row["dps"] = dps
            rows.append(row)
    return rows


def _bvp_rows():
    rows = []
    for theta, slower in ((20.0, 1.0), (30.0, 1.5)):
        rows.append(dict(theta=theta, method="logit (reference)", tol=1e-10, status=0,
                         time_ms=380.0, max_abs_dphi=0.0, l2_error=0.06))
        for tol, t, err in ((1e-3, 10.0, 1e-7), (1e-6, 15.0, 1e-9), (1e-9, 100.0, 1e-12)):
            rows.append(dict(theta=theta, method="logit", tol=tol, status=0,
                             time_ms=t * slower, max_abs_dphi=err * slower, l2_error=0.06))
            rows.append(dict(theta=theta, method="fixed_alpha x2", tol=tol, status=0,
                             time_ms=5 * t * slower, max_abs_dphi=50 * err, l2_error=0.06))
        rows.append(dict(theta=theta, method="paper", tol=1e-3, status=7, time_ms=250.0,
                         max_abs_dphi=2e76 if theta == 30.0 else 0.87, l2_error=float("nan")))
    return rows


def _result(**parts):
    from granflow_cli.bench.suite import Part, SuiteResult

    return SuiteResult(quick=False, parts=[Part(name, rows=rows) for name, rows in
                                           parts.items()], started="now", machine="here")


def _method_lines(ax):
    return {line.get_label(): line for line in ax.get_lines()
            if not line.get_label().startswith("_")}


def test_bench_figure_is_one_panel_per_problem_with_a_line_per_method():
    from granflow_cli.bench.suite import figure_error_vs_time
    from tests.plot.checks import assert_inside_the_figure, legend_texts

    fig = figure_error_vs_time(_result(model=_model_rows(), bvp=_bvp_rows(),
                                       sweep=[dict(scheduler="threads", seconds=3.0)]))
    model, bvp = fig.axes
    # one error measure per panel, said on its axis
    assert model.get_ylabel() == "max relative error of $C$ and $u/u(1)$ [-]"
    assert bvp.get_ylabel() == r"max $|\phi - \phi_\mathrm{ref}|$ [-]"
    assert {ax.get_xlabel() for ax in fig.axes} == {"time per solve [s]"}
    assert model.get_xscale() == model.get_yscale() == bvp.get_yscale() == "log"
    # a short legend: one entry per method, the references left out
    assert legend_texts(model.get_legend()) == ["fast single", "fast vectorised",
                                                "meijer-g dps=15", "mpmath dps=30"]
    labels = legend_texts(bvp.get_legend())
    assert labels[:2] == ["logit", "fixed_alpha x2"]
    assert labels[2] == "paper: bvp_not_converged\n(error up to 2e+76, drawn at 1)"
    # C + u only: the single point of each method is its C + u row
    lines = _method_lines(model)
    assert lines["meijer-g dps=15"].get_xdata().tolist() == [pytest.approx(3.4)]
    # the phi solve: logit through its three tolerances, loosest (fastest) first, at the
    # median time and the worst error over the inclinations
    logit = _method_lines(bvp)["logit"]
    assert logit.get_xdata().tolist() == pytest.approx([1.25e-2, 1.875e-2, 0.125])
    assert logit.get_ydata().tolist() == pytest.approx([1.5e-7, 1.5e-9, 1.5e-12])
    assert [t.get_text() for t in bvp.texts if t.get_color() == logit.get_color()] == \
        ["1e-3", "1e-6", "1e-9"]
    paper = _method_lines(bvp)[labels[2]]
    assert paper.get_ydata().tolist() == [1.0]  # 2e76, drawn at the cap
    assert_inside_the_figure(fig, "bench")


def test_bench_figure_takes_a_new_problem_as_one_more_panel():
    # the hook for the full velocity: one BenchPanel naming its part and error column
    from granflow_cli.bench.suite import BENCH_PANELS, BenchPanel, figure_error_vs_time
    from tests.plot.checks import assert_inside_the_figure, legend_texts

    velocity = [dict(method=m, tol=tol, time_s=t, u_rel_error=e) for m, scale in
                (("collocation", 1.0), ("shooting", 3.0))
                for tol, t, e in ((1e-4, 0.01 * scale, 1e-5), (1e-8, 0.05 * scale, 1e-9))]
    panel = BenchPanel("full velocity: u from (4b)", "u_full", "u_rel_error",
                       "max relative error of $u$ [-]", setting="tol")
    fig = figure_error_vs_time(_result(model=_model_rows(), bvp=_bvp_rows(), u_full=velocity),
                               panels=[*BENCH_PANELS, panel])
    # (titles wrapped to the panel's width); the built-in panels of parts this result
    # does not hold (the real full_velocity part, say) are left out
    measured = [p.title for p in [*BENCH_PANELS, panel] if p.part in ("model", "bvp",
                                                                       "u_full")]
    assert [" ".join(ax.get_title().split()) for ax in fig.axes] == measured
    assert measured[-1] == panel.title and len(measured) == 3
    assert legend_texts(fig.axes[2].get_legend()) == ["collocation", "shooting"]
    assert_inside_the_figure(fig, "bench with three panels")
    # a problem that was not measured is no panel, and no problem at all is said
    fig = figure_error_vs_time(_result(bvp=_bvp_rows()), panels=[*BENCH_PANELS, panel])
    assert [" ".join(ax.get_title().split()) for ax in fig.axes] == [BENCH_PANELS[1].title]
    fig = figure_error_vs_time(_result(sweep=[dict(seconds=1.0)]))
    assert "no part reported both a time and an error" in fig.axes[0].texts[0].get_text()


def test_readme_shows_the_plot_options():
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    (line,) = [text for text in readme.splitlines() if "--sel" in text]
    assert "granflow plot outputs/large.nc --figure C --sel theta=25 --sel eta=3,7.3" in line
    assert "--sel ratio=-10:-0.1" in line
    assert any("granflow plot" in text and ".svg" in text for text in readme.splitlines())


def test_the_report_says_how_often_the_bounds_held():
    from granflow_cli.bench.suite import Part, SuiteResult, bounds_held, markdown

    result = SuiteResult(quick=False, started="now", machine="m", parts=[
        Part("accuracy", rows=[{"rtol": "1e-06", "kind": "C", "held": 1.0},
                               {"rtol": "1e-09", "kind": "u", "held": 0.98}]),
        Part("bounds", rows=[{"rtol": "0.001", "output": "phi_bvp", "held_pct": 100.0},
                             # below the second methods' own accuracy: not counted
                             {"rtol": "1e-12", "output": "alpha_star", "held_pct": 11.0}])])
    line = bounds_held(result)
    assert "in 2 of 3 (output, rtol) rows" in line
    assert "the lowest share is 98.0 % (u at rtol 1e-09)" in line
    assert line in markdown(result, plot_name="")
    assert bounds_held(SuiteResult(quick=False, started="", machine="", parts=[])) == ""
