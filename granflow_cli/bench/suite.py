"""The whole benchmark: runs ``bench/model.py``, ``bench/bvp.py`` and ``bench/sweep.py``.

Each part is a module of this package with ``run(quick=False) -> list[dict]`` (written by
the layer it measures).  A part that is missing or raises is reported with a note, and
the others still run.  The suite writes, into an output folder:

* ``bench_<part>.csv`` -- the rows of each part, as the part wrote them;
* ``bench.png`` -- speed against error, one log-log panel per problem of
  :data:`BENCH_PANELS` (C + u, the phi solve): a line per method through its settings,
  the same error measure for every method of a panel;
* ``bench.md`` -- the tables in Markdown (what ``granflow report`` embeds).

Run: ``granflow bench [--quick] [-o DIR]`` or ``python -m granflow_cli.bench.suite``.

Over 400 lines: running the parts, their figure and their tables are one report of the
benchmark, used together by ``granflow bench`` and ``granflow report``.
"""

import csv
import importlib
import math
import os
import platform
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

#: The parts, in the order they run: name -> what it measures.
PARTS = {
    "model": "C (13) and u(y) (12): float64 fast path, mpmath Meijer-G at 15 digits, "
             "mpmath reference at 30 digits",
    "bvp": "numerical phi: regular mode at tol 1e-3/1e-6/1e-9, the paper's shooting method, "
           "and fixed_alpha mode above the threshold",
    "full_velocity": "the full model's velocity (4b): on a numerical phi, fast DOP853 at three "
                     "tolerances against the Chebyshev reference; on phi (7), its cost "
                     "against C and u of (12)",
    "fast": "the fast solver against its second methods: phi at tol 1e-3/1e-6/1e-9 against "
            "solve_bvp at 1e-9, the compiled velocity march against the Chebyshev reference, "
            "phi + velocity per (theta, l*) against solve_bvp + DOP853",
    "accuracy": "error bounds of C (13), u (12) and ratio_full against mpmath per [accuracy] "
                "rtol (1e-3/1e-6/1e-9/1e-12) on the hard cases, and the bounds' cost",
    "bounds": "error bounds of the numerical outputs (phi, alpha*, eta_bvp, ratio_full_bvp, "
              "u_full_bvp) against solve_bvp at 1e-10 and the Chebyshev velocity per "
              "[accuracy] rtol, 200 (theta, l*) entries",
    "sweep": "whole sweeps: points per second against the I0/K0 floor, threads and processes, "
             "dask overhead, a (theta, l*) map with the full velocity, memory",
    "engine": "the sweep engine: a resume at half time against a whole run, and the "
              "profiles' filters (bytes against time)",
}

#: Columns that hold a time, with their factor to seconds, in order of preference.
TIME_KEYS = (("time_per_solve_s", 1.0), ("time_s", 1.0), ("seconds", 1.0),
             ("time_ms", 1e-3), ("time_per_solve_ms", 1e-3), ("time_us", 1e-6),
             ("time_per_point_ms", 1e-3), ("ms_per_entry", 1e-3))
#: Long free-text columns left out of the Markdown table (they stay in the CSV).
TEXT_KEYS = ("message",)


@dataclass
class Part:
    """One part of the suite: its rows, or the note saying why there are none."""

    name: str
    rows: list = field(default_factory=list)
    note: str = ""
    seconds: float = 0.0


@dataclass
class SuiteResult:
    quick: bool
    parts: list
    started: str
    machine: str

    def part(self, name):
        return next(p for p in self.parts if p.name == name)


def machine_stamp():
    """One line: host architecture, cores, load, Python and library versions."""
    import numpy
    import scipy

    try:
        load = " ".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:
        load = "n/a"
    return (f"{platform.system()} {platform.machine()}, {os.cpu_count()} cores, load "
            f"{load}, Python {platform.python_version()}, numpy {numpy.__version__}, "
            f"scipy {scipy.__version__}")


def run_part(name, quick):
    """Import ``granflow_cli.bench.<name>`` and run it; a :class:`Part` either way."""
    started = time.perf_counter()
    try:
        module = importlib.import_module(f"granflow_cli.bench.{name}")
    except ModuleNotFoundError as error:
        if error.name != f"granflow_cli.bench.{name}":
            raise
        return Part(name, note=f"granflow_cli/bench/{name}.py is not available (not written "
                               "yet): this part was not measured")
    if not hasattr(module, "run"):
        return Part(name, note=f"granflow_cli/bench/{name}.py has no run(quick): not measured")
    try:
        rows = list(module.run(quick=quick))
    except Exception as error:  # one failing part must not lose the others' numbers
        text = " ".join(f"{type(error).__name__}: {error}".split())
        return Part(name, note=f"bench/{name}.py raised {text}",
                    seconds=time.perf_counter() - started)
    return Part(name, rows=rows, seconds=time.perf_counter() - started)


def run_suite(quick=False, parts=tuple(PARTS), progress=None):
    """Run every part; ``progress(text)`` is called before each (e.g. ``click.echo``)."""
    from datetime import datetime, timezone

    started = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    machine = machine_stamp()
    results = []
    for name in parts:
        if progress:
            progress(f"bench {name}{' (quick)' if quick else ''} ...")
        results.append(run_part(name, quick))
    return SuiteResult(quick=quick, parts=results, started=started, machine=machine)


# ---------------------------------------------------------------------------------------
# bench.png: speed against error, one panel per problem
# ---------------------------------------------------------------------------------------
def row_time(row):
    """Time per solve of a row [s], or NaN if it has no time column."""
    for key, factor in TIME_KEYS:
        if key in row and _is_number(row[key]):
            return float(row[key]) * factor
    return math.nan


def _is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool) and \
        math.isfinite(float(value))


def _is_reference(row):
    return "reference" in str(row.get("method", ""))


@dataclass(frozen=True)
class BenchPanel:
    """One panel of ``bench.png``: one problem, one error measure for every method.

    ``part`` names the bench part whose rows the panel draws and ``include(row)`` picks
    them (the reference rows, error 0 against themselves, are always left out).  Every
    method (``row["method"]``) is one line through its values of ``setting`` (e.g. the
    tolerance), at the median time and the largest error over the other columns (the
    inclinations, say); each row is also a small dot, so the spread shows.
    """

    title: str
    part: str
    error_key: str
    error_label: str
    include: object = None  # callable(row) -> bool; None: every row of the part
    setting: str = ""  # column a method's line runs through ("" : one point per method)
    setting_label: str = ""  # how a setting value is written beside its point ("tol ")
    method_keys: tuple = ()  # columns appended to the method's name ("dps": meijer-g dps=15)

    def method(self, row):
        """The legend name of a row's method: ``method`` and its ``method_keys``."""
        name = str(row.get("method", "?"))
        extra = [f"{key}={row[key]}" for key in self.method_keys
                 if row.get(key) not in (None, "")]
        return " ".join([name, *extra])

    def rows(self, result):
        part = next((p for p in result.parts if p.name == self.part), None)
        if part is None:
            return []
        return [row for row in part.rows if not _is_reference(row)
                and (self.include is None or self.include(row))
                and self.error_key in row]


#: The panels of bench.png, in order.  A panel whose part has no rows is left out, so a
#: new problem (as the full velocity was) is one more entry here, naming its
#: bench part, its rows and the one error column all its methods report.
BENCH_PANELS = [
    BenchPanel("C (13) and u (12): one point, 1001-node profile", "model",
               "max_rel_error", "max relative error of $C$ and $u/u(1)$ [-]",
               include=lambda row: str(row.get("case", "")).startswith("C + u"),
               method_keys=("dps",)),
    BenchPanel(r"numerical $\phi$: (4a)+(1b)+(2)", "bvp", "max_abs_dphi",
               r"max $|\phi - \phi_\mathrm{ref}|$ [-]", setting="tol", setting_label=""),
    BenchPanel("full velocity (4b) on a numerical phi", "full_velocity", "rel_error_u_surface",
               "relative error of $u(1)$ against the reference [-]", setting="tol",
               setting_label="rtol ", include=lambda row: row.get("method") == "fast"),
    # speed against requested accuracy: a line per output through [accuracy] rtol
    BenchPanel("[accuracy] rtol: C (13) and u (12) against mpmath", "accuracy",
               "max_error_valid", "largest error where the flag is valid [-]",
               include=lambda row: row.get("rtol_value") is not None, setting="rtol_value",
               setting_label="rtol "),
    BenchPanel("[accuracy] rtol: the numerical outputs against the second methods", "bounds",
               "max_error", "largest error where the flag is valid [-]",
               include=lambda row: row.get("rtol_value") is not None and row.get("valid"),
               setting="rtol_value", setting_label="rtol "),
]

#: Panels of bench.png in a row (more go to the next row).
PANELS_PER_ROW = 3
#: Errors above this are drawn at it (open marker): a method that did not converge.
ERROR_CAP = 1.0


@dataclass
class MethodLine:
    """One method of a panel: its settings in order, median time and worst error of each."""

    method: str
    settings: list
    times: list
    errors: list
    dots: list  # (time, error) of every row
    statuses: set


def panel_lines(panel, result):
    """The :class:`MethodLine` of each method of ``panel`` (rows with a time and an error)."""
    import numpy as np

    grouped = {}
    for row in panel.rows(result):
        t, e = row_time(row), row.get(panel.error_key)
        if not (math.isfinite(t) and t > 0 and isinstance(e, (int, float))
                and not math.isnan(float(e)) and float(e) > 0):
            continue
        setting = row.get(panel.setting) if panel.setting else None
        grouped.setdefault(panel.method(row), {}).setdefault(setting, []).append(
            (t, float(e), row.get("status")))
    lines = []
    for method, by_setting in grouped.items():
        # loosest setting first: the line runs from fast and coarse to slow and fine
        order = sorted(by_setting, key=lambda s: -float(s) if _is_number(s) else 0.0)
        values = [by_setting[s] for s in order]
        lines.append(MethodLine(
            method=method, settings=order,
            times=[float(np.median([t for t, _, _ in v])) for v in values],
            errors=[max(e for _, e, _ in v) for v in values],
            dots=[(t, e) for v in values for t, e, _ in v],
            statuses={int(s) for v in values for _, _, s in v
                      if _is_number(s) and int(s) != 0}))
    return lines


def _setting_text(panel, value):
    if value is None:
        return ""
    if isinstance(value, float):
        text = f"{value:.0e}".replace("e-0", "e-").replace("e+0", "e")
    else:
        text = str(value)
    return panel.setting_label + text


def _wrap(text, width):
    """``text`` in lines of at most ``width`` characters, never breaking inside $...$."""
    words = []
    for word in text.split(" "):
        if words and words[-1].count("$") % 2:  # inside mathtext: keep going
            words[-1] += " " + word
        else:
            words.append(word)
    lines = [""]
    for word in words:
        if lines[-1] and len(lines[-1]) + 1 + len(word) > width:
            lines.append(word)
        else:
            lines[-1] = f"{lines[-1]} {word}".strip()
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------
# Outputs
# ---------------------------------------------------------------------------------------
def write_csv(part, folder):
    """``bench_<part>.csv`` with the union of the rows' columns, in first-seen order."""
    if not part.rows:
        return None
    columns = list(dict.fromkeys(k for row in part.rows for k in row))
    path = Path(folder) / f"bench_{part.name}.csv"
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns)
        writer.writeheader()
        for row in part.rows:
            writer.writerow({k: row.get(k, "") for k in columns})
    return path


def plot_error_vs_time(result, path, panels=None):
    """Write :func:`figure_error_vs_time` to ``path`` (.png, .pdf or .svg); returns it."""
    from granflow_cli.plot.style import save_figure

    save_figure(figure_error_vs_time(result, panels), path)
    return path


def figure_error_vs_time(result, panels=None):
    """Speed against error: one log-log panel per problem of :data:`BENCH_PANELS`.

    In a panel, each method is one line through its settings (the tolerances of the phi
    solve), the same error measure on the y axis for all, and one legend entry.  An error
    above :data:`ERROR_CAP` (a method that did not converge) is drawn at the cap with an
    open marker and its value in the legend.  ``panels`` replaces :data:`BENCH_PANELS`.
    Returns the :class:`~matplotlib.figure.Figure`.
    """
    import matplotlib as mpl
    import numpy as np
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    from granflow_cli.plot.style import RC, TEXT_WIDTH, new_figure

    panels = BENCH_PANELS if panels is None else panels
    drawn = [(panel, lines) for panel in panels
             for lines in [panel_lines(panel, result)] if lines]
    markers = "osD^v<>pP*Xh"
    with mpl.rc_context(RC):
        longest = max((len(lines) for _, lines in drawn), default=0)
        ncols = max(1, min(len(drawn), PANELS_PER_ROW))
        nrows = max(1, -(-len(drawn) // ncols))
        fig, axes = new_figure(ncols=ncols, nrows=nrows, width=TEXT_WIDTH,
                               height=(3.3 + 0.22 * longest) * nrows)
        axes = np.atleast_1d(axes).ravel()
        for ax in axes[len(drawn):]:
            ax.set_visible(False)
        if not drawn:
            axes[0].text(0.5, 0.5, "no part reported both a time and an error",
                         ha="center", transform=axes[0].transAxes)
        for ax, (panel, lines) in zip(axes, drawn):
            for k, line in enumerate(lines):
                color, marker = f"C{k % 10}", markers[k % len(markers)]
                times, errors = np.array(line.times), np.array(line.errors)
                off = errors > ERROR_CAP
                shown = np.where(off, ERROR_CAP, errors)
                label = line.method
                if line.statuses:
                    from granflow_cli.model.status import Status

                    label += ": " + ", ".join(Status(s).name.lower() for s in
                                              sorted(line.statuses))
                if np.any(off):
                    label += f"\n(error up to {errors.max():.0e}, drawn at {ERROR_CAP:g})"
                ax.loglog(times, shown, color=color, marker=marker, ms=5, lw=1.2,
                          mfc="none" if np.all(off) else color, label=label)
                if np.any(off) and not np.all(off):
                    ax.loglog(times[off], shown[off], linestyle="none", marker=marker,
                              mfc="white", color=color, ms=5)
                dots = np.array(line.dots)
                if len(dots) > len(times):  # the rows behind each point, when several
                    ax.loglog(dots[:, 0], np.minimum(dots[:, 1], ERROR_CAP),
                              linestyle="none", marker=".", ms=3, color=color, alpha=0.5)
                if panel.setting:
                    for t, e, s in zip(times, shown, line.settings):
                        ax.annotate(_setting_text(panel, s), (t, e), xytext=(4, 3),
                                    textcoords="offset points", fontsize=6.5, color=color)
            low, high = ax.get_ylim()  # room above and below the extreme points (log)
            ax.set_ylim(low / 3.0, high * 3.0)
            low, high = ax.get_xlim()  # and right of the last one, for its setting
            ax.set_xlim(low / 1.3, high * (2.0 if panel.setting else 1.3))
            ax.set_title(_wrap(panel.title, 66 // ncols), fontsize=8.5)
            ax.set_xlabel("time per solve [s]")
            ax.set_ylabel(panel.error_label)
            low, high = ax.get_xlim()
            if high / low < 1e3:  # a decade or two: 1-3-10 steps in plain numbers
                ax.xaxis.set_major_locator(LogLocator(subs=(1.0, 3.0)))
            ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
            ax.xaxis.set_minor_formatter(NullFormatter())
            ax.yaxis.set_minor_formatter(NullFormatter())
            ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), fontsize=7,
                      title="method" + (f" (labels: {panel.setting})" if panel.setting
                                        else ""), title_fontsize=7)
        fig.suptitle(f"granflow bench{' --quick' if result.quick else ''}: error against "
                     "time per solve (lower left is better)", fontsize=9)
        # constrained layout settles the legends below the panels on its second pass
        fig.draw_without_rendering()
    return fig


def markdown_table(rows, max_width=60):
    """A Markdown table of dict rows (union of columns; free text left out)."""
    columns = [c for c in dict.fromkeys(k for row in rows for k in row) if c not in TEXT_KEYS]
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for row in rows:
        cells = []
        for c in columns:
            value = row.get(c, "")
            if isinstance(value, float):
                text = "nan" if math.isnan(value) else f"{value:.3g}"
            else:
                text = str(value)
            text = text.replace("|", "/")
            cells.append(text if len(text) <= max_width else text[: max_width - 3] + "...")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def markdown(result, plot_name="bench.png"):
    """The suite's results as Markdown sections (one per part), with the plot."""
    out = [f"Measured {result.started} on {result.machine}; settings: "
           f"{'--quick' if result.quick else 'default (full)'}.", ""]
    if plot_name:
        out += [f"![error against time per solve]({plot_name})", ""]
    held = bounds_held(result)
    if held:
        out += [held, ""]
    for part in result.parts:
        out.append(f"#### {part.name}: {PARTS.get(part.name, '')}")
        out.append("")
        if part.note:
            out += [f"*{part.note}*", ""]
        if part.rows:
            out += [markdown_table(part.rows), "", f"({part.seconds:.1f} s)", ""]
    return "\n".join(out)


#: Below this rtol the second methods' own error (solve_bvp at 1e-10: ~1e-11) is what the
#: bounds part measures: its rows there are not counted in :func:`bounds_held`.
REFERENCE_RTOL_FLOOR = 1e-10


def bounds_held(result):
    """One line: how often the error bounds held (bound >= measured error) over the rows of
    the parts ``accuracy`` and ``bounds``, and the lowest share; "" without them."""
    shares = []
    for part in result.parts:
        for row in part.rows:
            if part.name == "accuracy" and _is_number(row.get("held")):
                shares.append((100.0 * row["held"], f"{row['kind']} at rtol {row['rtol']}"))
            elif part.name == "bounds" and _is_number(row.get("held_pct")):
                rtol = row["rtol"]
                if rtol == "default" or float(rtol) >= REFERENCE_RTOL_FLOOR:
                    shares.append((row["held_pct"], f"{row['output']} at rtol {rtol}"))
    if not shares:
        return ""
    full = sum(share == 100.0 for share, _ in shares)
    lowest, where = min(shares)
    rest = ("" if full == len(shares) else
            f"; the lowest share is {lowest:.1f} % ({where})")
    return (f"**Error bounds held** (bound at least the measured error) for every entry in "
            f"{full} of {len(shares)} (output, rtol) rows of the parts accuracy and bounds"
            f"{rest} (rows below rtol {REFERENCE_RTOL_FLOOR:g}, where the second methods' "
            f"own error is what is measured, not counted).")


def text_table(rows):
    """A plain-text table of dict rows (for the terminal)."""
    columns = [c for c in dict.fromkeys(k for row in rows for k in row) if c not in TEXT_KEYS]

    def cell(value):
        if isinstance(value, float):
            return "nan" if math.isnan(value) else f"{value:.3g}"
        return str(value)

    widths = {c: max(len(c), *(len(cell(r.get(c, ""))) for r in rows)) for c in columns}
    lines = ["  ".join(c.rjust(widths[c]) for c in columns)]
    lines += ["  ".join(cell(r.get(c, "")).rjust(widths[c]) for c in columns) for r in rows]
    return "\n".join(lines)


def write_outputs(result, folder):
    """CSV per part, ``bench.png`` and ``bench.md`` in ``folder``; returns their paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = [p for p in (write_csv(part, folder) for part in result.parts) if p]
    paths.append(plot_error_vs_time(result, folder / "bench.png"))
    md = folder / "bench.md"
    md.write_text(markdown(result) + "\n", encoding="utf-8")
    paths.append(md)
    return paths


def main(argv=None):
    import matplotlib

    matplotlib.use("Agg")
    argv = sys.argv[1:] if argv is None else argv
    result = run_suite(quick="--quick" in argv, progress=print)
    for part in result.parts:
        print(f"\n== {part.name}" + (f": {part.note}" if part.note else ""))
        if part.rows:
            print(text_table(part.rows))
    print("\n".join(str(p) for p in write_outputs(result, "outputs/bench")))


if __name__ == "__main__":
    main()
