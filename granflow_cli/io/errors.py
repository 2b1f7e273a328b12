"""Errors a user can fix: bad config, bad output path.  The CLI maps them to exit status 2.

They carry the offending key, its value and what is allowed, and print as one line.
This module sits in io/ because every layer above it (io, sweep, cli) raises them.
"""

import datetime as _datetime
import json
import math
import re


def _short(text, limit):
    text = " ".join(text.split())  # one line, whatever the value held
    return text if len(text) <= limit else text[: limit - 3] + "..."


def show_value(value, limit=60):
    """A short, one-line rendering of a command-line value for an error message (Python
    spelling: strings in single quotes)."""
    if isinstance(value, str):
        text = repr(value)
    elif isinstance(value, float):
        text = repr(value)
    elif isinstance(value, (list, tuple)):
        text = "[" + ", ".join(show_value(v, limit) for v in value) + "]"
    elif isinstance(value, dict):
        text = "{" + ", ".join(f"{k} = {show_value(v, limit)}" for k, v in value.items()) + "}"
    else:
        text = repr(value)
    return _short(text, limit)


_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")
_EXPONENT = re.compile(r"e([+-]?)0+(\d)")


def toml_value(value, limit=60):
    """A config value spelled as TOML writes it, short and on one line.

    ``true``/``false``, strings in double quotes with TOML's escapes, ``nan``/``inf``,
    ``[a, b]``, inline tables ``{key = value}`` and dates in ISO form, so that an error
    message shows what the user typed (tomllib gives Python objects back).
    """
    return _short(_toml(value), limit)


def toml_literal(value):
    """``value`` spelled as TOML, whole (no shortening): a valid TOML value, e.g. for
    writing a config table back as text."""
    return _toml(value)


def _toml(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # a valid TOML basic string
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        # repr is a TOML float (95.0, inf, -inf); 1e-09 is written 1e-9, as typed
        return _EXPONENT.sub(r"e\1\2", repr(value))
    if isinstance(value, int):
        return str(value)
    if isinstance(value, (_datetime.date, _datetime.time)):  # datetime is a date
        return value.isoformat()
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k if _BARE_KEY.match(str(k)) else json.dumps(str(k))} = "
                               f"{_toml(v)}" for k, v in value.items()) + "}"
    return str(value)


class UserError(Exception):
    """A mistake in the input that the user can fix; never a bug in granflow.

    Parameters
    ----------
    key : str -- the config key or option at fault, dotted (``sweep.theta``, ``--output``)
    value : object -- what was given (rendered short, on one line)
    allowed : str -- what would be accepted, or how to fix it
    """

    #: How the value is spelled in the message: command-line values as Python would
    #: (``'out.nc'``); :class:`~granflow_cli.sweep.config.ConfigError` spells TOML.
    show = staticmethod(show_value)

    def __init__(self, key, value, allowed, source=None):
        self.key = key
        self.value = value
        self.allowed = " ".join(str(allowed).split())
        self.source = source
        super().__init__(self._render())

    def _render(self):
        prefix = f"{self.source}: " if self.source else ""
        shown = "" if self.value is _NO_VALUE else f" = {self.show(self.value)}"
        return f"{prefix}{self.key}{shown}: {self.allowed}"

    def with_source(self, source):
        """The same error, prefixed with the file it comes from."""
        return type(self)(self.key, self.value, self.allowed, source=source)


class _NoValue:
    def __repr__(self):
        return "<no value>"


#: Marker for an error about a missing key (there is no value to show).
_NO_VALUE = _NoValue()
NO_VALUE = _NO_VALUE


class OutputError(UserError):
    """The output path cannot be written as asked (exists, folder missing, unwritable, too big)."""


def dump_toml(doc):
    """TOML text of ``doc`` (a dict as tomllib returns it): top-level values first, then one
    ``[table]`` per table; a table inside a table is written inline."""
    lines = [f"{k} = {toml_literal(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for name, table in doc.items():
        if isinstance(table, dict):
            lines += ["", f"[{name}]"] if lines else [f"[{name}]"]
            lines += [f"{k} = {toml_literal(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"
