"""The sweep benchmark runs its cases for real (quick sizes) and fills every column it
reports; no timing is asserted (the machine is shared)."""

from granflow_cli.bench import sweep as bench


def test_the_solve_case_reports_each_scheduler_and_the_machines_own_ceiling():
    rows = bench.run(quick=True, cases=("bvp",))
    schedulers = [row["scheduler"] for row in rows]
    assert schedulers == ["synchronous", "threads", "processes", "multiprocessing, no dask",
                          "thread pool, no dask"]
    assert all(row["distinct_solves"] == 12 for row in rows)
    for row in rows[1:]:
        assert 0 < row["efficiency_%"] and row["slots"] == 2
        low, high = (float(x) for x in row["efficiency_range"].split("-"))
        assert low <= high
    # efficiency is the synchronous phase over slots x this phase, as documented
    sync = rows[0]["phase_s"]
    for row in rows[1:3]:
        assert abs(row["efficiency_%"] - 100 * sync / (2 * row["phase_s"])) < 0.1
    table = bench.format_rows(rows)
    assert "efficiency_range" in table and "multiprocessing, no dask" in table
    assert "thread pool, no dask" in table
