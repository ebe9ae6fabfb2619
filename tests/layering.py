"""Composite takes as animators layer them: the lower body of one take (legs, pelvis, spine, head)
and the arms of another, of one rig, spliced in the joints' own rotations (each arm from its
shoulder or collar down); real material for recognition per body part."""

from __future__ import annotations

import os

import numpy as np

from mocapclass.body.canonical import SIDES
from mocapclass.errors import MocapFormatError
from mocapclass.io.takes import read_take


def arm_joints(skeleton, mapping) -> list[int]:
    """The joints of both arms: from each side's collar (or upper arm, where the rig has none) down."""
    roots = []
    for side in SIDES:
        name = mapping.joints.get(f"{side}_shoulder") or mapping.joints.get(f"{side}_upper_arm")
        if name is None:
            raise ValueError(f"the rig maps no {side} arm")
        roots.append(skeleton.index(name))
    out = []
    for j in range(skeleton.joint_count):
        k = j
        while k >= 0 and k not in roots:
            k = int(skeleton.parents[k])
        if k >= 0:
            out.append(j)
    return out


def layered(lower: str | os.PathLike, upper: str | os.PathLike, out: str | os.PathLike) -> int:
    """Write to ``out`` (BVH) the take whose arms move as ``upper``'s and the rest as ``lower``'s
    (both BVH of one skeleton and frame rate), as long as the shorter of the two; its frame count."""
    lower, upper = os.fspath(lower), os.fspath(upper)
    (a, mapping), (b, _) = read_take(lower), read_take(upper)
    if a.skeleton.names != b.skeleton.names or a.skeleton.channels != b.skeleton.channels:
        raise MocapFormatError(upper, None, f"not the skeleton of {lower}: layering needs one rig")
    if abs(a.motion.frame_time_s - b.motion.frame_time_s) > 1e-6:
        raise MocapFormatError(upper, None, f"not the frame rate of {lower}")
    frames = min(a.motion.frame_count, b.motion.frame_count)
    values = a.motion.values[:frames].copy()
    starts, skeleton = a.skeleton.channel_starts, a.skeleton
    for j in arm_joints(skeleton, mapping):
        count = len(skeleton.channels[j])
        values[:, starts[j]:starts[j] + count] = b.motion.values[:frames, starts[j]:starts[j] + count]
    with open(lower, "rb") as f:
        header = f.read().split(b"MOTION")[0].decode()
    with open(out, "w") as f:
        f.write(header.rstrip() + f"\nMOTION\nFrames: {frames}\nFrame Time: {a.motion.frame_time_s:.7f}\n")
        np.savetxt(f, values, fmt="%.6f")
    return frames
