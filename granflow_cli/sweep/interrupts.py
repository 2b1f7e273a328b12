"""Stopping a run: SIGINT/SIGTERM turned into an exception between writes, never inside one."""

import signal
import threading
from contextlib import contextmanager


class SweepInterrupted(Exception):
    """SIGINT/SIGTERM during a run: what was finished is in the cache."""

    def __init__(self, done, total, cache_dir, signum=signal.SIGINT):
        self.done, self.total, self.cache_dir = done, total, cache_dir
        #: the signal that stopped the run (the CLI exits with 128 + signum)
        self.signum = int(signum)
        super().__init__(f"interrupted after {done} of {total} tasks; the finished ones are "
                         f"kept in {cache_dir}; rerun the same command to resume")


class Interrupts:
    """SIGINT (and whatever other ``signums``) during a run, turned into KeyboardInterrupt.

    Why not Python's default handler: a KeyboardInterrupt raised while the main thread is
    inside netCDF4 (a slab written, a cache entry saved) can be lost there -- netCDF4
    1.7.5 swallows it silently, and the run went on to complete with exit status 0 (2 of
    15 SIGINTs in the setting of tests/cli/test_interrupt.py, where most of the main
    thread's time is writing).  So the handler records the signal; it raises at once when
    the main thread is outside a write (waiting for results: the usual, prompt case), and
    otherwise when that write ends (:meth:`deferred`); :meth:`check` raises for a recorded
    signal whatever swallowed the exception.  Installed only from the main thread (the only
    one Python delivers signals to); elsewhere the process's handlers are left alone.
    """

    def __init__(self, signums=(signal.SIGINT,)):
        self.signums = tuple(signums)
        self.pending = None   #: the signal received and not yet acted on
        self.depth = 0        #: nesting of :meth:`deferred`
        self._previous = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for signum in self.signums:
                self._previous[signum] = signal.signal(signum, self._handler)
        return self

    def __exit__(self, *exc):
        for signum, previous in self._previous.items():
            signal.signal(signum, previous)
        self._previous = {}
        return False

    def _handler(self, signum, frame):
        self.pending = signum
        if not self.depth:
            raise KeyboardInterrupt

    @contextmanager
    def deferred(self):
        """A block (a write) that a signal does not cut: it raises when the block ends."""
        self.depth += 1
        try:
            yield
        finally:
            self.depth -= 1
            if not self.depth:
                self.check()

    def check(self):
        """Raise KeyboardInterrupt if a signal was received."""
        if self.pending is not None and not self.depth:
            raise KeyboardInterrupt


class Deferring:
    """``target`` (the writer, the cache) with each method call in :meth:`Interrupts.deferred`."""

    def __init__(self, target, interrupts):
        self._target, self._interrupts = target, interrupts

    def __getattr__(self, name):
        attr = getattr(self._target, name)
        if not callable(attr):
            return attr

        def call(*args, **kwargs):
            with self._interrupts.deferred():
                return attr(*args, **kwargs)

        return call


