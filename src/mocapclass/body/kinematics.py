"""Forward kinematics: world positions of every joint and end site for all frames at once."""

from __future__ import annotations

import numpy as np

from ..kernels import compiled
from ..kernels import kinematics as kinematics_kernels
from .scene import POSITION_CHANNELS, ROTATION_CHANNELS, Motion, Skeleton

AXIS_NAMES = ("X", "Y", "Z")


def forward_kinematics(skeleton: Skeleton, motion: Motion, points: np.ndarray | None = None) -> np.ndarray:
    """World positions (F, J + E, 3): the J joints in hierarchy order, then the E end sites; or
    only those of ``points`` (indices into that order), computing just the joints they hang from.
    One compiled pass over the frames (:func:`kinematics_kernels.positions`)."""
    joints = skeleton.joint_count
    points = np.arange(joints + len(skeleton.end_site_parents)) if points is None else np.asarray(points, dtype=int)
    point_joints, point_offsets = points.copy(), np.zeros((len(points), 3))
    ends = points >= joints
    point_joints[ends] = skeleton.end_site_parents[points[ends] - joints]
    point_offsets[ends] = skeleton.end_site_offsets[points[ends] - joints]
    needed = np.zeros(joints, dtype=bool)
    for j in point_joints:
        while j >= 0 and not needed[j]:
            needed[j] = True
            j = skeleton.parents[j]
    position_columns = np.full((joints, 3), -1)
    rotation_columns = np.full((joints, max([len(c) for c in skeleton.channels] + [1])), -1)
    rotation_axes = np.zeros_like(rotation_columns)
    for j, layout in enumerate(skeleton.channels):
        start = skeleton.channel_starts[j]
        turns = [(start + k, "XYZ".index(c[0])) for k, c in enumerate(layout) if c in ROTATION_CHANNELS]
        for r, (column, axis) in enumerate(turns):
            rotation_columns[j, r], rotation_axes[j, r] = column, axis
        for axis, name in enumerate(POSITION_CHANNELS):
            if name in layout:
                position_columns[j, axis] = start + layout.index(name)
    if np.any(skeleton.parents >= np.arange(joints)):
        raise ValueError("joints must come after their parents")
    kernel = kinematics_kernels.positions if compiled.large(len(motion.values) * int(needed.sum()), compiled.FRAMES_JOINTS) else kinematics_kernels.positions_numpy
    return kernel(np.ascontiguousarray(motion.values, dtype=float), np.asarray(skeleton.parents, dtype=np.int64),
                  np.ascontiguousarray(skeleton.offsets, dtype=float), position_columns, rotation_columns,
                  rotation_axes, needed, point_joints.astype(np.int64), np.ascontiguousarray(point_offsets, dtype=float))


def rest_positions(skeleton: Skeleton) -> np.ndarray:
    """World positions (J + E, 3) of the rest pose (offsets only, no channels)."""
    zero = Motion(1.0, np.zeros((1, skeleton.channel_count)))
    # position channels replace offsets, so in the rest pose they take the offset values
    for j, layout in enumerate(skeleton.channels):
        for axis, name in enumerate(POSITION_CHANNELS):
            if name in layout:
                zero.values[0, skeleton.channel_starts[j] + layout.index(name)] = skeleton.offsets[j, axis]
    return forward_kinematics(skeleton, zero)[0]


def up_axis(positions: np.ndarray, top: np.ndarray, bottom: np.ndarray) -> tuple[int, int]:
    """The world up axis as (axis index, sign), from points that are above others over the take.

    ``top`` and ``bottom`` index into the point axis of ``positions`` (F, P, 3), e.g. the head and
    the feet. The rest pose cannot be trusted (Bandai-Namco's rest bones all lie along +X), so the
    mean over the posed frames decides.
    """
    up = (positions[:, top].mean(axis=1) - positions[:, bottom].mean(axis=1)).mean(axis=0)
    axis = int(np.argmax(np.abs(up)))
    return axis, 1 if up[axis] >= 0 else -1


def axis_label(axis: int, sign: int) -> str:
    return ("+" if sign > 0 else "-") + AXIS_NAMES[axis]
