"""Forward kinematics: world positions of every joint and end site for all frames at once."""

from __future__ import annotations

import numpy as np

from ..kernels import compiled
from .scene import POSITION_CHANNELS, ROTATION_CHANNELS, Motion, Skeleton

AXIS_NAMES = ("X", "Y", "Z")
FRAMES_JOINTS_COMPILED = 200_000  # frames x joints from which the compiled loop runs (docs/speed.md)


@compiled.njit(error_model="numpy")
def _positions(values, parents, offsets, position_columns, rotation_columns, rotation_axes, needed,
               point_joints, point_offsets):
    """World positions (F, P, 3) of points hung at ``point_offsets`` from ``point_joints``: per
    frame, the joints ``needed`` in hierarchy order (a parent before its children), each joint's
    rotation its channels' turns in file order (intrinsic), its translation its position channels
    where it has them (they replace the offset), else its offset."""
    frames, joints = values.shape[0], len(parents)
    out = np.empty((frames, len(point_joints), 3))
    rotation = np.empty((joints, 3, 3))
    position = np.empty((joints, 3))
    local = np.empty((3, 3))
    for f in range(frames):
        for j in range(joints):
            if not needed[j]:
                continue
            for a in range(3):
                for b in range(3):
                    local[a, b] = 1.0 if a == b else 0.0
            for r in range(rotation_columns.shape[1]):
                column = rotation_columns[j, r]
                if column < 0:
                    break
                i = rotation_axes[j, r]
                a, b = (i + 1) % 3, (i + 2) % 3  # the plane the axis turns, right-handed
                angle = values[f, column] * (np.pi / 180.0)
                c, s = np.cos(angle), np.sin(angle)
                for row in range(3):  # local @ (turn about axis i): mixes columns a and b
                    column_a, column_b = local[row, a], local[row, b]
                    local[row, a] = column_a * c + column_b * s
                    local[row, b] = column_b * c - column_a * s
            t0, t1, t2 = offsets[j, 0], offsets[j, 1], offsets[j, 2]
            if position_columns[j, 0] >= 0:
                t0 = values[f, position_columns[j, 0]]
            if position_columns[j, 1] >= 0:
                t1 = values[f, position_columns[j, 1]]
            if position_columns[j, 2] >= 0:
                t2 = values[f, position_columns[j, 2]]
            p = parents[j]
            if p < 0:
                rotation[j] = local
                position[j, 0], position[j, 1], position[j, 2] = t0, t1, t2
                continue
            for a in range(3):
                position[j, a] = position[p, a] + rotation[p, a, 0] * t0 + rotation[p, a, 1] * t1 + rotation[p, a, 2] * t2
                for b in range(3):
                    rotation[j, a, b] = (rotation[p, a, 0] * local[0, b] + rotation[p, a, 1] * local[1, b]
                                         + rotation[p, a, 2] * local[2, b])
        for k in range(len(point_joints)):
            j = point_joints[k]
            for a in range(3):
                out[f, k, a] = position[j, a] + (rotation[j, a, 0] * point_offsets[k, 0] + rotation[j, a, 1]
                                                 * point_offsets[k, 1] + rotation[j, a, 2] * point_offsets[k, 2])
    return out


def _positions_numpy(values, parents, offsets, position_columns, rotation_columns, rotation_axes, needed,
                     point_joints, point_offsets):
    """:func:`_positions` over all frames at once, the same sums in the same order."""
    frames = values.shape[0]
    rotation, position = {}, {}
    for j in range(len(parents)):
        if not needed[j]:
            continue
        local = np.zeros((3, 3, frames))
        local[0, 0] = local[1, 1] = local[2, 2] = 1.0
        for r in range(rotation_columns.shape[1]):
            column = rotation_columns[j, r]
            if column < 0:
                break
            i = rotation_axes[j, r]
            a, b = (i + 1) % 3, (i + 2) % 3
            angle = values[:, column] * (np.pi / 180.0)
            c, s = np.cos(angle), np.sin(angle)
            column_a, column_b = local[:, a].copy(), local[:, b].copy()
            local[:, a] = column_a * c + column_b * s
            local[:, b] = column_b * c - column_a * s
        t = [values[:, position_columns[j, a]] if position_columns[j, a] >= 0 else np.full(frames, offsets[j, a])
             for a in range(3)]
        p = parents[j]
        if p < 0:
            rotation[j], position[j] = local, np.stack(t)
            continue
        up, at = rotation[p], position[p]
        position[j] = np.stack([at[a] + up[a, 0] * t[0] + up[a, 1] * t[1] + up[a, 2] * t[2] for a in range(3)])
        rotation[j] = np.stack([np.stack([up[a, 0] * local[0, b] + up[a, 1] * local[1, b] + up[a, 2] * local[2, b]
                                          for b in range(3)]) for a in range(3)])
    out = np.empty((frames, len(point_joints), 3))
    for k, j in enumerate(point_joints):
        o = point_offsets[k]
        for a in range(3):
            out[:, k, a] = position[j][a] + (rotation[j][a, 0] * o[0] + rotation[j][a, 1] * o[1]
                                             + rotation[j][a, 2] * o[2])
    return out


def forward_kinematics(skeleton: Skeleton, motion: Motion, points: np.ndarray | None = None) -> np.ndarray:
    """World positions (F, J + E, 3): the J joints in hierarchy order, then the E end sites; or
    only those of ``points`` (indices into that order), computing just the joints they hang from.
    One compiled pass over the frames (:func:`_positions`)."""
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
    kernel = _positions if compiled.large(len(motion.values) * int(needed.sum()), FRAMES_JOINTS_COMPILED) else _positions_numpy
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
