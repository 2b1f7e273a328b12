"""Wording shared by the commands' messages: counts with the right plural, task counts.

A *task* is what the progress bar, the cache and the ``run_tasks*`` attributes count: one
numerical phi solve (one inclination) or one point chunk.  ``granflow plan``, the summary
of ``granflow sweep`` and its interruption message all say it with :func:`task_counts`.
"""

import signal

from granflow_cli.wording import plural

__all__ = ["plural", "task_counts", "task_parts", "own_task_counts", "signal_name", "seconds"]


def task_counts(n_bvp, n_chunks):
    """``"4 tasks (3 numerical phi solves + 1 point chunk)"``: the total and what it counts."""
    return f"{plural(n_bvp + n_chunks, 'task')} ({task_parts(n_bvp, n_chunks)})"


def task_parts(n_bvp, n_chunks):
    """``"3 numerical phi solves + 1 point chunk"`` (the kinds present; chunks if none is)."""
    parts = []
    if n_bvp:
        parts.append(plural(n_bvp, "numerical phi solve"))
    if n_chunks or not parts:
        parts.append(plural(n_chunks, "point chunk"))
    return " + ".join(parts)


def own_task_counts(plan):
    """:func:`task_counts` of the tasks a run of ``plan`` (its shard, if any) computes."""
    return task_counts(sum(len(group) for group in plan.own_bvp_groups), len(plan.own_chunks))


def signal_name(signum):
    """``"Ctrl-C (SIGINT)"``, ``"SIGTERM"``."""
    name = signal.Signals(signum).name
    return "Ctrl-C (SIGINT)" if signum == signal.SIGINT else name


def seconds(value):
    """A duration with its unit: ``"0.12 s"``, ``"12.3 s"``, ``"4 min 05 s"``."""
    if value < 10:
        return f"{value:.2f} s"
    if value < 60:
        return f"{value:.1f} s"
    minutes, rest = divmod(round(value), 60)
    if minutes < 60:
        return f"{minutes} min {rest:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min"
