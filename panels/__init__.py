# SPDX-License-Identifier: GPL-3.0-or-later
"""The "Rotation" tab of the sidebar (N panel) of the 3D Viewport, the Graph Editor and the Dope Sheet,
and the findings drawn on the Timeline, the Dope Sheet and the Graph Editor.

Each panel module owns a ``classes`` tuple and its own ``register`` / ``unregister``; the add-on's
``register()`` registers them in the order of ``_MODULES`` (the order of the panels in the tab) and
unregisters them in reverse. ``common.panels_for_every_space`` makes each panel once per editor.
"""

from . import diagnose, inspect, operations, timeline
from . import cleanup, graph_overlay
from . import export

_MODULES = (inspect, diagnose, operations, cleanup, export, timeline, graph_overlay)
