"""How the per-point kinds batch their entries: points per task, aligned with the storage
chunks.  Pure: the sizes depend on the grid and the variables only, never on the number of
points or workers."""

import math

from granflow_cli.io.schema import aligned_point_chunks

#: Automatic chunk size: a fixed amount of results per task [bytes], whatever the size of
#: the sweep, so that what is in flight (a bounded window of tasks) and the size of every
#: allocation are the same at 1e4 and at 1e8 points: peak memory does not grow with the
#: sweep.  8 MiB is ~2500 points of C + u + u_normalized at n_y = 201 (under a second of
#: work on one core, against dask's ~1 ms per task).
TASK_BYTES = 8 << 20
#: Bounds of the automatic chunk size [points]: at least a few hundred points per task
#: (dask's per-task cost), at most 4096 (sweeps without profiles, ~64 bytes per point).
MIN_CHUNK_POINTS = 256
MAX_CHUNK_POINTS = 4096
#: Largest result of one task [bytes] when choosing the chunk size automatically (wins
#: over MIN_CHUNK_POINTS for very long profiles).
MAX_CHUNK_BYTES = 16 << 20
#: Largest storage (compression) chunk of a variable [bytes].
STORAGE_CHUNK_BYTES = 1 << 20


def auto_chunk_size(n_y, computes_u):
    """Points per task when [compute] chunk_size is not given: :data:`TASK_BYTES` of results.

    Depends on the grid and the variables only: never on the number of points (memory in
    flight independent of the sweep's size) nor on the number of workers (a rerun with
    other workers finds the same chunks in the cache).
    """
    per_point = 64 + (2 * 8 * n_y if computes_u else 0)  # bytes of results per point
    by_memory = max(1, MAX_CHUNK_BYTES // per_point)
    target = max(MIN_CHUNK_POINTS, TASK_BYTES // per_point)
    return int(min(by_memory, MAX_CHUNK_POINTS, target))


def point_layout(point_shape, n_y, computes_u, chunk_size=None):
    """Points per task and the storage chunks of per-point variables, aligned.

    Returns ``(chunk_size, storage)``: ``storage`` is the storage chunk shape over the
    point dims from :func:`~granflow_cli.io.schema.aligned_point_chunks` (None: no aligned
    layout, the writer's default chunks), and every task covers whole storage chunks
    (``chunk_size`` a multiple of their flat size), so that no compressed chunk is
    written by two tasks (read back, decompressed, recompressed).  A ``chunk_size`` given
    in [compute] is kept; the storage chunks are then chosen to divide it if they can.
    """
    n_points = math.prod(point_shape)
    per_point = 8 * n_y if computes_u else 8  # bytes of the largest variable per point
    if chunk_size:
        storage, _ = aligned_point_chunks(point_shape, per_point, divides=chunk_size)
        return int(chunk_size), storage
    target = min(auto_chunk_size(n_y, computes_u), n_points)
    # Storage chunks no larger than a task, so that a task can hold whole chunks.
    storage, block = aligned_point_chunks(point_shape, per_point,
                                          target_bytes=min(STORAGE_CHUNK_BYTES,
                                                           target * per_point))
    if storage is None:
        return target, None
    return max(1, target // block) * block, storage
