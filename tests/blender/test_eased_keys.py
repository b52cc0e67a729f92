"""Keys with Blender's easing interpolations (BACK, ELASTIC) play with each key's ``back``, ``amplitude``
and ``period``. An edit that writes such keys again (the original keys outside a frame range, a put-back
after a refusal) must write those too: ``keyframe_points.add()`` gives new keys zeros, and a BACK key with
``back`` 0 no longer overshoots (found on an unseen scene: a refused Smooth left an ELASTIC/BACK curve
playing 25 degrees away while its report said nothing was changed).
"""

import numpy as np
import pytest

import rigs
from rotation_doctor import animio
from rotation_doctor.animio import action_compat
from rotation_doctor.operations import rebake

KEY_FRAMES = [1, 7, 13, 19, 25, 31, 37]
# Per key: interpolation of the segment after it, and back / amplitude / period unlike Blender's defaults.
EASINGS = ["BACK", "ELASTIC", "BEZIER", "BACK", "ELASTIC", "BACK", "BEZIER"]
PARAMETERS = [(3.2, 0.0, 0.0), (1.7, 1.4, 2.5), (1.7, 0.8, 4.1), (0.6, 0.8, 4.1), (1.7, 0.3, 7.0),
              (2.4, 0.8, 4.1), (1.7, 0.8, 4.1)]


@pytest.fixture(autouse=True)
def _scene(empty_scene):
    empty_scene.frame_start, empty_scene.frame_end = 1, 37
    yield empty_scene


def _eased_object(name="Eased"):
    obj = rigs.new_empty(name)
    rng = np.random.default_rng(4)
    rigs.key_rotation(obj, "XYZ", KEY_FRAMES, rigs.random_smooth_values("XYZ", len(KEY_FRAMES), rng, step_deg=35.0))
    for fcurve in action_compat.fcurves_of(obj):
        for point, easing, (back, amplitude, period) in zip(fcurve.keyframe_points, EASINGS, PARAMETERS):
            point.interpolation, point.easing = easing, "EASE_IN_OUT"
            point.back, point.amplitude, point.period = back, amplitude, period
    return obj


def _parameters(obj):
    return [[(round(p.back, 5), round(p.amplitude, 5), round(p.period, 5)) for p in fcurve.keyframe_points]
            for fcurve in action_compat.fcurves_of(obj)]


def _refused_once_written(write):
    def refuse_once_written(*args, **kwargs):
        write(*args, **kwargs)
        raise animio.InvalidKeysError("refused here for the test")
    return refuse_once_written


def test_a_refused_edit_puts_back_eased_keys_with_their_overshoot(monkeypatch):
    obj = _eased_object()
    frames = rigs.check_frames(KEY_FRAMES, 1, 37)
    before, parameters = rigs.evaluated_rotations([obj], frames), _parameters(obj)
    for name in ("write_rotation_channels", "write_rotation_block"):  # whichever the edit writes with
        monkeypatch.setattr(animio, name, _refused_once_written(getattr(animio, name)))
    report = rebake.rebake_targets([animio.RotationTarget(obj)], rebake.RebakeOptions("SLERP"))
    monkeypatch.undo()

    assert not report.rebaked and "nothing of it was changed" in report.skipped[0].reason
    assert _parameters(obj) == parameters
    assert rigs.worst_angle_per_rna(before, rigs.evaluated_rotations([obj], frames)).max() < 1e-4


def test_a_snapshot_put_back_gives_eased_keys_their_back_amplitude_and_period_again():
    obj = _eased_object()
    target = animio.RotationTarget(obj)
    frames = rigs.check_frames(KEY_FRAMES, 1, 37)
    before, parameters = rigs.evaluated_rotations([obj], frames), _parameters(obj)

    snapshot = animio.snapshot_rotation(target)
    animio.write_rotation_channels(target, "XYZ", [animio.CurveKeys(
        np.array([[1.0, 0.0], [37.0, 1.0]]), np.array([[0.0, 0.0], [36.0, 1.0]]), np.array([[2.0, 0.0], [38.0, 1.0]]),
        np.full(2, animio.INTERPOLATION_VALUES["LINEAR"]))] * 3, set_mode=False)
    animio.restore_rotation(snapshot)

    assert _parameters(obj) == parameters
    assert rigs.worst_angle_per_rna(before, rigs.evaluated_rotations([obj], frames)).max() < 1e-4


def test_a_rebake_of_a_frame_range_keeps_the_eased_keys_outside_it_as_they_play():
    obj = _eased_object()
    outside = rigs.check_frames(KEY_FRAMES, 1, 37)
    outside = outside[(outside <= 7) | (outside >= 31)]
    before = rigs.evaluated_rotations([obj], outside)

    report = rebake.rebake_targets([animio.RotationTarget(obj)], rebake.RebakeOptions("SLERP", frame_range=(13, 25)))

    assert report.rebaked, report.summary()
    assert rigs.worst_angle_per_rna(before, rigs.evaluated_rotations([obj], outside)).max() < 1e-4
