"""Forward kinematics: world positions of every joint and end site for all frames at once."""

from __future__ import annotations

import numpy as np

from .scene import POSITION_CHANNELS, ROTATION_CHANNELS, Motion, Skeleton

AXIS_NAMES = ("X", "Y", "Z")


def local_transforms(skeleton: Skeleton, motion: Motion,
                     needed: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per-joint local rotation matrices (F, J, 3, 3) and translations (F, J, 3) (of the joints
    ``needed`` marks, a boolean mask; the others are left at rest).

    A joint's translation is its position channels where it has them (they replace the offset, as
    in every BVH exporter we read), else its rest offset. Its rotation is the product of its
    rotation channels in file order, intrinsic (``Z X Y`` gives Rz @ Rx @ Ry).
    """
    frames, joints = motion.frame_count, skeleton.joint_count
    rotations = np.broadcast_to(np.eye(3), (frames, joints, 3, 3)).copy()
    translations = np.broadcast_to(skeleton.offsets, (frames, joints, 3)).copy()
    by_order: dict[str, tuple[list[int], list[list[int]]]] = {}  # one call per rotation order
    for j, layout in enumerate(skeleton.channels):
        if needed is not None and not needed[j]:
            continue
        start = skeleton.channel_starts[j]
        for axis, name in enumerate(POSITION_CHANNELS):
            if name in layout:
                translations[:, j, axis] = motion.values[:, start + layout.index(name)]
        rotation_columns = [start + k for k, c in enumerate(layout) if c in ROTATION_CHANNELS]
        if rotation_columns:
            order = "".join(layout[c - start][0] for c in rotation_columns)
            group = by_order.setdefault(order, ([], []))
            group[0].append(j)
            group[1].append(rotation_columns)
    for order, (group_joints, columns) in by_order.items():
        if frames:
            rotations[:, group_joints] = euler_matrices(order, motion.values[:, np.array(columns)])
    return rotations, translations


def euler_matrices(order: str, degrees: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of intrinsic Euler angles (..., len(order)) in degrees, about the
    axes ``order`` names in turn (``"ZXY"``: Rz @ Rx @ Ry). Turning about an axis mixes two columns
    of the product so far, so each axis is two multiply-adds over all frames at once."""
    radians = np.moveaxis(np.radians(degrees), -1, 0)  # (axes, ...): each axis's angles contiguous
    out = np.zeros((3, 3) + radians.shape[1:])  # out[row, column]: one contiguous array per entry
    out[0, 0] = out[1, 1] = out[2, 2] = 1.0
    for k, name in enumerate(order):
        i = "XYZ".index(name.upper())
        a, b = (i + 1) % 3, (i + 2) % 3  # the plane the axis turns, right-handed
        c, s = np.cos(radians[k]), np.sin(radians[k])
        column_a = out[:, a].copy()
        out[:, a] *= c
        out[:, a] += out[:, b] * s
        out[:, b] *= c
        out[:, b] -= column_a * s
    return np.moveaxis(out, (0, 1), (-2, -1))


def forward_kinematics(skeleton: Skeleton, motion: Motion, points: np.ndarray | None = None) -> np.ndarray:
    """World positions (F, J + E, 3): the J joints in hierarchy order, then the E end sites; or
    only those of ``points`` (indices into that order), computing just the joints they hang from.

    Vectorised over frames, and over all joints of one tree depth at a time.
    """
    joints = skeleton.joint_count
    needed = None
    if points is not None:
        points = np.asarray(points, dtype=int)
        needed = np.zeros(joints, dtype=bool)
        for p in points:
            j = p if p < joints else skeleton.end_site_parents[p - joints]
            while j >= 0 and not needed[j]:
                needed[j] = True
                j = skeleton.parents[j]
    local_rot, local_pos = local_transforms(skeleton, motion, needed)
    world_rot = np.empty_like(local_rot)
    world_pos = np.empty_like(local_pos)
    depths = skeleton.depths()
    for depth in range(depths.max() + 1 if joints else 0):
        level = np.flatnonzero((depths == depth) & (True if needed is None else needed))
        if depth == 0:
            world_rot[:, level] = local_rot[:, level]
            world_pos[:, level] = local_pos[:, level]
            continue
        parents = skeleton.parents[level]
        parent_rot = world_rot[:, parents]
        world_rot[:, level] = parent_rot @ local_rot[:, level]
        world_pos[:, level] = world_pos[:, parents] + np.einsum("fjab,fjb->fja", parent_rot, local_pos[:, level])
    ends = skeleton.end_site_parents
    if points is not None:  # only the end sites asked for
        ends = ends[points[points >= joints] - joints]
        offsets = skeleton.end_site_offsets[points[points >= joints] - joints]
    else:
        offsets = skeleton.end_site_offsets
    end_pos = world_pos[:, ends] + np.einsum("fjab,jb->fja", world_rot[:, ends], offsets)
    if points is None:
        return np.concatenate([world_pos, end_pos], axis=1)
    out = np.empty((world_pos.shape[0], len(points), 3))
    out[:, points < joints] = world_pos[:, points[points < joints]]
    out[:, points >= joints] = end_pos
    return out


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
