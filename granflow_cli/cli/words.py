"""Wording shared by the commands' messages: counts with the right plural, task counts.

A *task* is what the progress bar, the cache and the ``run_tasks*`` attributes count: one
range of one solve kind (a numerical phi solve at one (theta, l*), a point chunk, ...).  ``granflow plan``, the summary
of ``granflow sweep`` and its interruption message all say it with :func:`task_counts`.
"""

import signal

from granflow_cli.wording import plural

__all__ = ["plural", "task_counts", "task_parts", "own_task_counts", "signal_name", "seconds"]


def task_counts(counts):
    """``"4 tasks (3 numerical phi solves + 1 point chunk)"``: the total and what it counts.

    ``counts``: ``[(kind, n), ...]`` as :meth:`granflow_cli.sweep.plan.Plan.task_counts`.
    """
    return f"{plural(sum(n for _, n in counts), 'task')} ({task_parts(counts)})"


def task_parts(counts):
    """``"3 numerical phi solves + 1 point chunk"``: the kinds present (point chunks if
    none is)."""
    parts = [plural(n, kind.noun, kind.noun_plural) for kind, n in counts if n]
    return " + ".join(parts) or plural(0, "point chunk")


def own_task_counts(plan):
    """:func:`task_counts` of the tasks a run of ``plan`` (its shard, if any) computes."""
    return task_counts(plan.task_counts(own=True))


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
