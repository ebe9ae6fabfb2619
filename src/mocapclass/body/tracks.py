"""Motion tracks: a stretch of a take as one sequence to align whole (:func:`motion_track`, the
plain :func:`plain_track`, the catalog's :func:`key_pose_track`), as a lane of the body sees it
(:func:`lane_track`), mirrored (:func:`mirrored_track`, :func:`mirrored_features`); and when a
take is moving (:func:`moving_span`)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..parameters import REPRESENTATION as R
from .layout import (ANGLE_FEATURES, ARM_JOINTS, FEATURE_JOINTS, POSTURE_COUNT, POSTURE_JOINTS, ROOT_FEATURES,
                     TakeFeatures, activity, column, columns, group_slices)

from ..kernels import filters


TRACK_COUNT = POSTURE_COUNT + 1 + len(R.track_gait_weights)




def moving_span(values: np.ndarray, margin: int = 3) -> tuple[int, int]:
    """First and last frame (inclusive) of the moving part of frames (n, FEATURE_COUNT), with
    ``margin`` frames of the standing before and after; the whole when fewer than
    ``R.min_moving_frames`` move."""
    moving = np.flatnonzero(activity(values) >= R.moving_speed)
    if len(moving) < R.min_moving_frames:
        return 0, len(values) - 1
    return max(int(moving[0]) - margin, 0), min(int(moving[-1]) + margin, len(values) - 1)


def gait_columns(take: TakeFeatures, first: int = 0, last: int | None = None) -> np.ndarray:
    """Two measures of gait that physics makes the same for every body and style, at each feature
    frame ``first..last`` over the ``R.gait_window_s`` around it: (frames, 2).

    - pendulum against spring: the correlation of the pelvis's rise and fall with the feet's spread
      (both with their moving average removed). A walk vaults over the stance leg, highest with the
      feet together (near -1); a run lands on it like a spring, lowest there (near +1). Times the
      pelvis speed up to one leg length per second, so standing counts as neither;
    - flight: the share of frames with both feet ``R.flight_height`` above the lowest foot of
      that window (a walk always has one foot down; a run, a dash, a jump leave the ground)."""
    last = take.frame_count - 1 if last is None else last
    span = max(3, int(round(R.gait_window_s * take.rate_hz)) | 1)
    lo, hi = max(0, first - span), min(take.frame_count, last + 1 + span)
    values = take.values[lo:hi]
    root = {name: column("root", name) for name in ROOT_FEATURES}
    smooth = lambda x: filters.uniform(x, span)  # noqa: E731
    rise = values[:, root["height"]] - smooth(values[:, root["height"]])
    apart = np.linalg.norm(values[:, columns("left_foot", "forward", "left")]
                           - values[:, columns("right_foot", "forward", "left")], axis=1)
    spread = apart - smooth(apart)
    correlation = smooth(rise * spread) / np.sqrt(smooth(rise * rise) * smooth(spread * spread) + 1e-12)
    speed = np.hypot(values[:, root["velocity_forward"]], values[:, root["velocity_left"]])
    lowest = np.minimum(values[:, root["left_foot_height"]], values[:, root["right_foot_height"]])
    flight = smooth((lowest - filters.minimum(lowest, span) > R.flight_height).astype(float))
    out = np.column_stack([correlation * np.clip(smooth(speed), 0.0, 1.0), flight])
    return out[first - lo:last + 1 - lo]


def motion_track(take: TakeFeatures, first: int = 0, last: int | None = None) -> np.ndarray:
    """What a stretch of feature frames ``first..last`` (inclusive) is aligned whole by, at
    ``R.track_rate_hz``: the posture (without the speed; its median over the stretch kept at
    ``R.track_posture_share``), the pelvis velocity forward and left relative to facing, signed,
    so walking back or sideways is not walking on, and the :func:`gait_columns`:
    (frames, TRACK_COUNT)."""
    last = take.frame_count - 1 if last is None else last
    frames = np.arange(first, last + 1, max(1, int(round(take.rate_hz / R.track_rate_hz))))
    return _track_at(take, frames, np.median(take.posture[frames, :-1], axis=0),
                     gait_columns(take, first, last)[frames - first])


def _track_at(take: TakeFeatures, frames: np.ndarray, median_posture: np.ndarray, gait: np.ndarray) -> np.ndarray:
    """The track's columns at feature frames ``frames``: posture less its share of
    ``median_posture``, velocity, and the frames' ``gait`` columns, weighted."""
    posture = take.posture[frames, :-1] - (1.0 - R.track_posture_share) * median_posture
    velocity = take.values[np.ix_(frames, columns("root", "velocity_forward", "velocity_left"))]
    return np.column_stack([posture, R.track_velocity_weight * velocity, gait * np.array(R.track_gait_weights)])


# The plain nearest neighbour's channels (benchmarks/bench_baseline.py's floor), kept as one of the
# candidates that name a stretch (:mod:`~mocapclass.recognition.stretches`): the whole posture, its median not
# removed, and the signed turning rate, so that which way the body turns is in them (a walk turning
# left is not one turning right). R.plain_yaw_weight: body heights one radian per second counts as.
PLAIN_COUNT = POSTURE_COUNT + 1


def plain_track(take: TakeFeatures, first: int = 0, last: int | None = None) -> np.ndarray:
    """The posture (:data:`POSTURE_JOINTS`, pelvis height and horizontal speed) and the signed yaw
    rate over feature frames ``first..last`` at ``R.track_rate_hz``: (frames, PLAIN_COUNT)."""
    last = take.frame_count - 1 if last is None else last
    frames = np.arange(first, last + 1, max(1, int(round(take.rate_hz / R.track_rate_hz))))
    yaw = take.values[frames, column("root", "yaw_rate")]
    return np.column_stack([take.posture[frames], R.plain_yaw_weight * yaw])


# Search by example also weighs the direction of travel relative to facing, whatever the speed (a
# style walks fast or slow, but to the left is to the left): body heights the direction counts as
# (chosen among 0.3, 0.6, 1.0 on half of the shared labelled takes), in full once moving faster
# than R.direction_full_speed leg lengths per second and less below.
KEY_POSE_TRACK_COUNT = TRACK_COUNT + 2


def key_pose_track(take: TakeFeatures, frames: np.ndarray) -> np.ndarray:
    """The :func:`motion_track`'s columns at feature frames ``frames`` (a take's key poses), the
    share of the median posture that is removed taken over the take's moving part, and the
    direction of travel (``R.direction_weight``): what search by example compares takes by,
    (len(frames), KEY_POSE_TRACK_COUNT)."""
    frames = np.asarray(frames, dtype=int)
    first, last = moving_span(take.values)
    track = _track_at(take, frames, np.median(take.posture[first:last + 1, :-1], axis=0), gait_columns(take)[frames])
    velocity = take.values[np.ix_(frames, columns("root", "velocity_forward", "velocity_left"))]
    speed = np.maximum(np.linalg.norm(velocity, axis=1, keepdims=True), R.direction_full_speed)
    return np.column_stack([track, R.direction_weight * velocity / speed])


def _posture_columns(joints) -> list[int]:
    return [3 * POSTURE_JOINTS.index(j) + axis for j in joints for axis in range(3)]


_CHEST_COLUMNS = _posture_columns(["chest"])
_ARM_COLUMNS = _posture_columns([j for j in POSTURE_JOINTS if j in ARM_JOINTS])
_LOWER_COLUMNS = _posture_columns([j for j in POSTURE_JOINTS if j not in ARM_JOINTS]) + \
    list(range(3 * len(POSTURE_JOINTS), TRACK_COUNT))  # and the pelvis height, speed and gait


def lane_track(track: np.ndarray, lane: str) -> np.ndarray:
    """A :func:`motion_track` as one lane (:data:`LANES`) sees it, the same columns with the rest
    zero: the lower body's joints, pelvis height, speed and gait; or the arms, from the chest (so a
    walk's sway under a wave is not the wave's)."""
    out = np.zeros_like(track)
    if lane == "lower":
        out[:, _LOWER_COLUMNS] = track[:, _LOWER_COLUMNS]
    else:
        arms = track[:, _ARM_COLUMNS].reshape(len(track), -1, 3) - track[:, None, _CHEST_COLUMNS]
        out[:, _ARM_COLUMNS] = arms.reshape(len(track), -1)
    return out


MIRRORED_POSTURE = (0, 1) + tuple(range(7, 12)) + tuple(range(2, 7))  # POSTURE_JOINTS, left and right swapped


def mirrored_track(track: np.ndarray) -> np.ndarray:
    """A :func:`motion_track` of the same motion done the other way round (left for right)."""
    joints = len(POSTURE_JOINTS)
    out = track.copy()
    mirrored = track[:, :3 * joints].reshape(len(track), joints, 3)[:, MIRRORED_POSTURE] * np.array([1.0, -1.0, 1.0])
    out[:, :3 * joints] = mirrored.reshape(len(track), -1)
    out[:, 3 * joints + 2] *= -1.0  # leftward speed
    return out


def _other_side(name: str) -> str:
    return name.replace("left_", "@").replace("right_", "left_").replace("@", "right_")


def mirrored_features(take: TakeFeatures) -> TakeFeatures:
    """The features of the same take done the other way round (left for right, turning and
    travelling to the other side): each side's joints and angles swapped, the body's leftward
    axis reversed. A left-hand wave from a right-hand one, for tests of left and right."""
    slices, values = group_slices(), take.values
    out = values.copy()
    root = slices["root"].start
    for name in ("velocity_left", "yaw_rate"):
        out[:, root + ROOT_FEATURES.index(name)] *= -1.0
    for name in ("left_foot_height", "right_foot_height"):
        out[:, root + ROOT_FEATURES.index(name)] = values[:, root + ROOT_FEATURES.index(_other_side(name))]
    for name in FEATURE_JOINTS:
        block = values[:, slices[_other_side(name)]].copy()
        block[:, [1, 4]] *= -1.0  # leftward position and velocity
        out[:, slices[name]] = block
    angles = slices["angles"].start
    for k, name in enumerate(ANGLE_FEATURES):
        out[:, angles + k] = values[:, angles + ANGLE_FEATURES.index(_other_side(name))]
    posture = None
    if take.posture is not None:
        joints = len(POSTURE_JOINTS)
        posture = take.posture.copy()
        mirrored = posture[:, :3 * joints].reshape(len(posture), joints, 3)[:, MIRRORED_POSTURE] * np.array([1.0, -1.0, 1.0])
        posture[:, :3 * joints] = mirrored.reshape(len(posture), -1)
    return replace(take, values=out, posture=posture, source=f"{take.source} (mirrored)")

