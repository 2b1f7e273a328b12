"""Errors a user can fix: bad config, bad output path.  The CLI maps them to exit status 2.

They carry the offending key, its value and what is allowed, and print as one line.
This module sits in io/ because every layer above it (io, sweep, cli) raises them.
"""


def show_value(value, limit=60):
    """A short, one-line rendering of a config value for an error message."""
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
    text = " ".join(text.split())  # one line, whatever the value held
    return text if len(text) <= limit else text[: limit - 3] + "..."


class UserError(Exception):
    """A mistake in the input that the user can fix; never a bug in granflow.

    Parameters
    ----------
    key : str -- the config key or option at fault, dotted (``sweep.theta``, ``--output``)
    value : object -- what was given (rendered short, on one line)
    allowed : str -- what would be accepted, or how to fix it
    """

    def __init__(self, key, value, allowed, source=None):
        self.key = key
        self.value = value
        self.allowed = " ".join(str(allowed).split())
        self.source = source
        super().__init__(self._render())

    def _render(self):
        prefix = f"{self.source}: " if self.source else ""
        shown = "" if self.value is _NO_VALUE else f" = {show_value(self.value)}"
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
