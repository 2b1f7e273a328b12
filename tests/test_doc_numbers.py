"""Numbers quoted in the README, the docs and the comments are the report's: each quote
names its row of docs/report.md (written by ``granflow report``), and this check fails
when the report and the quote no longer agree (regenerate the report, then the quotes)."""

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def report_rows():
    """``{(case, second column): {column: text}}`` of every benchmark table of the report
    (the second column is the scheduler, the filters, ...)."""
    rows, header = {}, None
    for line in (REPO / "docs" / "report.md").read_text(encoding="utf-8").splitlines():
        if not line.startswith("|"):
            header = None
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells[0] == "case":
            header = cells
        elif header and not set(cells[0]) <= set("-"):
            rows[(cells[0], cells[1])] = dict(zip(header, cells))
    return rows


def _per_point_us(row):
    return f"{1e6 * float(row['phase_s']) / float(row['points']):.0f}"


#: (file, quote with {fields}, {field: ((case, second column), column or a function)}).
QUOTES = [
    ("granflow_cli/sweep/kinds/base.py", "{s} s in one process, {p} s on processes",
     {"s": (("map 30x20 full, scipy", "synchronous"), "wall_s"),
      "p": (("map 30x20 full, scipy", "processes"), "wall_s")}),
    ("README.md", "1.34x, at {us} us per point: about what computing C and u costs, {c} us",
     {"us": (("codecs", "shuffle+zlib1"), "us_per_point"),
      "c": (("analytic 120000 pts", "synchronous"), _per_point_us)}),
    ("granflow_cli/io/schema.py", "shuffle + zlib 1 shrinks them {r}x at {us} us per point, "
     "zlib 1 alone {r1}x at {us1} us, no filter 1x at {us0} us -- while C and u themselves "
     "cost {c} us per point",
     {"r": (("codecs", "shuffle+zlib1"), "ratio"), "us": (("codecs", "shuffle+zlib1"),
                                                         "us_per_point"),
      "r1": (("codecs", "zlib1"), "ratio"), "us1": (("codecs", "zlib1"), "us_per_point"),
      "us0": (("codecs", "none"), "us_per_point"),
      "c": (("analytic 120000 pts", "synchronous"), _per_point_us)}),
    ("README.md", "takes {r}x the time of an uninterrupted run in the median of 3 pairs, {range}",
     {"r": (("resume", ""), "resume/full"), "range": (("resume", ""), "ratio_range")}),
    ("granflow_cli/sweep/config/tables.py", "1.2e5 at n_y = 201 in {t} s on threads, {p} s "
     "on processes",
     {"t": (("analytic 120000 pts", "threads"), "wall_s"),
      "p": (("analytic 120000 pts", "processes"), "wall_s")}),
]


def _flat(text):
    """Text with comment markers and line breaks folded: a quote may wrap."""
    text = re.sub(r"\n\s*(#:?|\*)?\s*", " ", text)
    return re.sub(r"\s+", " ", text)


def test_every_quoted_number_is_its_report_rows():
    rows = report_rows()
    wrong = []
    for path, quote, fields in QUOTES:
        values = {}
        for name, (key, column) in fields.items():
            row = rows[key]
            values[name] = column(row) if callable(column) else row[column]
        expected = quote.format(**values)
        if expected not in _flat((REPO / path).read_text(encoding="utf-8")):
            wrong.append(f"{path}: expected {expected!r} (docs/report.md)")
    assert not wrong, "\n".join(wrong)


def test_the_report_names_the_module_that_holds_each_sweeps_toml():
    text = (REPO / "docs" / "report.md").read_text(encoding="utf-8")
    assert "their TOML in `granflow_cli/report/full_claims.py` (`FULL_SWEEPS`)" in text
    assert "FULL_SWEEPS" in (REPO / "granflow_cli" / "report" / "full_claims.py").read_text()
