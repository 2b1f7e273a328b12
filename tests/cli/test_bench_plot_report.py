"""`granflow plot`, `granflow bench`, `granflow report` end to end on small real files."""

import re

import pytest

from granflow_cli.report import claims
from granflow_cli.sweep.config import Closure
from tests.plot.sweep_files import C_CONFIG, PHI_CONFIG, U_CONFIG, make_result_files


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    return make_result_files(tmp_path_factory.mktemp("cli-results"))


@pytest.mark.parametrize("figure, source, suffix", [("closures", "phi", ".png"),
                                                    ("phi", "phi", ".pdf"),
                                                    ("C", "C", ".png"), ("u", "u", ".pdf")])
def test_plot_writes_a_non_empty_image(cli, files, tmp_path, figure, source, suffix):
    out = tmp_path / f"figure{suffix}"
    result = cli("plot", files[source], "--figure", figure, "-o", out)
    assert result.exit_code == 0, result.output
    assert result.output.strip() == f"wrote {out}"
    data = out.read_bytes()
    assert len(data) > 5000
    assert data.startswith(b"\x89PNG" if suffix == ".png" else b"%PDF")


def test_plot_default_output_is_next_to_the_file(cli, files):
    result = cli("plot", files["C"], "--figure", "C")
    assert result.exit_code == 0, result.output
    assert (files["C"].parent / "c_C.png").stat().st_size > 5000


@pytest.mark.parametrize("args, message", [
    (["--figure", "phi"], "Error: --figure = 'phi': the file has no dimension 'theta'"),
    (["--figure", "C", "-o", "x.jpg"], "must end in .png or .pdf"),
    (["--figure", "C", "-o", "no/such/x.png"], "does not exist"),
])
def test_plot_user_errors_are_one_line_and_exit_2(cli, files, args, message):
    result = cli("plot", files["C"], *args)
    assert result.exit_code == 2
    assert message in result.output
    assert len(result.output.strip().splitlines()) == 1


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
    assert len(csv) == 1 + 5  # reference, three tolerances, the paper's method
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


def test_report_writes_markdown_with_figures_and_computed_claims(cli, tmp_path):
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
    for name in ("closures", "phi", "C", "u"):
        assert f"](figures/{name}.png)" in text
        assert (tmp_path / "docs" / "figures" / f"{name}.png").stat().st_size > 5000
    rows = [line for line in text.splitlines() if re.match(r"\| \d+ \|", line)]
    assert len(rows) == 13
    verdicts = [re.search(r"\*\*(.+?)\*\*", row).group(1) for row in rows]
    assert set(verdicts) <= {"reproduced", "not reproduced", "corrected"}
    (with_shift,) = claims.claim_y_m_band(closure=Closure(phi_bar_intercept=0.99))
    (default,) = claims.claim_y_m_band()
    assert with_shift.granflow in text and default.granflow not in text
    assert "granflow report --no-bench" in text  # the command that regenerates it
    assert "benchmark was left out" in text


def test_report_refuses_a_missing_config(cli, tmp_path):
    (tmp_path / "empty").mkdir()
    result = cli("report", "--no-bench", "--configs", tmp_path / "empty", "-o", "r.md")
    assert result.exit_code == 2
    assert "has no fig4_5_phi.toml" in result.output
