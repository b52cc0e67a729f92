# SPDX-License-Identifier: GPL-3.0-or-later
"""What the sidebar remembers: one settings group on the Scene (``scene.rotation_doctor``), the findings
of the last analysis for its list and the timeline, and the add-on's preferences.

The settings hold the choices an animator makes in the panels (they are saved with the file); the
panels hand them to the operators as operator properties, so the operators and their redo panel work
the same from a button, from F3 search and from a script. The gimbal threshold and the tolerances
follow the add-on preferences until they are changed in a scene.

:func:`store_analysis` turns an ``analysis.AnalysisReport`` into findings; the analyze operator calls it.
"""

import bpy

from ..operations import analysis, conversion, rebake
from . import option_properties
from .choices import DEFAULT_SCOPE, FINDING_KIND_ITEMS



def finding_frames_text(finding, short=False):
    """Where a finding is: "frames 12–18" ("12–18" short) for a gimbal-lock region, "frame 12" ("12")
    for a one-frame region, "between keys 12 and 13" ("12→13") for a flip or a jump."""
    start, end = f"{finding.frame_start:g}", f"{finding.frame_end:g}"
    if finding.kind != "GIMBAL":
        return f"{start}→{end}" if short else f"between keys {start} and {end}"
    if finding.frame_start == finding.frame_end:
        return start if short else f"frame {start}"
    return f"{start}–{end}" if short else f"frames {start}–{end}"


# --- add-on preferences ------------------------------------------------------------------------------

# The add-on's root package, one above this one: "rotation_doctor" in development,
# "bl_ext.<repository>.rotation_doctor" installed.
ADDON_PACKAGE = __package__.rpartition(".")[0]


class RotationDoctorPreferences(bpy.types.AddonPreferences):
    """Defaults for every new scene; a scene's own settings win once changed in the sidebar."""

    bl_idname = ADDON_PACKAGE

    default_threshold: bpy.props.FloatProperty(
        name="Gimbal Threshold", default=analysis.DEFAULT_THRESHOLD_DEG, min=0.0, max=90.0, precision=1,
        description="Default for Analyze: a frame counts as gimbal lock when the middle Euler angle is "
                    "within this many degrees of +-90")
    default_tolerance: bpy.props.FloatProperty(
        name="Tolerance", default=conversion.DEFAULT_TOLERANCE_DEG, min=0.001, soft_max=5.0, precision=3,
        description="Default for Convert (Adaptive) and Re-bake (Adaptive): the largest angle, in degrees, "
                    "that the result may stray from the motion at any frame or half frame")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.label(text="Defaults for scenes whose sidebar settings were never changed:")
        layout.prop(self, "default_threshold", text="Gimbal Threshold (°)")
        layout.prop(self, "default_tolerance", text="Tolerance (°)")


def preferences():
    """The add-on's preferences, or None when the add-on is registered without being enabled (tests)."""
    addon = bpy.context.preferences.addons.get(ADDON_PACKAGE)
    return None if addon is None else addon.preferences


def _follows_preference(key, preference, fallback):
    """get/set for a scene setting that reads the preference until the scene stores a value of its own."""
    def get(self):
        if key in self:
            return self[key]
        prefs = preferences()
        return fallback if prefs is None else getattr(prefs, preference)

    def set(self, value):
        self[key] = value

    return {"get": get, "set": set}


# --- findings ----------------------------------------------------------------------------------------

class _TargetNames:
    """Which target a stored row is about: its label for people, its names for code (labels can collide)."""

    label: bpy.props.StringProperty(name="Target", description="The object, or \"Armature / Bone\"")
    object_name: bpy.props.StringProperty(name="Object", description="The object that holds the rotation")
    bone_name: bpy.props.StringProperty(name="Bone", description="The pose bone, empty for the object itself")


class RotationDoctorFinding(_TargetNames, bpy.types.PropertyGroup):
    """One problem found by the analysis: a gimbal-lock region, a quaternion sign flip or an Euler jump."""

    kind: bpy.props.EnumProperty(
        name="Kind", items=FINDING_KIND_ITEMS, default="GIMBAL",
        description="What kind of problem this is")
    frame_start: bpy.props.FloatProperty(
        name="Start", description="First frame of the region (the key before, for a flip or a jump)")
    frame_end: bpy.props.FloatProperty(
        name="End", description="Last frame of the region (the key after, for a flip or a jump)")
    peak_frame: bpy.props.FloatProperty(
        name="Frame", description="The frame to look at: the worst frame of a region, the key after a flip "
                                  "or a jump")
    severity: bpy.props.FloatProperty(
        name="Severity",
        description="Gimbal lock: the smallest margin in degrees (smaller is worse); jump: its size in "
                    "degrees; sign flip: 180")
    severity_text: bpy.props.StringProperty(name="Severity", description="The severity, for people")


class RotationDoctorOrderScore(bpy.types.PropertyGroup):
    """How close one target comes to gimbal lock in one Euler order."""

    order: bpy.props.StringProperty(name="Order", description="An Euler order, e.g. XYZ")
    worst_margin_deg: bpy.props.FloatProperty(
        name="Worst Margin", description="The smallest gimbal margin in degrees over the analysed frames")
    frames_in_lock: bpy.props.IntProperty(
        name="Frames in Lock", description="Analysed frames within the threshold of gimbal lock")


class RotationDoctorAnalyzedTarget(_TargetNames, bpy.types.PropertyGroup):
    """One target of the last analysis: its Euler order ranking, or why it was skipped."""

    fingerprint: bpy.props.StringProperty(
        name="Fingerprint",
        description="Its rotation curves when analysed (key counts and a checksum of the keys): the "
                    "findings describe the curves while they still match")
    rotation_mode: bpy.props.StringProperty(name="Mode", description="Its rotation mode when analysed")
    gimbal_order: bpy.props.StringProperty(
        name="Gimbal Order", description="The Euler order its gimbal-lock regions were measured in")
    skipped_reason: bpy.props.StringProperty(name="Skipped", description="Why it was not analysed")
    best_order: bpy.props.StringProperty(
        name="Best Order", description="The Euler order that stays farthest from gimbal lock")
    first_frame: bpy.props.FloatProperty(name="First Frame", description="First analysed frame")
    last_frame: bpy.props.FloatProperty(name="Last Frame", description="Last analysed frame")
    orders: bpy.props.CollectionProperty(type=RotationDoctorOrderScore, name="Order Ranking",
                                         description="The six Euler orders, best first")


# --- the result of the last run of an operation ------------------------------------------------------

class RotationDoctorResultLine(bpy.types.PropertyGroup):
    """One line of a result box in the sidebar."""

    text: bpy.props.StringProperty(name="Text", description="What the line says")
    icon: bpy.props.StringProperty(name="Icon", default="NONE", description="The icon before it")


class RotationDoctorResult(bpy.types.PropertyGroup):
    """What the last Convert, Fix or Re-bake did, as its panel shows it.

    Kept on the scene, not in Python, so that Ctrl+Z brings back what the panel showed before the
    operation and Ctrl+Shift+Z the result again.
    """

    has_result: bpy.props.BoolProperty(name="Has Result", default=False, description="The operation ran")
    summary: bpy.props.StringProperty(
        name="Summary", description="The whole result line of the operation (its status-bar message)")
    lines: bpy.props.CollectionProperty(
        type=RotationDoctorResultLine, name="Lines", description="The short lines the panel shows")
    changed: bpy.props.IntProperty(
        name="Changed", description="Targets converted, fixed or re-baked")
    skipped: bpy.props.IntProperty(name="Skipped", description="Targets left alone, with a reason")
    worst_deg: bpy.props.FloatProperty(
        name="Worst", description="The largest change, in degrees (from the original motion, the path, or "
                                  "of the pose at keys for a fix)")
    worst_frame: bpy.props.FloatProperty(name="Worst Frame", description="Where the largest change is")
    has_worst_frame: bpy.props.BoolProperty(
        name="Has Worst Frame", description="The largest change has a frame (it is not zero)")


# --- the scene's settings ----------------------------------------------------------------------------

class RotationDoctorFrameRange(bpy.types.PropertyGroup):
    """Which frames an operation works on, as its operator's properties of the same names say."""

    range_mode: option_properties.range_mode_property()
    frame_start: option_properties.frame_start_property()
    frame_end: option_properties.frame_end_property()



def _frames_setting(description):
    return bpy.props.PointerProperty(type=RotationDoctorFrameRange, name="Frames", description=description)


def _result_property(name, operation):
    """Where the scene keeps what the last run of `operation` did, as its panel shows it."""
    return bpy.props.PointerProperty(type=RotationDoctorResult, name=f"{name} Result",
                                     description=f"What the last {operation} did")


class RotationDoctorSettings(bpy.types.PropertyGroup):
    """The Rotation tab's choices for this scene, and the findings of its last analysis."""

    # Inspect: Copy As and Paste From
    clipboard_convention: option_properties.convention_property(
        "The tool whose terms Copy As writes and Paste From reads (its axes, Euler order or quaternion "
        "layout, and units)")

    # Convert
    convert_target_mode: option_properties.target_mode_property()
    convert_method: option_properties.method_property()
    convert_tolerance: option_properties.conversion_tolerance_property(
        **_follows_preference("_convert_tolerance", "default_tolerance", conversion.DEFAULT_TOLERANCE_DEG))
    convert_step: option_properties.bake_step_property()
    convert_scope: option_properties.scope_property("convert", DEFAULT_SCOPE)
    convert_frames: _frames_setting("Bake: which frames to bake")
    convert_all_takes: option_properties.all_takes_property("convert", default=True)

    # Analyze
    analysis_threshold: option_properties.threshold_property(
        "Threshold",
        **_follows_preference("_analysis_threshold", "default_threshold", analysis.DEFAULT_THRESHOLD_DEG))
    analysis_gimbal_order: option_properties.gimbal_order_property("Gimbal Order")
    analysis_scope: option_properties.scope_property("analyse", DEFAULT_SCOPE)
    analysis_frames: _frames_setting("Which frames to analyse; every frame is checked, not only keys")
    analysis_all_takes: option_properties.all_takes_property("analyse")

    # Fix
    fix_scope: option_properties.scope_property("fix", DEFAULT_SCOPE)
    fix_all_takes: option_properties.all_takes_property("fix")
    fix_frames: _frames_setting(
        "Euler Filter: which keys may change (the first in a range continues from the key before it)")

    # Re-bake
    rebake_interpolation: option_properties.interpolation_property()
    rebake_timing: option_properties.timing_property()
    rebake_adaptive: option_properties.adaptive_property()
    rebake_tolerance: option_properties.rebake_tolerance_property(
        **_follows_preference("_rebake_tolerance", "default_tolerance", rebake.DEFAULT_TOLERANCE_DEG))
    rebake_step: option_properties.rebake_step_property()
    rebake_scope: option_properties.scope_property("re-bake", DEFAULT_SCOPE)
    rebake_all_takes: option_properties.all_takes_property("re-bake")
    rebake_frames: _frames_setting(
        "Which frames to re-bake, widened to the keys around them; keys outside stay as they are")

    # Findings
    show_timeline_bands: bpy.props.BoolProperty(
        name="Show in Editors", default=True,
        description="Draw the findings in the Timeline, the Dope Sheet and behind the curves of the Graph "
                    "Editor: red bands for gimbal lock, violet ticks for sign flips, yellow ticks for Euler jumps",
        update=lambda self, context: _redraw_timelines(context))
    findings_filter: bpy.props.EnumProperty(
        name="Show", items=FINDING_KIND_ITEMS, options={"ENUM_FLAG"},
        default={"GIMBAL", "FLIP", "DISCONTINUITY"},
        description="Which kinds of findings the list, the Timeline and the Graph Editor show",
        update=lambda self, context: _redraw_timelines(context))
    findings: bpy.props.CollectionProperty(
        type=RotationDoctorFinding, name="Findings", description="What the last analysis found")
    findings_index: bpy.props.IntProperty(
        name="Finding", default=-1, min=-1,
        description="The finding last clicked (-1: none yet, so no row looks chosen before a click)")
    analyzed_targets: bpy.props.CollectionProperty(
        type=RotationDoctorAnalyzedTarget, name="Analysed Targets",
        description="Every target of the last analysis, with its Euler order ranking")
    has_analysis: bpy.props.BoolProperty(
        name="Analysed", default=False, description="An analysis has been stored for this scene")
    analysis_summary: bpy.props.StringProperty(
        name="Summary", description="The result line of the last analysis")
    analysis_counted_after: bpy.props.StringProperty(
        name="Counted After", description="The edit after which the findings were counted again, if any")
    analysis_other_takes: bpy.props.StringProperty(
        name="Other Takes", description="What the last analysis found in the other takes, a line per take "
                                        "(All Takes), or how many it left alone")

    # The last run of each operation, as its panel shows it (see RotationDoctorResult)
    result_convert: _result_property("Convert", "Convert")
    result_fix_quaternion_flips: _result_property("Sign Flip Fix", "Fix Sign Flips")
    result_euler_filter: _result_property("Euler Filter", "Euler Filter")
    result_rebake: _result_property("Re-bake", "Re-bake")
    result_simplify: _result_property("Simplify", "Simplify")
    result_bake_visual: _result_property("Bake Visual", "Bake Visual")
    result_clean_up: _result_property("Clean Up", "Clean Up")
    result_smooth: _result_property("Smooth", "Smooth Rotations")


def _redraw_timelines(context):
    screen = getattr(context, "screen", None)
    for area in (screen.areas if screen is not None else ()):
        if area.type in {"DOPESHEET_EDITOR", "GRAPH_EDITOR"}:
            area.tag_redraw()


# --- from an analysis report to findings -------------------------------------------------------------

_AXES = "XYZ"


def _finding_rows(result):
    """(kind, start, end, peak, severity, text) for each finding of one TargetAnalysis, in frame order."""
    rows = []
    # A quaternion or axis-angle rotation cannot lock: its margin is that of the order it was judged in.
    only_in = ("" if result.rotation_mode not in ("QUATERNION", "AXIS_ANGLE") else
               f" only: as {'a quaternion' if result.rotation_mode == 'QUATERNION' else 'axis-angle'} it cannot "
               f"lock; it would if converted to {result.gimbal_order}")
    for region in result.gimbal_regions:
        rows.append(("GIMBAL", region.start, region.end, region.peak_frame, region.min_margin_deg,
                     f"{region.min_margin_deg:.1f}° from lock in {result.gimbal_order}{only_in}"))
    for flip in result.quaternion_flips:
        rows.append(("FLIP", flip.frame_before, flip.frame, flip.frame, 180.0, "swings the long way round"))
    jumps = {}
    for jump in result.euler_discontinuities:  # one finding per pair of keys, every channel that jumps
        jumps.setdefault((jump.frame_before, jump.frame), []).append(jump)
    for (before, frame), channels in jumps.items():
        size = max(abs(c.jump_deg) for c in channels)
        kind = "wrap" if all(c.kind == "WRAP" for c in channels) else "branch flip"
        axes = "".join(_AXES[c.channel] for c in sorted(channels, key=lambda c: c.channel))
        rows.append(("DISCONTINUITY", before, frame, frame, size, f"{size:.0f}° {kind} on {axes}"))
    rows.sort(key=lambda row: (row[3], row[0]))
    return rows


def store_analysis(scene, report, fingerprints=None):
    """Replace the scene's findings with those of ``report`` (an ``analysis.AnalysisReport``).

    Findings are stored ordered by target (in the report's order), each target's in frame order.
    Skipped targets are kept with their reason, without findings. ``fingerprints`` maps a result's
    (object name, bone name or "") to the fingerprint of its curves as analysed
    (``freshness.curves_fingerprint``); computed here when not given.
    """
    from . import freshness
    from ..operations.report import Status

    settings = scene.rotation_doctor
    settings.findings.clear()
    settings.analyzed_targets.clear()
    for result in report.results:
        stored = settings.analyzed_targets.add()
        stored.label, stored.object_name = result.label, result.object_name
        stored.bone_name = result.bone_name or ""
        stored.rotation_mode = result.rotation_mode
        key = (result.object_name, result.bone_name or "")
        stored.fingerprint = (fingerprints[key] if fingerprints and key in fingerprints
                              else freshness.fingerprint_of(scene, *key))
        if result.status is not Status.DONE:
            stored.skipped_reason = result.reason or "skipped"
            continue
        stored.gimbal_order, stored.best_order = result.gimbal_order, result.best_order
        if result.frame_range:
            stored.first_frame, stored.last_frame = result.frame_range
        for score in result.order_ranking:  # best first, as analysis ranks them
            row = stored.orders.add()
            row.order, row.worst_margin_deg, row.frames_in_lock = (
                score.order, score.worst_margin_deg, score.frames_in_lock)
        for kind, start, end, peak, severity, text in _finding_rows(result):
            finding = settings.findings.add()
            finding.label, finding.object_name, finding.bone_name = (
                result.label, result.object_name, result.bone_name or "")
            finding.kind = kind
            finding.frame_start, finding.frame_end, finding.peak_frame = start, end, peak
            finding.severity, finding.severity_text = severity, text
    settings.findings_index = -1
    settings.has_analysis = True
    settings.analysis_summary = report.summary()
    freshness.forget()


def clear_analysis(scene):
    """Forget the scene's findings (the list and the timeline bands go empty)."""
    settings = scene.rotation_doctor
    settings.findings.clear()
    settings.analyzed_targets.clear()
    settings.findings_index = -1
    settings.has_analysis = False
    settings.analysis_summary = ""
    settings.analysis_other_takes = ""
    settings.analysis_counted_after = ""


def analyzed_target(scene, object_name, bone_name):
    """The stored analysis of one target, or None."""
    for stored in scene.rotation_doctor.analyzed_targets:
        if stored.object_name == object_name and stored.bone_name == (bone_name or ""):
            return stored
    return None


classes = (
    RotationDoctorPreferences,
    RotationDoctorFinding,
    RotationDoctorOrderScore,
    RotationDoctorAnalyzedTarget,
    RotationDoctorResultLine,
    RotationDoctorResult,
    RotationDoctorFrameRange,
    RotationDoctorSettings,
)

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(classes)


def register():
    _register_classes()
    bpy.types.Scene.rotation_doctor = bpy.props.PointerProperty(
        type=RotationDoctorSettings, name="Rotation Doctor",
        description="The Rotation tab's settings and the last analysis of this scene")


def unregister():
    del bpy.types.Scene.rotation_doctor
    _unregister_classes()
