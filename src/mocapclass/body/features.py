"""Per-frame motion features that every skeleton shares.

A take is resampled by time to :data:`FEATURE_RATE_HZ`; forward kinematics on the canonical joints
gives world positions, which are expressed relative to the pelvis (midpoint of the thighs) in a frame
that turns with the body's heading, and divided by the leg length. This removes actor size, units,
facing direction and rest-pose conventions, so a CMU take (120 fps, 31 joints) and a Bandai-Namco
take (30 fps, 22 joints, bones along +X) of the same motion give close features.

Features come in groups, one per canonical joint plus ``root`` and ``angles``; importances and
similarities work per group (the thesis's per-joint comparison):

- ``root``: pelvis velocity (forward, left, up) in leg lengths per second, pelvis height above the
  ground, yaw rate (rad/s), left and right foot heights above the ground;
- each joint of :data:`FEATURE_JOINTS`: position (forward, left, up) relative to its anchor (see
  :data:`ANCHOR`) in units of its body part, and its velocity in that frame, per second;
- ``angles``: knee and elbow angles in radians (pi = straight).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, replace

import numpy as np

from ..kernels import filters
from .canonical import JointMapping
from ..errors import MocapFormatError
from .kinematics import forward_kinematics
from .scene import Motion, Scene, Skeleton

FEATURE_RATE_HZ = 30.0
FEATURE_JOINTS = ("chest", "head") + tuple(
    f"{side}_{part}" for side in ("left", "right")
    for part in ("upper_arm", "forearm", "hand", "shin", "foot", "toe"))
ROOT_FEATURES = ("velocity_forward", "velocity_left", "velocity_up", "height", "yaw_rate",
                 "left_foot_height", "right_foot_height")
ANGLE_FEATURES = ("left_knee", "right_knee", "left_elbow", "right_elbow")
JOINT_COLUMNS = ("forward", "left", "up", "velocity_forward", "velocity_left", "velocity_up")  # a feature joint's six
GROUPS: tuple[tuple[str, int], ...] = (("root", len(ROOT_FEATURES)),) + tuple(
    (joint, 6) for joint in FEATURE_JOINTS) + (("angles", len(ANGLE_FEATURES)),)
FEATURE_COUNT = sum(size for _, size in GROUPS)
# Each feature joint is measured from an anchor, in units of the body part it belongs to, so that
# proportions (hip width, arm length, torso height), which differ between rigs, do not show: the
# torso from the pelvis in torso lengths, the shoulders from the chest in torso lengths, elbows and
# wrists from the shoulder in arm lengths, knees, ankles and toes from the hip in leg lengths.
ANCHOR = {"chest": ("pelvis", "torso"), "head": ("pelvis", "torso")} | {
    f"{side}_{part}": (anchor if anchor == "chest" else f"{side}_{anchor}", unit)
    for side in ("left", "right") for part, anchor, unit in (
        ("upper_arm", "chest", "torso"), ("forearm", "upper_arm", "arm"), ("hand", "upper_arm", "arm"),
        ("shin", "thigh", "leg"), ("foot", "thigh", "leg"), ("toe", "thigh", "leg"))}
# The canonical joint each feature joint hangs from: its incoming bone scales its importance.
BONE_PARENT = {"chest": "hips", "head": "chest"} | {
    f"{side}_{part}": parent if parent in ("chest", "hips") else f"{side}_{parent}"
    for side in ("left", "right") for part, parent in (
        ("upper_arm", "chest"), ("forearm", "upper_arm"), ("hand", "forearm"),
        ("shin", "thigh"), ("foot", "shin"), ("toe", "foot"))}
REQUIRED_JOINTS = ("hips", "chest", "head") + tuple(
    f"{side}_{part}" for side in ("left", "right")
    for part in ("upper_arm", "forearm", "hand", "thigh", "shin", "foot"))
# The whole-body posture a stretch is aligned by, whole, against the training samples (what makes a
# plain nearest neighbour strong across performers): these joints relative to the pelvis, in a frame
# turned with the line between the thighs, over the body's height (leg chain plus pelvis-to-head
# chain), then the pelvis height over the ground and its horizontal speed per second, over height.
POSTURE_JOINTS = ("chest", "head") + tuple(f"{side}_{part}" for side in ("left", "right")
                                           for part in ("upper_arm", "forearm", "hand", "shin", "foot"))
POSTURE_COUNT = 3 * len(POSTURE_JOINTS) + 2
SMOOTHING_S = 0.05  # Gaussian smoothing of positions before differentiating: removes capture jitter


def group_slices() -> dict[str, slice]:
    out, start = {}, 0
    for name, size in GROUPS:
        out[name] = slice(start, start + size)
        start += size
    return out


def column(group: str, name: str) -> int:
    """The feature column of ``group``'s ``name``: ``root`` and one of :data:`ROOT_FEATURES`,
    ``angles`` and one of :data:`ANGLE_FEATURES`, a feature joint and one of :data:`JOINT_COLUMNS`."""
    names = ROOT_FEATURES if group == "root" else ANGLE_FEATURES if group == "angles" else JOINT_COLUMNS
    if group not in _SLICES or name not in names:
        raise KeyError(f"no feature column {group}.{name}")
    return _SLICES[group].start + names.index(name)


def columns(group: str, *names: str) -> list[int]:
    """:func:`column` of each name."""
    return [column(group, name) for name in names]


_SLICES = group_slices()
_POSITION = ("forward", "left", "up")
_VELOCITY_COLUMNS = np.array([c for g in FEATURE_JOINTS for c in columns(g, *(f"velocity_{a}" for a in _POSITION))])


def _joint_speeds(values: np.ndarray) -> np.ndarray:
    """Speed of every feature joint: (..., FEATURE_COUNT) -> (..., len(FEATURE_JOINTS))."""
    return np.linalg.norm(values[..., _VELOCITY_COLUMNS].reshape(values.shape[:-1] + (-1, 3)), axis=-1)


def activity(values: np.ndarray) -> np.ndarray:
    """How much each frame or key pose (..., FEATURE_COUNT) moves: mean joint speed, per second."""
    return _joint_speeds(values).mean(axis=-1)


BODY_PARTS = {"legs": ("shin", "foot", "toe"), "arms": ("upper_arm", "forearm", "hand"), "torso": ("chest", "head")}
_PART_JOINTS = {part: np.array([k for k, j in enumerate(FEATURE_JOINTS) if j.split("_", 1)[-1] in joints])
                for part, joints in BODY_PARTS.items()}


def part_activity(values: np.ndarray) -> np.ndarray:
    """:func:`activity` per body part (legs, arms, torso): (..., 3)."""
    speeds = _joint_speeds(values)
    return np.stack([speeds[..., joints].mean(axis=-1) for joints in _PART_JOINTS.values()], axis=-1)


_POSITION_COLUMNS = _VELOCITY_COLUMNS - 3

# The body parts a class can be about (`learn --parts`; "arms" is both arms), and the two lanes
# recognition per body part runs in: the lower body carries the pelvis, spine and head with it (a
# walk's torso is the walk's), the upper body is the arms. A class whose parts lie in one lane is
# matched there on that lane alone; one whose parts are in both is a whole-body class.
PARTS = ("legs", "torso", "left_arm", "right_arm")
PART_ALIASES = {"arms": ("left_arm", "right_arm")}
LANES = {"lower": ("legs", "torso"), "upper": ("left_arm", "right_arm")}
_ARM_JOINTS = {j for j in FEATURE_JOINTS if j.split("_", 1)[-1] in BODY_PARTS["arms"]}
_SIDE_PART_JOINTS = {
    "legs": _PART_JOINTS["legs"], "torso": _PART_JOINTS["torso"],
    **{f"{side}_arm": np.array([k for k, j in enumerate(FEATURE_JOINTS) if j in _ARM_JOINTS and j.startswith(f"{side}_")])
       for side in ("left", "right")}}


def parse_parts(text: str) -> tuple[str, ...]:
    """``legs,arms`` -> the :data:`PARTS` named (``arms`` is both), in :data:`PARTS` order; a
    ValueError naming what is not a part."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    bad = [n for n in names if n not in PARTS and n not in PART_ALIASES]
    if bad or not names:
        raise ValueError(f"not a body part: {', '.join(bad) or repr(text)} (one or more of "
                         f"{', '.join(PARTS + tuple(PART_ALIASES))}, comma-separated)")
    chosen = {p for n in names for p in PART_ALIASES.get(n, (n,))}
    return tuple(p for p in PARTS if p in chosen)


def lane_of(parts: tuple[str, ...]) -> str | None:
    """The lane (:data:`LANES`) holding all of ``parts``, or None for a whole-body class."""
    return next((lane for lane, held in LANES.items() if set(parts) <= set(held)), None)


def parts_motion(values: np.ndarray) -> np.ndarray:
    """How far each of :data:`PARTS` moves over key poses (n, FEATURE_COUNT): the mean over the
    part's joints of their positions' spread (the root of the summed variances of the three axes,
    each joint from its anchor in its body part's lengths), (len(PARTS),). Far, not fast: a bow
    moves the torso slowly but far (its spread 0.82-1.00 of its most moving part's over Bandai's
    15 styles, against the gestures' medians of 0.12-0.34), where its speed is as the arms'."""
    if len(values) < 2:
        return np.zeros(len(PARTS))
    spread = np.sqrt(values[:, _POSITION_COLUMNS].reshape(len(values), -1, 3).var(axis=0).sum(axis=-1))
    return np.array([spread[_SIDE_PART_JOINTS[p]].mean() for p in PARTS])


def lane_columns(lane: str) -> np.ndarray:
    """The feature columns (of :data:`GROUPS`) of one lane's parts: the arms' joints and elbows, or
    the rest (the root's, the legs', the torso's and the knees)."""
    out = []
    for name, size in GROUPS:
        group = range(_SLICES[name].start, _SLICES[name].start + size)
        if name == "angles":
            out += [c for c, angle in zip(group, ANGLE_FEATURES) if ("elbow" in angle) == (lane == "upper")]
        elif (name in _ARM_JOINTS) == (lane == "upper"):
            out += list(group)
    return np.array(out)


def lane_activity(values: np.ndarray, lane: str) -> np.ndarray:
    """How much one lane moves per frame: the most moving of its parts (:data:`LANES`), each part's
    :func:`activity` over its joints (a wave with one hand is not halved by the other one's rest)."""
    speeds = _joint_speeds(values)
    return np.max([speeds[..., _SIDE_PART_JOINTS[p]].mean(axis=-1) for p in LANES[lane]], axis=0)


def keypose_motion(values: np.ndarray, times_s: np.ndarray) -> np.ndarray:
    """How much the body moves around each key pose (n, FEATURE_COUNT): mean joint displacement
    between the neighbouring key poses, per second. Unlike :func:`activity` at the key pose itself,
    this does not vanish at turning points of a swing, where the joints stand still for an instant."""
    if len(values) < 2:
        return np.zeros(len(values))
    return _keypose_steps(values, times_s).mean(axis=-1)


def _keypose_steps(values: np.ndarray, times_s: np.ndarray) -> np.ndarray:
    positions = values[:, _POSITION_COLUMNS].reshape(len(values), -1, 3)
    return np.linalg.norm(np.gradient(positions, times_s, axis=0), axis=-1)


def keypose_part_motion(values: np.ndarray, times_s: np.ndarray) -> np.ndarray:
    """:func:`keypose_motion` per body part (legs, arms, torso): (n, 3). A wave moves the arms
    only, which the whole body's mean hardly shows."""
    if len(values) < 2:
        return np.zeros((len(values), len(_PART_JOINTS)))
    steps = _keypose_steps(values, times_s)
    return np.stack([steps[:, joints].mean(axis=-1) for joints in _PART_JOINTS.values()], axis=-1)


@dataclass
class TakeFeatures:
    """A take's features at :data:`FEATURE_RATE_HZ`: ``values`` is (frames, FEATURE_COUNT)."""

    source: str
    values: np.ndarray
    rate_hz: float
    leg_length: float  # in the take's own units
    bone_lengths: dict[str, float]  # incoming bone of each feature joint, in leg lengths
    first_source_frame: int  # the take's frame where these features start
    source_frame_time_s: float
    source_frame_count: int = 0  # the take's frames these features cover
    posture: np.ndarray | None = None  # (frames, POSTURE_COUNT), see :data:`POSTURE_JOINTS`
    rig: str = ""  # the skeleton's joint names, hashed: takes of one rig share it (:func:`rig_of`)

    @property
    def frame_count(self) -> int:
        return int(self.values.shape[0])

    @property
    def duration_s(self) -> float:
        return max(self.frame_count - 1, 0) / self.rate_hz

    def source_frame(self, feature_frame):
        """The take's frame number at a feature frame (scalar or array)."""
        seconds = np.asarray(feature_frame) / self.rate_hz
        return np.rint(seconds / self.source_frame_time_s).astype(int) + self.first_source_frame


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
    return filters.gaussian(world, SMOOTHING_S * rate_hz)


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


GROUND_PERCENTILE = 2.0  # of the lowest foot's height: the ground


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
                      float(np.percentile(measures["lowest_foot"], GROUND_PERCENTILE)), source)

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
                              self.quantile("lowest_foot", GROUND_PERCENTILE / 100), source)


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
        self._radius = int(4.0 * SMOOTHING_S * rate_hz + 0.5)  # gaussian_filter1d's reach (truncate 4)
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


TRACK_RATE_HZ = 10.0  # a stretch is aligned whole at this rate (30 Hz measured the same, 9x the cost)
TRACK_VELOCITY_WEIGHT = 0.45  # body heights that one leg length per second of travel counts as
# A style holds the body its own way (a proud chest back, a tired stoop) through the whole motion:
# of a stretch's median posture only this share is kept, the rest of each frame is its change from it.
TRACK_POSTURE_SHARE = 0.5
GAIT_WINDOW_S = 1.0  # about one stride: the span the gait columns are measured over
FLIGHT_HEIGHT = 0.03  # leg lengths above the local ground both feet must be for a frame in the air
TRACK_GAIT_WEIGHTS = (0.3, 1.0)  # body heights that the gait columns' full range counts as
TRACK_COUNT = POSTURE_COUNT + 1 + len(TRACK_GAIT_WEIGHTS)


MOVING_SPEED = 0.3  # mean joint speed (leg lengths per second) of a frame that is not standing
MIN_MOVING_FRAMES = 10  # fewer moving frames than this are standing with a fidget


def moving_span(values: np.ndarray, margin: int = 3) -> tuple[int, int]:
    """First and last frame (inclusive) of the moving part of frames (n, FEATURE_COUNT), with
    ``margin`` frames of the standing before and after; the whole when fewer than
    :data:`MIN_MOVING_FRAMES` move."""
    moving = np.flatnonzero(activity(values) >= MOVING_SPEED)
    if len(moving) < MIN_MOVING_FRAMES:
        return 0, len(values) - 1
    return max(int(moving[0]) - margin, 0), min(int(moving[-1]) + margin, len(values) - 1)


def gait_columns(take: TakeFeatures, first: int = 0, last: int | None = None) -> np.ndarray:
    """Two measures of gait that physics makes the same for every body and style, at each feature
    frame ``first..last`` over the :data:`GAIT_WINDOW_S` around it: (frames, 2).

    - pendulum against spring: the correlation of the pelvis's rise and fall with the feet's spread
      (both with their moving average removed). A walk vaults over the stance leg, highest with the
      feet together (near -1); a run lands on it like a spring, lowest there (near +1). Times the
      pelvis speed up to one leg length per second, so standing counts as neither;
    - flight: the share of frames with both feet :data:`FLIGHT_HEIGHT` above the lowest foot of
      that window (a walk always has one foot down; a run, a dash, a jump leave the ground)."""
    last = take.frame_count - 1 if last is None else last
    span = max(3, int(round(GAIT_WINDOW_S * take.rate_hz)) | 1)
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
    flight = smooth((lowest - filters.minimum(lowest, span) > FLIGHT_HEIGHT).astype(float))
    out = np.column_stack([correlation * np.clip(smooth(speed), 0.0, 1.0), flight])
    return out[first - lo:last + 1 - lo]


def motion_track(take: TakeFeatures, first: int = 0, last: int | None = None) -> np.ndarray:
    """What a stretch of feature frames ``first..last`` (inclusive) is aligned whole by, at
    :data:`TRACK_RATE_HZ`: the posture (without the speed; its median over the stretch kept at
    :data:`TRACK_POSTURE_SHARE`), the pelvis velocity forward and left relative to facing, signed,
    so walking back or sideways is not walking on, and the :func:`gait_columns`:
    (frames, TRACK_COUNT)."""
    last = take.frame_count - 1 if last is None else last
    frames = np.arange(first, last + 1, max(1, int(round(take.rate_hz / TRACK_RATE_HZ))))
    return _track_at(take, frames, np.median(take.posture[frames, :-1], axis=0),
                     gait_columns(take, first, last)[frames - first])


def _track_at(take: TakeFeatures, frames: np.ndarray, median_posture: np.ndarray, gait: np.ndarray) -> np.ndarray:
    """The track's columns at feature frames ``frames``: posture less its share of
    ``median_posture``, velocity, and the frames' ``gait`` columns, weighted."""
    posture = take.posture[frames, :-1] - (1.0 - TRACK_POSTURE_SHARE) * median_posture
    velocity = take.values[np.ix_(frames, columns("root", "velocity_forward", "velocity_left"))]
    return np.column_stack([posture, TRACK_VELOCITY_WEIGHT * velocity, gait * np.array(TRACK_GAIT_WEIGHTS)])


# The plain nearest neighbour's channels (benchmarks/bench_baseline.py's floor), kept as one of the
# candidates that name a stretch (:mod:`~mocapclass.recognition.stretches`): the whole posture, its median not
# removed, and the signed turning rate, so that which way the body turns is in them (a walk turning
# left is not one turning right). PLAIN_YAW_WEIGHT: body heights one radian per second counts as.
PLAIN_YAW_WEIGHT = 0.3
PLAIN_COUNT = POSTURE_COUNT + 1


def plain_track(take: TakeFeatures, first: int = 0, last: int | None = None) -> np.ndarray:
    """The posture (:data:`POSTURE_JOINTS`, pelvis height and horizontal speed) and the signed yaw
    rate over feature frames ``first..last`` at :data:`TRACK_RATE_HZ`: (frames, PLAIN_COUNT)."""
    last = take.frame_count - 1 if last is None else last
    frames = np.arange(first, last + 1, max(1, int(round(take.rate_hz / TRACK_RATE_HZ))))
    yaw = take.values[frames, column("root", "yaw_rate")]
    return np.column_stack([take.posture[frames], PLAIN_YAW_WEIGHT * yaw])


# Search by example also weighs the direction of travel relative to facing, whatever the speed (a
# style walks fast or slow, but to the left is to the left): body heights the direction counts as
# (chosen among 0.3, 0.6, 1.0 on half of the shared labelled takes), in full once moving faster
# than DIRECTION_FULL_SPEED leg lengths per second and less below.
DIRECTION_WEIGHT = 0.6
DIRECTION_FULL_SPEED = 0.5
KEY_POSE_TRACK_COUNT = TRACK_COUNT + 2


def key_pose_track(take: TakeFeatures, frames: np.ndarray) -> np.ndarray:
    """The :func:`motion_track`'s columns at feature frames ``frames`` (a take's key poses), the
    share of the median posture that is removed taken over the take's moving part, and the
    direction of travel (:data:`DIRECTION_WEIGHT`): what search by example compares takes by,
    (len(frames), KEY_POSE_TRACK_COUNT)."""
    frames = np.asarray(frames, dtype=int)
    first, last = moving_span(take.values)
    track = _track_at(take, frames, np.median(take.posture[first:last + 1, :-1], axis=0), gait_columns(take)[frames])
    velocity = take.values[np.ix_(frames, columns("root", "velocity_forward", "velocity_left"))]
    speed = np.maximum(np.linalg.norm(velocity, axis=1, keepdims=True), DIRECTION_FULL_SPEED)
    return np.column_stack([track, DIRECTION_WEIGHT * velocity / speed])


def _posture_columns(joints) -> list[int]:
    return [3 * POSTURE_JOINTS.index(j) + axis for j in joints for axis in range(3)]


_CHEST_COLUMNS = _posture_columns(["chest"])
_ARM_COLUMNS = _posture_columns([j for j in POSTURE_JOINTS if j in _ARM_JOINTS])
_LOWER_COLUMNS = _posture_columns([j for j in POSTURE_JOINTS if j not in _ARM_JOINTS]) + \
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

