"""The axes of [sweep]: a number, a list of numbers, or a range {start, stop, num, spacing}."""

import math
from dataclasses import dataclass

from granflow_cli.io.errors import NO_VALUE, toml_value

from .schema import ConfigError, check_keys, choice, integer, is_number, number

_RANGE_KEYS = ("start", "stop", "num", "spacing")
#: ``spacing`` of a range table {start, stop, num, spacing}.
SPACINGS = ("linear", "log")

#: Axis rules: (check, message) applied to every value.
AXIS_RULES = {
    "theta": (lambda v: 0.0 < v < 90.0, "every value must be an inclination in (0, 90) degrees"),
    "y_m": (lambda v: 0.0 < v < 1.0, "every value must be a matching point in (0, 1)"),
    "eta": (lambda v: v > 0.0, "every value must be > 0"),
    "ratio": (lambda v: v < 0.0,
              "every value must be < 0: the model needs gamma_b / gamma_s' < 0 (a base shear "
              "rate and a surface slope of opposite signs)"),
    "l": (lambda v: v > 0.0, "every value must be > 0"),
    # the scalar keys that may be given as an axis (PARAMETER_AXES of .tables)
    "mu_s": (lambda v: v > 0.0, "every value must be > 0"),
    "alpha": (lambda v: v > 0.0, "every value must be > 0"),
    "tol": (lambda v: 0.0 < v < 1.0, "every value must be in (0, 1), e.g. 1e-6"),
}


@dataclass(frozen=True)
class Axis:
    """One sweep axis: its name and its values, in the order the user gave them."""

    name: str
    values: tuple
    given_as: str = "list"  #: "number", "list", "linear range" or "log range" (for `plan`)

    def __len__(self):
        return len(self.values)

    def array(self):
        """The values as a float64 array."""
        import numpy as np

        return np.asarray(self.values, dtype=np.float64)

    def __repr__(self):
        # as the file's attributes name it: "the mu_s axis [0.3, 0.35]"
        return f"the {self.name} axis [{', '.join(f'{v:g}' for v in self.values)}]"


def axis(name, value, key=None):
    """An :class:`Axis` from a number, a list of numbers or a range table (``key``: the
    dotted key named in messages; ``sweep.<name>`` by default)."""
    key = key or f"sweep.{name}"
    if is_number(value):
        values, given_as = [float(value)], "number"
    elif isinstance(value, list):
        if not value:
            raise ConfigError(key, value, "empty axis: give at least one value")
        if not all(is_number(item) for item in value):
            raise ConfigError(key, value, "a list must hold numbers only")
        values, given_as = [float(v) for v in value], "list"
    elif isinstance(value, dict):
        values, given_as = _range(key, value)
    else:
        raise ConfigError(key, value, "must be a number, a list of numbers, or a table "
                          "{start, stop, num, spacing}")
    if not all(math.isfinite(v) for v in values):
        raise ConfigError(key, value, "every value must be finite (no nan or inf)")
    check, rule = AXIS_RULES[name]
    bad = [v for v in values if not check(v)]
    if bad and given_as == "number":  # one value: "must be > 0", not "every value must be"
        raise ConfigError(key, value, rule.replace("every value must", "must", 1))
    if bad:
        raise ConfigError(key, value, f"{rule}; {toml_value(bad[0])} is not")
    seen = set()
    for v in values:
        if v in seen:
            raise ConfigError(key, value, f"duplicate value {toml_value(v)}: every value must "
                              "be distinct")
        seen.add(v)
    return Axis(name, tuple(values), given_as)


def _range(key, table):
    """Values of a {start, stop, num, spacing} table (both ends included)."""
    check_keys(key, table, _RANGE_KEYS, what=f"the range table {key}")
    for name in ("start", "stop", "num"):
        if name not in table:
            raise ConfigError(f"{key}.{name}", NO_VALUE,
                              "missing: a range needs start, stop and num (spacing is optional)")
    start = number()(f"{key}.start", table["start"])
    stop = number()(f"{key}.stop", table["stop"])
    num = integer(1)(f"{key}.num", table["num"])
    spacing = choice(SPACINGS)(f"{key}.spacing", table.get("spacing", "linear"))
    if num > 1 and start == stop:
        raise ConfigError(f"{key}.stop", stop,
                          f"equals start with num = {num}: the values would repeat; "
                          "use num = 1 or a different stop")
    import numpy as np

    if spacing == "log":
        if start == 0 or stop == 0 or (start > 0) != (stop > 0):
            raise ConfigError(f"{key}.spacing", "log",
                              f"needs start and stop of the same sign and nonzero "
                              f"(got start = {toml_value(start)}, stop = {toml_value(stop)}); "
                              'use spacing = "linear"')
        values = np.geomspace(start, stop, num)
    else:
        values = np.linspace(start, stop, num)
    return [float(v) for v in values], f"{spacing} range"
