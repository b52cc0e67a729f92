"""Analysis finds gimbal lock, quaternion sign flips and Euler discontinuities where they are, and only there."""

import json
import os
from pathlib import Path

import addon_utils
import bpy
import numpy as np
import pytest

import rigs
from euler_tracks import continuous_other_branch
import rotation_doctor
from rotation_doctor.operations import analysis
from rotation_doctor import animio, rotmath
from rotation_doctor.settings.last_reports import LAST_REPORTS

SHARED_DATA = Path(os.environ.get("SHARED", Path(__file__).resolve().parents[3] / "shared")) / "data"
ORDERS = rotmath.EULER_ORDERS
TURN = 2 * np.pi
KEY_FRAMES = np.arange(1, 62, 2)  # 31 keys, every other frame


@pytest.fixture(autouse=True)
def _scene(empty_scene):
    empty_scene.frame_start, empty_scene.frame_end = 1, 61
    yield empty_scene


def smooth_euler(order, count, seed, middle_deg=(20.0, 50.0)):
    """A continuous Euler track in `order`: small steps, one extra turn on the first axis."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, count)
    (first, middle, last), _ = rotmath.euler_axes(order)
    euler = np.zeros((count, 3))
    euler[:, first] = TURN * t + rng.uniform(-0.5, 0.5) * np.sin(4 * t)
    euler[:, middle] = np.radians(middle_deg[0] + middle_deg[1] * np.sin(3 * t + rng.uniform(0, 1)))
    euler[:, last] = -0.7 * TURN * t + rng.uniform(-0.5, 0.5) * np.cos(5 * t)
    return euler


# Injected into every Euler bone: a whole-turn wrap of the first axis from key 5 (frame 11) on, and
# the other branch from key 15 to key 22 (branch flips at frames 31 and 45).
WRAP_KEY, FLIP_KEYS = 5, (15, 22)
QUATERNION_FLIP_KEYS = (8, 9, 20)  # frames 17, 19 and 41


def broken_euler(order, seed):
    track = smooth_euler(order, len(KEY_FRAMES), seed)
    (first, _, _), _ = rotmath.euler_axes(order)
    track[WRAP_KEY:, first] += TURN
    start, end = FLIP_KEYS
    track[start:end] = continuous_other_branch(track[start:end], order)
    return track


def broken_quaternions(seed):
    q = rotmath.euler_to_quaternion(smooth_euler("XYZ", len(KEY_FRAMES), seed), "XYZ")
    q = rotmath.continuous_track(q, "QUATERNION")
    for key in QUATERNION_FLIP_KEYS:
        q[key:] *= -1
    return q


def rig_with_injected_problems():
    """One bone per Euler order (named after it) with a wrap and two branch flips, and a quaternion
    bone with three sign flips."""
    rig = rigs.new_armature(list(ORDERS) + ["Quat"])
    for number, order in enumerate(ORDERS):
        rigs.key_rotation(rig.pose.bones[order], order, KEY_FRAMES, broken_euler(order, number))
    rigs.key_rotation(rig.pose.bones["Quat"], "QUATERNION", KEY_FRAMES, broken_quaternions(7))
    return rig


def analyze(targets, **options):
    return analysis.analyze_targets(targets, analysis.AnalysisOptions(**options))


def by_bone(report):
    return {result.bone_name: result for result in report.results}


def test_every_injected_problem_is_found_at_its_frames_and_nothing_else():
    rig = rig_with_injected_problems()
    report = analyze(list(animio.targets_with_rotation_animation([rig])))
    results = by_bone(report)
    assert len(report.analyzed) == 7
    for order in ORDERS:
        found = results[order]
        assert found.quaternion_flips == []
        wraps = {(d.frame, d.channel) for d in found.euler_discontinuities if d.kind == "WRAP"}
        (first, _, _), _ = rotmath.euler_axes(order)
        assert wraps == {(float(KEY_FRAMES[WRAP_KEY]), first)}, order
        flips = sorted({d.frame for d in found.euler_discontinuities if d.kind == "BRANCH_FLIP"})
        assert flips == [float(KEY_FRAMES[k]) for k in FLIP_KEYS], order
        for d in found.euler_discontinuities:
            assert d.frame_before == d.frame - 2
        assert found.discontinuity_frames == sorted(float(KEY_FRAMES[k]) for k in (WRAP_KEY,) + FLIP_KEYS)
        wrap = next(d for d in found.euler_discontinuities if d.kind == "WRAP")
        assert wrap.jump_deg == pytest.approx(360, abs=30)
    quaternion = results["Quat"]
    assert [f.frame for f in quaternion.quaternion_flips] == [float(KEY_FRAMES[k]) for k in QUATERNION_FLIP_KEYS]
    assert [f.frame_before for f in quaternion.quaternion_flips] == [float(KEY_FRAMES[k - 1])
                                                                  for k in QUATERNION_FLIP_KEYS]
    assert quaternion.euler_discontinuities == []
    assert "3 quaternion sign flips on Rig / Quat" in report.summary()


def _margins_blender_plays(rna, order, frames):
    q = rigs.evaluated_rotations([rna], frames)[:, 0]
    return np.stack([rotmath.gimbal_margin_of_quaternion(q, o) for o in ORDERS]), \
        rotmath.gimbal_margin_of_quaternion(q, order)


def _expected_regions(frames, margin, threshold):
    inside = margin <= threshold
    regions, start = [], None
    for index, flag in enumerate(inside.tolist() + [False]):
        if flag and start is None:
            start = index
        elif not flag and start is not None:
            peak = start + int(np.argmin(margin[start:index]))
            regions.append((frames[start], frames[index - 1], frames[peak], margin[peak]))
            start = None
    return regions


@pytest.mark.parametrize("order", ORDERS)
def test_gimbal_regions_and_ranking_match_what_blender_plays_at_every_frame(order):
    rig = rigs.new_armature(["Bone", "Quat"])
    # The middle angle swings up to 86 degrees and back, keyed every 6 frames: between keys too.
    keys = np.arange(1, 62, 6)
    euler = smooth_euler(order, len(keys), seed=3, middle_deg=(40.0, 46.0))
    rigs.key_rotation(rig.pose.bones["Bone"], order, keys, euler)
    rigs.key_rotation(rig.pose.bones["Quat"], "QUATERNION", keys,
                      rotmath.continuous_track(rotmath.euler_to_quaternion(euler, order), "QUATERNION"))
    report = analyze([animio.RotationTarget(rig, "Bone"), animio.RotationTarget(rig, "Quat")],
                     threshold_deg=10.0, gimbal_order=order)
    frames = np.arange(1.0, 62.0)
    for bone in ("Bone", "Quat"):
        result = by_bone(report)[bone]
        every_order, own = _margins_blender_plays(rig.pose.bones[bone], order, frames)
        expected = _expected_regions(frames, own, 10.0)
        assert expected, "the test motion must come near gimbal lock"
        assert result.gimbal_order == order
        got = [(r.start, r.end, r.peak_frame, r.min_margin_deg) for r in result.gimbal_regions]
        assert [g[:3] for g in got] == [e[:3] for e in expected]
        np.testing.assert_allclose([g[3] for g in got], [e[3] for e in expected], atol=1e-3)  # float32 poses
        assert result.frames_analyzed == 61 and result.keys == len(keys)
        scores = {s.order: s for s in result.order_ranking}
        np.testing.assert_allclose([scores[o].worst_margin_deg for o in ORDERS], every_order.min(axis=1), atol=1e-3)
        assert [scores[o].frames_in_lock for o in ORDERS] == np.count_nonzero(every_order <= 10, axis=1).tolist()
        assert result.best_order != order
        assert scores[result.best_order].worst_margin_deg == max(s.worst_margin_deg for s in result.order_ranking)
        assert result.euler_discontinuities == [] and result.quaternion_flips == []


def test_a_frame_range_limits_what_is_analysed():
    rig = rig_with_injected_problems()
    report = analyze([animio.RotationTarget(rig, "XYZ"), animio.RotationTarget(rig, "Quat")],
                     frame_range=(20, 40))
    xyz, quat = by_bone(report)["XYZ"], by_bone(report)["Quat"]
    assert xyz.frame_range == (20.0, 40.0) and xyz.frames_analyzed == 21 and xyz.keys == 10
    assert xyz.discontinuity_frames == [31.0]  # the wrap at 11 and the flip back at 45 are outside
    assert [f.frame for f in quat.quaternion_flips] == []  # 17/19 and 41 are outside; keys 21..39 are not flipped
    report = analyze([animio.RotationTarget(rig, "Quat")], frame_range=(15, 45))
    assert [f.frame for f in report.results[0].quaternion_flips] == [17.0, 19.0, 41.0]


UNEVEN_FRAMES = np.arange(1, 42, 5)  # 1, 6, ..., 41: the keyed frames of any channel
# Per channel (x, y, z slot), the frames it is keyed on; all key 16 and 21, around the branch flip.
UNEVEN_CHANNEL_FRAMES = ((1, 6, 11, 16, 21, 26, 31, 36, 41), (1, 16, 21, 31, 41), (1, 16, 21, 41))


def unevenly_keyed_object(order="ZXY", name="Uneven"):
    """An object whose three channels are keyed on different frames, with a branch flip at frame 21."""
    obj = rigs.new_empty(name)
    obj.rotation_mode = order
    track = 0.4 * smooth_euler(order, len(UNEVEN_FRAMES), seed=5)  # slow: summed steps under 40 degrees
    track[4:] = continuous_other_branch(track[4:], order)
    for channel, channel_frames in enumerate(UNEVEN_CHANNEL_FRAMES):
        for frame in channel_frames:
            obj.rotation_euler[channel] = track[list(UNEVEN_FRAMES).index(frame), channel]
            obj.keyframe_insert("rotation_euler", index=channel, frame=float(frame))
    return obj


def test_channels_keyed_on_different_frames_are_judged_as_whole_rotations():
    obj = unevenly_keyed_object()
    result = analyze([animio.RotationTarget(obj)]).results[0]
    assert result.keys == 9
    assert result.discontinuity_frames == [21.0]
    assert all(d.kind == "BRANCH_FLIP" for d in result.euler_discontinuities)


def test_to_dict_has_exactly_the_batch_report_keys_and_plain_json_types():
    rig = rig_with_injected_problems()
    skipped = rigs.new_empty("Still")
    report = analyze(list(animio.targets_with_rotation_animation([rig])) + [animio.RotationTarget(skipped)])
    data = report.to_dict()
    assert json.loads(json.dumps(data)) == data
    assert len(data["targets"]) == 7
    assert data["skipped"] == [{"object": "Still", "bone": None, "reason": "no rotation keys"}]
    assert data["summary"] == {"targets": 7, "gimbal_regions": sum(len(t["gimbal_regions"]) for t in data["targets"]),
                               "quaternion_flips": 3, "euler_discontinuities": 6 * 3}
    for target in data["targets"]:
        assert set(target) == {"object", "bone", "action", "rotation_mode", "frame_range", "keys",
                               "frames_analyzed", "gimbal_order", "gimbal_regions", "quaternion_flips",
                               "euler_discontinuities", "order_ranking", "best_order"}
        assert target["object"] == "Rig" and target["action"] == rig.animation_data.action.name
        assert target["frame_range"] == [1.0, 61.0] and target["keys"] == 31 and target["frames_analyzed"] == 61
        assert sorted(row["order"] for row in target["order_ranking"]) == sorted(ORDERS)
        assert target["order_ranking"][0]["order"] == target["best_order"]  # a ranking: best first
        margins = [row["worst_margin_deg"] for row in target["order_ranking"][1:]]
        assert margins == sorted(margins, reverse=True)
        assert all(set(row) == {"order", "worst_margin_deg", "frames_in_lock"} for row in target["order_ranking"])
        assert all(set(r) == {"start", "end", "peak_frame", "min_margin_deg"} for r in target["gimbal_regions"])
        assert all(set(d) == {"frame", "channel", "jump_deg"} for d in target["euler_discontinuities"])
        assert target["best_order"] in ORDERS
    quat = next(t for t in data["targets"] if t["bone"] == "Quat")
    assert quat["quaternion_flips"] == [17.0, 19.0, 41.0] and quat["gimbal_order"] == "XYZ"


def test_targets_that_cannot_be_analysed_are_skipped_with_a_reason():
    still = rigs.new_empty("Still")
    stale = rigs.new_empty("Stale")
    rigs.key_rotation(stale, "QUATERNION", [1, 11], [(1, 0, 0, 0), (0, 1, 0, 0)])
    stale.rotation_mode = "XYZ"
    broken = rigs.new_empty("Broken")
    rigs.key_rotation(broken, "XYZ", [1, 11], [(0, 0, 0), (1, 1, 1)])
    animio.action_compat.find_fcurve(animio.action_compat.channel_container(broken),
                                     "rotation_euler", 1).keyframe_points[1].co[1] = float("nan")
    report = analyze([animio.RotationTarget(o) for o in (still, stale, broken)])
    reasons = {r.label: r.reason for r in report.skipped}
    assert reasons["Still"] == "no rotation keys"
    assert "only rotation_quaternion is keyed" in reasons["Stale"]
    assert reasons["Broken"].startswith("rotation_euler[1]: key 1 at frame 11 has the value NaN")
    assert report.summary().startswith("Nothing analysed")
    with pytest.raises(ValueError, match="between 0 and 90"):
        analyze([animio.RotationTarget(still)], threshold_deg=120)
    with pytest.raises(ValueError, match="unknown Euler order"):
        analyze([animio.RotationTarget(still)], gimbal_order="XXY")


@pytest.fixture
def registered(_scene):
    rotation_doctor.register()
    yield _scene
    rotation_doctor.unregister()


def _all_key_coordinates(obj):
    return {(fc.data_path, fc.array_index): animio.read_fcurve_keys(fc).co.copy()
            for fc in animio.action_compat.fcurves_of(obj)}


def test_the_operator_changes_no_animation_and_keeps_the_report_for_the_panel(registered):
    rig = rig_with_injected_problems()
    before = _all_key_coordinates(rig)
    bpy.context.view_layer.objects.active = rig
    assert bpy.ops.rotation_doctor.analyze(scope="ALL", threshold=10.0) == {"FINISHED"}
    after = _all_key_coordinates(rig)
    assert before.keys() == after.keys()
    assert all(np.array_equal(before[key], after[key]) for key in before)
    report = LAST_REPORTS["analyze"]
    assert isinstance(report, analysis.AnalysisReport) and len(report.analyzed) == 7
    # It replaces the scene's stored findings: an undo step of its own (test_sidebar_undo.py).
    assert "UNDO" in bpy.types.ROTATION_DOCTOR_OT_analyze.bl_options
    assert bpy.ops.rotation_doctor.analyze(scope="ALL", range_mode="CUSTOM", frame_start=20,
                                           frame_end=40) == {"FINISHED"}
    assert by_bone(LAST_REPORTS["analyze"])["XYZ"].frame_range == (20.0, 40.0)


def test_the_operator_says_what_to_do_when_nothing_is_selected(registered):
    rig_with_injected_problems()
    for obj in bpy.context.scene.objects:
        obj.select_set(False)
    with pytest.raises(RuntimeError, match="No selected objects to analyse: select some, or set Scope to All"):
        bpy.ops.rotation_doctor.analyze()


needs_mocap = pytest.mark.skipif(not (SHARED_DATA / "01_01.bvh").exists() and os.environ.get("CI") != "true",
                                 reason="../shared/data/01_01.bvh is not here")


def import_mocap(rotate_mode):
    addon_utils.enable("io_anim_bvh")
    bpy.ops.import_anim.bvh(filepath=str(SHARED_DATA / "01_01.bvh"), rotate_mode=rotate_mode)
    return bpy.context.object


@needs_mocap
def test_cmu_mocap_as_quaternions_has_its_16_sign_flips_on_hips():
    rig = import_mocap("QUATERNION")
    targets = list(animio.targets_with_rotation_animation([rig]))
    report = analyze(targets)
    assert len(report.analyzed) == 31
    flips = {r.bone_name: len(r.quaternion_flips) for r in report.analyzed if r.quaternion_flips}
    assert flips == {"Hips": 16}
    hips = by_bone(report)["Hips"]
    assert hips.keys == 2752 and hips.frames_analyzed == 2752
    # the oracle: dot products of consecutive keys as Blender stores them
    q = animio.evaluate_rotation(animio.RotationTarget(rig, "Hips"), np.arange(1.0, 2753.0), normalize=False)
    expected = np.flatnonzero((q[1:] * q[:-1]).sum(axis=1) < 0) + 2.0
    assert [f.frame for f in hips.quaternion_flips] == expected.tolist()


@needs_mocap
def test_cmu_mocap_in_zyx_has_its_near_lock_frames_found_as_regions():
    rig = import_mocap("NATIVE")
    targets = list(animio.targets_with_rotation_animation([rig]))
    report = analyze(targets, threshold_deg=10.0)
    assert len(report.analyzed) == 31 and {r.gimbal_order for r in report.analyzed} == {"ZYX"}
    assert sum(r.frames_in_lock for r in report.analyzed) == 21
    # the oracle: the middle (Y) angle as stored, within 10 degrees of +-90
    frames_near_lock = 0
    for target in targets:
        euler = animio.evaluate_rotation(target, np.arange(1.0, 2753.0))
        frames_near_lock += int(np.count_nonzero(np.abs(np.abs(np.degrees(euler[:, 1])) - 90) <= 10))
    assert frames_near_lock == 21
    regions = [r for result in report.analyzed for r in result.gimbal_regions]
    assert all(r.min_margin_deg <= 10 and r.start <= r.peak_frame <= r.end for r in regions)
    assert sum(r.euler_discontinuities != [] for r in report.analyzed) == 0  # the importer unwrapped them
