"""The registry of solve kinds: every kind of solve a sweep can run, in run order.

Adding a solve is one module here (its :class:`~.base.Kind`), one glossary section, and
its physics: the plan, the run loop, the cache, the merge and the messages pick it up
from :data:`KINDS`.
"""

from .base import Kind
from .closures import Closures
from .full_velocity import FullVelocity, FullVelocityBvp
from .phi_bvp import PhiBvp
from .points import Points

#: Every kind, in the order of their variables in a file.  The run order follows from
#: ``inside`` and ``needs`` (:func:`granflow_cli.sweep.execute.stages`).
KINDS = (Closures(), PhiBvp(), Points(), FullVelocity(), FullVelocityBvp())
BY_KEY = {kind.key: kind for kind in KINDS}


def kind(key):
    return BY_KEY[key]


__all__ = ["KINDS", "BY_KEY", "Kind", "kind"]
