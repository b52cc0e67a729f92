# SPDX-License-Identifier: GPL-3.0-or-later
"""The "Rotation" tab of the 3D Viewport's sidebar (N panel).

Each panel module owns a ``classes`` tuple and its own ``register`` / ``unregister``; they are
registered in the order of ``_MODULES`` and unregistered in reverse.
"""

from . import inspect

_MODULES = (inspect,)


def register():
    for module in _MODULES:
        module.register()


def unregister():
    for module in reversed(_MODULES):
        module.unregister()
