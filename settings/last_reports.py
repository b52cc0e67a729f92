# SPDX-License-Identifier: GPL-3.0-or-later
"""The last report of each operation ("analyze", "convert", ...) in this session, for scripts and tests.

Undo does not touch this dict, so the panels never draw from it: they draw what
``shown_results.store_result`` and ``properties.store_analysis`` keep on the scene, which undo and redo
bring back with the curves. The reports describe the file they were made in: they are forgotten when
another file opens.
"""

import bpy
from bpy.app.handlers import persistent

LAST_REPORTS = {}


@persistent
def _forget_reports(_filepath=None):
    LAST_REPORTS.clear()


def register():
    if _forget_reports not in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.append(_forget_reports)


def unregister():
    if _forget_reports in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.remove(_forget_reports)
