"""Figures of the paper from granflow result files (matplotlib, no pyplot).

Each function takes an :class:`xarray.Dataset` as written by ``granflow sweep`` and
returns a :class:`matplotlib.figure.Figure`:

* :func:`figure_closures` -- figures 2-3: the fits (8a), (8b) and y_m(theta);
* :func:`figure_phi` -- figures 4-5: asymptotic and numerical phi(y);
* :func:`figure_c` -- figure 6: the ratio against C;
* :func:`figure_u` -- figure 7: u/u(1) against y;
* :func:`figure_u_full` -- the full model's u/u(1) (4b) against (12) at its ratio;
* :func:`figure_regime` -- monotone against reversing flow over (theta, l*).

:data:`FIGURES` is the one list of figure names: ``granflow plot --figure`` takes its
keys and shows its descriptions in ``--help``, and ``granflow report`` draws from it.  A
new figure is one entry there (module, function, description) and its module.  Importing
this package (or reading :data:`FIGURES`) does not import matplotlib: a figure's module
is imported when its function is first asked for, so the command line stays fast.

:func:`select` restricts a file to nearest values of its dimensions (``--sel``) before a
figure is drawn.  A file without the axes a figure needs raises
:class:`~.data.FigureDataError` (a :class:`~granflow_cli.io.errors.UserError`).  The
physics never imports this package.
"""

import importlib
from collections.abc import Mapping

#: Image formats ``save_figure`` (and ``granflow plot -o``) writes, by file suffix.
SUFFIXES = (".png", ".pdf", ".svg")

#: ``--figure`` name -> (module of this package, function, one line for ``--help``).
FIGURE_TABLE = {
    "closures": ("closures", "figure_closures",
                 "fits (8a), (8b) and y_m against theta (paper fig. 2-3)"),
    "phi": ("phi", "figure_phi", "asymptotic and numerical phi(y) (fig. 4-5)"),
    "C": ("ratio", "figure_c", "the ratio against C (fig. 6)"),
    "u": ("velocity", "figure_u", "u/u(1) against y (fig. 7)"),
    "u_full": ("u_full", "figure_u_full",
               "the full model's u/u(1) against (12) at the ratio it implies, on each phi"),
    "regime": ("regime", "figure_regime",
               "monotone or reversing flow of the full model over (theta, l*), l*_min and "
               "eta contours"),
}


class _Figures(Mapping):
    """``name -> figure function``, each module imported on first use."""

    def __init__(self, table):
        self._table = table

    def __getitem__(self, name):
        module, function, _ = self._table[name]
        return getattr(importlib.import_module(f"{__name__}.{module}"), function)

    def __iter__(self):
        return iter(self._table)

    def __len__(self):
        return len(self._table)

    def description(self, name):
        """The one-line description of figure ``name`` (for ``--help``)."""
        return self._table[name][2]


#: ``--figure`` name -> function(ds) -> Figure.
FIGURES = _Figures(FIGURE_TABLE)

#: Public name -> module that defines it (imported on first access).
_LAZY = {
    "figure_closures": "closures", "fits": "closures", "no_solution_threshold": "closures",
    "figure_phi": "phi", "figure_c": "ratio", "figure_u": "velocity",
    "figure_u_full": "u_full", "figure_regime": "regime",
    "FigureDataError": "data", "save_figure": "style",
    "select": "selection", "parse_selection": "selection",
}


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["FIGURES", "FIGURE_TABLE", "SUFFIXES", *_LAZY]
