"""Giving freed memory back to the system between written chunks (glibc)."""

import ctypes
import ctypes.util
import sys


def _glibc_malloc_trim():
    """glibc's ``malloc_trim`` (a ctypes function), or None where there is none.

    Why: with the ``threads`` scheduler the tasks run in this process, in dask's worker
    threads, and every result (megabytes of profiles) is allocated in one thread's malloc
    arena and freed in another's after it is written.  glibc returns the freed memory of
    those arenas to the system only at their top, and raises its mmap threshold after
    each large free, so the resident size of a long run crept up with the number of
    chunks (fragmentation, measured: 1.37x less peak growth from 1e4 to 1e5 points with
    ``MALLOC_TRIM_THRESHOLD_``/``MALLOC_MMAP_THRESHOLD_`` set).  ``malloc_trim(0)`` gives
    back the free pages of every arena, including those inside a heap (glibc >= 2.8).
    Not glibc (macOS, musl): None, and nothing is done.
    """
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        trim = libc.malloc_trim
    except (OSError, AttributeError):
        return None
    trim.argtypes = [ctypes.c_size_t]
    trim.restype = ctypes.c_int
    return trim


_MALLOC_TRIM = _glibc_malloc_trim()


def release_freed_memory():
    """Give the heap's free pages back to the system (glibc); after each written chunk."""
    if _MALLOC_TRIM is not None:
        _MALLOC_TRIM(0)


