"""Benchmarks: functions that time the solvers and return rows (lists of dicts).

They print tables when run as ``python -m granflow_cli.bench.<name>`` and are
collected by ``granflow bench``.  Nothing here runs in the test suite's timed paths:
speed is reported, never asserted.
"""
