"""Forward kinematics: rotation convention, a per-frame reference, bone lengths on real takes, up axis."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import SAMPLES, sample, shared_bvh_files
from mocapclass import Motion, Skeleton, read_bvh
from mocapclass.body.canonical import map_joints, reference_positions
from mocapclass.body.kinematics import forward_kinematics, rest_positions, up_axis


def _elementary(axis: str, degrees: float) -> np.ndarray:
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    return {"X": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
            "Y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "Z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]


def test_local_rotation_is_the_product_in_listed_order():
    skeleton = Skeleton(["root", "child"], [-1, 0], [[0, 0, 0], [1.0, 2.0, 3.0]],
                        [("Zrotation", "Xrotation", "Yrotation"), ()])
    motion = Motion(0.01, np.array([[30.0, -50.0, 70.0]]))
    expected = _elementary("Z", 30) @ _elementary("X", -50) @ _elementary("Y", 70)
    assert np.allclose(forward_kinematics(skeleton, motion)[0, 1], expected @ [1.0, 2.0, 3.0])
    assert np.allclose(forward_kinematics(skeleton, motion, [1]), forward_kinematics(skeleton, motion)[:, [1]])


def _reference_fk(skeleton: Skeleton, motion: Motion) -> np.ndarray:
    """Frame-by-frame, joint-by-joint FK written the slow, obvious way."""
    frames = []
    for values in motion.values:
        world = []
        for j, layout in enumerate(skeleton.channels):
            start = skeleton.channel_starts[j]
            translation = skeleton.offsets[j].copy()
            rotation = np.eye(3)
            for k, channel in enumerate(layout):
                if channel.endswith("position"):
                    translation["XYZ".index(channel[0])] = values[start + k]
                else:
                    rotation = rotation @ _elementary(channel[0], values[start + k])
            local = np.eye(4)
            local[:3, :3], local[:3, 3] = rotation, translation
            parent = skeleton.parents[j]
            world.append(local if parent < 0 else world[parent] @ local)
        points = [w[:3, 3] for w in world]
        for parent, offset in zip(skeleton.end_site_parents, skeleton.end_site_offsets):
            points.append(world[parent][:3, :3] @ offset + world[parent][:3, 3])
        frames.append(points)
    return np.array(frames)


@pytest.mark.parametrize("name", ["dataset-1_walk_normal_001.bvh", "xia_angry_13_000.bvh",
                                  "snu_wd2_long_broad_jump.bvh"])
def test_vectorised_fk_matches_the_per_frame_reference(name):
    scene = read_bvh(sample(name))
    motion = Motion(scene.motion.frame_time_s, scene.motion.values[:20])
    assert np.allclose(forward_kinematics(scene.skeleton, motion), _reference_fk(scene.skeleton, motion),
                       atol=1e-9)


def _bone_length_error(scene) -> float:
    """Largest change of any bone's length from its rest offset, as a fraction of skeleton height."""
    skeleton, values = scene.skeleton, scene.motion.values
    positions = forward_kinematics(skeleton, scene.motion)
    parents = np.concatenate([skeleton.parents, skeleton.end_site_parents])
    offsets = np.concatenate([skeleton.offsets, skeleton.end_site_offsets])
    # joints with animated translation channels (a root, Bandai-Namco's Hips) are not bones
    animated = {j for j, layout in enumerate(skeleton.channels) if "Xposition" in layout
                and np.ptp(values[:, skeleton.channel_starts[j] + layout.index("Xposition")]) > 1e-9}
    bones = np.array([b for b in np.flatnonzero(parents >= 0) if b not in animated])
    lengths = np.linalg.norm(positions[:, bones] - positions[:, parents[bones]], axis=2)
    height = np.ptp(positions[0], axis=0).max()
    return float(np.abs(lengths - np.linalg.norm(offsets[bones], axis=1)).max() / height)


def test_bone_lengths_constant_on_samples():
    for path in SAMPLES.glob("*.bvh"):
        assert _bone_length_error(read_bvh(path)) < 1e-3, path.name


@pytest.mark.parametrize("path", shared_bvh_files(), ids=lambda p: p.name)
def test_bone_lengths_constant_on_shared_takes(path, shared):
    assert _bone_length_error(read_bvh(path)) < 1e-3


def test_up_axis_from_posed_frames_not_rest_pose():
    scene = read_bvh(sample("dataset-1_walk_normal_001.bvh"))
    idx = map_joints(scene).indices(scene.skeleton)
    head, feet = np.array([idx["head"]]), np.array([idx["left_foot"], idx["right_foot"]])
    rest = rest_positions(scene.skeleton)[None]
    assert up_axis(rest, head, feet)[0] == 0  # Bandai-Namco's rest bones all lie along +X
    posed = reference_positions(scene)
    assert up_axis(posed, head, feet) == (1, 1)
    z_up = posed @ Rotation.from_euler("X", 90, degrees=True).as_matrix().T  # +Y becomes +Z
    assert up_axis(z_up, head, feet) == (2, 1)
    assert up_axis(-z_up, head, feet) == (2, -1)
