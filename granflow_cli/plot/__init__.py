"""Figures of the paper from granflow result files (matplotlib, no pyplot).

Each function takes an :class:`xarray.Dataset` as written by ``granflow sweep`` and
returns a :class:`matplotlib.figure.Figure`:

* :func:`figure_closures` -- figures 2-3: the fits (8a), (8b) and y_m(theta);
* :func:`figure_phi` -- figures 4-5: asymptotic and numerical phi(y);
* :func:`figure_c` -- figure 6: the ratio against C;
* :func:`figure_u` -- figure 7: u/u(1) against y.

A file without the axes a figure needs raises :class:`~.data.FigureDataError` (a
:class:`~granflow_cli.io.errors.UserError`).  The physics never imports this package.
"""

from .closures import figure_closures, fits, no_solution_threshold
from .data import FigureDataError
from .phi import figure_phi
from .ratio import figure_c
from .style import save_figure
from .velocity import figure_u

#: ``--figure`` name -> function.
FIGURES = {"closures": figure_closures, "phi": figure_phi, "C": figure_c, "u": figure_u}

__all__ = ["FIGURES", "FigureDataError", "figure_closures", "figure_phi", "figure_c",
           "figure_u", "fits", "no_solution_threshold", "save_figure"]
