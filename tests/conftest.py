"""Shared fixtures: configs written into tmp_path, the CLI run in tmp_path.

No test writes into the current folder: every run gets ``-o`` inside ``tmp_path`` or runs
with ``tmp_path`` as its working directory (``monkeypatch.chdir``).
"""

import textwrap

import pytest


@pytest.fixture
def write_config(tmp_path):
    """``write_config(text, name="sweep.toml") -> Path`` of a dedented TOML file."""

    def write(text, name="sweep.toml"):
        path = tmp_path / name
        path.write_text(textwrap.dedent(text).lstrip(), encoding="utf-8")
        return path

    return write


@pytest.fixture
def cli(tmp_path, monkeypatch):
    """``cli(*args) -> click.testing.Result`` of ``granflow args`` run in ``tmp_path``."""
    from click.testing import CliRunner

    from granflow_cli.cli.main import main

    monkeypatch.chdir(tmp_path)

    def run(*args):
        return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)

    return run


#: The node ids of the collected tests marked ``slurm`` (for the count below).
SLURM_TESTS = set()


def pytest_collection_modifyitems(items):
    SLURM_TESTS.update(item.nodeid for item in items if item.get_closest_marker("slurm"))


def pytest_terminal_summary(terminalreporter):
    """How many tests ran against the real SLURM cluster (tests/slurm/), so that a CI log
    shows they ran rather than skipped."""
    counts = {}
    for outcome in ("passed", "failed", "error", "skipped"):
        for report in terminalreporter.stats.get(outcome, []):
            if getattr(report, "nodeid", None) in SLURM_TESTS and \
                    (report.when == "call" or outcome in ("skipped", "error")):
                counts[outcome] = counts.get(outcome, 0) + 1
    if SLURM_TESTS:
        terminalreporter.write_line("real-SLURM tests: " + ", ".join(
            f"{counts.get(o, 0)} {o}" for o in ("passed", "failed", "error", "skipped")))
