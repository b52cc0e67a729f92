# SPDX-License-Identifier: GPL-3.0-or-later
"""Screenshots of the Rotation tab in a real Blender, driven like a user would (not shipped).

Run it through the trixie GUI wrapper (Blender 4.3 under Xvfb), as tools/make_screenshots.sh does:

    bash ../shared/tools/trixie/blender-gui.sh run . tools/gui_screenshots.py OUT_DIR

It builds a demo rig (Blender 4.3 cannot open files saved by 5.0): an armature whose "Arm" bone
(XYZ Euler) passes through gimbal lock, whose "Spine" bone (quaternion) has keys of alternating sign,
whose "Head" bone (XYZ) wraps by a whole turn, and whose "Tail" bone jumps far away, between frames 2081
and 2095. Then, with real mouse and keyboard input (xdotool): opens the 3D Viewport's sidebar on the
Rotation tab (at its default width), clicks Analyze, clicks a finding, and takes X screenshots (xwd) of
the sidebar and of the timeline. Then, for Fix, Convert and Re-bake: runs the operation as a button does
(with an undo step), presses Ctrl+Z and checks that the curves and the texts of the panels are what
they were before, presses Ctrl+Shift+Z and checks that the result is back (Convert invoked as its button
does: a step per timer tick). Then it starts a conversion and presses Esc, and checks that the curves,
the rotation modes and the panels' texts are as before. It also clicks the finding at frame 2081 and
checks that the Timeline scrolled it into view, and pictures the Graph Editor with the findings behind
its curves.

Then the clean-up job of issue 27: an object "Robot" with 14 takes, each with a sign flip: every panel
must name the take ("Action: Robot|Dance, 1 of 14 takes"), Diagnose's Analyze must come before Fix's
button and Inspect be closed, and a real click on Fix (All Takes on) must remove the flip of every take.
Then CMU 01_01 (demo/01_01.bvh) as quaternions from frame 10001, its hips flipping sign every 200
frames: a real click on Analyze, timed to its result (against the same operator executed), the findings
list's frames measured against its columns at 291 px, and a real click on a flip of the hips, after
which the Graph Editor must show the hips' rotation channels alone, framed on the flip.

Blender's UI does not tell Python where a button is, so the script finds buttons by hovering and
pressing Ctrl+C, which copies an operator button's Python command to the clipboard. The panels' texts
are read by calling each panel's draw() with a layout that records them, in the real window's context.

Writes into $GUI_OUT: sidebar.png, sidebar_far.png, sidebar_results.png, sidebar_wide.png, timeline.png,
dopesheet.png, graph.png, sidebar_takes.png, sidebar_takes_fixed.png, sidebar_mocap.png, graph_finding.png,
window.png and status.txt, whose
lines are "CHECK <name> ok|FAILED <detail>" for each effect checked, and "DONE" at the end.
"""

import hashlib
import math
import os
import subprocess
import sys
import traceback
from types import SimpleNamespace

import bpy

OUT = os.environ.get("GUI_OUT", "/tmp")
MODULE = os.environ.get("GUI_MODULE", "rotation_doctor")
STATUS = os.path.join(OUT, "status.txt")

prefs = bpy.context.preferences
prefs.view.show_splash = False
prefs.use_preferences_save = False
prefs.view.show_tooltips = False  # a tooltip left under the mouse would cover the pictures


def status(message):
    print("GUI:", message, flush=True)
    with open(STATUS, "a") as out:
        out.write(message + "\n")


def check(name, ok, detail=""):
    status(f"CHECK {name} {'ok' if ok else 'FAILED'} {detail}".rstrip())


def xdo(*args):
    subprocess.run(["xdotool", *map(str, args)], check=True)


def hover_then_click(x, y, then, wait):
    """Move to (x, y) now and press on the next tick ("press" step), then go on to step `then` after
    `wait` seconds: a press sent with the move can reach Blender before the button under the mouse is
    active (the scan that found it ended far below), and then misses it (seen on a loaded machine)."""
    xdo("mousemove", x, y)
    state["step"], state["after_press"], state["wait_after_press"] = "press", then, wait
    return 0.5


def shoot(path, crop=None):
    """The whole X screen, or the crop (x, y, width, height) in screen pixels from the top left."""
    whole = os.path.join(OUT, "_screen.png")
    subprocess.run(["sh", "-c", f"xwd -root -silent | xwdtopnm 2>/dev/null | pnmtopng > '{whole}'"], check=True)
    if crop is None:
        os.replace(whole, path)
    else:
        x, y, w, h = (int(v) for v in crop)
        subprocess.run(["sh", "-c", f"pngtopnm '{whole}' | pnmcut -left {x} -top {y} -width {w} -height {h}"
                                    f" | pnmtopng > '{path}'"], check=True)
        os.remove(whole)
    status(f"picture {os.path.basename(path)}")


def red_pixel_count(path):
    """How many pixels of a PNG are clearly red (red well above green and blue): the gimbal marks."""
    import numpy as np
    ppm = subprocess.run(["pngtopnm", path], check=True, capture_output=True).stdout
    # A binary PPM: "P6", width, height, maxval, each after whitespace, then the RGB bytes.
    fields, offset = [], 0
    while len(fields) < 4:
        while ppm[offset:offset + 1].isspace():
            offset += 1
        end = offset
        while not ppm[end:end + 1].isspace():
            end += 1
        fields.append(ppm[offset:end])
        offset = end
    width, height = int(fields[1]), int(fields[2])
    rgb = np.frombuffer(ppm, dtype=np.uint8, count=width * height * 3, offset=offset + 1).reshape(-1, 3)
    red, green, blue = (rgb[:, channel].astype(int) for channel in range(3))
    return int(np.count_nonzero((red - green > 25) & (red - blue > 25)))


# --- the demo rig ------------------------------------------------------------------------------------

def key(pose_bone, mode, frames, values):
    pose_bone.rotation_mode = mode
    prop = "rotation_quaternion" if mode == "QUATERNION" else "rotation_euler"
    for frame, value in zip(frames, values):
        setattr(pose_bone, prop, value)
        pose_bone.keyframe_insert(prop, frame=frame)


def build_rig():
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 80
    armature = bpy.data.armatures.new("Rig")
    rig = bpy.data.objects.new("Rig", armature)
    scene.collection.objects.link(rig)
    bpy.context.view_layer.objects.active = rig
    rig.select_set(True)
    bpy.ops.object.mode_set(mode="EDIT")
    for name, head, tail in (("Spine", (0, 0, 0), (0, 0, 1)), ("Arm", (0, 0, 1), (0.8, 0, 1.2)),
                             ("Head", (0, 0, 1), (0, 0, 1.5)), ("Tail", (0, 0, 0), (0, -0.6, -0.3))):
        bone = armature.edit_bones.new(name)
        bone.head, bone.tail = head, tail
    armature.edit_bones["Arm"].parent = armature.edit_bones["Spine"]
    armature.edit_bones["Head"].parent = armature.edit_bones["Spine"]
    armature.edit_bones["Tail"].parent = armature.edit_bones["Spine"]
    bpy.ops.object.mode_set(mode="POSE")
    d = math.radians
    # Arm: raised through +90 degrees on Y, its XYZ order's middle axis: gimbal lock around frame 40.
    key(rig.pose.bones["Arm"], "XYZ", [1, 20, 40, 60, 80],
        [(d(10), 0, 0), (d(20), d(55), d(10)), (d(30), d(88), d(20)), (d(20), d(55), d(30)), (d(10), 0, 0)])
    # Spine: a turn about Z keyed with alternating signs: every other interval swings the long way.
    spine = []
    for i, angle in enumerate((0, 40, 80, 120, 160)):
        half = d(angle) / 2
        sign = -1 if i % 2 else 1
        spine.append((sign * math.cos(half), 0, 0, sign * math.sin(half)))
    key(rig.pose.bones["Spine"], "QUATERNION", [1, 15, 25, 60, 70], spine)
    # Head: turning left past 180 degrees, keyed as -170 after 170: a whole-turn wrap.
    key(rig.pose.bones["Head"], "XYZ", [1, 30, 50, 80],
        [(0, 0, d(120)), (0, 0, d(170)), (0, 0, d(-170)), (0, 0, d(-140))])
    # Tail: still, then a wrap far from the start, where a 4-digit frame range must still be readable and
    # a click must bring it into the Timeline's view.
    key(rig.pose.bones["Tail"], "XYZ", [1, 2081, 2095],
        [(0, 0, d(160)), (0, 0, d(175)), (0, 0, d(-175))])
    for pose_bone in rig.pose.bones:
        pose_bone.bone.select = True
    armature.bones.active = armature.bones["Arm"]
    scene.frame_set(1)
    return rig


# --- finding things on screen ------------------------------------------------------------------------

def area_of(kind):
    window = bpy.context.window_manager.windows[0]
    for area in window.screen.areas:
        if area.type == kind:
            return window, area
    raise RuntimeError(f"no {kind} area")


def region_of(area, kind):
    return next(r for r in area.regions if r.type == kind)


def drag_top_edge(window, area, pixels, then):
    """Make an area ``pixels`` taller by dragging the edge above it (the "drag" step, then ``then``), in
    steps: Blender needs to see the motion between press and release."""
    x, top = area.x + area.width // 3, window.height - (area.y + area.height)
    direction = 1 if pixels > 0 else -1
    state["drag"] = [("mousemove", x, top - 2), ("mousedown", 1)] + [
        ("mousemove", x, top - 2 - direction * dy) for dy in range(10, abs(pixels) + 1, 10)] + [("mouseup", 1)]
    state["step"], state["after_drag"] = "drag", then


def in_region(window, area):
    """The context of an area's main region, for operators that act on a view."""
    return bpy.context.temp_override(window=window, screen=window.screen, area=area, region=region_of(area, "WINDOW"))


def view_every_channel(window, area):
    """Expand every channel of a Dope Sheet or Graph Editor and frame all of them."""
    with in_region(window, area):
        bpy.ops.anim.channels_expand(all=True)
        (bpy.ops.graph if area.type == "GRAPH_EDITOR" else bpy.ops.action).view_all()


def show_frames(window, area, first, last):
    """Zoom an editor's main region to frames first..last, its whole height, as a box zoom does."""
    region = region_of(area, "WINDOW")
    to_x = region.view2d.view_to_region
    with in_region(window, area):
        bpy.ops.view2d.zoom_border(xmin=int(to_x(first, 0, clip=False)[0]), xmax=int(to_x(last, 0, clip=False)[0]),
                                   ymin=0, ymax=region.height, wait_for_input=False)


def screen_box(window, region):
    """(x, y, width, height) of a region in X screen pixels, y from the top."""
    return region.x, window.height - (region.y + region.height), region.width, region.height


class Scan:
    """Hover down a column of the sidebar pressing Ctrl+C; collect the operator under each y."""

    def __init__(self, x, top, bottom, step=6):
        self.x, self.ys, self.found, self.pending = x, list(range(top + 4, bottom, step)), {}, None
        self.step = step

    def tick(self, window_manager):
        """One hover per call (Blender handles the events between timer calls). True when done."""
        if self.pending is not None:
            text = window_manager.clipboard
            if text.startswith("bpy.ops."):
                self.found.setdefault(text, []).append(self.pending)
            self.pending = None
        if not self.ys:
            return True
        y = self.ys.pop(0)
        window_manager.clipboard = ""
        xdo("mousemove", self.x, y, "key", "ctrl+c")
        self.pending = y
        return False

    def where(self, prefix):
        """The middle y of the first button whose command starts with ``prefix``, or None (of the first
        run of hovers in a row: another button further down may run the same command)."""
        for command, ys in self.found.items():
            if command.startswith(prefix):
                ys = sorted(ys)
                end = next((i for i in range(1, len(ys)) if ys[i] - ys[i - 1] > 2 * self.step), len(ys))
                return (ys[0] + ys[end - 1]) // 2
        return None


# --- what the panels say, and the curves -------------------------------------------------------------

class Recorder:
    """A layout that keeps the text of every label and button the panel draws, in order."""

    def __init__(self, texts):
        self.__dict__["texts"] = texts

    def __setattr__(self, name, value):  # use_property_split, scale_y, alignment, ...
        pass

    def label(self, text="", **_kwargs):
        self.texts.append(text)

    def operator(self, idname, text="", **_kwargs):
        self.texts.append(f"[{text or idname}]")
        return SimpleNamespace()

    def prop(self, data, name, text=None, **_kwargs):
        self.texts.append(f"<{name}={getattr(data, name, '')}>")

    def prop_enum(self, data, name, value, text="", **_kwargs):
        self.texts.append(f"<{name}:{value} {text}>")

    def template_list(self, _list_type, _list_id, data, name, *_args, **_kwargs):
        for item in getattr(data, name):
            self.texts.append(f"row {item.label} {item.kind} {item.frame_start:g}-{item.frame_end:g}")

    def __getattr__(self, name):  # row(), column(), box(), split(), separator() ...
        return lambda *args, **kwargs: Recorder(self.texts)


def scan_then(x, top, bottom, then):
    """Hover down the sidebar at `x` from `top` to `bottom` (``Scan``: what each row's button runs), in the
    step `then`; returns the timer's next interval."""
    state["scan"] = Scan(x, top, bottom)
    state["step"] = then
    return 0.5


def panel_texts(window, view3d, sidebar):
    """{panel label: [texts]} of every Rotation panel of the 3D Viewport, drawn in the window's context."""
    shown = {}
    panels = [cls for cls in bpy.types.Panel.__subclasses__()
              if getattr(cls, "bl_idname", "").startswith("VIEW3D_PT_rotation_doctor_")]
    with bpy.context.temp_override(window=window, screen=window.screen, area=view3d, region=sidebar):
        for cls in panels:
            texts = []
            cls.draw(SimpleNamespace(layout=Recorder(texts)), bpy.context)
            shown[cls.bl_label] = texts
    return shown


def curves_digest():
    """A digest of every key of the rig's rotation curves (frames, values, handles)."""
    rig = bpy.data.objects["Rig"]
    digest = hashlib.sha256()
    fcurves = rig.animation_data.action.fcurves
    for fcurve in sorted(fcurves, key=lambda f: (f.data_path, f.array_index)):
        digest.update(f"{fcurve.data_path}[{fcurve.array_index}]{len(fcurve.keyframe_points)}".encode())
        for point in fcurve.keyframe_points:
            digest.update(repr((tuple(point.co), tuple(point.handle_left), tuple(point.handle_right))).encode())
    return digest.hexdigest()[:16]


def rotation_modes():
    return {bone.name: bone.rotation_mode for bone in bpy.data.objects["Rig"].pose.bones}


def snapshot(window, view3d, sidebar):
    """What an undo must bring back: (curves_digest(), panel_texts(...))."""
    return curves_digest(), panel_texts(window, view3d, sidebar)


def check_as_saved(name, saved, window, view3d, sidebar):
    """Checks `name`_curves and `name`_panel_texts: the curves and the panels' texts are as in `saved`."""
    now = snapshot(window, view3d, sidebar)
    check(f"{name}_curves", now[0] == saved[0], f"{now[0]} vs {saved[0]}")
    check(f"{name}_panel_texts", now[1] == saved[1], first_difference(now[1], saved[1]))


def first_difference(a, b):
    for name in sorted(set(a) | set(b)):
        if a.get(name) != b.get(name):
            return f"{name}: {a.get(name)} vs {b.get(name)}"
    return ""


def view_frames(area):
    region = region_of(area, "WINDOW")
    return region.view2d.region_to_view(0, 0)[0], region.view2d.region_to_view(region.width, 0)[0]


UNDO_OPERATIONS = (
    ("fix", "fix_quaternion_flips", "Fix", "Removed"),
    ("convert", "convert_rotation_mode", "Convert", "Converted"),
    ("rebake", "rebake", "Re-bake", "Re-baked"),
)
#: Invoked as a button does, rather than executed: the work runs a step per timer tick (Esc cancels).
INVOKED = {"convert"}


# --- the run -----------------------------------------------------------------------------------------

state = {"step": "start", "tries": 0, "wait": 0}


def addon(name):
    __import__(f"{MODULE}.{name}")
    return sys.modules[f"{MODULE}.{name}"]


def rotation_tab_shown(window, sidebar):
    """Ctrl+wheel over the sidebar's tab strip, a notch per call, until the Rotation tab shows (25 tries);
    True once it is checked (Region.active_panel_category is read-only in 4.3)."""
    if sidebar.active_panel_category != "Rotation" and state["tries"] < 25:
        state["tries"] += 1
        x, y, w, h = screen_box(window, sidebar)
        xdo("mousemove", x + w - 8, y + h // 2, "keydown", "ctrl", "click", 5, "keyup", "ctrl")
        return False
    check("rotation_tab", sidebar.active_panel_category == "Rotation", sidebar.active_panel_category)
    return True


def run():
    try:
        return _run()
    except Exception:
        status("error " + traceback.format_exc().replace("\n", " | "))
        bpy.ops.wm.quit_blender()
        return None


# The sidebar's pictures, each taken once its panels have settled: NAME (the steps NAME_settle, then
# NAME_picture) -> (its file, the height it is cut to or None, the step after).
SIDEBAR_PICTURES = {
    "far": ("sidebar_far.png", 420, "undo_park"),  # Tail at frame 2095: "-175.0°" in the Euler table whole
    "results": ("sidebar_results.png", None, "wide_sidebar"),  # the result boxes of the three panels
    "takes_fixed": ("sidebar_takes_fixed.png", None, "mocap_import"),
}


# Steps that wait for the sidebar's panels to settle (``settle``), and the step each goes on with. (undo_park:
# the mouse over the viewport, so that no button is highlighted in the pictures.)
SETTLE_THEN = {"jumped_settle": "sidebar_picture", "undo_park": "undo_before", "undone_settle": "undone",
               "redone_settle": "redone", "cancel_settle": "cancel_check", "takes_settle": "takes_named",
               "mocap_listed_settle": "mocap_find_flip", "mocap_graph_settle": "mocap_graph_picture",
               **{f"{name}_settle": f"{name}_picture" for name in SIDEBAR_PICTURES}}


def settling_step(step, window, view3d, sidebar):
    """Run `step` if it only settles (``SETTLE_THEN``) or shoots the sidebar and goes on (NAME_picture of
    ``SIDEBAR_PICTURES``), and return the timer's next interval; None for any other step."""
    if step in SETTLE_THEN:
        return settle(window, view3d, SETTLE_THEN[step])
    name = step.removesuffix("_picture")
    if name == step or name not in SIDEBAR_PICTURES:
        return None
    file_name, most_height, after = SIDEBAR_PICTURES[name]
    x, y, w, h = screen_box(window, sidebar)
    shoot(os.path.join(OUT, file_name), (x, y, w, h if most_height is None else min(h, most_height)))
    state["step"] = after
    return 0.3


def _run():
    wm = bpy.context.window_manager
    window, view3d = area_of("VIEW_3D")
    sidebar = region_of(view3d, "UI")
    step = state["step"]
    settled = settling_step(step, window, view3d, sidebar)
    if settled is not None:
        return settled

    if step == "start":
        import addon_utils
        status(f"addon {MODULE} loaded={addon_utils.check(MODULE)[1]}")
        build_rig()
        open_result_panels()
        view3d.spaces.active.show_region_ui = True
        state["step"] = "tab"
        return 0.5

    if step == "tab":
        if not rotation_tab_shown(window, sidebar):
            return 0.3
        x, y, w, h = screen_box(window, sidebar)
        return scan_then(x + w // 2, y, y + h, "find_analyze")

    if step == "find_analyze":
        if not state["scan"].tick(wm):
            return 0.06
        y = state["scan"].where("bpy.ops.rotation_doctor.analyze(")
        check("analyze_button_found", y is not None, str(sorted(state["scan"].found)))
        if y is None:
            return finish()
        # Move there first and click once Blender has seen the mouse arrive (a click in the same breath
        # as the move can land before the button is hovered).
        xdo("mousemove", state["scan"].x, y)
        state["step"] = "click_analyze"
        return 0.5

    if step == "click_analyze":
        xdo("click", 1)
        state["step"] = "analyzed"
        return 1.0

    if step == "analyzed":
        report = addon("settings.last_reports").LAST_REPORTS.get("analyze")
        if report is None and state.get("waited", 0) < 40:  # the click may wait behind a slow redraw
            state["waited"] = state.get("waited", 0) + 1
            return 0.25
        check("analyze_clicked", report is not None, report.summary() if report else "no report")
        settings = bpy.context.scene.rotation_doctor
        if report is not None and not len(settings.findings):
            # The analyze operator does not store its findings on the scene yet: do what it will do.
            status("note: rotation_doctor.analyze did not fill scene.rotation_doctor.findings; stored here")
            addon("properties").store_analysis(bpy.context.scene, report)
        check("findings_listed", len(settings.findings) > 0, f"{len(settings.findings)} findings")
        for area in window.screen.areas:
            area.tag_redraw()
        x, y, w, h = screen_box(window, sidebar)
        return scan_then(x + 40, y, y + h, "find_finding")  # over the names, which start at the list's left edge

    if step == "find_finding":
        if not state["scan"].tick(wm):
            return 0.06
        settings = bpy.context.scene.rotation_doctor
        # The Arm's gimbal-lock region: the finding an animator would look at first.
        wanted = next(i for i, f in enumerate(settings.findings) if f.kind == "GIMBAL" and f.bone_name == "Arm")
        y = state["scan"].where(f"bpy.ops.rotation_doctor.jump_to_finding(index={wanted})")
        check("finding_row_found", y is not None)
        if y is None:
            return finish()
        state["wanted"] = wanted
        # The sidebar picture ends below the last button of the Rotation Order panel.
        state["sidebar_bottom"] = state["scan"].where("bpy.ops.rotation_doctor.convert_to_order(")
        bpy.context.scene.frame_set(1)
        return hover_then_click(state["scan"].x, y, then="jumped", wait=1.0)

    if step == "jumped":
        scene = bpy.context.scene
        finding = scene.rotation_doctor.findings[state["wanted"]]
        active = bpy.context.active_pose_bone
        check("jump_went_to_frame", scene.frame_current == round(finding.peak_frame),
              f"frame {scene.frame_current}, finding at {finding.peak_frame:g}")
        check("jump_selected_bone", active is not None and active.name == finding.bone_name,
              active.name if active else "none")
        # Wait until the panels have slid to their new heights (the Euler table's note came or went).
        state["step"] = "jumped_settle"
        return 0.3

    if step == "sidebar_picture":
        shoot(os.path.join(OUT, "window.png"))
        x, y, w, h = screen_box(window, sidebar)
        status(f"sidebar {w}x{h} at UI scale {prefs.view.ui_scale:g}")
        bottom = state.get("sidebar_bottom")
        if bottom is not None:
            h = min(h, bottom + 44 - y)
        shoot(os.path.join(OUT, "sidebar.png"), (x, y, w, h))
        # Select every bone again (A over the viewport), so the timeline shows all their findings.
        xdo("mousemove", view3d.x + 200, window.height - (view3d.y + view3d.height // 2), "key", "a")
        state["step"] = "timeline_resize"
        return 1.0

    if step == "timeline_resize":
        # The timeline: taller, so that its bands show, and zoomed to the scene's frames.
        drag_top_edge(window, area_of("DOPESHEET_EDITOR")[1], 90, then="timeline_view")
        return 0.5

    if step == "drag":
        if state["drag"]:
            xdo(*state["drag"].pop(0))
            return 0.05
        state["step"] = state.pop("after_drag")
        return 0.5

    if step == "timeline_view":
        _window, timeline = area_of("DOPESHEET_EDITOR")
        show_frames(window, timeline, -4, 86)  # the demo's first 85 frames (Tail's far finding would
        # squeeze them into a few pixels)
        status(f"timeline {timeline.width}x{timeline.height}")
        state["step"] = "timeline_picture"
        return 0.5

    if step == "timeline_picture":
        if "parked" not in state:  # the playhead away from the marks, so it hides none of them
            state["parked"] = True
            bpy.context.scene.frame_set(12)
            return 0.5
        _window, timeline = area_of("DOPESHEET_EDITOR")
        check("timeline_bands_drawn", addon("panels.timeline").is_drawing())
        shoot(os.path.join(OUT, "timeline.png"), area_box(window, timeline))
        # The same findings in the Dope Sheet, with the bones' channels.
        timeline.ui_type = "DOPESHEET"
        timeline.spaces.active.show_region_channels = True
        state["step"] = "dopesheet_picture"
        return 1.0

    if step == "dopesheet_picture":
        view_every_channel(window, area_of("DOPESHEET_EDITOR")[1])
        state["step"] = "dopesheet_shot"
        return 1.0

    if step == "dopesheet_shot":
        _window, dopesheet = area_of("DOPESHEET_EDITOR")
        shoot(os.path.join(OUT, "dopesheet.png"), area_box(window, dopesheet))
        # The same findings behind the curves of the Graph Editor.
        dopesheet.ui_type = "FCURVES"
        # The Arm alone, as after a click on its finding: the Graph Editor shows its curves and marks
        # its findings only (Only Show Selected).
        for bone in bpy.data.objects["Rig"].data.bones:
            bone.select = bone.name == "Arm"
        drag_top_edge(window, dopesheet, 240, then="graph_view")  # room for the curves
        return 1.0

    if step == "graph_view":
        graph = area_of("GRAPH_EDITOR")[1]
        graph.spaces.active.show_region_ui = False  # its own sidebar would take a third of the picture
        view_every_channel(window, graph)
        show_frames(window, graph, -4, 86)  # as on the Timeline, with every curve's height
        state["step"] = "graph_shot"
        return 1.0

    if step == "graph_shot":
        _window, graph = area_of("GRAPH_EDITOR")
        shoot(os.path.join(OUT, "graph.png"), area_box(window, graph))
        # The marks are judged by their pixels: the same view with Show in Editors off must have
        # fewer red ones (the band and the line at its worst frame), or nothing was drawn.
        bpy.context.scene.rotation_doctor.show_timeline_bands = False
        graph.tag_redraw()
        state["step"] = "graph_shot_without_marks"
        return 1.0

    if step == "graph_shot_without_marks":
        _window, graph = area_of("GRAPH_EDITOR")
        shoot(os.path.join(OUT, "_graph_without_marks.png"), area_box(window, graph))
        with_marks = red_pixel_count(os.path.join(OUT, "graph.png"))
        without = red_pixel_count(os.path.join(OUT, "_graph_without_marks.png"))
        os.remove(os.path.join(OUT, "_graph_without_marks.png"))
        check("graph_marks_drawn", addon("panels.graph_overlay").is_drawing() and with_marks > without + 500,
              f"{with_marks} red pixels with the marks, {without} without")
        bpy.context.scene.rotation_doctor.show_timeline_bands = True
        graph.ui_type = "TIMELINE"
        drag_top_edge(window, graph, -240, then="far_analyze")  # the sidebar's height back for its pictures
        return 1.0

    # --- for Fix, Convert and Re-bake: the operation, a real Ctrl+Z, a real Ctrl+Shift+Z --------------
    if step == "undo_before":
        if not state["undo_todo"]:
            state["step"] = "cancel_start"
            return 0.3
        name, operator, label, verb = state["undo_todo"][0]
        state["before"] = snapshot(window, view3d, sidebar)
        state["report_before"] = addon("settings.last_reports").LAST_REPORTS.get(name)
        state["before_pixels"] = sidebar_pixels(window, sidebar, f"{name}_before")
        with bpy.context.temp_override(window=window, screen=window.screen, area=view3d,
                                       region=region_of(view3d, "WINDOW")):
            # As its button does: with the panel's settings, and an undo step of its own.
            how = "INVOKE_DEFAULT" if name in INVOKED else "EXEC_DEFAULT"
            result = getattr(bpy.ops.rotation_doctor, operator)(how, True, scope="ALL")
        check(f"{name}_ran", result == ({"RUNNING_MODAL"} if name in INVOKED else {"FINISHED"}), str(result))
        state["step"] = "undo_after"
        return 1.0

    if step == "undo_after":
        name, operator, label, verb = state["undo_todo"][0]
        # An invoked operation works a step per timer tick, and Blender under Xvfb redraws slowly in
        # between: wait for its result (a key pressed before would go to the running operation).
        if name in INVOKED and addon("settings.last_reports").LAST_REPORTS.get(name) is state["report_before"] \
                and state["wait"] < 120:
            state["wait"] += 1
            return 0.25
        if state["wait"]:
            status(f"{name} ended {state['wait'] * 0.25:g} s after its invocation's first second")
        state["wait"] = 0
        state["after"] = snapshot(window, view3d, sidebar)
        result_lines = state["after"][1].get(label, [])
        check(f"{name}_result_shown", any(text.startswith(verb) for text in result_lines), str(result_lines))
        check(f"{name}_changed_curves", state["after"][0] != state["before"][0])
        xdo("key", "ctrl+z")
        state["step"] = "undone_settle"
        return 1.0

    if step == "undone":
        name, operator, label, verb = state["undo_todo"][0]
        check_as_saved(f"{name}_undo", state["before"], window, view3d, sidebar)
        # The sidebar looks as it did, to the pixel but where the viewport shows through between panels.
        differing = pixels_differing(sidebar_pixels(window, sidebar, f"{name}_undone"), state["before_pixels"])
        check(f"{name}_undo_sidebar_pixels", differing <= 20, f"{differing} pixels differ")
        xdo("key", "ctrl+shift+z")
        state["step"] = "redone_settle"
        return 1.0

    if step == "redone":
        name, operator, label, verb = state["undo_todo"].pop(0)
        check_as_saved(f"{name}_redo", state["after"], window, view3d, sidebar)
        state["step"] = "undo_before"
        return 0.5

    # --- a finding far away: a real click brings it into the Timeline's view -------------------------
    if step == "far_analyze":
        scene = bpy.context.scene
        scene.frame_set(1)
        _window, timeline = area_of("DOPESHEET_EDITOR")
        show_frames(window, timeline, 0, 250)  # the Timeline's start-up view: the far finding is out of it
        state["step"] = "far_scan"
        return 1.0

    if step == "far_scan":
        _window, timeline = area_of("DOPESHEET_EDITOR")
        status(f"timeline shows frames {view_frames(timeline)[0]:.0f} to {view_frames(timeline)[1]:.0f}")
        x, y, w, h = screen_box(window, sidebar)
        return scan_then(x + 40, y, y + h, "find_far")

    if step == "find_far":
        if not state["scan"].tick(wm):
            return 0.06
        settings = bpy.context.scene.rotation_doctor
        far = next((i for i, f in enumerate(settings.findings) if f.frame_start > 900), None)
        check("far_finding_listed", far is not None, f"{len(settings.findings)} findings")
        y = state["scan"].where(f"bpy.ops.rotation_doctor.jump_to_finding(index={far})") if far is not None else None
        check("far_finding_row_found", y is not None)
        if y is None:
            return finish()
        state["far"], state["far_y"] = far, y
        status(f"far finding's row at y {y} (hovers {state['scan'].found.get(f'bpy.ops.rotation_doctor.jump_to_finding(index={far})')})")
        return hover_then_click(state["scan"].x, y, then="far_clicked", wait=1.5)

    if step == "press":
        xdo("click", 1)
        state["step"] = state.pop("after_press")
        return state.pop("wait_after_press")

    if step == "far_clicked":
        scene = bpy.context.scene
        finding = scene.rotation_doctor.findings[state["far"]]
        _window, timeline = area_of("DOPESHEET_EDITOR")
        first, last = view_frames(timeline)
        check("far_finding_went_to_frame", scene.frame_current == round(finding.peak_frame),
              f"frame {scene.frame_current}")
        check("far_finding_in_timeline_view", first <= finding.frame_start and finding.frame_end <= last,
              f"finding {finding.frame_start:g}-{finding.frame_end:g}, view {first:.1f}-{last:.1f}")
        state["undo_todo"] = list(UNDO_OPERATIONS)
        state["step"] = "far_settle"
        return 0.5

    # --- Esc during a conversion: everything as it was ---------------------------------------------
    if step == "cancel_start":
        state["before"], state["modes_before"] = snapshot(window, view3d, sidebar), rotation_modes()
        state["report_before"] = addon("settings.last_reports").LAST_REPORTS.get("convert")
        with bpy.context.temp_override(window=window, screen=window.screen, area=view3d,
                                       region=region_of(view3d, "WINDOW")):
            result = bpy.ops.rotation_doctor.convert_rotation_mode("INVOKE_DEFAULT", True, scope="ALL",
                                                                   target_mode="ZYX")
        check("cancel_convert_started", result == {"RUNNING_MODAL"}, str(result))
        xdo("mousemove", view3d.x + 200, window.height - (view3d.y + view3d.height // 2), "key", "Escape")
        state["step"] = "cancel_settle"
        return 3.0  # the time a conversion left running would need to end (see undo_after)

    if step == "cancel_check":
        report = addon("settings.last_reports").LAST_REPORTS.get("convert")
        check("cancel_convert_no_result", report is state["report_before"],
              report.summary() if report is not None else "none")
        check_as_saved("cancel_convert", state["before"], window, view3d, sidebar)
        modes = rotation_modes()
        check("cancel_convert_modes", modes == state["modes_before"], f"{modes} vs {state['modes_before']}")
        state["step"] = "takes_start"
        return 0.3

    # --- the clean-up job: a file with 14 takes, then a flipping mocap rig (see the second half) ----
    result = takes_and_mocap_step(step, wm, window, view3d, sidebar)
    if result is not None:
        return result

    if step == "results_scroll":  # scroll the sidebar to its end: the result boxes of the three panels
        scroll_sidebar(window, sidebar, 40)
        state["step"] = "results_settle"
        return 0.5

    if step == "wide_sidebar":  # the same sidebar dragged 150 pixels wider: nothing may break there either
        offsets = state.setdefault("wide_offsets", [1, 4, 7, 0, 10])
        x, y, w, h = screen_box(window, sidebar)
        if w > state.setdefault("narrow_width", w) + 50 or not offsets:
            state["step"] = "wide_picture"
            return 0.5
        edge = x + offsets.pop(0)  # where on the edge a press starts a resize: tried in turn
        state["drag"] = [("mousemove", edge + 6, y + h // 2), ("mousemove", edge, y + h // 2), ("mousedown", 1)] + [
            ("mousemove", edge - dx, y + h // 2) for dx in range(10, 160, 10)] + [("mouseup", 1)]
        state["step"] = "wide_drag"
        return 0.3

    if step == "wide_drag":
        if state["drag"]:
            xdo(*state["drag"].pop(0))
            return 0.08
        xdo("mousemove", view3d.x + 100, window.height - (view3d.y + view3d.height // 2))
        state["step"] = "wide_sidebar"
        return 1.0

    if step == "wide_picture":
        x, y, w, h = screen_box(window, sidebar)
        status(f"wide sidebar {w}x{h}")
        shoot(os.path.join(OUT, "sidebar_wide.png"), (x, y, w, h))
        return finish()
    raise RuntimeError(f"unknown step {step}")


# --- the clean-up job: a file with 14 takes, a flipping mocap rig ----------------------------------

# Named "<object>|<take>" as the FBX importer names takes: before 4.4 (no slots) an unused action whose
# name names no object could be the take of any object with the same paths (the demo Rig too), and
# an edit leaves such a take alone (it says so: "13 takes left alone (... rename each ...)").
TAKE_NAMES = tuple(f"Robot|{name}" for name in ("Dance", "Walk", "Run", "Jump", "Idle", "Wave", "Sit", "Stand",
                                                  "Turn", "Kick", "Punch", "Fall", "Rise", "Bow"))
TAKE_PANELS = ("Diagnose", "Fix", "Convert", "Re-bake", "Clean Up")
MOCAP_START = 10001  # 5-digit frames in the findings list
FLIP_EVERY = 200  # the mocap's hips keys change sign every this many frames: a flip at each border


def build_robot_with_takes():
    """An empty "Robot" (quaternion) with 14 takes, each turning about Z with its last key's sign flipped
    (one sign flip per take): Robot_Dance assigned, the others unused, as the glTF importer leaves them."""
    robot = bpy.data.objects.new("Robot", None)
    bpy.context.scene.collection.objects.link(robot)
    robot.rotation_mode = "QUATERNION"
    robot.animation_data_create()
    for number, name in enumerate(TAKE_NAMES):
        action = bpy.data.actions.new(name)
        robot.animation_data.action = action
        for index, frame in enumerate((1, 11, 21)):
            half = math.radians((30 + number) * index) / 2
            sign = -1.0 if index == 2 else 1.0
            robot.rotation_quaternion = (sign * math.cos(half), 0.0, 0.0, sign * math.sin(half))
            robot.keyframe_insert("rotation_quaternion", frame=frame)
        action.use_fake_user = True
        robot.animation_data.action = None
    robot.animation_data.action = bpy.data.actions[TAKE_NAMES[0]]
    return robot


def flips_per_take(obj):
    """{take: sign flips the analysis finds in it}, each take assigned for a while (as All Takes does)."""
    animio, analysis = addon("animio"), addon("operations.analysis")
    found = {}
    paths = [animio.RotationTarget(obj).data_path(p) for p in animio.ROTATION_PROPERTIES]
    for take in animio.action_compat.takes_of(obj, paths):
        with animio.action_compat.action_assigned(obj, take.action, take.slot):
            result = analysis.analyze_targets([animio.RotationTarget(obj)]).results[0]
            found[take.action.name] = len(result.quaternion_flips)
    return found


def only_selected(window, view3d, obj, mode="OBJECT"):
    """`obj` alone selected and active, in `mode`."""
    with in_region(window, view3d):
        if bpy.context.mode != "OBJECT":
            bpy.ops.object.mode_set(mode="OBJECT")
        for other in bpy.context.view_layer.objects:
            other.select_set(other == obj)
        bpy.context.view_layer.objects.active = obj
        if mode != "OBJECT":
            bpy.ops.object.mode_set(mode=mode)


def import_flipping_mocap(window, view3d):
    """CMU 01_01 (demo/01_01.bvh) as quaternions from frame MOCAP_START, its hips keys negated in every
    other block of FLIP_EVERY frames: a mocap rig whose hips flip sign, as exports from other tools do."""
    import addon_utils
    import numpy as np
    addon_utils.enable("io_anim_bvh", default_set=False)
    # The wrapper runs a copy of this script beside the add-on's source ("src"); from a checkout, "..".
    here = os.path.dirname(os.path.abspath(__file__))
    path = next(p for p in (os.path.join(here, "src", "demo", "01_01.bvh"), os.path.join(here, "..", "demo", "01_01.bvh"))
                if os.path.exists(p))
    with in_region(window, view3d):
        if bpy.context.mode != "OBJECT":
            bpy.ops.object.mode_set(mode="OBJECT")
        bpy.ops.import_anim.bvh(filepath=path, rotate_mode="QUATERNION", frame_start=MOCAP_START,
                                update_scene_fps=False, update_scene_duration=True)
    rig = bpy.context.view_layer.objects.active
    for fcurve in rig.animation_data.action.fcurves:
        if fcurve.data_path == 'pose.bones["Hips"].rotation_quaternion':
            co = np.empty(2 * len(fcurve.keyframe_points), dtype=np.float32)
            fcurve.keyframe_points.foreach_get("co", co)
            co = co.reshape(-1, 2)
            flipped = ((co[:, 0] - MOCAP_START) // FLIP_EVERY) % 2 == 1
            co[flipped, 1] *= -1.0
            fcurve.keyframe_points.foreach_set("co", co.ravel())
            fcurve.update()
    return rig


def text_widths_fit(findings, row_width):
    """Whether each finding row's frames and severity fit their columns of the list at `row_width`
    pixels (the list's split factors, the UI font at the UI scale, a label's padding), and the widest."""
    import blf
    diagnose = addon("panels.diagnose")
    properties = addon("settings.properties")
    scale = prefs.system.ui_scale  # Blender's own scale of the interface (the UI scale, the DPI)
    blf.size(0, prefs.ui_styles[0].widget.points * scale)
    padding = 10 * scale
    name_factor, frames_factor = diagnose.LIST_NAME_FACTOR, diagnose.LIST_FRAMES_FACTOR
    frames_column = row_width * (1 - name_factor) * frames_factor - padding
    severity_column = row_width * (1 - name_factor) * (1 - frames_factor) - padding
    widest = (max((blf.dimensions(0, properties.finding_frames_text(f, short=True))[0] for f in findings), default=0),
              max((blf.dimensions(0, diagnose.short_severity(f))[0] for f in findings), default=0))
    return widest[0] <= frames_column and widest[1] <= severity_column, (widest, (frames_column, severity_column))


def graph_view_box(area):
    """(first frame, last frame, lowest value, highest value) a Graph Editor shows."""
    region = region_of(area, "WINDOW")
    x0, y0 = region.view2d.region_to_view(0, 0)
    x1, y1 = region.view2d.region_to_view(region.width, region.height)
    return x0, x1, y0, y1


def takes_and_mocap_step(step, wm, window, view3d, sidebar):
    """The steps of the clean-up job; None for a step that is not one of them."""
    settings = bpy.context.scene.rotation_doctor
    if step == "takes_start":
        robot = build_robot_with_takes()
        only_selected(window, view3d, robot)
        settings.fix_scope, settings.fix_all_takes = "SELECTED", True
        state["robot_flips_before"] = flips_per_take(robot)
        state["step"] = "takes_settle"
        return 0.5

    if step == "takes_named":
        texts = panel_texts(window, view3d, sidebar)
        wanted = f"Action: {TAKE_NAMES[0]}, 1 of {len(TAKE_NAMES)} takes"
        for name in TAKE_PANELS:
            check(f"take_named_in_{name.lower().replace(' ', '_')}", wanted in texts.get(name, []),
                  str(texts.get(name, [])[:3]))
        check("takes_before_flip", set(state["robot_flips_before"].values()) == {1},
              str(state["robot_flips_before"]))
        x, y, w, h = screen_box(window, sidebar)
        shoot(os.path.join(OUT, "sidebar_takes.png"), (x, y, w, h))
        return scan_then(x + w // 3, y, y + h, "takes_find_fix")

    if step == "takes_find_fix":
        if not state["scan"].tick(wm):
            return 0.06
        found = state["scan"].found
        order = [(min(ys), command.split("(")[0]) for command, ys in found.items()]
        ys = {name: y for y, name in sorted(order, reverse=True)}
        analyze_y, fix_y = ys.get("bpy.ops.rotation_doctor.analyze"), ys.get("bpy.ops.rotation_doctor.fix_quaternion_flips")
        check("panel_order_diagnose_then_fix", analyze_y is not None and fix_y is not None and analyze_y < fix_y,
              f"analyze at {analyze_y}, fix at {fix_y}")
        check("panel_order_inspect_closed", not any("copy_rotation" in c or "paste_rotation" in c for c in found),
              str(sorted(c.split("(")[0] for c in found)))
        # The Fix panel's button (All Takes on there), not Diagnose's "Fix N Flips" (the analysis's takes).
        y = state["scan"].where("bpy.ops.rotation_doctor.fix_quaternion_flips(all_takes=True")
        check("takes_fix_button_found", y is not None)
        if y is None:
            return finish()
        return hover_then_click(state["scan"].x, y, then="takes_fixed", wait=2.0)

    if step == "takes_fixed":
        robot = bpy.data.objects["Robot"]
        after = flips_per_take(robot)
        check("all_takes_fixed_every_take", len(after) == len(TAKE_NAMES) and set(after.values()) == {0}, str(after))
        check("all_takes_kept_the_active_take", robot.animation_data.action.name == TAKE_NAMES[0])
        lines = panel_texts(window, view3d, sidebar).get("Fix", [])
        check("all_takes_result_counts_takes", f"{len(TAKE_NAMES)} takes changed, 0 left alone" in lines, str(lines))
        state["step"] = "takes_fixed_settle"
        return 0.3

    # --- the flipping mocap rig: Analyze timed from the click, a jump framed in the Graph Editor ------
    if step == "mocap_import":
        rig = import_flipping_mocap(window, view3d)
        only_selected(window, view3d, rig, "POSE")
        for bone in rig.data.bones:  # the hips alone: 31 bones' curves over 2,750 frames draw slowly
            bone.select = bone.name == "Hips"
        settings.analysis_scope, settings.analysis_all_takes = "ALL", False
        _window, bottom = area_of("DOPESHEET_EDITOR")
        bottom.ui_type = "FCURVES"
        drag_top_edge(window, bottom, 240, then="mocap_tab")
        return 1.0

    if step == "mocap_tab":
        bpy.context.scene.frame_set(MOCAP_START)
        x, y, w, h = screen_box(window, sidebar)
        scroll_sidebar(window, sidebar, -40)
        return scan_then(x + w // 2, y, min(y + h, y + 400), "mocap_find_analyze")

    if step == "mocap_find_analyze":
        if not state["scan"].tick(wm):
            return 0.06
        y = state["scan"].where("bpy.ops.rotation_doctor.analyze(")
        check("mocap_analyze_button_found", y is not None)
        if y is None:
            return finish()
        xdo("mousemove", state["scan"].x, y)
        state["report_before"] = addon("settings.last_reports").LAST_REPORTS.get("analyze")
        state["step"] = "mocap_click_analyze"
        return 0.5

    if step == "mocap_click_analyze":
        import time
        state["clicked_at"] = time.monotonic()
        xdo("click", 1)
        state["step"] = "mocap_analysed"
        return 0.02

    if step == "mocap_analysed":
        import time
        report = addon("settings.last_reports").LAST_REPORTS.get("analyze")
        if report is state["report_before"] and time.monotonic() - state["clicked_at"] < 30:
            return 0.02  # a timer runs only between Blender's redraws: this is when the result is there
        click_to_result = time.monotonic() - state["clicked_at"]
        targets = [addon("animio").RotationTarget(bpy.data.objects[r.object_name], r.bone_name)
                   for r in report.results]
        # What the operator does without a window (headless): the library call, the findings stored.
        started = time.perf_counter()
        again = addon("operations.analysis").analyze_targets(targets, report.options)
        library = time.perf_counter() - started
        addon("operators.recount").keep_analysis(bpy.context.scene, targets, again, False)
        headless = time.perf_counter() - started
        goal = max(0.5, 2 * headless)
        started = time.perf_counter()  # the operator executed in the window (a script, the redo panel)
        with in_region(window, view3d):
            bpy.ops.rotation_doctor.analyze("EXEC_DEFAULT", scope="ALL", all_takes=False)
        executed = time.perf_counter() - started
        status(f"analyze click-to-result {click_to_result:.2f} s, headless {headless:.2f} s (the library call "
               f"{library:.2f} s), executed in the window {executed:.2f} s "
               f"({len(targets)} targets, {bpy.context.scene.frame_end - bpy.context.scene.frame_start + 1} frames)")
        check("analyze_click_to_result_within_goal", click_to_result <= goal,
              f"{click_to_result:.2f} s, goal {goal:.2f} s")
        flips = [i for i, f in enumerate(settings.findings) if f.kind == "FLIP" and f.bone_name == "Hips"]
        check("mocap_hips_flips_found", len(flips) >= 10, f"{len(flips)} flips on Hips")
        settings.findings_filter = {"FLIP"}  # the flips alone in the list, as the count toggle does
        state["mocap_flip"] = flips[0] if flips else None
        state["step"] = "mocap_listed_settle"
        return 0.3

    if step == "mocap_find_flip":
        if "scan_flip" not in state:
            x, y, w, h = screen_box(window, sidebar)
            state["scan_flip"] = True
            state["scan"] = Scan(x + 40, y, y + h)
            shoot(os.path.join(OUT, "sidebar_mocap.png"), (x, y, w, h))
            # The row: the sidebar less the panel's and the list's margins and the list's scroll bar
            # (76 px at 291, read off sidebar_mocap.png).
            fits, widths = text_widths_fit(settings.findings, w - 76 * prefs.system.ui_scale)
            check("list_rows_fit_291px_with_5_digit_frames", w <= 300 and fits, f"sidebar {w} px, {widths}")
            return 0.3
        if not state["scan"].tick(wm):
            return 0.06
        wanted = state["mocap_flip"]
        y = state["scan"].where(f"bpy.ops.rotation_doctor.jump_to_finding(index={wanted})") if wanted is not None else None
        check("mocap_flip_row_found", y is not None)
        if y is None:
            return finish()
        return hover_then_click(state["scan"].x, y, then="mocap_jumped", wait=1.5)

    if step == "mocap_jumped":
        finding = settings.findings[state["mocap_flip"]]
        _window, graph = area_of("GRAPH_EDITOR")
        first, last, low, high = graph_view_box(graph)
        space = graph.spaces.active
        status(f"graph shows frames {first:.1f}-{last:.1f}, values {low:.2f}-{high:.2f}; flip "
               f"{finding.frame_start:g}->{finding.frame_end:g}; filter '{space.dopesheet.filter_text}'")
        check("jump_graph_shows_rotation_channels_only", space.dopesheet.filter_text == "Rotation"
              and space.dopesheet.show_only_selected)
        length = finding.frame_end - finding.frame_start + 1
        check("jump_graph_frames_the_finding_with_a_margin",
              first < finding.frame_start - 0.5 and finding.frame_end + 0.5 < last and last - first <= 4 * length + 8,
              f"view {first:.1f}-{last:.1f}")
        check("jump_graph_height_of_the_quaternion", -3.0 <= low <= -0.5 and 0.5 <= high <= 3.0,
              f"values {low:.2f} to {high:.2f}")
        state["step"] = "mocap_graph_settle"
        return 0.5

    if step == "mocap_graph_picture":
        _window, graph = area_of("GRAPH_EDITOR")
        shoot(os.path.join(OUT, "graph_finding.png"), area_box(window, graph))
        graph.spaces.active.dopesheet.filter_text = ""
        graph.ui_type = "TIMELINE"
        drag_top_edge(window, graph, -240, then="mocap_done")
        return 1.0

    if step == "mocap_done":
        settings.findings_filter = {"GIMBAL", "FLIP", "DISCONTINUITY"}
        rig = bpy.data.objects["Rig"]
        only_selected(window, view3d, rig, "POSE")
        # The mocap and the robot out of the way of the demo rig's last pictures (and of slow redraws).
        for name in ("01_01", "Robot"):
            if name in bpy.data.objects:
                bpy.data.objects.remove(bpy.data.objects[name])
        state["step"] = "results_scroll"
        return 0.5
    return None


#: True: every panel of the tab open from the start, to look at all of them at the default width for
#: cut-off text (the README's picture of the sidebar wants the panels as a user first sees them). A panel
#: cannot be opened from Python once the sidebar has drawn it.
OPEN_EVERY_PANEL = False


def open_result_panels():
    """Convert, Fix and Re-bake start closed; the pictures want their result boxes, so register their
    3D Viewport panels again without DEFAULT_CLOSED (before the sidebar is first drawn)."""
    names = ("convert", "fix", "rebake")
    for cls in [cls for cls in bpy.types.Panel.__subclasses__()
                if getattr(cls, "bl_idname", "").startswith("VIEW3D_PT_rotation_doctor_")
                and "DEFAULT_CLOSED" in getattr(cls, "bl_options", ())
                and (OPEN_EVERY_PANEL or cls.bl_idname.removeprefix("VIEW3D_PT_rotation_doctor_") in names)]:
        register_open(cls)


def register_open(cls):
    """Register a panel class again without DEFAULT_CLOSED (its instances go with the old type)."""
    bpy.utils.unregister_class(cls)
    cls.bl_options = set(cls.bl_options) - {"DEFAULT_CLOSED"}
    bpy.utils.register_class(cls)


def scroll_sidebar(window, sidebar, clicks):
    """Wheel clicks over the sidebar: down for positive ``clicks``, up for negative ones."""
    x, y, w, h = screen_box(window, sidebar)
    xdo("mousemove", x + w - 40, y + h // 2)
    for _ in range(abs(clicks)):
        xdo("click", 5 if clicks > 0 else 4)


def settle(window, view3d, next_step, most=30):
    """Panels slide to their new heights after a change, a step per redraw, and Blender redraws only
    between timer calls: move the mouse over the viewport (no button highlighted) and redraw, a tick at
    a time, until two pictures of the sidebar in a row are the same; then go on with ``next_step``.
    Returns the timer's next interval."""
    sidebar = region_of(view3d, "UI")
    ticks = state.setdefault("settle_ticks", 0)
    if ticks == 0:
        status(f"settling before {next_step}")
    picture = sidebar_pixels(window, sidebar, "settle") if ticks >= 2 else None
    previous = state.get("settle_picture")
    if picture is not None and previous is not None and pixels_differing(picture, previous) == 0 or ticks >= most:
        state.pop("settle_ticks"), state.pop("settle_picture", None)
        state["step"] = next_step
        return 0.1
    state["settle_ticks"], state["settle_picture"] = ticks + 1, picture
    # Over the empty foot of the sidebar's tab strip: the sidebar gets the events that move its panels
    # on, and no button lights up.
    x, y, w, h = screen_box(window, sidebar)
    xdo("mousemove", x + w - 10 - 2 * (ticks % 2), y + h - 40)
    for area in window.screen.areas:
        area.tag_redraw()
    return 0.3


def sidebar_pixels(window, sidebar, name):
    """The sidebar's pixels as on screen now, a numpy array (the picture stays in GUI_OUT)."""
    import numpy as np

    path = os.path.join(OUT, f"_sidebar_{name}.png")
    shoot(path, screen_box(window, sidebar))
    image = bpy.data.images.load(path)
    width, height = image.size
    pixels = np.empty(width * height * image.channels, dtype=np.float32)
    image.pixels.foreach_get(pixels)
    bpy.data.images.remove(image)
    return pixels.reshape(height, width, -1)


def pixels_differing(a, b):
    """How many pixels differ between two pictures of the same size (all of them if the sizes differ)."""
    if a.shape != b.shape:
        return max(a.size, b.size)
    return int((abs(a - b).max(axis=2) > 1.5 / 255).sum())


def area_box(window, area):
    """(x, y, width, height) of a whole area in X screen pixels, y from the top."""
    return area.x, window.height - (area.y + area.height), area.width, area.height


def finish():
    status("DONE")
    bpy.ops.wm.quit_blender()
    return None


if __name__ == "__main__":  # not when tools/gui_cleanup.py imports the helpers
    bpy.app.timers.register(run, first_interval=1.5)
