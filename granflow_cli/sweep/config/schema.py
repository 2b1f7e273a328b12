"""The schema machinery: a TOML key is a dataclass field that carries its default, its check
and its doc; :func:`build` makes a table's dataclass from its TOML table.

A field made with :func:`key` is a TOML key of its table; a field made with
:func:`derived` is not (it is computed from other keys: ``Compute.scheduler_given``).
Every check is a function ``check(dotted_key, value) -> value`` that raises
:class:`ConfigError` with one line naming the key, the value and what is allowed.
"""

import difflib
import math
from dataclasses import MISSING, field, fields

from granflow_cli.io.errors import UserError, show_value, toml_value


class ConfigError(UserError):
    """A config value that granflow refuses; the message names key, value and fix.

    The value is spelled as in TOML (``true``, ``"threads"``, ``[3.0, "7"]``): what the
    user typed, not Python's repr of what tomllib returned.
    """

    show = staticmethod(toml_value)


class OptionError(ConfigError):
    """A command-line value that granflow refuses, spelled like the other commands'
    (``--set = 'phi_bvp.tol'``)."""

    show = staticmethod(show_value)


class ConfigFileError(OptionError):
    """The config file named on the command line cannot be read (``CONFIG = 'x.toml'``)."""


# ---------------------------------------------------------------------------------------
# Fields
# ---------------------------------------------------------------------------------------
def key(default=MISSING, check=None, doc="", *, factory=MISSING):
    """A TOML key: its ``default`` (used when the key is absent; or made by ``factory()``),
    its ``check`` (None: the key is checked elsewhere, by a named rule) and one line of
    ``doc``."""
    return field(default=default, default_factory=factory,
                 metadata={"toml": True, "check": check, "doc": doc})


def derived(default=None, doc=""):
    """A field that is not a TOML key: set by the parser from other keys."""
    return field(default=default, metadata={"toml": False, "doc": doc})


def toml_keys(cls):
    """The TOML keys of a table's dataclass, in declaration order."""
    return tuple(f.name for f in fields(cls) if f.metadata.get("toml"))


def dotted(table, name):
    return f"{table}.{name}" if table else name


def build(cls, table, name, *, defaults=None, extra=None):
    """``cls`` from the TOML ``table`` (a dict) of the table ``name``.

    Unknown keys are refused with a did-you-mean; every given key is checked by its field's
    check; an absent key takes ``defaults[key]`` if given there, else the field's default.
    ``extra`` sets derived fields.
    """
    check_keys(name, table, toml_keys(cls))
    values = dict(extra or {})
    for f in fields(cls):
        if not f.metadata.get("toml"):
            continue
        if f.name in table:
            check = f.metadata["check"]
            value = table[f.name]
            values[f.name] = check(dotted(name, f.name), value) if check else value
        elif defaults and f.name in defaults:
            values[f.name] = defaults[f.name]
    return cls(**values)


def suggest(word, choices):
    """'did you mean "x"? ' for the closest of ``choices`` (case-insensitive), or ''."""
    word = str(word)
    lowered = {c.lower(): c for c in choices}
    if word.lower() in lowered:
        return f'did you mean "{lowered[word.lower()]}"? '
    close = difflib.get_close_matches(word.lower(), list(lowered), n=1, cutoff=0.6)
    return f'did you mean "{lowered[close[0]]}"? ' if close else ""


def check_keys(table, mapping, allowed, what=None):
    """Refuse keys not in ``allowed``, suggesting the closest allowed one."""
    for name, value in mapping.items():
        if name in allowed:
            continue
        hint = suggest(name, allowed)
        where = what or (f"[{table}]" if table else "the top level")
        raise ConfigError(dotted(table, name), value,
                          f"unknown key in {where}; {hint}allowed: {', '.join(allowed)}")


# ---------------------------------------------------------------------------------------
# Checks: each returns ``check(dotted_key, value) -> value``
# ---------------------------------------------------------------------------------------
def is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def number(*, positive=False, negative=False, below=None):
    """A finite float, optionally > 0 or < 0; ``below = (bound, message)`` refuses values
    >= bound.  The message shows the value as given (``-1``, not ``-1.0``)."""
    def check(name, value):
        if not is_number(value):
            raise ConfigError(name, value, "must be a number")
        result = float(value)
        if not math.isfinite(result):
            raise ConfigError(name, value, "must be a finite number (no nan or inf)")
        if positive and not result > 0:
            raise ConfigError(name, value, "must be > 0")
        if negative and not result < 0:
            raise ConfigError(name, value, "must be < 0")
        if below is not None and not result < below[0]:
            raise ConfigError(name, value, below[1])
        return result
    return check


def integer(minimum, *, maximum=None):
    """An int >= ``minimum``; ``maximum = (bound, message)`` refuses values above bound."""
    def check(name, value):
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise ConfigError(name, value, f"must be an integer >= {minimum}")
        if maximum is not None and value > maximum[0]:
            raise ConfigError(name, value, maximum[1])
        return value
    return check


def choice(choices):
    """One of ``choices`` (strings), with a did-you-mean."""
    def check(name, value):
        if not isinstance(value, str) or value not in choices:
            raise ConfigError(name, value, f"{suggest(value, choices)}allowed: {', '.join(choices)}")
        return value
    return check


def string(name, value):
    """A non-empty string."""
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(name, value, "must be a non-empty string")
    return value


def matching(pattern, message, *, nonempty=False, strip=False):
    """A string matching the regular expression ``pattern``."""
    def check(name, value):
        if nonempty:
            string(name, value)
        if not isinstance(value, str) or not pattern.match(value):
            raise ConfigError(name, value, message)
        return value.strip() if strip else value
    return check


def names_from(choices, what):
    """A non-empty list of distinct ``choices`` (a single string is a list of one)."""
    def check(name, value):
        values = [value] if isinstance(value, str) else value
        if not isinstance(values, list) or not values:
            raise ConfigError(name, value, f"must be a non-empty list from: {', '.join(choices)}")
        for item in values:
            choice(choices)(name, item)
        if len(set(values)) != len(values):
            raise ConfigError(name, value, f"lists a {what} twice")
        return tuple(values)
    return check


# ---------------------------------------------------------------------------------------
# Writing a table back as TOML (the config attribute of a run with --set)
# ---------------------------------------------------------------------------------------
