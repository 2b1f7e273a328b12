"""What a solve kind declares, and the unit of work the run loop hands to dask.

A *kind* is one kind of solve of a sweep (the numerical phi, the points' C and u, ...).
It declares, in one module of this package:

* ``key`` (the cache-entry prefix, the error table's ``task_error_kind``) and ``noun``,
  what one task of it is called in messages ("numerical phi solve");
* ``section``: its outputs, rows of :mod:`granflow_cli.glossary` (which give their dtype,
  fill value and whether they are CF flags); ``status``: the flag variable among them;
  ``trailing``: the outputs with a dim after the index (profiles over ``y``);
* ``inside``: the kind on the same index whose task runs this one as well, handing on its
  result (the dense phi); ``needs``: kinds on another index whose results build this
  kind's inputs (``shared`` names what a kind hands on that way);
* ``code``: the modules whose source its numbers depend on (part of every cache key);
* methods: :meth:`Kind.available` (which outputs a config can ask for), :meth:`Kind.dims`,
  :meth:`Kind.ranges` (how it batches), :meth:`Kind.cost`, :meth:`Kind.inputs`,
  :attr:`Kind.solve` (the name of its task function), :meth:`Kind.initial` (what
  entries that no task solves hold) and :meth:`Kind.attrs`.

Units are flat ranges ``[start, stop)`` of the C-order flattening of the kind's dims: the
plan, the run loop, the cache, the writer and the merge treat every kind alike.  Nothing
here runs a solver or touches a file.
"""

import functools

import numpy as np

from granflow_cli import glossary


class Kind:
    """Base of the solve kinds (see the module docstring)."""

    key = ""
    noun = "task"
    noun_plural = None
    section = ()
    status = ""
    trailing = {}
    inside = None
    needs = ()
    shared = ()
    #: outputs the writer derives from others (u / u(1)): not cached
    derived = {}
    #: large arrays of its results that only tasks read (the dense phi solutions): the
    #: task writes them beside its cache entry itself, and they do not travel to the
    #: single writer (:func:`granflow_cli.sweep.tasks.stash_arrays`)
    stashed = ()
    #: outputs written only when ``output.variables`` names them: a reader derives them
    #: for free (u_normalized is u / u(1)), and per point they double the bytes to write
    on_request = ()
    code = ()
    #: Share of its solves' time that holds the GIL: 1 where the solver runs in Python
    #: (scipy's solve_bvp, an ODE integrator's steps), so that such solves go to processes
    #: (a 30 x 20 map of solve_bvp and DOP853 solves: 25.1 s in one process, 16.2 s
    #: on processes; docs/report.md, benchmark rows `map 30x20 full, scipy`); 0 for numpy work.
    gil_share = 0.0

    def gil_share_in(self, config):
        """Share of this kind's solve time that holds the GIL under ``config`` (default:
        ``gil_share``)."""
        return self.gil_share
    #: True: the kind's index is small (per theta, per (theta, l)): its initial values are
    #: written over the whole index at once; False: range by range (the points).
    small = True
    #: name of its task function in :mod:`granflow_cli.sweep.tasks`, ``f(inputs, host)``
    #: (looked up when the task runs, so that a worker imports it by name)
    solve = ""

    # -- what a config can ask of it ------------------------------------------------------
    @property
    def outputs(self):
        return tuple(row.name for row in self.section)

    def groups(self, config):
        """``[(names, why_not), ...]``: groups of outputs and, for each, None where
        ``config`` (possibly a draft without its variables) makes it available, or why not,
        in words (``'needs a [phi_bvp] table'``).  The one availability rule of the kind:
        config's ``output.variables`` and :meth:`available` derive from it."""
        return [(self.outputs, None)]

    def available(self, config):
        """The outputs ``config`` makes available (before ``output.variables`` selects)."""
        return tuple(n for names, why in self.groups(config) if why is None for n in names)

    def wanted(self, config):
        """The outputs this run writes."""
        available = self.available(config)
        return tuple(name for name in self.outputs if name in available and config.wants(name))

    def enabled(self, config):
        return bool(self.wanted(config))

    def computes(self, config, name):
        """Whether the task computes ``name`` (wanted, or needed by a wanted output)."""
        if config.wants(name):
            return True
        return any(source == name and config.wants(out) for out, source in self.derived.items())

    def depends_on(self, config):
        """The config keys given as axes (``"material.mu_s"``, ...) that this kind's numbers
        depend on: its outputs get their dims (:mod:`granflow_cli.sweep.variants`)."""
        return set()

    def needs_of(self, config):
        """The kinds (on another index) whose results this kind's inputs need."""
        return self.needs

    # -- batching -------------------------------------------------------------------------
    def dims(self, plan):
        raise TypeError(f"{type(self).__name__} declares no dims: every kind must")

    def ranges(self, plan):
        """``(ranges, storage)``: the flat ranges the tasks solve (entries outside them
        take :meth:`initial`; None: no task, all is :meth:`initial`), and the storage
        chunk shape over the index that they tile (None: the writer's default)."""
        raise TypeError(f"{type(self).__name__} declares no ranges: every kind must")

    def cost(self, plan, start, stop):
        """Estimated run time of a range [s], to submit the most expensive first."""
        return 0.0

    def inputs(self, plan, start, stop, upstream):
        """The picklable argument of :attr:`solve` for one range."""
        raise TypeError(f"{type(self).__name__} declares no inputs: every kind must")

    def initial(self, plan):
        """``{name: array over the index}`` for entries no task of this run solves (small
        kinds), statuses included; None: nothing beyond the file's fill values."""
        return None

    def attrs(self, config):
        return {}

    def solves(self, plan):
        """``[(label, count, note), ...]``: the distinct solves ``granflow plan`` lists."""
        return []

    def theta_of(self, plan, start):
        """The inclination of the entry ``start`` (the error table), NaN if none."""
        return np.nan


def fill_arrays(names, n, n_y, trailing):
    """``{name: array}`` of ``n`` unsolved entries: each output's glossary fill value
    (fresh arrays; for a few entries, copies of one set made per layout: a task fills
    one per entry, and the glossary lookups cost 10 times the copies)."""
    key = (tuple(names), n, n_y, tuple((name, len(dims)) for name, dims in trailing.items()))
    if n * max(n_y, 1) > _TEMPLATE_VALUES:
        return _filled(key)
    return {name: value.copy() for name, value in _filled_template(key).items()}


#: Up to this many values a profile (n entries x n_y), fill_arrays copies a kept template
#: (kept small in memory: 160 kB a profile).
_TEMPLATE_VALUES = 20000


@functools.lru_cache(maxsize=32)
def _filled_template(key):
    return _filled(key)


def _filled(key):
    names, n, n_y, trailing = key
    trailing = dict(trailing)
    out = {}
    for name in names:
        row = glossary.entry(name)
        shape = (n,) + (n_y,) * trailing.get(name, 0)
        dtype = object if row.dtype == "str" else np.dtype(_NUMPY[row.dtype])
        out[name] = np.full(shape, row.fill, dtype=dtype)
    return out


_NUMPY = {"f8": np.float64, "i1": np.int8, "i4": np.int32, "i8": np.int64}


def numpy_dtype(code):
    """The numpy dtype of a glossary dtype code."""
    return object if code == "str" else np.dtype(_NUMPY[code])
