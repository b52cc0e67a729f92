# SPDX-License-Identifier: GPL-3.0-or-later
"""Blender operators of Rotation Doctor.

Each operator module owns a ``classes`` tuple and
``register, unregister = bpy.utils.register_classes_factory(classes)`` (the pattern of Blender's
pose_library). Add a module to ``_MODULES`` to have it registered by the add-on's ``register()``, in that
order, and unregistered in reverse. An operator reads its properties into options, validates, calls a
library function, reports (``scope.ScopedOperation``).
"""

from . import analyze, clipboard, convert, export_check, findings, fix, rebake, simplify, smooth

_MODULES = (convert, rebake, findings, analyze, fix, clipboard, simplify, export_check, smooth)
