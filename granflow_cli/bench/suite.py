"""The whole benchmark: runs ``bench/model.py``, ``bench/bvp.py`` and ``bench/sweep.py``.

Each part is a module of this package with ``run(quick=False) -> list[dict]`` (written by
the layer it measures).  A part that is missing or raises is reported with a note, and
the others still run.  The suite writes, into an output folder:

* ``bench_<part>.csv`` -- the rows of each part, as the part wrote them;
* ``bench.png`` -- log-log plot of error against time per solve, one marker per method
  and setting, for the parts whose rows carry both (model, bvp);
* ``bench.md`` -- the tables in Markdown (what ``granflow report`` embeds).

Run: ``granflow bench [--quick] [-o DIR]`` or ``python -m granflow_cli.bench.suite``.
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
    "sweep": "whole sweeps: points per second, threads and processes, dask overhead, memory",
}

#: Columns that hold a time, with their factor to seconds, in order of preference.
TIME_KEYS = (("time_per_solve_s", 1.0), ("time_s", 1.0), ("seconds", 1.0),
             ("time_ms", 1e-3), ("time_per_solve_ms", 1e-3), ("time_us", 1e-6))
#: Columns that hold an error against the reference, in order of preference.  (The bvp
#: rows' ``l2_error`` is the distance from the asymptotic profile (7), not an error of the
#: method, so it is never used here.)
ERROR_KEYS = ("max_rel_error", "rel_error", "max_abs_error", "max_abs_dphi", "abs_error",
              "error")
#: Errors above this are drawn at it (open marker): a method that did not converge.
ERROR_CAP = 1.0
#: Columns that name a method and its setting, joined into the marker label.
LABEL_KEYS = ("method", "path", "case", "tol", "dps", "setting", "scheduler")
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
# Reading time, error and label out of rows written by different hands
# ---------------------------------------------------------------------------------------
def row_time(row):
    """Time per solve of a row [s], or NaN if it has no time column."""
    for key, factor in TIME_KEYS:
        if key in row and _is_number(row[key]):
            return float(row[key]) * factor
    return math.nan


def row_error(row):
    """Error of a row against its reference, or NaN if it has none."""
    for key in ERROR_KEYS:
        if key in row and _is_number(row[key]):
            return float(row[key])
    return math.nan


def row_label(row):
    """``method setting`` of a row, e.g. ``logit tol=1e-06``."""
    parts = []
    for key in LABEL_KEYS:
        if key in row and row[key] not in (None, ""):
            value = row[key]
            parts.append(str(value) if key in ("method", "path", "case")
                         else f"{key}={_short(value)}")
    return " ".join(parts) or "?"


def _is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool) and \
        math.isfinite(float(value))


def _short(value):
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)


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


def plot_points(result):
    """``[(part, label, time_s, error), ...]`` of every row with a time and a positive error.

    Rows without an error (throughput rows) or with zero error (a reference against
    itself) cannot sit on a log-log error axis and are left to the tables.
    """
    points = []
    for part in result.parts:
        for row in part.rows:
            t, e = row_time(row), row_error(row)
            if math.isfinite(t) and t > 0 and math.isfinite(e) and e > 0:
                where = f" theta={row['theta']:g}" if _is_number(row.get("theta")) else ""
                if _is_number(row.get("status")) and int(row["status"]) != 0:
                    where += f" [status {int(row['status'])}]"
                points.append((part.name, row_label(row) + where, t, e))
    return points


def plot_error_vs_time(result, path):
    """Log-log plot of error against time per solve; one marker per method and setting."""
    import matplotlib as mpl

    from granflow_cli.plot.style import RC, new_figure, save_figure

    import numpy as np

    points = plot_points(result)
    with mpl.rc_context(RC):
        n_labels = len({(p, lab) for p, lab, _, _ in points})
        fig, ax = new_figure(width=6.5, height=3.4 + 0.16 * n_labels)
        if not points:
            ax.text(0.5, 0.5, "no part reported both a time and an error", ha="center",
                    transform=ax.transAxes)
        markers = "osD^v<>pP*Xh"
        by_label = {}
        for part, label, t, e in points:
            by_label.setdefault((part, label), []).append((t, e))
        for k, ((part, label), values) in enumerate(sorted(by_label.items())):
            ts, es = (np.array(v, float) for v in zip(*values))
            # An unconverged method's "error" can be 1e76: drawn at the cap, open marker,
            # with the value in the legend, so it does not squash every other point.
            off = es > ERROR_CAP
            if np.any(off):
                label += f" (error {es[off].max():.0e}, drawn at {ERROR_CAP:g})"
            color, marker = f"C{k % 10}", markers[k % len(markers)]
            ax.loglog(ts[~off], es[~off], linestyle="none", marker=marker, color=color, ms=5,
                      label=f"{part}: {label}" if not np.all(off) else None)
            if np.any(off):
                ax.loglog(ts[off], np.full(off.sum(), ERROR_CAP), linestyle="none",
                          marker=marker, mfc="none", color=color, ms=6,
                          label=f"{part}: {label}")
        from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

        # times span a decade or two: label 1-3-10 steps in plain numbers, not overlapping
        # minor labels
        ax.xaxis.set_major_locator(LogLocator(subs=(1.0, 3.0)))
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("time per solve [s]")
        ax.set_ylabel("error against the reference [-]")
        if points:
            fig.legend(loc="outside lower center", fontsize=7, ncols=1)
        ax.set_title(f"granflow bench{' --quick' if result.quick else ''}: error against time "
                     "(lower left is better)", fontsize=8)
    save_figure(fig, path)
    return path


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
    for part in result.parts:
        out.append(f"#### {part.name}: {PARTS.get(part.name, '')}")
        out.append("")
        if part.note:
            out += [f"*{part.note}*", ""]
        if part.rows:
            out += [markdown_table(part.rows), "", f"({part.seconds:.1f} s)", ""]
    return "\n".join(out)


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
