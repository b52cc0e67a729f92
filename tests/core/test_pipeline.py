"""Every editing operation goes through the one edit pipeline (operations/pipeline.py).

Read with ``ast`` (nothing is imported). The editing operations are found, not listed: a module of
operations/ writes curves where its code calls one of animio's writing functions (``animio.write_*``,
``animio.edit_*``); it may do so only inside a subclass of ``pipeline.Edit`` (the pipeline calls its
``write``), never on a path from a function of the module that does not go through an Edit. Every public
function that runs an Edit (``pipeline.run`` or ``pipeline.edit_steps``, or another module's registered
editing function) is registered with ``pipeline.edit_function``. And no module of operations/ but
pipeline.py screens targets, takes snapshots of curves, puts them back or measures the played motion by
itself: those steps belong to the pipeline, which an operation supplies only its plan and its write.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
OPERATIONS = ROOT / "operations"

#: Editing functions that must be found (the discovery's floor: it cannot silently find nothing).
KNOWN_EDITING_FUNCTIONS = {
    "fixes.fix_quaternion_flips", "fixes.euler_filter", "rebake.rebake_targets", "simplify.simplify_targets",
    "conversion.convert_targets", "conversion.conversion_steps", "visualbake.bake_visual", "cleanup.clean_up",
    "smooth.smooth_targets", "export_fix.fix_for_export",
}

#: The pipeline's own steps: no other module of operations/ calls these.
PIPELINE_STEPS = {"screen", "snapshot_rotation", "restore_rotation", "PlayedMotion"}

#: What runs an Edit: the pipeline's entry points.
PIPELINE_ENTRIES = {"run", "edit_steps"}


def _tree(module):
    return ast.parse((OPERATIONS / f"{module}.py").read_text(encoding="utf-8"))


def _modules() -> list:
    return sorted(path.stem for path in OPERATIONS.glob("*.py") if path.stem not in ("__init__", "pipeline"))


def _curve_writers() -> set:
    """animio's public functions that write curves: ``write_*`` and ``edit_*`` of its modules."""
    found = set()
    for path in (ROOT / "animio").glob("*.py"):
        for node in ast.parse(path.read_text(encoding="utf-8")).body:
            if isinstance(node, ast.FunctionDef) and node.name.startswith(("write_", "edit_")):
                found.add(node.name)
    return found


def _calls(node) -> list:
    """(object name or None, called name) of every call inside `node` (lambdas too)."""
    found = []
    for call in ast.walk(node):
        if isinstance(call, ast.Call):
            function = call.func
            if isinstance(function, ast.Attribute):
                owner = function.value.id if isinstance(function.value, ast.Name) else None
                found.append((owner, function.attr))
            elif isinstance(function, ast.Name):
                found.append((None, function.id))
    return found


def _is_edit(node) -> bool:
    return any(isinstance(base, ast.Attribute) and base.attr == "Edit" for base in node.bases)


class _Module:
    """One module of operations/: its top-level functions, its classes' methods, which classes are Edits."""

    def __init__(self, module):
        self.name, tree = module, _tree(module)
        self.functions = {node.name: node for node in tree.body if isinstance(node, ast.FunctionDef)}
        self.classes = {node.name: node for node in tree.body if isinstance(node, ast.ClassDef)}
        self.edits = {name for name, node in self.classes.items() if _is_edit(node)}

    def methods(self, cls) -> dict:
        return {node.name: node for node in self.classes[cls].body if isinstance(node, ast.FunctionDef)}

    def callees(self, node, cls=None) -> list:
        """(class or None, function node) of what `node` calls in this module: its functions, the
        constructors of its classes that are not Edits (an Edit is run by the pipeline), ``self``'s methods
        (by name: another object's methods are not followed, an Edit's write may call them)."""
        found = []
        for owner, name in _calls(node):
            if owner is None and name in self.functions:
                found.append((None, self.functions[name]))
            elif owner is None and name in self.classes and name not in self.edits:
                found.extend((name, method) for method_name, method in self.methods(name).items()
                             if method_name in ("__init__", "__post_init__"))
            elif owner == "self" and cls is not None and name in self.methods(cls):
                found.append((cls, self.methods(cls)[name]))
        return found

    def writes_outside_an_edit(self, writers) -> list:
        """The functions reached from this module's functions without going through an Edit that call
        one of animio's `writers`."""
        seen, pending, found = set(), [(None, node) for node in self.functions.values()], []
        while pending:
            cls, node = pending.pop()
            if id(node) in seen:
                continue
            seen.add(id(node))
            if any(owner == "animio" and name in writers for owner, name in _calls(node)):
                found.append(f"{self.name}.{cls + '.' if cls else ''}{node.name}")
            pending.extend(self.callees(node, cls))
        return sorted(found)

    def runs_an_edit(self, node, registered_elsewhere, seen=None) -> bool:
        """Whether the function `node` runs an Edit: calls the pipeline's entries or another module's
        registered editing function, itself or through this module's functions."""
        seen = set() if seen is None else seen
        if id(node) in seen:
            return False
        seen.add(id(node))
        for owner, name in _calls(node):
            if (owner == "pipeline" and name in PIPELINE_ENTRIES) or f"{owner}.{name}" in registered_elsewhere:
                return True
        return any(self.runs_an_edit(callee, registered_elsewhere, seen) for cls, callee in self.callees(node)
                   if cls is None)

    def registered(self) -> set:
        """The top-level functions decorated with ``pipeline.edit_function``."""
        found = set()
        for node in self.functions.values():
            for decorator in node.decorator_list:
                name = decorator.attr if isinstance(decorator, ast.Attribute) else getattr(decorator, "id", None)
                if name == "edit_function":
                    found.add(f"{self.name}.{node.name}")
        return found


def _all_registered() -> set:
    return set().union(*(_Module(module).registered() for module in _modules()))


def _editing_functions() -> set:
    """The public top-level functions of operations/ that run an Edit."""
    registered = _all_registered()
    found = set()
    for module in _modules():
        parsed = _Module(module)
        for name, node in parsed.functions.items():
            if not name.startswith("_") and parsed.runs_an_edit(node, registered - {f"{module}.{name}"}):
                found.add(f"{module}.{name}")
    return found


def test_the_discovery_finds_every_known_editing_function():
    assert KNOWN_EDITING_FUNCTIONS <= _editing_functions()


def test_the_discovery_knows_animios_curve_writers():
    assert {"write_rotation", "write_rotation_channels", "write_rotation_block", "edit_rotation_keys"} <= _curve_writers()


@pytest.mark.parametrize("module", _modules())
def test_curves_are_written_only_inside_an_edit(module):
    outside = _Module(module).writes_outside_an_edit(_curve_writers())
    assert not outside, f"{outside} write curves outside a pipeline.Edit: make it the Edit's write"


@pytest.mark.parametrize("module", _modules())
def test_every_function_that_runs_an_edit_is_registered(module):
    parsed = _Module(module)
    editing = {name for name in _editing_functions() if name.split(".")[0] == module}
    missing = editing - parsed.registered()
    assert not missing, f"{sorted(missing)} run an Edit but are not decorated with pipeline.edit_function"


def test_only_editing_functions_are_registered():
    registered = _all_registered()
    assert registered <= _editing_functions(), f"registered but run no Edit: {sorted(registered - _editing_functions())}"


@pytest.mark.parametrize("module", _modules())
def test_no_operation_screens_snapshots_or_measures_by_itself(module):
    own_steps = {name for _, name in _calls(_tree(module))} & PIPELINE_STEPS
    assert not own_steps, f"operations/{module}.py calls {sorted(own_steps)}: leave that to pipeline.py"


def test_the_pipeline_does_every_step():
    assert PIPELINE_STEPS <= {name for _, name in _calls(_tree("pipeline"))}
