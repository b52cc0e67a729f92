# SPDX-License-Identifier: GPL-3.0-or-later
"""Rotation Doctor: analyse, convert and clean up animated rotations in Blender.

The repository root is the extension package. It is imported as ``rotation_doctor`` in development and
as ``bl_ext.<repository>.rotation_doctor`` once installed, so every import inside it is relative.

bpy is imported lazily, inside :func:`register`: the pure maths (``rotation_doctor.rotmath``) must be
importable, and testable, without Blender.
"""


def _modules():
    """The modules that own Blender classes, in registration order.

    Operators come first because panels draw their buttons.
    """
    from . import operators, panels

    return (operators, panels)


def register():
    """Register every class of the add-on. If one module fails, undo the ones already registered."""
    done = []
    try:
        for module in _modules():
            module.register()
            done.append(module)
    except Exception:
        for module in reversed(done):
            module.unregister()
        raise


def unregister():
    """Unregister every class, in the reverse order of :func:`register`."""
    for module in reversed(_modules()):
        module.unregister()
