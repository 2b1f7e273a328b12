"""Values in labels, rounded: ``28.6°`` and ``η = 6.1``, not ``28.5714°`` and ``η = 6.10256``.

A sweep axis from ``{start, stop, num}`` holds values such as 28.571428...; a label shows
the fewest significant digits (at least :data:`MIN_DIGITS`) that still tell apart the
values shown together.  Numbers between 1e-4 and 1e6 are written without an exponent
(``1000``, not ``1e+03``).  This module does not import matplotlib.
"""

import numpy as np

#: Fewest significant digits of a label.
MIN_DIGITS = 3
#: Most significant digits tried to tell values apart.
MAX_DIGITS = 10

#: Mathtext symbol of each sweep axis.
SYMBOLS = {"theta": r"$\theta$", "y_m": r"$y^*_m$", "eta": r"$\eta$",
           "ratio": r"$\dot\gamma^*_b/\dot\gamma^{*\prime}_s$", "y": r"$y^*$",
           "l": r"$\ell^*$"}
#: Unit appended to a value of the axis.
UNITS = {"theta": r"$^\circ$"}


def rounded(value, digits=MIN_DIGITS):
    """``value`` to ``digits`` significant digits, trailing zeros dropped."""
    value = float(value)
    if not np.isfinite(value):
        return f"{value}"
    if value == 0 or 1e-4 <= abs(value) < 1e6:
        return np.format_float_positional(value, precision=digits, unique=True,
                                          fractional=False, trim="-")
    return f"{value:.{digits}g}"


def distinct(values, min_digits=MIN_DIGITS):
    """Labels of ``values``: the fewest digits (>= ``min_digits``) that keep them apart.

    Equal values get equal labels; values that differ get different labels unless they
    differ only beyond :data:`MAX_DIGITS` digits.
    """
    values = [float(v) for v in np.ravel(values)]
    n_distinct = len({rounded(v, MAX_DIGITS) for v in values})
    for digits in range(min_digits, MAX_DIGITS + 1):
        labels = [rounded(v, digits) for v in values]
        if len(set(labels)) == n_distinct:
            return labels
    return labels


def value_label(dim, value, among=None):
    """One value of axis ``dim`` with its unit (``28.6$^\\circ$``), rounded among ``among``."""
    if among is None:
        text = rounded(value)
    else:
        among = [float(v) for v in np.ravel(among)]
        text = dict(zip(among, distinct(among))).get(float(value), rounded(value))
    return text + UNITS.get(dim, "")


def name_value(dim, value, among=None):
    """``$\\theta$ = 28.6$^\\circ$``: the axis symbol, then its rounded value."""
    return f"{SYMBOLS.get(dim, dim)} = {value_label(dim, value, among)}"


def symbol(dim):
    """Mathtext symbol of axis ``dim`` (the name itself for an unknown axis)."""
    return SYMBOLS.get(dim, dim)


def visible_length(text):
    """Roughly how many characters ``text`` shows (mathtext commands as one character)."""
    import re

    shown = re.sub(r"\\[A-Za-z]+", "x", text)
    return len(shown.replace("$", "").replace("{", "").replace("}", "").replace("^", "")
               .replace("_", ""))


def wrap_parts(parts, width, separator="; "):
    """Join ``parts`` with ``separator`` into lines of at most ``width`` visible characters.

    Lines break only between parts, never inside one (a mathtext ``$...$`` split over two
    lines would not render); a part longer than ``width`` gets a line of its own.
    """
    lines, line = [], ""
    for part in parts:
        candidate = f"{line}{separator}{part}" if line else part
        if line and visible_length(candidate) > width:
            lines.append(line + separator.rstrip())
            line = part
        else:
            line = candidate
    if line:
        lines.append(line)
    return "\n".join(lines)
