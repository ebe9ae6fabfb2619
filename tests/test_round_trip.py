"""Every writer's files read back as the take written: real sample takes of each rig written as
glTF (binary and JSON) and USD (text and binary) by ``convert``, then read."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import sample
from mocapclass.body.kinematics import forward_kinematics
from mocapclass.io.formats import convert, load_scene, read_bvh

# three rigs: 22 joints of 6 channels with bones along +X (Bandai-Namco), a 60 fps frame time that glTF
# reads as 60 (m21), the 31-joint CMU skeleton at 120 fps
RIGS = ["dataset-1_run_active_001.bvh", "m21_walk.bvh", "cmu_01_01_forward_jumps_turn_around_frames160-319.bvh"]


@pytest.mark.parametrize("name", RIGS)
@pytest.mark.parametrize("ext", [".glb", ".gltf", ".usda", ".usdc"])
def test_a_take_written_in_another_format_reads_back_the_same(name, ext, tmp_path):
    original = read_bvh(sample(name))
    convert(sample(name), tmp_path / f"take{ext}")
    back = load_scene(tmp_path / f"take{ext}")
    assert back.skeleton.names == original.skeleton.names
    assert np.array_equal(back.skeleton.parents, original.skeleton.parents)
    assert len(back.skeleton.end_site_parents) == len(original.skeleton.end_site_parents)
    assert back.motion.frame_count == original.motion.frame_count
    assert abs(back.motion.frame_rate_hz - original.motion.frame_rate_hz) < 0.01
    a, b = (forward_kinematics(s.skeleton, s.motion) for s in (original, back))
    # float32 in the files; glTF keeps no rate, so m21's 0.016667 s frames (59.9988 fps) are read at 60
    assert np.abs(a - b).max() < 2e-4 * np.ptp(a[0], axis=0).max()
    assert back.warnings == []
