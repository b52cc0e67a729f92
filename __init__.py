# SPDX-License-Identifier: GPL-3.0-or-later
"""Rotation Doctor: analyse, convert and clean up animated rotations in Blender.

The repository root is the extension package. It is imported as ``rotation_doctor`` in development and
as ``bl_ext.<repository>.rotation_doctor`` once installed, so every import inside it is relative.

bpy is imported lazily, inside :func:`register`: the pure maths (``rotation_doctor.rotmath``) must be
importable, and testable, without Blender.
"""


def _modules():
    """The modules that own Blender classes or handlers, in registration order.

    The settings come first because operators and panels read them (and their handlers: whether the
    findings still describe the curves, the session's last reports), operators before panels because
    panels draw their buttons.
    """
    from . import operators, panels
    from .settings import export_results, freshness, last_reports, properties

    return (properties, export_results, freshness, last_reports, *operators._MODULES, *panels._MODULES)


# The handle of `blender -c rotation_doctor ...`, kept to unregister it.
_cli_command = None


def _register_cli_command():
    """`blender -b -c rotation_doctor SUBCOMMAND ...` runs the same front end as `python -m`."""
    global _cli_command
    import bpy

    from .cli.main import cli_command

    if hasattr(bpy.utils, "register_cli_command"):
        _cli_command = bpy.utils.register_cli_command("rotation_doctor", cli_command)


def _unregister_cli_command():
    global _cli_command
    import bpy

    if _cli_command is not None:
        bpy.utils.unregister_cli_command(_cli_command)
        _cli_command = None


def register():
    """Register every class of the add-on. If one module fails, undo the ones already registered."""
    done = []
    try:
        for module in _modules():
            module.register()
            done.append(module)
        _register_cli_command()
    except Exception:
        for module in reversed(done):
            module.unregister()
        raise


def unregister():
    """Unregister every class, in the reverse order of :func:`register`."""
    _unregister_cli_command()
    for module in reversed(_modules()):
        module.unregister()
