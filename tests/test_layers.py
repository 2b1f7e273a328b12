"""The layers of the package read one way (CONTRACTS.md, "Layers"): no import cycle among
its modules, counting the imports inside functions; sweep/ in one order; no private name
imported from another module.

The imports are collected from the source with ``ast``, so an import inside a function
counts as much as one at the top of the module: an import moved into a function to dodge
a cycle is still a cycle here.
"""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "granflow_cli"

#: sweep/ in one order (CONTRACTS.md): a module imports only from its own layer or those
#: before it.  config: typed settings, knowing nothing of the kinds; kinds: declarations;
#: plan: the index spaces and the file schema; execute: running the tasks, writing.
SWEEP_LAYERS = {
    "config": ("config",),
    "kinds": ("kinds",),
    "plan": ("plan", "layout", "variants", "provenance"),
    "execute": ("execute", "executors", "batch", "tasks", "results", "interrupts", "stats",
                "memory", "health"),
}


def _modules():
    """``{dotted name: (path, is_package)}`` of every module of the package."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        out[".".join(parts[:-1] if is_package else parts)] = (path, is_package)
    return out


MODULES = _modules()


def _owner(name):
    """The module of the package that ``name`` (a dotted import target) loads."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def imports_of(module):
    """``[(target module, imported name or None, line), ...]``: every import of a package
    module in ``module``, at any depth (functions, methods, branches)."""
    path, is_package = MODULES[module]
    here = module if is_package else module.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out += [(_owner(a.name), None, node.lineno) for a in node.names
                    if a.name.split(".")[0] == "granflow_cli"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.split(".")[:len(here.split(".")) - (node.level - 1)]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            if source.split(".")[0] != "granflow_cli":
                continue
            for alias in node.names:
                full = f"{source}.{alias.name}"
                # ``from package import submodule`` loads the submodule
                out.append((full if full in MODULES else _owner(source), alias.name,
                            node.lineno))
    return [(target, name, line) for target, name, line in out if target != module]


def import_graph():
    return {m: {target for target, _, _ in imports_of(m)} for m in MODULES}


def cycles(graph):
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(frozenset(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_collector_sees_imports_inside_functions_and_the_finder_their_cycles():
    # granflow_cli/__init__.py imports the API inside __getattr__ (lazily, for start-up)
    assert "granflow_cli.api" in {t for t, _, _ in imports_of("granflow_cli")}
    # relative imports resolve to the module they load
    assert "granflow_cli.sweep.kinds.base" in {
        t for t, _, _ in imports_of("granflow_cli.sweep.kinds.scene")}
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [
        frozenset({"a", "b", "c"})]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycle_among_the_package_modules():
    found = cycles(import_graph())
    assert not found, "import cycles: " + "; ".join(" <-> ".join(sorted(c)) for c in found)


def test_no_private_name_is_imported_from_another_module():
    found = [(m, target, name, line) for m in MODULES for target, name, line in imports_of(m)
             if name and name.startswith("_") and not name.startswith("__")
             and not target.endswith("." + name)]  # a module, not a name in one
    assert not found, "private names imported: " + "; ".join(
        f"{m}:{line} imports {target}.{name}" for m, target, name, line in found)


def _sweep_layer(module):
    parts = module.split(".")
    if len(parts) < 3 or parts[:2] != ["granflow_cli", "sweep"]:
        return None
    for rank, (layer, names) in enumerate(SWEEP_LAYERS.items()):
        if parts[2] in names:
            return rank, layer
    raise AssertionError(f"{module} is in no layer of SWEEP_LAYERS: add it there and in "
                         "CONTRACTS.md")


def test_sweep_imports_only_from_its_own_layer_or_below():
    wrong = []
    for module in MODULES:
        own = _sweep_layer(module)
        if own is None:
            continue
        for target, _, line in imports_of(module):
            other = _sweep_layer(target) if target else None
            if other is not None and other[0] > own[0]:
                wrong.append(f"{module}:{line} ({own[1]}) imports {target} ({other[1]})")
    assert not wrong, "; ".join(wrong)


def test_config_knows_nothing_of_the_kinds():
    """Stated on its own: the config says which variables exist without the kinds."""
    config = [m for m in MODULES if m.startswith("granflow_cli.sweep.config")]
    assert len(config) >= 6
    for module in config:
        assert not any(t and t.startswith(("granflow_cli.sweep.kinds", "granflow_cli.sweep.plan"))
                       for t, _, _ in imports_of(module)), module
