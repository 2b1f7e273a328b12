"""Freezing a running sweep (SIGSTOP) so that a test sees a still picture of it.

``kill(pid, SIGSTOP)`` returns before the kernel has stopped the process: until then it
may still finish a cache entry.  :func:`frozen` waits until ``/proc/<pid>/stat`` says
stopped (or gone), so what the test counts afterwards is what the process had done.
"""

import os
import signal
import time
from contextlib import contextmanager
from pathlib import Path


def process_state(pid):
    """The one-letter state of ``pid`` in /proc (R, S, T, Z, ...); "X" if it is gone."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return "X"
    return stat.rsplit(")", 1)[1].split()[0]


@contextmanager
def frozen(process, timeout=30):
    """SIGSTOP ``process`` (a Popen), wait until it is stopped, SIGCONT it on exit."""
    os.kill(process.pid, signal.SIGSTOP)
    try:
        deadline = time.monotonic() + timeout
        while process_state(process.pid) not in ("T", "t", "Z", "X"):
            if time.monotonic() > deadline:
                raise AssertionError(f"process {process.pid} did not stop in {timeout} s")
            time.sleep(0.001)
        yield
    finally:
        try:
            os.kill(process.pid, signal.SIGCONT)
        except ProcessLookupError:  # it exited (or was killed) meanwhile
            pass
