"""cut: each recognized segment written as a take of its own, in the source's format, loading back
to the same frames and recognized again as its class."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import SAMPLES, SHARED, run_cli, sample
from mocapclass import Classifier
from mocapclass.io.formats import load_scene
from mocapclass.body.kinematics import forward_kinematics

CLASSIFIER = Classifier.from_store()  # the shipped walk/run/jump model
LONG = SHARED / "cmu" / "cmu_01_01_forward_jumps_turn_around.bvh"  # 23 s: jumps, turns between


def _same_frames(source, clip, first: int, last: int) -> None:
    """The clip's frames are the source's first..last: same channel values (as the file rounds
    them) and the same joint positions."""
    assert clip.motion.frame_count == last - first + 1
    assert clip.motion.frame_time_s == pytest.approx(source.motion.frame_time_s, rel=1e-6)
    assert clip.skeleton.names == source.skeleton.names
    np.testing.assert_allclose(clip.motion.values, source.motion.values[first:last + 1], atol=1e-4)
    a = forward_kinematics(source.skeleton, type(source.motion)(1.0, source.motion.values[first:last + 1]))
    b = forward_kinematics(clip.skeleton, clip.motion)
    np.testing.assert_allclose(a, b, atol=1e-4 * max(1.0, float(np.abs(a).max())))


@pytest.mark.parametrize("take", [sample("cmu_01_01_forward_jumps_turn_around_frames720-879.bvh"),
                                  SAMPLES / "fbx" / "cmu_09_11.fbx"] + ([LONG] if LONG.is_file() else []))
def test_clips_load_back_to_the_take_s_frames_and_are_recognized_as_their_class(tmp_path, take):
    result = CLASSIFIER.recognize(take)
    written, kept = CLASSIFIER.cut(take, tmp_path)
    assert not kept and len(written) == len(result.segments) >= 1
    source = load_scene(take)
    for segment, path in zip(result.segments, written):
        assert path.name == f"{take.stem}_{segment.class_path}_{segment.start_frame}-{segment.end_frame}{take.suffix}"
        _same_frames(source, load_scene(path), segment.start_frame, segment.end_frame)
        if segment.end_s - segment.start_s >= 1.0:  # long enough to be a motion of its own
            again = CLASSIFIER.recognize(path)
            assert again.best is not None and again.best.cls == segment.class_path, (path, again.best)


def test_cut_cli_filters_keeps_what_is_there_and_says_when_nothing_is_cut(tmp_path):
    take = sample("xia_neutral_01_000.bvh")  # one walk
    out = tmp_path / "clips"
    first = run_cli("cut", take, "--out", out)
    assert first.returncode == 0, first.stderr
    (clip,) = out.iterdir()
    assert first.stdout.strip() == str(clip) and clip.name.startswith("xia_neutral_01_000_walk_")
    clip.write_text("mine")
    again = run_cli("cut", take, "--out", out)
    assert again.returncode == 0 and "exists, kept" in again.stderr and clip.read_text() == "mine"
    assert run_cli("cut", take, "--out", out, "--force").returncode == 0 and clip.read_text() != "mine"
    nothing = run_cli("cut", take, "--out", out, "--class", "jump")
    assert nothing.returncode == 1 and "no segment of jump" in nothing.stderr and not nothing.stdout
    short = run_cli("cut", take, "--out", tmp_path / "short", "--min-s", "60")
    assert short.returncode == 1 and not (tmp_path / "short").exists()  # nothing written, not even the folder
    unknown = run_cli("cut", take, "--out", out, "--class", "swim")
    assert unknown.returncode == 2 and unknown.stderr.count("\n") == 1 and "not a learned class" in unknown.stderr
    broken = tmp_path / "broken.bvh"
    broken.write_text("HIERARCHY\nROOT x\n")
    bad = run_cli("cut", broken, take, "--out", tmp_path / "more", "--force")
    assert bad.returncode == 2 and "broken.bvh" in bad.stderr and "Traceback" not in bad.stderr
    assert len(list((tmp_path / "more").iterdir())) == 1  # the good take is still cut
