"""The layout of the features every skeleton shares: their rate, groups and columns, the body parts
and lanes over them, how fast each part moves, and :class:`TakeFeatures`, a take's features.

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

from dataclasses import dataclass

import numpy as np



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
ARM_JOINTS = {j for j in FEATURE_JOINTS if j.split("_", 1)[-1] in BODY_PARTS["arms"]}
_SIDE_PART_JOINTS = {
    "legs": _PART_JOINTS["legs"], "torso": _PART_JOINTS["torso"],
    **{f"{side}_arm": np.array([k for k, j in enumerate(FEATURE_JOINTS) if j in ARM_JOINTS and j.startswith(f"{side}_")])
       for side in ("left", "right")}}


def joints_of(parts: tuple[str, ...]) -> list[str]:
    """The feature joints on ``parts`` (:data:`PARTS`), in :data:`FEATURE_JOINTS` order."""
    kept = {int(k) for p in parts for k in _SIDE_PART_JOINTS[p]}
    return [j for k, j in enumerate(FEATURE_JOINTS) if k in kept]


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
        elif (name in ARM_JOINTS) == (lane == "upper"):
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


