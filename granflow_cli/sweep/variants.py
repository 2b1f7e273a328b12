"""Scalar keys given as axes (``[material] mu_s = [...]``, ``[phi_bvp] tol = [...]``, ...).

A sweep whose config gives some of :data:`~granflow_cli.sweep.config.PARAMETER_AXES` as
lists is planned as one *base* plan per combination of their values (each a config of
scalars, as the kinds read), and every kind is wrapped in a :class:`Varied` kind whose
index is the axes its numbers depend on (``Kind.depends_on``), then its base index.  A
kind that does not depend on an axis is solved once, not once per value: the numerical
phi does not depend on mu_s, so a mu_s axis adds full-velocity solves on each phi, not phi
solves.  Flat ranges of a varied kind are the base ranges of each combination, one block
after the other, so the run loop, the cache, the writer and the merge see ordinary kinds.
"""

import itertools
import math

import numpy as np


class Varied:
    """A kind over (its variant axes) + (its base index); everything else is the kind's."""

    def __init__(self, kind, axes, plans, first_combo):
        self.kind = kind
        #: ``[(position in the config's variants, dim name, number of values), ...]``
        self.axes = axes
        self._plans = plans           # full combination (tuple of indices) -> base plan
        self._first = first_combo     # the combination of the axes it does not depend on
        base = plans[first_combo]
        self._base_dims, self._base_shape = base.spaces.get(kind.key, ((), ()))
        self.base_size = math.prod(self._base_shape)

    def __getattr__(self, name):
        return getattr(self.kind, name)

    # -- the sub-index of the axes -> the base plan of that combination -------------------
    def _combos(self):
        return list(itertools.product(*(range(n) for _, _, n in self.axes)))

    def _plan_of(self, sub):
        full = list(self._first)
        for (position, _, _), i in zip(self.axes, sub):
            full[position] = i
        return self._plans[tuple(full)]

    def _locate(self, start, stop=None):
        sub_flat, base_start = divmod(start, self.base_size)
        sub = self._combos()[sub_flat]
        base_stop = None if stop is None else stop - sub_flat * self.base_size
        return self._plan_of(sub), base_start, base_stop

    # -- the Kind interface ---------------------------------------------------------------
    def dims(self, plan):
        return tuple(dim for _, dim, _ in self.axes) + self._base_dims

    def ranges(self, plan):
        out = []
        base = self._plans[self._first]
        _, storage = self.kind.ranges(base)
        for sub_flat, sub in enumerate(self._combos()):
            ranges = self._plan_of(sub).ranges.get(self.kind.key)
            if ranges is None:
                return None, None
            offset = sub_flat * self.base_size
            out.extend((start + offset, stop + offset) for start, stop in ranges)
        if storage is not None:
            storage = (1,) * len(self.axes) + tuple(storage)
        return tuple(out), storage

    def cost(self, plan, start, stop):
        base, s0, s1 = self._locate(start, stop)
        return self.kind.cost(base, s0, s1)

    def inputs(self, plan, start, stop, upstream):
        base, s0, s1 = self._locate(start, stop)
        return self.kind.inputs(base, s0, s1, self._upstream_of(plan, start, upstream))

    def _upstream_of(self, plan, start, upstream):
        """What the kinds this one needs hand on (``Kind.shared``, over each producer's own
        index: its axes, then its base index), cut to this range's combination of the
        axes: the base kind reads it over the base index (eta_bvp at this mu_s and tol).
        A producer's axes are among this kind's (it depends on what it reads)."""
        if not upstream:
            return upstream
        full = list(self._first)
        for (position, _, _), i in zip(self.axes, self._combos()[start // self.base_size]):
            full[position] = i
        out = dict(upstream)
        for producer in plan.kinds:
            for name in producer.shared:
                if name not in upstream or not isinstance(producer, Varied):
                    continue
                sub = tuple(full[position] for position, _, _ in producer.axes)
                block = producer._combos().index(sub) * producer.base_size
                out[name] = upstream[name][block:block + producer.base_size]
        return out

    def inside_ranges(self, host, start, stop):
        """The ranges of this kind (run inside ``host``'s tasks, on the same base index)
        that a range ``[start, stop)`` of the host covers: the host's values of the axes they
        share, and every value of the axes only this kind has (a mu_s axis: the full
        velocity on each phi at every mu_s, the phi solved once)."""
        host_sub_flat, base_start = divmod(start, host.base_size)
        base_stop = stop - host_sub_flat * host.base_size
        at = dict(zip((position for position, _, _ in host.axes),
                      host._combos()[host_sub_flat]))
        out = []
        for sub_flat, sub in enumerate(self._combos()):
            if all(at.get(position, i) == i for (position, _, _), i in zip(self.axes, sub)):
                offset = sub_flat * self.base_size
                out.append((base_start + offset, base_stop + offset))
        return out

    def theta_of(self, plan, start):
        base, s0, _ = self._locate(start)
        return self.kind.theta_of(base, s0)

    def initial(self, plan):
        parts = [self.kind.initial(self._plan_of(sub)) for sub in self._combos()]
        if not parts or parts[0] is None:
            return None
        shape = tuple(n for _, _, n in self.axes)
        return {name: np.stack([p[name] for p in parts]).reshape(shape + parts[0][name].shape)
                for name in parts[0]}

    def solves(self, plan):
        """The base kind's lines, each count summed over the values of the axes this kind
        depends on (a combination may solve fewer: eta undefined at one mu_s), and its
        note saying so ("one per theta, at each of 3 tol")."""
        per_combo = [self.kind.solves(self._plan_of(sub)) for sub in self._combos()]
        each = ", ".join(f"{n} {dim}" for _, dim, n in self.axes)
        out = []
        for i, (label, _, note) in enumerate(per_combo[0]):
            count = sum(lines[i][1] for lines in per_combo)
            if self.axes:
                note = f"{note}, at each of {each}" if note else f"at each of {each}"
            out.append((label, count, note))
        return out

    def attrs(self, config):
        return self.kind.attrs(config)


def varied_kinds(config, plans, kinds):
    """The kinds of the varied sweep: each over the variant axes it depends on."""
    variants = config.variants
    first = tuple(0 for _ in variants)
    base_config = plans[first].config
    out = []
    for kind in kinds:
        depends = kind.depends_on(base_config)
        axes = [(position, axis.name, len(axis))
                for position, (table, key, axis) in enumerate(variants)
                if f"{table}.{key}" in depends]
        out.append(Varied(kind, axes, plans, first))
    return tuple(out)


def base_plans(config, make_plan):
    """``{combination: base plan}`` for every combination of the variant axes' values."""
    variants = config.variants
    plans = {}
    for combo in itertools.product(*(range(len(axis)) for _, _, axis in variants)):
        values = {(table, key): axis.values[i]
                  for (table, key, axis), i in zip(variants, combo)}
        plans[combo] = make_plan(config.at(values))
    return plans
