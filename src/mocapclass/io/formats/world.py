"""Scenes from world transforms: what the readers of formats that keep a node tree of transforms
(FBX, glTF, USD) share. A reader computes every joint's world transform at every frame; this turns
them into the BVH-like scene model (:func:`world_scene`): each joint's offset and its rotation
channels relative to its parent, position channels where a joint moves against its parent."""

from __future__ import annotations

import numpy as np

from ...body.scene import POSITION_CHANNELS, ROTATION_CHANNELS, Motion, Scene, Skeleton


def euler_matrices(angles_deg: np.ndarray, order: str) -> np.ndarray:
    """(F, 3) angles about X, Y, Z in degrees, applied in ``order`` (first letter first): (F, 3, 3)."""
    from scipy.spatial.transform import Rotation  # where such a file is read or written (0.05 s a process)
    columns = ["XYZ".index(a) for a in order]
    return Rotation.from_euler(order.lower(), angles_deg[:, columns], degrees=True).as_matrix()


def translation(v: np.ndarray) -> np.ndarray:
    m = np.broadcast_to(np.eye(4), v.shape[:-1] + (4, 4)).copy()
    m[..., :3, 3] = v
    return m


def rotation(r: np.ndarray) -> np.ndarray:
    m = np.broadcast_to(np.eye(4), r.shape[:-2] + (4, 4)).copy()
    m[..., :3, :3] = r
    return m


def scaling(s: np.ndarray) -> np.ndarray:
    m = np.broadcast_to(np.eye(4), s.shape[:-1] + (4, 4)).copy()
    m[..., 0, 0], m[..., 1, 1], m[..., 2, 2] = s[..., 0], s[..., 1], s[..., 2]
    return m


def rigid(world: np.ndarray, axes: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """World positions (F, J, 3) and rotations (F, J, 3, 3) of world transforms (F, J, 4, 4), their
    scale left out (each column's length), in our axes: ``axes``' rows are the file's axes in ours,
    times the unit (None: the file's axes and unit are ours)."""
    axes = np.eye(3) if axes is None else axes
    linear = world[:, :, :3, :3]
    norms = np.sqrt(np.einsum("...ij,...ij->...j", linear, linear))[..., None, :]  # columns' lengths: the scale
    rotations = linear / np.maximum(norms, 1e-12)
    if np.any(norms <= 1e-12):  # a column scaled to nothing: no rotation there
        rotations = np.where(norms > 1e-12, rotations, np.eye(3))
    basis = axes / np.linalg.norm(axes, axis=1, keepdims=True)
    if np.allclose(basis, np.eye(3)):  # the file's axes are ours (glTF, most FBX): only the unit
        return world[:, :, :3, 3] * np.diag(axes), rotations
    return world[:, :, :3, 3] @ axes.T, basis @ rotations @ basis.T


def angles_of(r: np.ndarray, channels: tuple[str, ...]) -> np.ndarray:
    """Angles (degrees, F x 3) of rotation matrices (F, 3, 3) in the intrinsic order of ``channels``
    (``Zrotation Xrotation Yrotation``: R = Rz @ Rx @ Ry), continuous over the take: of a rotation's
    two angle triples each frame takes the one nearer the frame before (a turn past 90 degrees
    about the middle axis stays a turn about it) and angles are unwrapped past 180."""
    i, j, k = ("XYZ".index(c[0]) for c in channels)
    s = 1.0 if (j - i) % 3 == 1 else -1.0  # an even (XYZ, YZX, ZXY) or odd order
    middle = np.arctan2(s * r[:, i, k], np.hypot(r[:, j, k], r[:, k, k]))
    first = np.arctan2(-s * r[:, j, k], r[:, k, k])
    last = np.arctan2(-s * r[:, i, j], r[:, i, i])
    one = np.degrees(np.column_stack([first, middle, last]))
    other = one * [1, -1, 1] + [180, 180, 180]  # the same rotation
    if len(one) > 1:
        def apart(a, b):
            return np.abs((a - b + 180.0) % 360.0 - 180.0).sum(axis=1)
        switch = apart(other[1:], one[:-1]) < apart(one[1:], one[:-1])
        flipped = np.concatenate([[False], np.cumsum(switch) % 2 == 1])
        one[flipped] = other[flipped]
    return np.unwrap(one, period=360.0, axis=0)


def local_motion(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """What the writers of node-tree formats (glTF, USD) key: each joint's local translation
    (F, J, 3: its position channels where it has them, else its offset) and rotation as a
    quaternion (F, J, 4: x, y, z, w) of its rotation channels, in the scene's units."""
    from scipy.spatial.transform import Rotation
    skeleton, values = scene.skeleton, scene.motion.values
    frames = len(values)
    translations = np.repeat(skeleton.offsets[None], frames, axis=0)
    quaternions = np.tile([0.0, 0.0, 0.0, 1.0], (frames, skeleton.joint_count, 1))
    for j, layout in enumerate(skeleton.channels):
        columns = values[:, skeleton.channel_starts[j]:skeleton.channel_starts[j] + len(layout)]
        for axis, channel in enumerate(POSITION_CHANNELS):
            if channel in layout:
                translations[:, j, axis] = columns[:, layout.index(channel)]
        turns = [k for k, c in enumerate(layout) if c in ROTATION_CHANNELS]
        if turns and frames:
            quaternions[:, j] = Rotation.from_euler("".join(layout[k][0] for k in turns), columns[:, turns],
                                                    degrees=True).as_quat()
    return translations, quaternions


BVH_ORDER = "YXZ"  # Y applied first: BVH's usual ``Zrotation Xrotation Yrotation``


def world_scene(path, names, parents, positions, rotations, rate, layouts, end_sites, warnings=()) -> Scene:
    """The BVH-like scene from world positions (F, J, 3) and rotations (F, J, 3, 3): each joint's
    rotation channels and animated translation as ``layouts`` says (per joint: its rotation order,
    first axis applied first, as FBX's ``RotationOrder``; whether its translation is animated; and
    the file's own angles about X, Y, Z at each frame, or None where the file keeps none), the joints
    ``end_sites`` (leaves) as End Sites of their parents."""
    frames, nodes = positions.shape[:2]
    ends = set(end_sites)
    index = np.cumsum([k not in ends for k in range(nodes)]) - 1  # node -> joint
    joints = [k for k in range(nodes) if k not in ends]
    offsets = np.zeros((len(joints), 3))
    channels, columns = [], []
    end_parents, end_offsets = [], []

    def local_position(k):
        p = parents[k]
        if p < 0:
            return positions[:, k]
        return np.einsum("fba,fb->fa", rotations[:, p], positions[:, k] - positions[:, p])

    for k in end_sites:
        end_parents.append(int(index[parents[k]]))
        end_offsets.append(local_position(k)[0] if frames else np.zeros(3))
    for j, k in enumerate(joints):
        p = parents[k]
        local_rotation = rotations[:, k] if p < 0 else np.swapaxes(rotations[:, p], 1, 2) @ rotations[:, k]
        local = local_position(k)
        offsets[j] = local[0]
        size = max(float(np.abs(local).max()), 1e-9)
        order, translated, angles = layouts[k]
        rotation_layout = tuple(f"{a}rotation" for a in reversed(order))  # the same rotation, BVH's way
        moves = p < 0 or translated or float(np.abs(local - local[0]).max()) > 1e-4 * size
        channels.append((POSITION_CHANNELS if moves else ()) + rotation_layout)
        if moves:
            columns.append(local)
        # the file's own angles where they are the local rotation (no pre-rotation, pivot or axis
        # change in between), else angles of the rotation itself
        exact = angles is not None and (not frames or np.allclose(euler_matrices(angles, order), local_rotation,
                                                                  rtol=0, atol=1e-9))
        columns.append(angles[:, ["XYZ".index(a) for a in reversed(order)]] if exact
                       else angles_of(local_rotation, rotation_layout))
    values = np.concatenate(columns, axis=1) if columns else np.zeros((frames, 0))
    skeleton = Skeleton([names[k] for k in joints], np.array([index[parents[k]] if parents[k] >= 0 else -1
                                                              for k in joints]), offsets, channels,
                        np.array(end_parents, dtype=int), np.array(end_offsets).reshape(-1, 3))
    return Scene(skeleton, Motion(1.0 / rate, values), path, list(warnings))
