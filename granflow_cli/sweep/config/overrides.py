"""The command-line overrides, merged into the TOML table before the one validation:
``--set KEY=VALUE`` (:func:`apply_sets`) and the options ``--output``, ``--format``,
``--scheduler``, ``--workers``, ``--address`` (:func:`merge_options`)."""

import copy
import tomllib

from .schema import ConfigError, OptionError, suggest, toml_keys
from .tables import BATCH_SCHEDULERS, SWEEP_KEYS, TABLES, TOP_LEVEL_KEYS


def allowed_keys(table):
    """The TOML keys of ``table`` (a name of TABLES)."""
    return SWEEP_KEYS if table == "sweep" else toml_keys(TABLES[table])


def apply_sets(doc, sets):
    """``doc`` with each ``KEY=VALUE`` of ``sets`` put at its dotted KEY, and the keys set.

    A KEY names a key of a table (``phi_bvp.tol``, a table missing from the file is added),
    ``title``, or a key of a range table already there (``sweep.eta.num``).  VALUE is read
    as a TOML value, or else taken as a bare string (``--set compute.scheduler=threads``).
    """
    doc = copy.deepcopy(doc)
    keys = []
    for item in sets:
        name, equals, text = item.partition("=")
        name = name.strip()
        if not equals or not name:
            raise OptionError("--set", item, "must be KEY=VALUE with a dotted KEY, e.g. "
                              "--set phi_bvp.tol=1e-9")
        try:
            value = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            value = text.strip()
        parts = name.split(".")
        where = f"--set {name}"
        if parts[0] not in TOP_LEVEL_KEYS:
            owners = [t for t in TABLES if parts[0] in allowed_keys(t)]  # theta: sweep.theta
            hint = f'did you mean "{owners[0]}.{name}"? ' if owners else \
                suggest(parts[0], TOP_LEVEL_KEYS)
            raise ConfigError(where, value, f"unknown key in the top level; {hint}allowed: "
                              f"{', '.join(TOP_LEVEL_KEYS)}")
        if parts[0] == "title":
            if len(parts) > 1:
                raise ConfigError(where, value, "title is a value, not a table: --set title=...")
            doc["title"] = value
        elif len(parts) == 1:
            raise ConfigError(where, value, f"[{name}] is a table: set one of its keys, e.g. "
                              f"--set {name}.{allowed_keys(name)[0]}=...")
        else:
            table = doc.setdefault(parts[0], {})
            if not isinstance(table, dict):  # the file is wrong there: the validation says so
                continue
            if parts[1] not in allowed_keys(parts[0]):
                hint = suggest(parts[1], allowed_keys(parts[0]))
                raise ConfigError(where, value, f"unknown key in [{parts[0]}]; {hint}allowed: "
                                  f"{', '.join(allowed_keys(parts[0]))}")
            for part in parts[1:-1]:
                table = table.get(part)
                if not isinstance(table, dict):
                    raise ConfigError(where, value, f"{'.'.join(parts[:-1])} is not a table in "
                                      "the config: set it whole")
            table[parts[-1]] = value
        keys.append(name)
    return doc, keys


def merge_options(doc, output_path, formats, scheduler, workers, address):
    """``doc`` with the command-line options put at their keys, and where the output path
    comes from ("--output", "output.path" or "default")."""
    doc = copy.deepcopy(doc)
    output = doc.get("output") if isinstance(doc.get("output"), dict) else {}
    path_from = "output.path" if "path" in output else "default"
    if output_path is not None or formats is not None:
        output = doc.setdefault("output", {})
        if isinstance(output, dict) and output_path is not None:
            output["path"], path_from = str(output_path), "--output"
        if isinstance(output, dict) and formats is not None:
            output["formats"] = list(formats)
    if scheduler is workers is address is None:
        return doc, path_from
    compute = doc.setdefault("compute", {})
    if not isinstance(compute, dict):
        return doc, path_from
    if scheduler is not None:
        compute["scheduler"] = scheduler
        # keys of the file that only apply to its own scheduler go with it
        dropped = () if scheduler in BATCH_SCHEDULERS else \
            ("cores", "memory", "walltime", "queue", "account", "jobs")
        dropped += () if scheduler == "distributed" else ("address",)
        dropped += ("workers",) if scheduler == "synchronous" else ()
        for name in dropped:
            compute.pop(name, None)
    if workers is not None:
        compute["workers"] = workers
    if address is not None:
        compute["address"] = address
    return doc, path_from
