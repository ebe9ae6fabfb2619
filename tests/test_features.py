"""Features: resampling by time, and the same motion giving close features on different skeletons."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from conftest import sample
from mocapclass import MocapFormatError, read_bvh
from mocapclass.body.canonical import map_joints
from mocapclass.body.layout import FEATURE_COUNT, FEATURE_RATE_HZ, group_slices
from mocapclass.body.features import extract_features
from mocapclass.library.pipeline import read_features
from mocapclass.io.takes import parse_take_spec
from mocapclass.body.scene import Motion, Scene

WALKS = {"bandai": "dataset-1_walk_normal_001.bvh", "xia": "xia_neutral_01_000.bvh", "m21": "m21_walk.bvh",
         "woody2": "snu_wd2_WalkForwardNormal00.bvh"}
OTHERS = {"bandai run": "dataset-1_run_active_001.bvh", "xia run": "xia_angry_13_000.bvh",
          "woody2 jump": "snu_wd2_long_broad_jump.bvh", "xia jump": "xia_neutral_16_000.bvh"}


def _descriptor(features):
    return np.concatenate([features.values.mean(axis=0), features.values.std(axis=0)])


def test_walks_of_different_skeletons_are_closer_than_walk_and_other_motions():
    """CMU-family (120/60 fps, 31/21 joints), Bandai-Namco (30 fps, 22 joints, bones along +X) and
    woody2 walks: every cross-skeleton walk pair is closer than any walk to a run or a jump."""
    takes = {k: read_features(str(sample(v))) for k, v in {**WALKS, **OTHERS}.items()}
    descriptors = {k: _descriptor(f) for k, f in takes.items()}
    scale = np.std(np.array(list(descriptors.values())), axis=0) + 1e-3

    def distance(a, b):
        return float(np.linalg.norm((descriptors[a] - descriptors[b]) / scale))

    walk_pairs = max(distance(a, b) for a, b in itertools.combinations(WALKS, 2))
    walk_other = min(distance(a, b) for a in WALKS for b in OTHERS)
    assert walk_pairs < walk_other


def test_walk_features_agree_on_speed_height_and_stride():
    root = group_slices()["root"]
    for name in ("bandai", "xia", "m21"):
        values = read_features(str(sample(WALKS[name]))).values
        assert 0.8 < values[:, root.start].mean() < 2.0, name  # forward speed, leg lengths per second
        assert abs(values[:, root.start + 1].mean()) < 0.2, name  # no sideways travel
        assert 0.9 < values[:, root.start + 3].mean() < 1.15, name  # pelvis height, leg lengths
        foot = values[:, group_slices()["left_foot"]]
        assert 0.5 < np.ptp(foot[:, 0]) < 1.3, name  # the foot swings about one leg length


def test_resampled_by_time_to_the_internal_rate():
    scene = read_bvh(sample("xia_neutral_01_000.bvh"))  # 120 fps, 327 frames
    features = extract_features(scene, map_joints(scene))
    assert features.rate_hz == FEATURE_RATE_HZ
    assert features.values.shape == (82, FEATURE_COUNT)  # 326 frame times of 1/120 s at 30 Hz, plus one
    assert features.source_frame(81) == 324
    bandai = read_features(str(sample(WALKS["bandai"])))
    assert bandai.frame_count == 195  # 30 fps stays frame for frame, despite 'Frame Time: 0.0333333'


def test_half_rate_take_gives_the_same_features():
    scene = read_bvh(sample("xia_neutral_01_000.bvh"))
    half = Scene(scene.skeleton, Motion(scene.motion.frame_time_s * 4, scene.motion.values[::4]), "half")
    full = extract_features(scene, map_joints(scene))
    dropped = extract_features(half, map_joints(half))
    assert dropped.frame_count == full.frame_count
    positions = np.concatenate([np.arange(s.start, s.start + 3) for k, s in group_slices().items()
                                if k not in ("root", "angles")])
    assert np.abs(dropped.values[:, positions] - full.values[:, positions]).max() < 0.02


def test_frame_range_spec(tmp_path):
    path = str(sample("m21_walk.bvh"))
    assert parse_take_spec(path) == (path, None)
    assert parse_take_spec(path + ":10-100") == (path, (10, 100))
    features = read_features(path + ":10-100")
    assert features.first_source_frame == 10 and features.source_frame(features.frame_count - 1) == 100
    with pytest.raises(MocapFormatError, match="outside the take's frames 0-161"):
        read_features(path + ":100-500")
    with pytest.raises(MocapFormatError, match="ends before it starts"):
        read_features(path + ":100-10")


def test_missing_joints_are_named():
    scene = read_bvh(sample("m21_walk.bvh"))
    mapping = map_joints(scene)
    del mapping.joints["left_hand"]
    with pytest.raises(MocapFormatError, match="joints not found: left_hand"):
        extract_features(scene, mapping)


def test_a_one_frame_pose_is_that_pose_held_still():
    """MakeHuman's T-pose file (one frame, real): features of the pose standing still, one take frame."""
    from conftest import ROOT, run_cli

    path = ROOT / "tests" / "compat" / "files" / "makehuman_tpose.bvh"
    scene = read_bvh(path)
    features = extract_features(scene, map_joints(scene))
    assert scene.motion.frame_count == 1 and features.source_frame_count == 1
    assert features.frame_count >= 1 and np.allclose(features.values, features.values[0])
    empty = Scene(scene.skeleton, Motion(scene.motion.frame_time_s, scene.motion.values[:0]), "empty.bvh")
    with pytest.raises(MocapFormatError, match="the take has no frames"):
        extract_features(empty, map_joints(scene))
    assert run_cli("learn", "tpose", path, "--no-save").returncode == 0


def _gait(name):
    from mocapclass.body.tracks import gait_columns, moving_span
    take = read_features(str(sample(name)))
    first, last = moving_span(take.values)
    return gait_columns(take, first, last).mean(axis=0)


def test_gait_columns_tell_a_walk_from_a_run_on_every_rig():
    """Pendulum (walk, pelvis highest with the feet together) against spring (run), and time in
    the air, on Bandai-Namco, Xia (CMU family) and m21 takes: every walk below every run on both."""
    walks = [_gait(n) for n in ("dataset-1_walk_normal_001.bvh", "xia_neutral_01_000.bvh", "m21_walk.bvh",
                                "m21_female-walk.bvh")]
    runs = [_gait(n) for n in ("dataset-1_run_active_001.bvh", "dataset-1_run_masculinity_001.bvh",
                               "xia_angry_13_000.bvh", "xia_old_13_000.bvh")]
    for column in (0, 1):
        assert max(w[column] for w in walks) < min(r[column] for r in runs)
    assert max(w[1] for w in walks) < 0.05 and max(w[0] for w in walks) < -0.5


def test_a_mirrored_track_swaps_the_sides_and_mirrors_back():
    from mocapclass.body.layout import POSTURE_JOINTS
    from mocapclass.body.tracks import mirrored_track, motion_track
    take = read_features(str(sample("m21_walk.bvh")))
    track = motion_track(take)
    mirrored = mirrored_track(track)
    np.testing.assert_array_equal(mirrored_track(mirrored), track)
    hand = 3 * POSTURE_JOINTS.index("left_hand")
    other = 3 * POSTURE_JOINTS.index("right_hand")
    np.testing.assert_array_equal(mirrored[:, hand:hand + 3], track[:, other:other + 3] * [1, -1, 1])
    np.testing.assert_array_equal(mirrored[:, -2:], track[:, -2:])  # gait has no side


def _stream_features(scene, chunks, **options):
    from mocapclass.body.features import FeatureStream

    stream = FeatureStream(scene.skeleton, map_joints(scene), scene.motion.frame_time_s, **options)
    values = scene.motion.values
    for part in np.array_split(values, chunks):
        stream.push(part)
    return stream


@pytest.mark.parametrize("name", ["xia_neutral_01_000.bvh", "snu_wd2_WalkForwardNormal00.bvh"])
def test_stream_features_before_the_first_calibration_are_the_take_so_far(name):
    """Pushed in pieces, until calibrate_s have come, the features are those of the frames so far
    read as one take (120 and 30 fps: four source frames per feature frame, and one)."""
    scene = read_bvh(sample(name))
    stream = _stream_features(scene, 7, keep_s=60.0, calibrate_s=60.0)
    whole = extract_features(scene, map_joints(scene))
    got = stream.take(0)
    np.testing.assert_allclose(got.values, whole.values, rtol=0, atol=1e-9)
    np.testing.assert_allclose(got.posture, whole.posture, rtol=0, atol=1e-9)
    assert (got.first_source_frame, got.source_frame_count) == (0, whole.source_frame_count)
    assert got.leg_length == pytest.approx(whole.leg_length, rel=1e-12)
    assert got.bone_lengths == pytest.approx(whole.bone_lengths, rel=1e-12)


def _whole_take_positions(scene):
    from mocapclass.body import features

    mapping = map_joints(scene)
    names, indices = features._position_joints(mapping), mapping.indices(scene.skeleton)
    source = features._source_positions(scene.motion.frame_time_s, FEATURE_RATE_HZ, 0, scene.motion.frame_count)
    world = features._world_at(scene.skeleton, scene.motion.values, [indices[c] for c in names], source)
    return features._joints(features._smoothed(world, FEATURE_RATE_HZ), names), mapping


def test_stream_features_are_the_take_in_the_stream_calibration_and_it_converges_to_the_take():
    """Pushed 13 frames at a time and asked for after each: the final frames of the window are the
    whole take's features in the stream's calibration of the moment, whatever the pieces; the
    calibration, measured again every 0.5 s over all final frames so far, ends within the bins of
    the whole take's; the buffer keeps what was asked for and drops the rest."""
    from mocapclass.body import features

    scene = read_bvh(sample("xia_neutral_01_000.bvh"))  # 327 frames at 120 fps: 82 feature frames
    at, mapping = _whole_take_positions(scene)
    values = scene.motion.values
    stream = features.FeatureStream(scene.skeleton, mapping, scene.motion.frame_time_s, keep_s=0.5, calibrate_s=0.5)
    checked = 0
    for k in range(0, len(values), 13):
        stream.push(values[k:k + 13])
        first = max(stream.kept, stream.count - 16)
        take = stream.take(first)
        expected, _ = features._columns(at, stream.calibration, FEATURE_RATE_HZ)
        for f in range(max(first, stream.kept + 7), stream.final):
            np.testing.assert_allclose(take.values[f - first], expected[f], rtol=0, atol=1e-12)
            checked += 1
    assert checked > 100 and stream.kept > 0 and stream.calibrations >= 4
    whole = features.Calibration.measure(at, mapping.up_axis, "take")
    bin_width = features.MEASURE_BIN * whole.leg_length
    # all but the last frames (not final yet when last measured) are in the stream's calibration
    partial = features.Calibration.measure({k: v[:stream.final] for k, v in at.items()}, mapping.up_axis, "take")
    assert abs(stream.calibration.ground - partial.ground) <= bin_width
    for unit in ("leg", "torso", "arm"):
        assert abs(stream.calibration.units[unit] - partial.units[unit]) <= 2 * bin_width
    assert abs(stream.calibration.ground - whole.ground) < 0.01 * whole.leg_length


def test_stream_features_refuse_a_frame_no_longer_kept():
    from mocapclass.body.features import FeatureStream

    scene = read_bvh(sample("xia_neutral_01_000.bvh"))
    stream = FeatureStream(scene.skeleton, map_joints(scene), scene.motion.frame_time_s, keep_s=0.5, calibrate_s=0.5)
    stream.push(scene.motion.values)
    with pytest.raises(ValueError, match="not kept"):
        stream.take(0)
