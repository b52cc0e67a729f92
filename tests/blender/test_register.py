"""register() and unregister() are symmetric: nothing of ours stays registered, and it runs again."""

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
