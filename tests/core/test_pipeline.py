"""Every editing operation goes through the one edit pipeline (operations/pipeline.py).

Read with ``ast`` (nothing is imported): every public editing function of operations/ is registered
with ``pipeline.edit_function``, and no module of operations/ but pipeline.py screens targets, takes
snapshots of curves, puts them back or measures the played motion by itself: those steps belong to the
pipeline, which an operation supplies only its plan and its write.
"""

import ast
from pathlib import Path

import pytest

OPERATIONS = Path(__file__).resolve().parents[2] / "operations"

#: The public editing functions of operations/ (module.function): what changes curves and reports it.
EDITING_FUNCTIONS = {
    "fixes.fix_quaternion_flips", "fixes.euler_filter", "rebake.rebake_targets", "simplify.simplify_targets",
    "conversion.convert_targets", "conversion.conversion_steps", "visualbake.bake_visual", "cleanup.clean_up",
    "smooth.smooth_targets",
}

#: The pipeline's own steps: no other module of operations/ calls these.
PIPELINE_STEPS = {"screen", "snapshot_rotation", "restore_rotation", "PlayedMotion"}

#: Modules still to be moved onto the pipeline (issue 22): to be removed from, never added to.
NOT_YET_ON_THE_PIPELINE = set()


def _tree(module):
    return ast.parse((OPERATIONS / f"{module}.py").read_text(encoding="utf-8"))


def _registered(module) -> set:
    """The top-level functions of `module` decorated with ``pipeline.edit_function``."""
    found = set()
    for node in _tree(module).body:
        if isinstance(node, ast.FunctionDef):
            for decorator in node.decorator_list:
                name = decorator.attr if isinstance(decorator, ast.Attribute) else getattr(decorator, "id", None)
                if name == "edit_function":
                    found.add(f"{module}.{node.name}")
    return found


def _called_names(module) -> set:
    names = set()
    for node in ast.walk(_tree(module)):
        if isinstance(node, ast.Call):
            function = node.func
            names.add(function.attr if isinstance(function, ast.Attribute) else getattr(function, "id", None))
    return names


def _modules() -> list:
    return sorted(path.stem for path in OPERATIONS.glob("*.py") if path.stem not in ("__init__", "pipeline"))


@pytest.mark.parametrize("qualified", sorted(EDITING_FUNCTIONS))
def test_every_editing_function_is_registered_with_the_pipeline(qualified):
    module = qualified.split(".")[0]
    if module in NOT_YET_ON_THE_PIPELINE:
        pytest.skip(f"{module} is not on the pipeline yet")
    assert qualified in _registered(module), f"{qualified} is not decorated with pipeline.edit_function"


def test_only_editing_functions_are_registered():
    registered = set().union(*(_registered(module) for module in _modules()))
    assert registered <= EDITING_FUNCTIONS, f"registered but not listed here: {sorted(registered - EDITING_FUNCTIONS)}"


@pytest.mark.parametrize("module", _modules())
def test_no_operation_screens_snapshots_or_measures_by_itself(module):
    own_steps = _called_names(module) & PIPELINE_STEPS
    if module in NOT_YET_ON_THE_PIPELINE:
        assert own_steps, f"{module} is on the pipeline now: remove it from NOT_YET_ON_THE_PIPELINE"
        return
    assert not own_steps, f"operations/{module}.py calls {sorted(own_steps)}: leave that to pipeline.py"


def test_the_pipeline_does_every_step():
    assert PIPELINE_STEPS <= _called_names("pipeline")
