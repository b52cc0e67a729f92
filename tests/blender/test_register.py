"""register() and unregister() are symmetric: nothing of ours stays registered, and it runs again."""

import sys

import bpy
import pytest

import rotation_doctor

PANELS = (
    "VIEW3D_PT_rotation_doctor_inspect",
    "VIEW3D_PT_rotation_doctor_inspect_euler",
    "VIEW3D_PT_rotation_doctor_inspect_quaternion",
    "VIEW3D_PT_rotation_doctor_inspect_axis_angle",
    "VIEW3D_PT_rotation_doctor_inspect_matrix",
)


def registered_classes_of_ours():
    found, todo = set(), [bpy.types.bpy_struct]
    while todo:
        cls = todo.pop()
        todo.extend(cls.__subclasses__())
        if cls.__module__.startswith("rotation_doctor") and getattr(cls, "is_registered", False):
            found.add(cls.bl_idname if hasattr(cls, "bl_idname") else cls.__name__)
    return found


@pytest.fixture
def unregistered(empty_scene):
    assert registered_classes_of_ours() == set()
    yield
    if registered_classes_of_ours():  # a failed test must not leave classes behind for the next one
        rotation_doctor.unregister()


def test_register_unregister_twice_in_a_row(unregistered):
    first = None
    for _ in range(2):
        rotation_doctor.register()
        registered = registered_classes_of_ours()
        assert set(PANELS) <= registered
        assert all(hasattr(bpy.types, name) for name in PANELS)
        assert first is None or registered == first  # the second time registers the same classes
        first = registered
        rotation_doctor.unregister()
        assert registered_classes_of_ours() == set()
        assert not any(hasattr(bpy.types, name) for name in PANELS)


def _region_drawings():
    """Every draw handler holder of ours (panels.timeline.RegionDrawing), found in our modules."""
    from rotation_doctor.panels.timeline import RegionDrawing
    found = {}
    for name, module in list(sys.modules.items()):
        if name.startswith("rotation_doctor"):
            for value in vars(module).values():
                if isinstance(value, RegionDrawing):
                    found[id(value)] = value
    return list(found.values())


def _app_handlers_of_ours():
    ours = []
    for name in dir(bpy.app.handlers):
        handlers = getattr(bpy.app.handlers, name)
        if isinstance(handlers, list):
            ours += [f"{name}: {h.__name__}" for h in handlers if getattr(h, "__module__", "").startswith("rotation_doctor")]
    return ours


def test_unregister_removes_every_draw_handler_app_handler_and_scene_property(unregistered):
    rotation_doctor.register()
    drawings = _region_drawings()
    assert len(drawings) >= 2  # the Timeline and Dope Sheet's, and the Graph Editor's
    handles = [(drawing.space_type, drawing.handle) for drawing in drawings]
    assert all(handle is not None for _, handle in handles)
    assert _app_handlers_of_ours()
    assert hasattr(bpy.types.Scene, "rotation_doctor")
    rotation_doctor.unregister()
    for space_type, handle in handles:
        # Blender refuses to remove a handler twice: this raises only if unregister() removed it.
        with pytest.raises(ValueError):
            space_type.draw_handler_remove(handle, "WINDOW")
    assert _app_handlers_of_ours() == []
    assert not hasattr(bpy.types.Scene, "rotation_doctor")
    assert not hasattr(bpy.types.Scene, "rotation_doctor_cleanup")
