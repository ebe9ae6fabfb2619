"""Forward kinematics: world positions of every joint and end site for all frames at once."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from .scene import POSITION_CHANNELS, ROTATION_CHANNELS, Motion, Skeleton

AXIS_NAMES = ("X", "Y", "Z")


def local_transforms(skeleton: Skeleton, motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    """Per-joint local rotation matrices (F, J, 3, 3) and translations (F, J, 3).

    A joint's translation is its position channels where it has them (they replace the offset, as
    in every BVH exporter we read), else its rest offset. Its rotation is the product of its
    rotation channels in file order, intrinsic (``Z X Y`` gives Rz @ Rx @ Ry).
    """
    frames, joints = motion.frame_count, skeleton.joint_count
    rotations = np.broadcast_to(np.eye(3), (frames, joints, 3, 3)).copy()
    translations = np.broadcast_to(skeleton.offsets, (frames, joints, 3)).copy()
    by_order: dict[str, tuple[list[int], list[list[int]]]] = {}  # one scipy call per rotation order
    for j, layout in enumerate(skeleton.channels):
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
            angles = motion.values[:, np.array(columns)]  # (F, joints in group, axes)
            matrices = Rotation.from_euler(order, angles.reshape(-1, len(order)), degrees=True).as_matrix()
            rotations[:, group_joints] = matrices.reshape(frames, len(group_joints), 3, 3)
    return rotations, translations


def forward_kinematics(skeleton: Skeleton, motion: Motion) -> np.ndarray:
    """World positions (F, J + E, 3): the J joints in hierarchy order, then the E end sites.

    Vectorised over frames, and over all joints of one tree depth at a time.
    """
    local_rot, local_pos = local_transforms(skeleton, motion)
    frames, joints = local_rot.shape[:2]
    world_rot = np.empty_like(local_rot)
    world_pos = np.empty_like(local_pos)
    depths = skeleton.depths()
    for depth in range(depths.max() + 1 if joints else 0):
        level = np.flatnonzero(depths == depth)
        if depth == 0:
            world_rot[:, level] = local_rot[:, level]
            world_pos[:, level] = local_pos[:, level]
            continue
        parents = skeleton.parents[level]
        parent_rot = world_rot[:, parents]
        world_rot[:, level] = parent_rot @ local_rot[:, level]
        world_pos[:, level] = world_pos[:, parents] + np.einsum("fjab,fjb->fja", parent_rot, local_pos[:, level])
    ends = skeleton.end_site_parents
    end_pos = world_pos[:, ends] + np.einsum("fjab,jb->fja", world_rot[:, ends], skeleton.end_site_offsets)
    return np.concatenate([world_pos, end_pos], axis=1)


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
