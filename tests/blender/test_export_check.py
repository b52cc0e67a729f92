"""Export Check: the worst angle it reports per take is what three.js plays of Blender's own glTF export,
against what Blender plays, within 0.01 degrees or 2% (whichever is larger), with the default and the
unsampled exporter settings; takes the export drops are named with the reason; bad settings are refused
in one sentence and the file is left as it was.

three.js is the pinned one of tests/node (``npm ci`` the first time); without node/npm the oracle tests
skip, and fail under CI=true, except on a leg that says (RD_NODE_ELSEWHERE) where they run instead.
"""

import json
import math
import os

import bpy
import mathutils
import numpy as np
import pytest

from rotation_doctor.animio import action_compat, gltf_export
from rotation_doctor.cli import batch
from rotation_doctor.operations import export_check

import rigs
import threejs

SHARED_DATA = rigs.SHARED_DATA
SETTINGS = ("default", "unsampled")
Y_UP = mathutils.Quaternion((1.0, 0.0, 0.0), -math.pi / 2)  # Blender's Z up to glTF's Y up


@pytest.fixture(scope="session")
def three():
    elsewhere = os.environ.get("RD_NODE_ELSEWHERE")  # a leg where Node cannot run (the trixie chroot)
    if elsewhere:
        pytest.skip(elsewhere)
    why_not = threejs.ensure_threejs()
    if why_not is not None:
        if os.environ.get("CI") == "true":
            pytest.fail(f"three.js is the oracle of these tests and CI must have it: {why_not}")
        pytest.skip(why_not)


def set_frames(start, end):
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = start, end
    scene.render.fps, scene.render.fps_base = 24, 1.0


def keyed_object(name, mode, frames, values, interpolation=None):
    obj = rigs.new_empty(name)
    rigs.key_rotation(obj, mode, frames, values)
    if interpolation is not None:
        for fcurve in action_compat.fcurves_of(obj):
            for key in fcurve.keyframe_points:
                key.interpolation = interpolation
    return obj


def about_z(degrees):
    half = math.radians(degrees) / 2
    return (math.cos(half), 0.0, 0.0, math.sin(half))


# --- the cases, built in code ------------------------------------------------------------------------

def euler_swing_in_zxy():
    """170 degrees about Z with a tilt about X, in ZXY: converted as XYZ by an unsampled export (issue 1343)."""
    set_frames(1, 12)
    keyed_object("Swing", "ZXY", (1, 11), ((0.6, 0.0, 0.0), (0.6, 0.3, math.radians(170))))


def quaternion_sign_flip():
    """The second key is the negation of a 100-degree turn: Blender swings the long way (260 degrees)."""
    set_frames(1, 10)
    far = [-v for v in about_z(100.0)]
    keyed_object("Flip", "QUATERNION", (1, 9), (about_z(0.0), far), interpolation="LINEAR")


def full_turn_in_two_keys():
    """Z from 0 to 360 degrees in two keys: equal quaternions once exported unsampled (issue 1253)."""
    set_frames(1, 12)
    keyed_object("Turn", "XYZ", (1, 11), ((0.0, 0.0, 0.0), (0.0, 0.0, 2 * math.pi)), interpolation="LINEAR")


def axis_angle_quarter_turn():
    """A 90-degree turn keyed in axis-angle (its angle converted twice by an unsampled export)."""
    set_frames(1, 10)
    keyed_object("AxisAngle", "AXIS_ANGLE", (1, 9), ((0.0, 0.0, 0.0, 1.0), (math.pi / 2, 0.0, 0.6, 0.8)))


def constant_keys():
    """CONSTANT quaternion keys at frames 1, 13 and 25: STEP in glTF, at float32 times."""
    set_frames(1, 25)
    keyed_object("Steps", "QUATERNION", (1, 13, 25), (about_z(0.0), about_z(60.0), about_z(20.0)),
                 interpolation="CONSTANT")


def key_between_frames():
    """A peak keyed at frame 7.5: a per-frame sampled export misses its top."""
    set_frames(1, 14)
    keyed_object("Peak", "XYZ", (1, 7.5, 14), ((0.0, 0.0, 0.0), (0.0, 0.0, math.radians(80)), (0.0, 0.0, 0.0)))


def bones_under_a_rolled_parent():
    """A child bone under a parent with a rest rotation (tilted, rolled), both animated in quaternions."""
    set_frames(1, 20)
    rig = rigs.new_armature(["Root", "Arm"], name="Rig")
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode="EDIT")
    rig.data.edit_bones["Root"].roll = 0.7
    rig.data.edit_bones["Arm"].parent = rig.data.edit_bones["Root"]
    rig.data.edit_bones["Arm"].roll = -0.4
    bpy.ops.object.mode_set(mode="OBJECT")
    rng = np.random.default_rng(3)
    for name in ("Root", "Arm"):
        values = rigs.random_smooth_values("QUATERNION", 4, rng, step_deg=35.0)
        rigs.key_rotation(rig.pose.bones[name], "QUATERNION", (1, 7, 13, 19), values)


def bones_with_a_limiting_constraint():
    """The rolled rig, its child bone held by a Limit Rotation constraint: what Blender plays is not its
    curves (the check then samples the scene, not the curves)."""
    bones_under_a_rolled_parent()
    limit = bpy.data.objects["Rig"].pose.bones["Arm"].constraints.new("LIMIT_ROTATION")
    limit.use_limit_z, limit.min_z, limit.max_z, limit.owner_space = True, -0.2, 0.2, "LOCAL"


def object_under_a_turning_parent():
    """An object under another object, both turning: its node rotation is relative to its parent's node."""
    set_frames(1, 12)
    parent = keyed_object("Parent", "YXZ", (1, 11), ((0.2, 0.4, 0.0), (1.2, -0.3, 2.0)))
    child = keyed_object("Child", "XYZ", (1, 6, 11), ((0.0, 0.0, 0.0), (0.5, 1.0, 0.2), (1.5, 0.0, -0.7)))
    child.parent = parent


def bezier_quaternions_holding_then_turning():
    """Bezier quaternion keys that hold still, then turn 200 degrees about Z with continuous signs (w
    crosses 0): an unsampled export makes each key w >= 0, and its cubic spline swings (issue 1072)."""
    set_frames(1, 15)
    keyed_object("Hold", "QUATERNION", (1, 5, 10, 15), (about_z(0.0), about_z(0.0), about_z(100.0), about_z(200.0)))


def keys_at_negative_frames():
    """A take from frame -5 to 7: a sampled export moves it to start at time 0 (export_negative_frame
    SLIDE, the default); an unsampled one keeps negative times."""
    set_frames(0, 10)
    keyed_object("Early", "XYZ", (-5, 1, 7), ((0.0, 0.0, 0.0), (0.4, 0.0, 1.5), (0.0, 0.6, 2.5)))


CASES = [bezier_quaternions_holding_then_turning, keys_at_negative_frames, euler_swing_in_zxy, quaternion_sign_flip, full_turn_in_two_keys, axis_angle_quarter_turn, constant_keys,
         key_between_frames, bones_under_a_rolled_parent, bones_with_a_limiting_constraint,
         object_under_a_turning_parent]


def import_shared(name):
    if not (SHARED_DATA / name).exists():
        pytest.skip(f"{SHARED_DATA / name} is not on this machine")
    bpy.ops.import_scene.gltf(filepath=str(SHARED_DATA / name))


# --- the oracle: what three.js plays against what Blender plays --------------------------------------

def blender_node_rotations(gltf, node_indices):
    """What Blender plays now as each node's glTF rotation (x, y, z, w), worked out with mathutils."""
    nodes = gltf["nodes"]
    parents = {child: i for i, node in enumerate(nodes) for child in node.get("children", [])}
    joints = {j for skin in gltf.get("skins", []) for j in skin["joints"]}
    rotations = []
    for index in node_indices:
        name = nodes[index]["name"]
        if index in joints:
            ancestor = parents[index]
            while ancestor in joints:
                ancestor = parents[ancestor]
            pose = bpy.data.objects[nodes[ancestor]["name"]].pose
            parent = parents[index]
            if parent in joints:
                q = (pose.bones[nodes[parent]["name"]].matrix.inverted() @ pose.bones[name].matrix).to_quaternion()
            else:
                q = Y_UP @ pose.bones[name].matrix.to_quaternion()
            rotations.append((q.x, q.y, q.z, q.w))
        else:
            obj = bpy.data.objects[name]
            world = obj.matrix_world if obj.parent is None else obj.parent.matrix_world.inverted() @ obj.matrix_world
            q = world.to_3x3().normalized().to_quaternion()
            rotations.append((q.x, q.z, -q.y, q.w))
    return np.array(rotations)


def angle_deg(a, b):
    """The angle between rotations, 4 atan2(|a - b|, |a + b|) of unit quaternions on one side: exact near
    0 (an arccos of the dot product of float32 numbers reads 0.03 degrees there)."""
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    b = np.where((np.einsum("...i,...i->...", a, b) < 0)[..., None], -b, b)
    return np.degrees(4 * np.arctan2(np.linalg.norm(a - b, axis=-1), np.linalg.norm(a + b, axis=-1)))


def clip_offset(take, fps, clip_times):
    """The frame at the clip's time 0, from the file: where its first time lies against the take's
    first whole frame (0 unless the export moved the clip)."""
    return float(round(math.trunc(take.frame_range[0]) - float(clip_times.min()) * fps))


def oracle_frames(take, worst_frame, fps, clip_times, offset):
    """Every quarter frame of the take and the clip, random sub-frames, and every 1/64 frame around the
    check's worst."""
    start = min(take.frame_range[0], float(clip_times.min()) * fps + offset)
    end = max(take.frame_range[1], float(clip_times.max()) * fps + offset)
    rng = np.random.default_rng(17)
    frames = np.concatenate([np.arange(math.floor(start * 4), math.ceil(end * 4) + 1) / 4.0,
                             rng.uniform(start, end, 64), worst_frame + np.arange(-64, 65) / 64.0])
    return np.unique(np.clip(frames, start, end).astype(np.float32).astype(np.float64))


def three_worst_per_take(report, settings, tmp_path):
    """{(owner, take): worst angle in degrees between what three.js and Blender play}."""
    path = tmp_path / "oracle.glb"
    bpy.ops.export_scene.gltf(filepath=str(path), export_format="GLB", **gltf_export.settings_from(settings))
    gltf = threejs.glb_json(path)
    fps = bpy.context.scene.render.fps
    clips = {a["name"]: a for a in gltf["animations"]}
    exported = [take for take in report.takes if take.exported]
    times, frames_of = {}, {}
    for take in exported:
        clip = clips[take.name]
        clip_times = np.concatenate([np.array(gltf["accessors"][s["input"]]["min"] + gltf["accessors"][s["input"]]["max"])
                                     for s in clip["samplers"]])
        offset = clip_offset(take, fps, clip_times)
        frames_of[take.name] = oracle_frames(take, take.worst.worst_frame, fps, clip_times, offset)
        times[take.name] = (frames_of[take.name] - offset) / fps
    played = threejs.play(path, times)
    worst = {}
    for take in exported:
        owner = bpy.data.objects[take.owner]
        nodes = sorted(played[take.name])
        node_owner = [n for n in nodes if _node_of_owner(gltf, n, owner)]
        with gltf_export.take_played_alone(owner, _take(owner, take.action)):
            blender = []
            for frame in frames_of[take.name]:
                bpy.context.scene.frame_set(int(math.floor(frame)), subframe=float(frame - math.floor(frame)))
                blender.append(blender_node_rotations(gltf, node_owner))
        runtime = np.stack([played[take.name][n] for n in node_owner], axis=1)
        worst[take.owner, take.name] = float(angle_deg(np.array(blender), runtime).max())
    return worst


def _node_of_owner(gltf, index, owner):
    nodes = gltf["nodes"]
    parents = {child: i for i, node in enumerate(nodes) for child in node.get("children", [])}
    while index is not None:
        if nodes[index].get("name") == owner.name:
            return True
        index = parents.get(index)
    return False


def _take(owner, name):
    return next(take for take in action_compat.takes_of(owner, export_check._rotation_paths(owner))
                if take.action.name == name)


def assert_check_agrees_with_threejs(settings, tmp_path):
    report = export_check.check_export(list(bpy.context.scene.objects),
                                       export_check.ExportCheckOptions(settings=settings))
    assert [take for take in report.takes if take.exported], report.summary()
    oracle = three_worst_per_take(report, settings, tmp_path)
    for take in report.takes:
        if not take.exported:
            continue
        checked, played = take.worst.worst_deviation_deg, oracle[take.owner, take.name]
        assert abs(checked - played) <= max(0.01, 0.02 * played), \
            f"{take.owner} '{take.name}' ({settings}): the check says {checked:.4f} degrees, three.js plays {played:.4f}"
    return report


@pytest.mark.parametrize("settings", SETTINGS)
@pytest.mark.parametrize("case", CASES, ids=lambda case: case.__name__)
def test_the_worst_angle_of_each_take_is_what_threejs_plays(empty_scene, three, tmp_path, case, settings):
    case()
    assert_check_agrees_with_threejs(settings, tmp_path)


def test_a_clip_moved_to_start_at_time_0_is_checked_from_its_first_frame(empty_scene, three, tmp_path):
    set_frames(1, 20)
    keyed_object("Late", "XYZ", (3.5, 9, 15), ((0.0, 0.0, 0.0), (0.4, 0.0, 1.5), (0.0, 0.6, 2.5)))
    report = assert_check_agrees_with_threejs({"export_anim_slide_to_zero": True}, tmp_path)
    take, = report.takes
    assert any("frame 3 plays at 0 s" in note for note in take.notes)


@pytest.mark.parametrize("settings", SETTINGS)
@pytest.mark.parametrize("name", ["AnimatedTriangle.gltf", "Fox.glb"])
def test_the_worst_angle_of_each_take_of_a_shared_file_is_what_threejs_plays(empty_scene, three, tmp_path, name,
                                                                            settings):
    import_shared(name)
    assert_check_agrees_with_threejs(settings, tmp_path)


# --- what the report says, and what it leaves alone -------------------------------------------------

def check(settings="default", **options):
    return export_check.check_export(list(bpy.context.scene.objects),
                                     export_check.ExportCheckOptions(settings=settings, **options))


@pytest.mark.parametrize("case, settings, cause, frame", [
    (euler_swing_in_zxy, "unsampled", export_check.EXPORTER_CONVERSION, 11.0),  # issue 1343: ZXY keys as XYZ
    (full_turn_in_two_keys, "unsampled", export_check.EXPORTER_CONVERSION, 6.0),  # issue 1253: two equal keys
    (axis_angle_quarter_turn, "unsampled", export_check.EXPORTER_CONVERSION, 9.0),
    (constant_keys, "default", export_check.STEP_TIMING, 13.0),  # 13/24 s stored later as float32
    (bezier_quaternions_holding_then_turning, "unsampled", export_check.EXPORTER_CONVERSION, None),  # issue 1072
    (quaternion_sign_flip, "default", export_check.BETWEEN_SAMPLES, None),
], ids=lambda value: getattr(value, "__name__", str(value)))
def test_the_worst_of_a_take_comes_with_its_frame_and_its_cause(empty_scene, case, settings, cause, frame):
    case()
    worst = check(settings).worst
    assert worst.cause == cause and worst.advice
    if frame is not None:
        assert worst.worst_frame == pytest.approx(frame, abs=1e-3)


def test_a_take_whose_keys_end_between_frames_is_cut_at_the_clip_range(empty_scene):
    import_shared("Fox.glb")
    run = next(take for take in check().takes if take.name.startswith("Run"))
    assert run.frame_range[1] == pytest.approx(27.8, abs=0.01)
    assert run.worst.cause == export_check.CLIP_RANGE and run.worst.worst_frame > 27.0


def test_a_take_within_the_tolerance_has_no_cause(empty_scene):
    full_turn_in_two_keys()  # LINEAR about one axis: Blender's path is the runtime's slerp
    worst = check("default").worst
    assert worst.worst_deviation_deg < 1e-3 and worst.cause is None and check("default").beyond_tolerance == []


def object_with_an_unused_take():
    """The sign-flip object whose take is left unused (a fake user keeps it) for a new active one; returns
    (object, the unused action)."""
    quaternion_sign_flip()
    obj = bpy.data.objects["Flip"]
    unused = obj.animation_data.action
    unused.use_fake_user = True
    obj.animation_data.action = None
    rigs.key_rotation(obj, "QUATERNION", (1, 5), (about_z(0.0), about_z(30.0)))  # the new active take
    return obj, unused


def test_an_unused_take_of_a_plain_object_is_named_as_not_exported_and_why(empty_scene):
    obj, unused = object_with_an_unused_take()
    report = check()
    takes = {take.name: take for take in report.takes}
    assert takes[unused.name].exported is False and "unused take of a plain object" in takes[unused.name].reason
    assert takes[obj.animation_data.action.name].exported is True
    assert "1 take not exported" in report.summary()


def test_the_check_leaves_the_file_as_it_was(empty_scene):
    quaternion_sign_flip()
    obj = bpy.data.objects["Flip"]
    track = obj.animation_data.nla_tracks.new()
    track.strips.new("Flip", 1, obj.animation_data.action)
    track.mute = False
    active = obj.animation_data.action
    bpy.context.scene.frame_set(4, subframe=0.5)
    before = os.listdir(gltf_export.tempfile.gettempdir())
    report = check()
    assert obj.animation_data.action == active and track.mute is False
    assert (bpy.context.scene.frame_current, bpy.context.scene.frame_subframe) == (4, pytest.approx(0.5))
    assert [name for name in os.listdir(gltf_export.tempfile.gettempdir()) if name not in before
            and name.startswith("rotation_doctor_export_")] == []
    assert report.takes and all(take.exported for take in report.takes)


def test_only_the_bones_asked_for_are_checked(empty_scene):
    bones_under_a_rolled_parent()
    labels = [result.label for result in check(bones="Arm").results]
    assert labels == ["Rig / Arm"]


def test_an_object_parented_to_a_bone_is_skipped_with_the_reason(empty_scene):
    bones_under_a_rolled_parent()
    prop = keyed_object("Prop", "XYZ", (1, 11), ((0.0, 0.0, 0.0), (0.0, 1.0, 0.0)))
    prop.parent, prop.parent_type, prop.parent_bone = bpy.data.objects["Rig"], "BONE", "Arm"
    report = check()
    skipped, = report.skipped
    assert skipped.label == "Prop" and "parented to a bone" in skipped.reason
    assert "skipped 1" in report.summary()


def test_a_nan_key_skips_the_nodes_blender_plays_as_nan_and_the_others_are_checked(empty_scene):
    """A NaN key of the root bone: Blender plays NaN for it and for the bone under it. Both are skipped (the
    root with its key's own sentence, the child with what to do), and a plain object beside is checked."""
    bones_under_a_rolled_parent()
    keyed_object("Plain", "XYZ", (1, 11), ((0.0, 0.0, 0.0), (0.0, 1.0, 0.0)))
    fcurve = next(f for f in action_compat.fcurves_of(bpy.data.objects["Rig"])
                  if f.data_path == 'pose.bones["Root"].rotation_quaternion' and f.array_index == 1)
    fcurve.keyframe_points[1].co[1] = float("nan")
    del fcurve
    report = check()
    skipped = {result.label: result.reason for result in report.skipped}
    assert set(skipped) == {"Rig / Root", "Rig / Arm"}
    assert "has the value NaN" in skipped["Rig / Root"]
    assert "NaN or infinite key of its own transform or of a parent's" in skipped["Rig / Arm"]
    assert [result.label for result in report.results if result.status.name != "SKIPPED"] == ["Plain"]


@pytest.mark.parametrize("settings, words", [
    ({"export_no_such_thing": 1}, "export_no_such_thing is not a property of Blender's glTF exporter"),
    ("/nonexistent/settings.json", "not 'default', 'unsampled' or a readable JSON file"),
    ({"export_animation_mode": "NLA_TRACKS"}, "'NLA_TRACKS' is not checked yet"),
])
def test_settings_it_cannot_check_are_refused_in_one_sentence(empty_scene, settings, words):
    euler_swing_in_zxy()
    with pytest.raises(ValueError, match=words):
        check(settings)


def test_the_exporter_refusing_a_setting_is_said_in_one_sentence(empty_scene, tmp_path):
    euler_swing_in_zxy()
    path = tmp_path / "wrong.json"
    path.write_text('{"export_force_sampling": "sometimes"}')
    with pytest.raises(gltf_export.AnimIOError, match="^Blender's glTF exporter failed: .*export_force_sampling"):
        check(str(path))


def test_settings_are_read_from_a_json_file_of_exporter_properties(empty_scene, tmp_path):
    euler_swing_in_zxy()
    path = tmp_path / "settings.json"
    path.write_text('{"export_force_sampling": false}')
    assert check(str(path)).worst.worst_deviation_deg == pytest.approx(check("unsampled").worst.worst_deviation_deg)


# --- the command line --------------------------------------------------------------------------------

@pytest.fixture
def swing_blend(empty_scene, tmp_path):
    euler_swing_in_zxy()
    path = tmp_path / "swing.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return path


def test_export_check_prints_a_table_per_take_and_writes_the_json_schema(swing_blend, tmp_path, capsys):
    out = tmp_path / "report.json"
    assert batch.main(["export-check", str(swing_blend), "--settings", "unsampled", "--json", str(out),
                       "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "SwingAction" in printed and "exporter conversion" in printed
    take, = json.loads(out.read_text())["files"][0]["takes"]
    assert take["name"] == "SwingAction" and take["exported"] is True and take["reason"] is None
    target, = take["targets"]
    assert target["target"] == "Swing" and target["cause"] == "exporter conversion"
    assert target["frame"] == pytest.approx(11.0) and target["worst_deg"] > 45.0


def test_strict_exits_1_when_a_take_plays_beyond_the_tolerance_and_0_when_none_does(swing_blend):
    assert batch.main(["export-check", str(swing_blend), "--settings", "unsampled", "--strict", "--quiet"]) == 1
    assert batch.main(["export-check", str(swing_blend), "--tolerance", "90", "--settings", "unsampled",
                       "--strict", "--quiet"]) == 0


def test_an_unused_take_is_in_the_json_as_not_exported_with_its_reason(empty_scene, tmp_path):
    unused = object_with_an_unused_take()[1].name  # (the run opens the file again: keep the name only)
    path, out = tmp_path / "takes.blend", tmp_path / "takes.json"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    assert batch.main(["export-check", str(path), "--json", str(out), "--quiet"]) == 0
    takes = {take["name"]: take for take in json.loads(out.read_text())["files"][0]["takes"]}
    assert takes[unused]["exported"] is False and "unused take" in takes[unused]["reason"]


def test_objects_narrows_the_takes_to_the_objects_asked_for(empty_scene, tmp_path):
    euler_swing_in_zxy()
    quaternion_sign_flip()
    path, out = tmp_path / "two.blend", tmp_path / "two.json"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    assert batch.main(["export-check", str(path), "--objects", "Fl*", "--json", str(out), "--quiet"]) == 0
    assert [take["owner"] for take in json.loads(out.read_text())["files"][0]["takes"]] == ["Flip"]


@pytest.mark.parametrize("arguments, words", [
    (["--settings", "nowhere.json"], "not 'default', 'unsampled' or a readable JSON file"),
    (["--tolerance", "-1"], "--tolerance must be a number of degrees"),
])
def test_bad_export_check_options_are_one_line_and_exit_2(swing_blend, capsys, arguments, words):
    assert batch.main(["export-check", str(swing_blend), "--quiet"] + arguments) == 2
    error = capsys.readouterr().err.strip()
    assert words in error and len(error.splitlines()) == 1


# --- the operator ------------------------------------------------------------------------------------

@pytest.fixture
def registered(empty_scene):
    import rotation_doctor

    rotation_doctor.register()
    yield empty_scene
    rotation_doctor.unregister()


def test_the_operator_runs_the_same_check_and_keeps_its_report(registered):
    from rotation_doctor.settings import last_reports

    euler_swing_in_zxy()
    assert bpy.ops.rotation_doctor.export_check(settings="unsampled") == {"FINISHED"}
    report = last_reports.LAST_REPORTS["export_check"]
    assert report.worst.cause == export_check.EXPORTER_CONVERSION
    assert report.worst.worst_deviation_deg == pytest.approx(check("unsampled").worst.worst_deviation_deg)


def test_the_operator_is_greyed_out_in_edit_mode(registered):
    bones_under_a_rolled_parent()
    bpy.context.view_layer.objects.active = bpy.data.objects["Rig"]
    bpy.ops.object.mode_set(mode="EDIT")
    try:
        assert not bpy.ops.rotation_doctor.export_check.poll()
    finally:
        bpy.ops.object.mode_set(mode="OBJECT")
