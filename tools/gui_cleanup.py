# SPDX-License-Identifier: GPL-3.0-or-later
"""Pictures of the Clean Up panel before and after its operations, in a real Blender (not shipped).

Run it through the trixie GUI wrapper (Blender 4.3 under Xvfb), as tools/make_screenshots.sh runs
tools/gui_screenshots.py, whose helpers it uses:

    SIZE=1600x1400 bash ../shared/tools/trixie/blender-gui.sh run . tools/gui_cleanup.py OUT_DIR

It builds the demo rig with Mixamo's bone names (the result lines must fit with real names), opens the
3D Viewport's sidebar on the Rotation tab (at its default width) with the Clean Up panel open and takes a
picture. Then it runs Bake Visual (Step 1; the Arm, the Spine and the Head have a Limit Rotation
constraint), Simplify and Clean Up as their buttons do (with the panel's settings and an undo step
each), scrolls the sidebar to its end and takes another.

Writes into $GUI_OUT: cleanup_before.png, cleanup_after.png (the sidebar) and status.txt, with the
panel's texts after each operation ("TEXTS ...") and "DONE" at the end.
"""

import os
import sys
import traceback

import bpy

# Beside this script, or, as blender-gui.sh runs it (a copy, beside the add-on's copy), in src/tools/.
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [HERE, os.path.join(HERE, "src", "tools")]
try:
    import gui_screenshots as gui  # (the helpers; its own run is not started on import)
except ImportError:
    traceback.print_exc()
    bpy.ops.wm.quit_blender()  # rather than wait for GUI_TIMEOUT
    raise

state = gui.state  # gui.settle() moves this state on to its next step
#: Bake Visual first (a key every frame where a constraint shows): Simplify then has keys to remove (the
#: demo's own keys are few, and none of them can go at the panel's tolerance).
OPERATIONS = ("bake_visual", "simplify", "clean_up")
#: The demo's bones renamed as in a Mixamo rig: the result lines must fit with real bone names.
MIXAMO_NAMES = {"Spine": "mixamorig:Spine", "Arm": "mixamorig:LeftForeArm", "Head": "mixamorig:Head",
                "Tail": "mixamorig:RightUpLeg"}


def button_properties(name, settings):
    """The operator's properties as the Clean Up panel's button sets them."""
    if name == "bake_visual":
        return {"tolerance": settings.tolerance, "step": settings.bake_step,
                "clear_constraints": settings.bake_clear_constraints, "scope": settings.scope}
    return {"tolerance": settings.tolerance, "keep_selected": settings.keep_selected, "scope": settings.scope}


def record_texts(window, view3d, sidebar, when):
    texts = gui.panel_texts(window, view3d, sidebar).get("Clean Up", [])
    gui.status(f"TEXTS {when}: " + " | ".join(texts))


def run():
    try:
        return _run()
    except Exception:
        gui.status("error " + traceback.format_exc().replace("\n", " | "))
        bpy.ops.wm.quit_blender()
        return None


def _run():
    window, view3d = gui.area_of("VIEW_3D")
    sidebar = gui.region_of(view3d, "UI")
    step = state["step"]

    if step == "start":
        rig = gui.build_rig()
        for bone in rig.data.bones:  # names as long as a Mixamo rig's (the curves follow a rename)
            bone.name = MIXAMO_NAMES[bone.name]
        for name in ("Arm", "Head", "Spine"):  # something for Bake Visual to bake
            limit = rig.pose.bones[MIXAMO_NAMES[name]].constraints.new("LIMIT_ROTATION")
            limit.use_limit_y, limit.max_y, limit.owner_space = True, 1.2, "LOCAL"
        bpy.context.scene.rotation_doctor_cleanup.bake_step = 1
        gui.register_open(bpy.types.VIEW3D_PT_rotation_doctor_cleanup)
        view3d.spaces.active.show_region_ui = True
        state["step"] = "tab"
        return 0.5

    if step == "tab":
        if not gui.rotation_tab_shown(window, sidebar):
            return 0.3
        gui.status(f"sidebar {sidebar.width}x{sidebar.height} at UI scale {gui.prefs.view.ui_scale:g}")
        gui.scroll_sidebar(window, sidebar, 40)
        state["step"] = "before_settle"
        return 0.5

    if step == "before_settle":
        return gui.settle(window, view3d, "before_picture")

    if step == "before_picture":
        record_texts(window, view3d, sidebar, "before")
        gui.shoot(os.path.join(gui.OUT, "cleanup_before.png"), gui.screen_box(window, sidebar))
        state["todo"] = list(OPERATIONS)
        state["step"] = "operation"
        return 0.3

    if step == "operation":
        if not state["todo"]:
            gui.scroll_sidebar(window, sidebar, 40)  # the result boxes made the panel taller
            state["step"] = "after_settle"
            return 0.5
        name = state["todo"].pop(0)
        settings = bpy.context.scene.rotation_doctor_cleanup
        with bpy.context.temp_override(window=window, screen=window.screen, area=view3d,
                                       region=gui.region_of(view3d, "WINDOW")):
            result = getattr(bpy.ops.rotation_doctor, name)("EXEC_DEFAULT", True, **button_properties(name, settings))
        gui.check(f"{name}_ran", result == {"FINISHED"}, str(result))
        record_texts(window, view3d, sidebar, f"after {name}")
        return 1.0

    if step == "after_settle":
        return gui.settle(window, view3d, "after_picture")

    if step == "after_picture":
        gui.shoot(os.path.join(gui.OUT, "cleanup_after.png"), gui.screen_box(window, sidebar))
        return gui.finish()
    raise RuntimeError(f"unknown step {step}")


bpy.app.timers.register(run, first_interval=1.5)
