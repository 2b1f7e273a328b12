"""Build ``docs/report.md``: the figure sweeps, the figures, the claims table, the bench.

Everything in the report is computed by :func:`build_report` when it runs: the sweeps go
through the same machinery as ``granflow sweep`` (config parser, plan, executor, writer),
the figures are drawn from the files those sweeps write, the claims are recomputed by
:mod:`.claims`, and the benchmark is :mod:`granflow_cli.bench.suite`.
"""

import math
import platform
import shutil
import subprocess
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from granflow_cli.version import __version__
from granflow_cli.io.errors import UserError
from granflow_cli.io.reader import normalized

#: Figure config (stem in configs/) -> the figures drawn from its file.
FIGURE_CONFIGS = {"fig4_5_phi": ("closures", "phi"), "fig6_C": ("C",), "fig7_u": ("u",)}

#: Captions: what each figure shows, and the paper's figure it stands for.
CAPTIONS = {
    "closures": "Paper figures 2-3. (a) The fits (8a) φ_max and (8b) φ̄ against θ (the "
                "paper's simulation data are not available); (b) the matching point y*_m "
                "(7a) from the fits, against the band 0.90-0.93 the paper states for 12-36°. "
                "Grey: no compressible solution (φ̄ ≥ φ_max). Markers: the θ of the phi sweep.",
    "phi": "Paper figures 4-5. (a) Asymptotic φ (7); (b) numerical φ (regular-mode solve, "
           "α* solved for) with its L2 relative difference from (7); (c) both near the "
           "surface. 15° has no compressible solution with the fits and is not drawn.",
    "C": "Paper figure 6. The ratio γ̇_b/γ̇_s' (magnitude, log axis) against C for η = 3, "
         "7.3, 9 at y*_m = 0.90 (solid) and 0.93 (dashed). Ratios between the small-C limit "
         "R0 and 0 have no real root and are not drawn.",
    "u": "Paper figure 7. u*/u*(1) at y*_m = 0.92, η = 7.3 for ratios -0.1 to -100 "
         "(corrected (12a), (12b)).",
    "u_full": "The full model's velocity (4b) on the asymptotic φ (7) at the paper's own "
              "(η, y*_m) (solid), and (12) at the ratio γ̇_b/γ̇_s' the full model implies "
              "(dashed; evaluated at C of (13) at that ratio); legend: the relative L2 "
              "difference of u/u(1).",
    "u_full_bvp": "The same on the numerical φ, at a few (θ, ℓ*) of the monotone band "
                  "(`--sel`); (12) at η of (10b) with the solved α*.",
    "regime": "The full model's flow over (θ, ℓ*) on the numerical φ (μ_s = {mu_s}): "
              "monotone or reversing u', grey where the layer does not flow (tan θ ≤ μ_s); "
              "black: the least ℓ* of the map with a monotone profile; red: ℓ*_min(θ) and "
              "the band's upper edge by root-finding (claims table); contours: η of (10b) "
              "with the solved α* (log levels). θ 20.6-24° of the map (which runs on to 36°, all "
              "reversing): 20.6-22.4° by 0.2°, then by 1°; ℓ* by half decades; a 41-point "
              "surface grid (coarse, to keep the report's run short; the L2 differences use "
              "the solvers' own meshes).",
    "bench": "Error against time per solve: one panel per problem, a line per method "
             "through its tolerances or settings (labelled), each point the median time and "
             "the worst error of its cases, which are the small dots; an open marker: an error "
             "above the cap, drawn at it (from `granflow bench`).",
}

#: The full-model sweeps (``full_claims.FULL_SWEEPS``) -> their figures: ``(figure name,
#: --sel of the file or None)``.
FULL_FIGURES = {"full_paper": (("u_full", "u_full", None),),
                "full_map": (("regime", "regime", {"theta": (20.6, 24.0)}),
                             ("u_full_bvp", "u_full", {"theta": [21.0, 21.6, 22.0],
                                                       "l": [0.1, 100.0]}))}


def repository_root():
    """The folder holding ``configs/`` (the checkout granflow runs from)."""
    return Path(__file__).resolve().parents[2]


def run_figure_sweeps(configs_dir, work_dir, progress=None):
    """Run the figure configs into ``work_dir``; ``{stem: path of the NetCDF file}``."""
    from granflow_cli.sweep.config import load_config, with_overrides
    from granflow_cli.sweep.execute import run_sweep

    files = {}
    for stem in FIGURE_CONFIGS:
        source = Path(configs_dir) / f"{stem}.toml"
        if not source.is_file():
            raise UserError("--configs", str(configs_dir), f"has no {stem}.toml")
        if progress:
            progress(f"sweep {source} ...")
        config = with_overrides(load_config(source), output_path=Path(work_dir) / f"{stem}.nc",
                                formats=("netcdf",), scheduler="synchronous")
        stats = run_sweep(config, overwrite=True, resume=False, progress=False,
                          command_line=f"granflow sweep {source}")
        files[stem] = Path(stats.paths[0])
    return files


def run_full_velocity_sweeps(work_dir, progress=None, sweeps=None):
    """Run the full model's sweeps (:data:`~.full_claims.FULL_SWEEPS`) into ``work_dir`` through
    the sweep machinery; ``{name: path of the NetCDF file}``."""
    from granflow_cli.sweep.config import parse_config
    from granflow_cli.sweep.execute import run_sweep

    from .full_claims import FULL_SWEEPS

    files = {}
    for name, text in (sweeps or FULL_SWEEPS).items():
        if progress:
            progress(f"sweep {name} (built in: granflow_cli/report/claims.py) ...")
        config = parse_config(text, source=f"{name}.toml", output_path=Path(work_dir) /
                              f"{name}.nc", formats=("netcdf",), scheduler="threads",
                              workers=2)
        stats = run_sweep(config, overwrite=True, resume=False, progress=False,
                          command_line=f"granflow report ({name})")
        files[name] = Path(stats.paths[0])
    return files


def git_revision(root):
    """Short commit hash, with ``+dirty`` if tracked files are modified; '' without git.

    The report's own outputs (docs/report.md, docs/figures/) do not count: regenerating a
    committed report changes them, and that is not a change of the code it describes."""
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, text=True,
                             capture_output=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--",
                                ".", ":(exclude)docs/report.md", ":(exclude)docs/figures"],
                               cwd=root, text=True, capture_output=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        return ""
    return rev + ("+dirty" if dirty.strip() else "") if rev else ""


def claims_table(rows):
    """The claims as a Markdown table."""
    lines = ["| # | claim | paper | granflow (computed) | verdict | reason |",
             "|---|---|---|---|---|---|"]
    for k, row in enumerate(rows, 1):
        cells = [str(k), row.claim, row.paper, row.granflow, f"**{row.verdict}**", row.reason]
        lines.append("| " + " | ".join(c.replace("|", "/") for c in cells) + " |")
    return "\n".join(lines)


def draw_full_velocity_figures(datasets, figures_dir, band=None):
    """Draw :data:`FULL_FIGURES` from the full model's datasets into ``figures_dir``.

    ``band``: the values of the claims' band row (upper edge and l*_min by
    root-finding), drawn on the regime map.  Returns ``{figure key: path}``.
    """
    from granflow_cli.plot import FIGURES, save_figure, select

    paths = {}
    for name, figures in FULL_FIGURES.items():
        ds = datasets[name]
        for key, figure, selection in figures:
            chosen = select(ds, selection)[0] if selection else ds
            if figure == "regime" and band:
                pairs = sorted(band.get("l_star_min", {}).items())
                fig = FIGURES[figure](chosen, upper_edge=band.get("upper_deg"),
                                      l_star_min=pairs or None)
            else:
                fig = FIGURES[figure](chosen)
            paths[key] = save_figure(fig, Path(figures_dir) / f"{key}.png")
    return paths


def _fig7_profiles(ds):
    """``{ratio: (y, u_normalized)}`` of the figure-7 file (first y_m and eta)."""
    u = normalized(ds)
    u = u.isel({d: 0 for d in u.dims if d not in ("ratio", "y")})
    y = np.asarray(ds["y"].values, float)
    return {float(r): (y, np.asarray(u.sel(ratio=r).values, float)) for r in ds["ratio"].values}


def build_report(output="docs/report.md", *, quick=False, configs_dir=None, work_dir=None,
                 bench=True, command="granflow report", progress=None):
    """Write the Markdown report to ``output`` and its figures to ``figures/`` beside it.

    Parameters
    ----------
    output : path -- the Markdown file
    quick : bool -- benchmark with its quick settings (said so in the report)
    configs_dir : path -- folder of the figure configs [default: the repository's configs/]
    work_dir : path -- where the sweeps write [default: a temporary folder, removed after]
    bench : bool -- run the benchmark (False: the report says it was left out)
    command : str -- the command line, printed in the report as the way to regenerate it

    Returns
    -------
    Path of the report.
    """
    from granflow_cli.io.reader import open_result
    from granflow_cli.plot import FIGURES, save_figure
    from granflow_cli.plot.closures import closure_from_dataset

    from .claims import all_claims
    from .full_claims import FULL_VELOCITY, MU_S, MU_S_SOURCE

    started = time.perf_counter()
    output = Path(output)
    if not output.parent.is_dir():
        raise UserError("--output", str(output), f"folder {output.parent} does not exist")
    if output.suffix.lower() != ".md":
        raise UserError("--output", str(output), "must end in .md")
    root = repository_root()
    configs_dir = Path(configs_dir) if configs_dir else root / "configs"
    figures_dir = output.parent / "figures"
    figures_dir.mkdir(exist_ok=True)

    temporary = tempfile.TemporaryDirectory(prefix="granflow-report-") if work_dir is None \
        else None
    work = Path(temporary.name if temporary else work_dir)
    work.mkdir(parents=True, exist_ok=True)
    try:
        files = run_figure_sweeps(configs_dir, work, progress)
        figure_paths = {}
        for stem, names in FIGURE_CONFIGS.items():
            with open_result(files[stem]) as ds:
                for name in names:
                    path = figures_dir / f"{name}.png"
                    save_figure(FIGURES[name](ds), path)
                    figure_paths[name] = path
                if stem == "fig4_5_phi":
                    closure = closure_from_dataset(ds)
                    sweep_l2 = {float(t): float(v) for t, v in
                                zip(ds["theta"].values, ds["phi_l2_error"].values)}
                    bvp_solver = str(ds.attrs.get("phi_bvp_solver", ""))
                if stem == "fig7_u":
                    fig7 = _fig7_profiles(ds)
        full_files = run_full_velocity_sweeps(work, progress)
        if progress:
            progress("claims ...")
        claim_started = time.perf_counter()
        with open_result(full_files["full_paper"]) as full_paper, \
                open_result(full_files["full_map"]) as full_map:
            full_paper, full_map = full_paper.load(), full_map.load()
        claims = all_claims(closure=closure, fig7_profiles=fig7, full_paper=full_paper,
                            full_map=full_map)
        claim_seconds = time.perf_counter() - claim_started
        band = next(row.values for row in claims if "upper_deg" in row.values)
        figure_paths.update(draw_full_velocity_figures(
            {"full_paper": full_paper, "full_map": full_map}, figures_dir, band))
        full_map_attrs = full_map.attrs

        bench_md = "*The benchmark was left out of this run (`--no-bench`).*"
        if bench:
            from granflow_cli.bench.suite import run_suite, write_outputs

            result = run_suite(quick=quick, progress=progress)
            write_outputs(result, work / "bench")
            shutil.copyfile(work / "bench" / "bench.png", figures_dir / "bench.png")
            figure_paths["bench"] = figures_dir / "bench.png"
            from granflow_cli.bench.suite import markdown

            bench_md = markdown(result, plot_name=None)
    finally:
        if temporary:
            temporary.cleanup()

    stamp = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    revision = git_revision(root)
    rel = {k: Path(v).relative_to(output.parent).as_posix() for k, v in figure_paths.items()}
    counts = {v: sum(r.verdict == v for r in claims) for v in
              ("reproduced", "not reproduced", "corrected")}
    full_rows = [k for k, row in enumerate(claims, 1) if row.section == FULL_VELOCITY]
    lines = [
        "# granflow: reproduction report",
        "",
        f"Generated {stamp} by granflow {__version__}"
        + (f" (commit {revision})" if revision else "")
        + f" on {platform.node() or 'this machine'}: {_machine()}.",
        "",
        f"Regenerate with: `{command}` (this run: "
        + (f"{'--quick' if quick else 'full'} benchmark" if bench else "benchmark left out")
        + f"; {time.perf_counter() - started:.0f} s in "
        "all). Every number below is computed by that command; none is copied from the "
        "paper or from earlier runs.",
        "",
        "## The paper's claims against granflow",
        "",
        f"{len(claims)} rows: {counts['reproduced']} reproduced, {counts['not reproduced']} "
        f"not reproduced, {counts['corrected']} corrected (computed in {claim_seconds:.1f} s; "
        "`granflow_cli/report/claims.py`).",
        "",
        claims_table(claims),
        "",
        "How each row is computed:",
        "",
        "* **L2 errors** (rows 1-4): `granflow_cli.bvp.solve_phi` in regular mode (α* solved "
        "for, p_c(1) = 0; the paper's own formulation does not converge, see "
        "[bvp.md](bvp.md)) at tol 1e-6 for each ℓ*, and its `l2_error`, the integral-norm "
        "relative difference from (7) on [0, 1]. \"Reproduced\" would need a value within "
        "0.005 of the paper's (half a unit of its last digit). The figure sweep "
        f"({bvp_solver}) wrote `phi_l2_error` = "
        + ", ".join(f"{v:.4f} at {t:g}°" for t, v in sweep_l2.items() if np.isfinite(v))
        + " (NaN at " + ", ".join(f"{t:g}°" for t, v in sweep_l2.items() if not np.isfinite(v))
        + ").",
        "* **y*_m band** (row 5): (7a) with the fits (8) over 12-36°, the band edges by "
        "`brentq`, the no-solution angle where φ̄ = φ_max.",
        "* **η balance** (rows 6-9): for each ratio, `brentq` over η in [3, 9] on "
        "C(η, 0.90) - C(η, 0.93) with `granflow_cli.model.ratio.solve_c`; \"reproduced\" "
        "when the two C differ by less than 1 % at η = 7.3.",
        "* **Figure 7** (row 10): u'' analytically from the velocity coefficients "
        "(inner: -(5/2) s [c1 I1(s) - c2 K1(s)]; outer: γ̇_s' cos η(1 - y)), its sign changes "
        "in 0 < y < y*_m refined by `brentq`, and the largest distance of the sweep file's "
        "u/u(1) below its concave envelope (upper hull).",
        "* **Corrections** (rows 11-13): 30-digit mpmath. (4b): the residual of (9) and of "
        "the printed form's inner equation on the inner solution w = c1 I0(s) + c2 K0(s), "
        "relative to its largest term. (12a): the printed Meijer-G sum (`mpmath.meijerg`) "
        "at y = 0 and its slope, and the fixed Meijer-G form against the closed form "
        "(`granflow_cli.model.reference`). (12b): u''' + η² u' on (y*_m, 1], u''(1) and "
        "the jump of u' at y*_m by `mpmath.diff`, printed and fixed.",
    ]
    if full_rows:
        lines += [
            f"* **The full model's velocity** (rows {full_rows[0]}-{full_rows[-1]}; mu_s = "
            f"{MU_S:g}, {MU_S_SOURCE}: the paper states no value). Two sweeps through the "
            "sweep machinery, their TOML in `granflow_cli/report/full_claims.py` (`FULL_SWEEPS`): "
            "`full_paper`, the full model (4b) on φ (7) at the paper's own (η, y*_m) "
            "(`ratio_full`, `u_l2_error`: closed form in J_±1/7, (12) at that ratio by C of "
            "(13)); `full_map`, on the numerical φ over (θ, ℓ*) "
            f"({float(full_map_attrs.get('run_wall_time', math.nan)):.0f} s; θ 20.6-22.4° by 0.2° then by "
            "1° to 36°, ℓ* 0.01-100 by half decades, a 41-point surface grid: coarse, so the "
            "report runs in minutes; the L2 differences use the solvers' own meshes). η "
            "(10b) and the ratios are the files' `eta_bvp`, `ratio_full`, `ratio_full_bvp` "
            "(monotone cells only); the band: `brentq` on the indicator -ratio (monotone) / "
            "-(depth of the first zero of u') (reversing), which is continuous through 0 "
            "where a zero of u' enters at the base, along θ at ℓ* = 1000 (and 100, the "
            "change said) for the upper edge, along ln ℓ* at four θ of the band for "
            "ℓ*_min, bracketed by a scan of ℓ* = 1e-3..1e3; η = 9 by `brentq` on ln η.",
        ]
    lines += [
        "",
        "## Figures",
        "",
        "Drawn by `granflow plot` from the files of `granflow sweep` on "
        "`configs/fig4_5_phi.toml`, `configs/fig6_C.toml`, `configs/fig7_u.toml`.",
        "",
    ]
    for name in ("closures", "phi", "C", "u"):
        lines += [f"![{name}]({rel[name]})", "", _italic(CAPTIONS[name]), ""]
    full_names = [key for figures in FULL_FIGURES.values() for key, _, _ in figures
                  if key in rel]
    if full_names:
        selections = "; ".join(
            f"`{key}`: `granflow plot {stem}.nc --figure {figure}"
            + "".join(f" --sel {d}=" + (f"{vs[0]:g}:{vs[1]:g}" if isinstance(vs, tuple)
                                         else ",".join(f"{v:g}" for v in vs))
                      for d, vs in (sel or {}).items()) + "`"
            for stem, figures in FULL_FIGURES.items() for key, figure, sel in figures)
        lines += ["### The full model's velocity", "",
                  "Drawn from the files of the report's sweeps `full_paper` and `full_map` "
                  f"({selections}).", ""]
        for name in ("regime", "u_full", "u_full_bvp"):
            if name in rel:
                lines += [f"![{name}]({rel[name]})", "",
                          _italic(CAPTIONS[name].format(mu_s=f"{MU_S:g}")), ""]
    lines += ["## Speed against error (`granflow bench`)", ""]
    if "bench" in rel:
        lines += [f"![bench]({rel['bench']})", "", _italic(CAPTIONS["bench"]), ""]
    lines += [bench_md, ""]
    output.write_text("\n".join(lines), encoding="utf-8")
    return output


def _italic(text):
    """``text`` in Markdown italics, its own asterisks (u*, y*_m, l*) escaped: an
    unescaped ``l*)`` would close the emphasis early."""
    return "*" + text.replace("*", "\\*") + "*"


def _machine():
    from granflow_cli.bench.suite import machine_stamp

    return machine_stamp()
