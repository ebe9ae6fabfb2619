"""Per-frame motion features that every skeleton shares, extracted from a take (:func:`extract_features`)
or from frames as they arrive (:class:`FeatureStream`); their layout is :mod:`~mocapclass.body.layout`.

A take is resampled by time to :data:`FEATURE_RATE_HZ`; forward kinematics on the canonical joints
gives world positions, which are expressed relative to the pelvis (midpoint of the thighs) in a frame
that turns with the body's heading, and divided by the leg length. This removes actor size, units,
facing direction and rest-pose conventions, so a CMU take (120 fps, 31 joints) and a Bandai-Namco
take (30 fps, 22 joints, bones along +X) of the same motion give close features. The columns and
their groups are :mod:`~mocapclass.body.layout`'s.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, replace

import numpy as np

from ..parameters import REPRESENTATION as R
from ..kernels import filters
from .canonical import JointMapping
from ..errors import MocapFormatError
from .kinematics import forward_kinematics
from .layout import (ANCHOR, BONE_PARENT, FEATURE_COUNT, FEATURE_JOINTS, FEATURE_RATE_HZ, POSTURE_COUNT,
                     POSTURE_JOINTS, REQUIRED_JOINTS, TakeFeatures)
from .scene import Motion, Scene, Skeleton




def _source_positions(frame_time_s: float, rate_hz: float, start: int, stop: int) -> np.ndarray:
    """The (fractional) source frames of the feature frames of source frames start..stop-1."""
    duration = (stop - start - 1) * frame_time_s
    count = int(np.floor(duration * rate_hz + 0.01)) + 1  # tolerate rounded frame times (0.0333333)
    return np.arange(count) / rate_hz / frame_time_s + start


def _world_at(skeleton: Skeleton, values: np.ndarray, joints: list[int], source: np.ndarray) -> np.ndarray:
    """World positions (n, len(joints), 3) of ``joints`` at fractional frames ``source`` of the
    channel values (frames, channels), interpolated between the frames either side."""
    nearest = np.rint(source)
    source = np.where(np.abs(source - nearest) < 0.01, nearest, source)  # 120 -> 30 fps: on source frames
    last = len(values) - 1
    lower = np.minimum(np.floor(source).astype(int), last)
    upper = np.minimum(lower + 1, last)
    weight = source - lower
    upper = np.where(weight > 0, upper, lower)  # on a source frame: no neighbour needed
    needed, inverse = np.unique(np.concatenate([lower, upper]), return_inverse=True)
    positions = forward_kinematics(skeleton, Motion(1.0, values[needed]), joints)
    count = len(source)
    low, high = positions[inverse[:count]], positions[inverse[count:]]
    return low + (high - low) * weight[:, None, None]


def _unit(vectors: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return vectors / np.where(norm > 1e-12, norm, 1.0)


def _angle(a: np.ndarray, centre: np.ndarray, b: np.ndarray) -> np.ndarray:
    cos = np.einsum("fi,fi->f", _unit(a - centre), _unit(b - centre))
    return np.arccos(np.clip(cos, -1.0, 1.0))


def _position_joints(mapping: JointMapping) -> list[str]:
    """The canonical joints whose positions the features are made of (toes where the rig has them)."""
    return list(REQUIRED_JOINTS) + [c for c in ("left_toe", "right_toe") if c in mapping.joints]


def _check_mapping(mapping: JointMapping, source: str) -> None:
    missing = [c for c in REQUIRED_JOINTS if c not in mapping.joints]
    if missing:
        why = "no joint where a spine and two legs branch; " if "hips" in missing else ""  # a pose of the arms only
        raise MocapFormatError(source, None,
                               f"joints not found: {', '.join(missing)} ({why}map them in an annotation file)")
    if mapping.up_axis is None:
        raise MocapFormatError(source, None, "no up axis could be found")


def _smoothed(world: np.ndarray, rate_hz: float) -> np.ndarray:
    return filters.gaussian(world, R.smoothing_s * rate_hz)


def _joints(world: np.ndarray, names: list[str]) -> dict[str, np.ndarray]:
    at = {c: world[:, k] for k, c in enumerate(names)}
    for side in ("left", "right"):
        at.setdefault(f"{side}_toe", at[f"{side}_foot"])  # a rig without toes: the toe is the foot
    at["pelvis"] = (at["left_thigh"] + at["right_thigh"]) / 2
    return at


def _up_vector(up_axis: str) -> np.ndarray:
    up = np.zeros(3)
    up["XYZ".index(up_axis[1])] = 1.0 if up_axis[0] == "+" else -1.0
    return up


def _calibration_measures(at: dict[str, np.ndarray], up: np.ndarray) -> dict[str, np.ndarray]:
    """Per frame, what a calibration is made of: the length of each feature joint's incoming bone,
    of pelvis-head, pelvis-chest and chest-head (their medians), and the lowest foot's height (its
    2nd percentile)."""
    length = lambda a, b: np.linalg.norm(at[a] - at[b], axis=1)  # noqa: E731
    out = {c: length(c, BONE_PARENT[c]) for c in FEATURE_JOINTS}
    out |= {"pelvis_head": length("head", "pelvis"), "pelvis_chest": length("chest", "pelvis"),
            "chest_head": length("head", "chest")}
    feet = [np.minimum(at[f"{side}_foot"] @ up, at[f"{side}_toe"] @ up) for side in ("left", "right")]
    out["lowest_foot"] = np.minimum(*feet)
    return out




@dataclass(frozen=True)
class Calibration:
    """What the features of a take are measured in: its up axis, ground height, body-part lengths
    (the medians over the take's frames), and the body's height for the posture."""

    up: np.ndarray
    ground: float
    units: dict[str, float]  # leg, torso, arm, in the take's own units
    bones: dict[str, float]  # incoming bone of each feature joint, in the take's own units
    height: float  # leg chain plus pelvis-to-head chain

    @property
    def leg_length(self) -> float:
        return self.units["leg"]

    @classmethod
    def measure(cls, at: dict[str, np.ndarray], up_axis: str, source: str) -> "Calibration":
        """The calibration of a take's smoothed joint positions."""
        up = _up_vector(up_axis)
        measures = _calibration_measures(at, up)
        return cls.of(up, lambda name: float(np.median(measures[name])),
                      float(np.percentile(measures["lowest_foot"], R.ground_percentile)), source)

    @classmethod
    def of(cls, up: np.ndarray, median, ground: float, source: str) -> "Calibration":
        """A calibration from the medians of :func:`_calibration_measures` (``median(name)``) and the ground."""
        bone = {c: median(c) for c in FEATURE_JOINTS}
        leg_length = (bone["left_shin"] + bone["left_foot"] + bone["right_shin"] + bone["right_foot"]) / 2
        if not leg_length > 0:
            raise MocapFormatError(source, None, "the legs have zero length")
        units = {"leg": leg_length, "torso": median("pelvis_head"),
                 "arm": (bone["left_forearm"] + bone["left_hand"] + bone["right_forearm"] + bone["right_hand"]) / 2}
        if not min(units.values()) > 0:
            raise MocapFormatError(source, None, "the torso or the arms have zero length")
        return cls(up, ground, units, bone, leg_length + median("pelvis_chest") + median("chest_head"))


class _RunningMeasures:
    """The calibration measures of every frame so far, in histograms of fixed bins (memory bounded
    whatever the length): their medians and the ground within :data:`MEASURE_BIN` leg lengths."""

    def __init__(self, first: Calibration):
        self._bin = MEASURE_BIN * first.leg_length
        span = int(MEASURE_RANGE / MEASURE_BIN)
        self._low = {name: 0.0 for name in list(first.bones) + ["pelvis_head", "pelvis_chest", "chest_head"]}
        self._low["lowest_foot"] = first.ground - MEASURE_RANGE / 2 * first.leg_length
        self._counts = {name: np.zeros(span, dtype=np.int64) for name in self._low}
        self.frames = 0

    def add(self, measures: dict[str, np.ndarray]) -> None:
        for name, values in measures.items():
            bins = np.clip(((values - self._low[name]) / self._bin).astype(np.int64), 0, len(self._counts[name]) - 1)
            np.add.at(self._counts[name], bins, 1)
        self.frames += len(next(iter(measures.values())))

    def quantile(self, name: str, q: float) -> float:
        counts = np.cumsum(self._counts[name])
        index = int(np.searchsorted(counts, q * (counts[-1] - 1), side="right"))
        return self._low[name] + (index + 0.5) * self._bin

    def calibration(self, up: np.ndarray, source: str) -> Calibration:
        return Calibration.of(up, lambda name: self.quantile(name, 0.5),
                              self.quantile("lowest_foot", R.ground_percentile / 100), source)


MEASURE_BIN = 2e-4  # leg lengths: the resolution of a stream's calibration measures
MEASURE_RANGE = 4.0  # leg lengths: the range of lengths measured (and of heights, around the first ground)


def _columns(at: dict[str, np.ndarray], calibration: Calibration, rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """The feature values (frames, FEATURE_COUNT) and the posture (frames, POSTURE_COUNT) of
    smoothed joint positions."""
    up, ground, leg_length, units = calibration.up, calibration.ground, calibration.leg_length, calibration.units
    dt = 1.0 / rate_hz
    pelvis = at["pelvis"]
    n = len(pelvis)

    def derivative(values):
        return np.gradient(values, dt, axis=0) if n > 1 else np.zeros_like(values)

    across = (at["left_thigh"] - at["right_thigh"]) + (at["left_upper_arm"] - at["right_upper_arm"])
    left = _unit(across - np.outer(across @ up, up))
    forward = np.cross(left, up)
    to_body = np.stack([forward, left, np.broadcast_to(up, forward.shape)], axis=1)  # rows: body axes
    feet_height = {side: np.minimum(at[f"{side}_foot"] @ up, at[f"{side}_toe"] @ up) for side in ("left", "right")}
    root = np.column_stack([
        np.einsum("fab,fb->fa", to_body, derivative(pelvis)) / leg_length,
        (pelvis @ up - ground) / leg_length,
        np.cross(forward, derivative(forward)) @ up,  # yaw rate, right-handed about up
        (feet_height["left"] - ground) / leg_length,
        (feet_height["right"] - ground) / leg_length,
    ])
    columns = [root]
    for c in FEATURE_JOINTS:
        anchor, unit = ANCHOR[c]
        local = np.einsum("fab,fb->fa", to_body, at[c] - at[anchor]) / units[unit]
        columns += [local, derivative(local)]
    angles = [_angle(at[f"{side}_{outer}"], at[f"{side}_{middle}"], at[f"{side}_{inner}"])
              for outer, middle, inner in (("thigh", "shin", "foot"), ("upper_arm", "forearm", "hand"))
              for side in ("left", "right")]
    columns.append(np.column_stack(angles))
    return np.concatenate(columns, axis=1), _posture(at, calibration, derivative)


def _posture(at: dict[str, np.ndarray], calibration: Calibration, derivative) -> np.ndarray:
    """:data:`POSTURE_JOINTS` relative to the pelvis in the thighs' frame, pelvis height and
    horizontal speed, all over the body's height: (frames, POSTURE_COUNT)."""
    up, pelvis = calibration.up, at["pelvis"]
    across = at["left_thigh"] - at["right_thigh"]
    left = _unit(across - np.outer(across @ up, up))
    forward = np.cross(left, up)
    to_body = np.stack([forward, left, np.broadcast_to(up, forward.shape)], axis=1)
    joints = [np.einsum("fab,fb->fa", to_body, at[c] - pelvis) for c in POSTURE_JOINTS]
    velocity = derivative(pelvis)
    horizontal = np.linalg.norm(velocity - np.outer(velocity @ up, up), axis=1)
    return np.column_stack(joints + [pelvis @ up - calibration.ground, horizontal]) / calibration.height


def rig_of(skeleton: Skeleton) -> str:
    """A short name for a skeleton's rig: its joint names in order, hashed (8 hex digits)."""
    return hashlib.sha1("\n".join(skeleton.names).encode("utf-8")).hexdigest()[:8]


def _take_features(source: str, values: np.ndarray, posture: np.ndarray, rate_hz: float, calibration: Calibration,
                   first_source_frame: int, frame_time_s: float, source_frame_count: int,
                   rig: str = "") -> "TakeFeatures":
    leg_length = calibration.leg_length
    return TakeFeatures(source, values, rate_hz, leg_length, {c: b / leg_length for c, b in calibration.bones.items()},
                        first_source_frame, frame_time_s, source_frame_count, posture, rig)


def extract_features(scene: Scene, mapping: JointMapping, frame_range: tuple[int, int] | None = None,
                     rate_hz: float = FEATURE_RATE_HZ) -> TakeFeatures:
    """Features of a take (or of source frames ``frame_range`` = (first, last), inclusive).

    A take of one frame (a pose file, a T-pose) is that pose held still for one frame time."""
    frames = scene.motion.frame_count
    held = frames == 1 and frame_range in (None, (0, 0))
    if held:
        scene = replace(scene, motion=Motion(scene.motion.frame_time_s, scene.motion.values[[0, 0]]))
        frames, frame_range = 2, None
    start, stop = (0, frames) if frame_range is None else (frame_range[0], frame_range[1] + 1)
    if frames < 2:
        raise MocapFormatError(scene.source_path, None, "the take has no frames")
    if not 0 <= start < stop <= frames:
        raise MocapFormatError(scene.source_path, None,
                               f"frame range {start}-{stop - 1} is outside the take's frames 0-{frames - 1}")
    if stop - start < 2:
        raise MocapFormatError(scene.source_path, None, "needs at least 2 frames of motion")
    _check_mapping(mapping, scene.source_path)
    names = _position_joints(mapping)
    indices = mapping.indices(scene.skeleton)
    source = _source_positions(scene.motion.frame_time_s, rate_hz, start, stop)
    world = _world_at(scene.skeleton, scene.motion.values[:stop], [indices[c] for c in names], source)
    at = _joints(_smoothed(world, rate_hz), names)
    calibration = Calibration.measure(at, mapping.up_axis, scene.source_path)
    values, posture = _columns(at, calibration, rate_hz)
    return _take_features(scene.source_path, values, posture, rate_hz, calibration, start, scene.motion.frame_time_s,
                          stop - start - held, rig_of(scene.skeleton))


class FeatureStream:
    """The features of frames that arrive a few at a time (a capture stream), on the grid the
    features of the whole stream as one take would have. While fewer than ``calibrate_s`` seconds
    have arrived, all of them are measured as one take whenever features are asked for. From then
    on only the newest feature frames are computed, in a calibration (ground, body-part lengths)
    measured again every ``calibrate_s`` over all the frames so far, as the take's would be (the
    features kept are computed again then, and :attr:`calibrations` counts up). Between those, a
    feature frame is final once the smoothing of the positions no longer reaches past the newest
    one (:attr:`final`). ``keep_s`` of features are kept, at least; memory is bounded whatever the
    length of the stream."""

    def __init__(self, skeleton: Skeleton, mapping: JointMapping, frame_time_s: float, *, keep_s: float,
                 calibrate_s: float, source: str = "stream", rate_hz: float = FEATURE_RATE_HZ):
        _check_mapping(mapping, source)
        self.skeleton, self.mapping, self.frame_time_s, self.rate_hz, self.source = (
            skeleton, mapping, frame_time_s, rate_hz, source)
        self._names = _position_joints(mapping)
        indices = mapping.indices(skeleton)
        self._joint_indices = [indices[c] for c in self._names]
        self._keep = int(np.ceil(keep_s * rate_hz)) + 1
        self._calibrate = int(np.ceil(calibrate_s * rate_hz))
        self._radius = int(4.0 * R.smoothing_s * rate_hz + 0.5)  # gaussian_filter1d's reach (truncate 4)
        size = 2 * self._keep + 4 * self._radius + 8
        self._world = np.zeros((size, len(self._names), 3))
        self._values = np.zeros((size, FEATURE_COUNT))
        self._posture = np.zeros((size, POSTURE_COUNT))
        self._first = 0  # the stream's feature frame of row 0
        self._rows = 0
        self._last_two = np.zeros((0, skeleton.channel_count))  # the newest source frames, to interpolate from
        self._pending: list[np.ndarray] = []  # source frames pushed, not yet turned into positions
        self._received = 0  # source frames
        self.calibration: Calibration | None = None
        self.calibrations = 0  # times the calibration was measured (the features computed again)
        self._measures: _RunningMeasures | None = None  # of the final frames, once calibrate_s have come
        self._calibrated_at = 0  # feature frames at the last calibration
        self.final = 0  # feature frames before this are final
        self._measured = 0  # feature frames measured

    @property
    def count(self) -> int:
        """Feature frames of the frames pushed so far."""
        if self._pending:
            self._catch_up()
        return self._first + self._rows

    def push(self, frames: np.ndarray) -> None:
        """Take new source frames (F, channels); their features are computed when :meth:`take`
        asks for them."""
        self._pending.append(np.array(frames, dtype=float))  # a copy: the caller may reuse its array
        self._received += len(frames)

    def _catch_up(self) -> None:
        """The joints' positions at the feature frames of the frames pushed since the last time."""
        frames = np.concatenate([self._last_two] + self._pending)
        self._pending = []
        step = 1.0 / self.rate_hz / self.frame_time_s  # source frames per feature frame
        most = max(1, int(self._keep * step))  # source frames whose feature frames fit the buffer at once
        origin = self._received - len(frames)  # the stream frame of frames[0]
        for start in range(0, len(frames), most):
            held = frames[max(start - 2, 0):start + most]  # with the two frames before, to interpolate from
            last = origin + max(start - 2, 0) + len(held) - 1  # the stream frame of held[-1]
            newest = int(np.floor((last + 0.01) / step))  # the last feature frame between two frames held
            if newest >= self.count:
                source = np.arange(self.count, newest + 1) * step - (origin + max(start - 2, 0))
                self._append(_world_at(self.skeleton, held, self._joint_indices, source))
        self._last_two = frames[-2:]

    def _append(self, world: np.ndarray) -> None:
        if self._rows + len(world) > len(self._world):
            self._measure()  # what is dropped is measured first (and in the calibration)
            drop = self._rows - self._keep - 2 * self._radius - 2
            for buffer in (self._world, self._values, self._posture):
                buffer[:self._rows - drop] = buffer[drop:self._rows]
            self._rows -= drop
            self._first += drop
        self._world[self._rows:self._rows + len(world)] = world
        self._rows += len(world)

    def _measure(self) -> None:
        """Features of the frames that are not final yet (all of them when the calibration is measured)."""
        count = self._first + self._rows
        if self._measured == count:
            return
        if self._measures is None:  # as one take, until calibrate_s have come
            at = _joints(_smoothed(self._world[:self._rows], self.rate_hz), self._names)
            self.calibration = Calibration.measure(at, self.mapping.up_axis, self.source)
            self.calibrations += 1
            self._values[:self._rows], self._posture[:self._rows] = _columns(at, self.calibration, self.rate_hz)
            if count >= self._calibrate:
                self._measures = _RunningMeasures(self.calibration)
                self._add_measures(at, 0)
                self._calibrated_at = count
        else:
            self.final = max(self.final, self._first)  # (frames dropped before they were measured are not measured)
            first = self.final - self._first  # rows from here on change
            lo = max(first - self._radius - 1, 0)  # what their smoothing and derivative reach back to
            at = _joints(_smoothed(self._world[lo:self._rows], self.rate_hz), self._names)
            self._add_measures(at, first - lo)
            if count - self._calibrated_at >= self._calibrate:
                self.calibration = self._measures.calibration(self.calibration.up, self.source)
                self.calibrations += 1
                self._calibrated_at, first, lo = count, 0, 0
                at = _joints(_smoothed(self._world[:self._rows], self.rate_hz), self._names)
            values, posture = _columns(at, self.calibration, self.rate_hz)
            self._values[first:self._rows], self._posture[first:self._rows] = values[first - lo:], posture[first - lo:]
        self._measured = count

    def _add_measures(self, at: dict[str, np.ndarray], start: int) -> None:
        """The calibration measures of the frames that become final (from row ``start`` of ``at``,
        the kept frame :attr:`final` or the first kept), and :attr:`final` moved past them: a frame's
        derivative reaches the smoothed frame after it, whose smoothing reaches the radius beyond."""
        final = max(self.final, self._first + self._rows - self._radius - 1)
        end = start + final - max(self.final, self._first)
        if end > start:
            self._measures.add(_calibration_measures({k: v[start:end] for k, v in at.items()}, self.calibration.up))
        self.final = final

    @property
    def kept(self) -> int:
        """The first feature frame still kept."""
        return self._first

    def take(self, first: int) -> "TakeFeatures":
        """The features from the stream's feature frame ``first`` (at most :attr:`count` - keep_s
        back) to the newest, as a take numbered in the stream's source frames. Raises
        MocapFormatError while the frames cannot be measured (legs of zero length, say)."""
        if self._pending:  # first, so that the kept frames below are those after the frames pushed
            self._catch_up()
        if not self._first <= first < self.count:
            raise ValueError(f"feature frame {first} is not kept (kept: {self._first}-{self.count - 1})")
        self._measure()
        rows = slice(first - self._first, self._rows)
        start = int(np.rint(first / self.rate_hz / self.frame_time_s))
        return _take_features(self.source, self._values[rows].copy(), self._posture[rows].copy(), self.rate_hz,
                              self.calibration, start, self.frame_time_s, self._received - start,
                              rig_of(self.skeleton))


