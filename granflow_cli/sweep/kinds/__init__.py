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

#: Every kind, in run order (a kind after those it needs or runs inside).
KINDS = (Closures(), PhiBvp(), FullVelocityBvp(), Points(), FullVelocity())
BY_KEY = {kind.key: kind for kind in KINDS}


def kind(key):
    return BY_KEY[key]


def available_variables(config):
    """Every output ``config`` makes available, in glossary order of the kinds."""
    out = []
    for k in KINDS:
        out.extend(name for name in k.available(config) if name not in out)
    return tuple(out)


__all__ = ["KINDS", "BY_KEY", "Kind", "kind", "available_variables"]
