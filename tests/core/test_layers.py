"""The add-on's modules import one way, down the layers, and form no import cycle.

Every .py file of the add-on is read with ``ast`` (nothing is imported), and every import in it counts,
those inside functions included: a function-level import only hides a dependency until it runs. The
layers, lowest first, each a folder; a module may import its own layer and the layers below it:

0. the rotation maths: ``rotmath/`` (numpy and the standard library only);
1. the curve maths: ``curvemath/``, F-curve evaluation and key planning (numpy, the standard library,
   rotmath);
2. the one bpy F-curve I/O layer: ``animio/``;
3. the operations: ``operations/`` (analysis, conversion, fixes, re-bake, the measurement, the screen,
   and the ones to come);
4. enum items, settings and UI state: ``settings/``, below the front ends;
5. the front ends: ``operators/``, ``panels/`` and the command line (``cli/`` and ``__main__.py``). They
   are three separate front ends: none imports another (helpers they share belong in a lower layer);
6. the package root, ``__init__.py``, which registers the front ends.

A new folder of .py files, or a new module at the top, must be given a layer here (the test says so).
Only the imports a file writes count, not the parent packages Python runs on the way
(``animio/__init__`` for ``animio.reading``). Today's known violations are listed in KNOWN_VIOLATIONS, to be removed; any
other fails, and so does an entry of that list that no longer happens (take it out).
"""

import ast
import os
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2]

# Folders of the repository that are not the add-on's code.
NOT_THE_ADDON = {"tests", "benchmarks", "tools", "demo", "docs", "dist", "build", "__pycache__"}

ROTATION_MATHS, CURVE_MATHS, FCURVE_IO, OPERATIONS, SETTINGS, FRONT_ENDS, ROOT = range(7)
LAYER_NAMES = ["rotation maths", "curve maths", "F-curve I/O", "operations", "settings", "front ends",
               "package root"]
LAYER_OF_FOLDER = {"rotmath": ROTATION_MATHS, "curvemath": CURVE_MATHS, "animio": FCURVE_IO,
                   "operations": OPERATIONS, "settings": SETTINGS, "operators": FRONT_ENDS, "panels": FRONT_ENDS,
                   "cli": FRONT_ENDS}
COMMAND_LINE_MODULES = {"__main__"}
# What the two lowest layers may import from outside the add-on, besides the standard library.
PURE_MATHS_THIRD_PARTY = {"numpy"}

# (importer, imported) pairs that break the rules, tolerated while a re-layering is under way: none
# today. An entry is taken out as soon as its import is gone (the test fails on an entry that no
# longer happens, so the list only shrinks); a new one is never added.
KNOWN_VIOLATIONS = set()


def module_name(relative_path):
    """'rotmath/splines.py' -> 'rotmath.splines'; a package's __init__.py is the package ('' the root)."""
    parts = list(relative_path.with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def addon_files(root=PACKAGE):
    """Module name -> path of every .py file of the add-on below `root`."""
    files = {}
    for folder, subfolders, names in os.walk(root):
        relative = Path(folder).relative_to(root)
        subfolders[:] = sorted(name for name in subfolders
                               if not name.startswith(".") and not (relative == Path(".") and name in NOT_THE_ADDON)
                               and name != "__pycache__")
        for name in sorted(names):
            if name.endswith(".py"):
                files[module_name(relative / name)] = Path(folder) / name
    return files


def _package_of(module, path):
    """The package a module's relative imports start from."""
    if path.name == "__init__.py":
        return module
    return module.rpartition(".")[0]


def imports_of(module, path, known_modules):
    """(imported, line, is_internal) of every import in the file, at any depth.

    Internal imports are resolved to the add-on's module names: ``from .x import y`` is module x.y when
    that is a module, else x; an absolute ``rotation_doctor...`` import is internal too. External
    ones give their top-level name.
    """
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                top, _, rest = alias.name.partition(".")
                if top == "rotation_doctor":
                    found.append((rest, node.lineno, True))
                else:
                    found.append((top, node.lineno, False))
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                top, _, rest = (node.module or "").partition(".")
                if top != "rotation_doctor":
                    found.append((top, node.lineno, False))
                    continue
                base = rest
            else:
                base = _package_of(module, path)
                for _ in range(node.level - 1):
                    base = base.rpartition(".")[0]
                if node.module:
                    base = f"{base}.{node.module}" if base else node.module
            for alias in node.names:
                child = f"{base}.{alias.name}" if base else alias.name
                found.append((child if child in known_modules else base, node.lineno, True))
    return found


def layer_of(module):
    """The layer of a module of the add-on, or None for one in a folder (or at the top) with no layer."""
    if module == "":
        return ROOT
    if module in COMMAND_LINE_MODULES:
        return FRONT_ENDS
    top, dot, _ = module.partition(".")
    return LAYER_OF_FOLDER.get(top)


def front_end_of(module):
    """'operators', 'panels' or 'command line' for a front-end module, else None."""
    top = module.split(".")[0]
    if top in ("operators", "panels"):
        return top
    return "command line" if top == "cli" or module in COMMAND_LINE_MODULES else None


def import_graph(root=PACKAGE):
    """(files, edges): edges (importer, imported) -> first line, internal imports only."""
    files = addon_files(root)
    edges = {}
    for module, path in files.items():
        for imported, line, internal in imports_of(module, path, files):
            if internal and imported != module:
                edges.setdefault((module, imported), line)
    return files, edges


def rule_broken(importer, imported):
    """Why importing `imported` from `importer` goes the wrong way, or None when it is allowed."""
    below, above = layer_of(importer), layer_of(imported)
    if above > below:
        return f"{LAYER_NAMES[below]} imports {LAYER_NAMES[above]}, a higher layer"
    ours, theirs = front_end_of(importer), front_end_of(imported)
    if ours and theirs and ours != theirs:
        return f"the {ours} front end imports the {theirs} front end"
    return None


def cycles(edges):
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    graph = {}
    for importer, imported in edges:
        graph.setdefault(importer, set()).add(imported)
        graph.setdefault(imported, set())
    index, low, on_stack, stack, found, counter = {}, {}, set(), [], [], [0]

    def visit(node):
        index[node] = low[node] = counter[0]
        counter[0] += 1
        stack.append(node)
        on_stack.add(node)
        for nxt in sorted(graph[node]):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


FILES, EDGES = import_graph()


def test_every_module_of_the_addon_has_a_layer():
    assert {"rotmath.splines", "curvemath.curve_eval", "operations.analysis", "settings.properties",
            "operators.scope", "cli.batch", ""} <= set(FILES)
    unplaced = sorted(module for module in FILES if layer_of(module) is None)
    assert unplaced == [], "give these modules' folder a layer in layer_of (and the docstring)"


def test_imports_go_down_the_layers_and_never_from_one_front_end_into_another():
    broken = {edge: rule_broken(*edge) for edge in EDGES}
    new = sorted(f"{importer} (line {EDGES[importer, imported]}) -> {imported}: {why}"
                 for (importer, imported), why in broken.items()
                 if why and (importer, imported) not in KNOWN_VIOLATIONS)
    assert new == []
    gone = sorted(f"{importer} -> {imported}" for importer, imported in KNOWN_VIOLATIONS
                  if (importer, imported) not in EDGES)
    assert gone == [], "these imports are gone: take them out of KNOWN_VIOLATIONS"


def test_no_import_cycle_besides_the_known_violations():
    assert cycles({edge: line for edge, line in EDGES.items() if edge not in KNOWN_VIOLATIONS}) == []


@pytest.mark.parametrize("layer", [ROTATION_MATHS, CURVE_MATHS])
def test_the_maths_layers_import_numpy_and_the_standard_library_only(layer):
    outside = sorted(f"{module}: {name}" for module, path in FILES.items() if layer_of(module) == layer
                     for name, _, internal in imports_of(module, path, FILES)
                     if not internal and name not in sys.stdlib_module_names
                     and name not in PURE_MATHS_THIRD_PARTY)
    assert outside == []


def test_imports_inside_functions_count_and_relative_imports_resolve_to_modules(tmp_path):
    (tmp_path / "rotmath").mkdir()
    (tmp_path / "rotmath" / "__init__.py").write_text("from .low import f\n")
    (tmp_path / "rotmath" / "low.py").write_text("def f():\n    from ..operations import analysis\n    import bpy\n")
    (tmp_path / "operations").mkdir()
    (tmp_path / "operations" / "analysis.py").write_text("from ..rotmath import low\nfrom .. import rotmath\n")
    (tmp_path / "tests").mkdir()
    (tmp_path / "tests" / "test_x.py").write_text("from rotation_doctor import properties\n")
    files, edges = import_graph(tmp_path)
    assert set(files) == {"rotmath", "rotmath.low", "operations.analysis"}
    assert set(edges) == {("rotmath", "rotmath.low"), ("rotmath.low", "operations.analysis"),
                          ("operations.analysis", "rotmath.low"), ("operations.analysis", "rotmath")}
    assert rule_broken("rotmath.low", "operations.analysis") == "rotation maths imports operations, a higher layer"
    assert cycles(edges) == [["operations.analysis", "rotmath", "rotmath.low"]]
    assert ("bpy", 3, False) in imports_of("rotmath.low", tmp_path / "rotmath" / "low.py", files)
