"""BVH reader and writer: real takes, round trips, layouts, and every malformed-input case."""

from __future__ import annotations

import json

import numpy as np
import pytest
from bvh import Bvh

from conftest import SAMPLES, run_cli, sample, shared_bvh_files
from mocapclass.io.reading import Reading
from mocapclass import MocapFormatError, read_bvh, write_bvh
from mocapclass.io.formats import RepairWarning, load_scene

SMALL = sample("snu_wd2_long_broad_jump.bvh")  # 20 joints, 6 + 19 x 3 channels, 79 frames


def test_every_sample_loads_with_header_frame_count():
    for path in SAMPLES.glob("*.bvh"):
        scene = read_bvh(path)
        header = next(line for line in path.read_text().splitlines() if line.startswith("Frames:"))
        assert scene.motion.frame_count == int(header.split()[1])
        assert scene.motion.values.shape == (scene.motion.frame_count, scene.skeleton.channel_count)


def test_values_and_hierarchy_match_the_bvh_package():
    """The `bvh` package (a slow but independent parser) is the oracle for one take per layout."""
    for name in ("dataset-1_walk_normal_001.bvh", "xia_angry_13_000.bvh", "m21_walk.bvh"):
        path = sample(name)
        scene = read_bvh(path)
        oracle = Bvh(path.read_text())
        assert scene.skeleton.names == oracle.get_joints_names()
        assert scene.motion.frame_count == oracle.nframes
        assert scene.motion.frame_time_s == pytest.approx(oracle.frame_time)
        for j, name_j in enumerate(scene.skeleton.names):
            assert scene.skeleton.channels[j] == tuple(oracle.joint_channels(name_j))
            assert np.allclose(scene.skeleton.offsets[j], oracle.joint_offset(name_j))
        expected = np.array([[float(v) for v in frame] for frame in oracle.frames])
        assert np.array_equal(scene.motion.values, expected)


def test_round_trip_keeps_skeleton_and_values(tmp_path):
    for name in ("dataset-1_walk_normal_001.bvh", "xia_angry_13_000.bvh", "snu_wd2_long_broad_jump.bvh"):
        scene = read_bvh(sample(name))
        write_bvh(scene, tmp_path / name)
        again = read_bvh(tmp_path / name)
        a, b = scene.skeleton, again.skeleton
        assert a.names == b.names and a.channels == b.channels
        assert np.array_equal(a.parents, b.parents) and np.array_equal(a.end_site_parents, b.end_site_parents)
        assert np.allclose(a.offsets, b.offsets, atol=1e-4)
        assert np.allclose(a.end_site_offsets, b.end_site_offsets, atol=1e-4)
        assert np.allclose(scene.motion.values, again.motion.values, atol=1e-4)
        assert again.motion.frame_time_s == pytest.approx(scene.motion.frame_time_s, rel=1e-6)


def test_tabs_crlf_exponents_and_negative_zero(tmp_path):
    text = SMALL.read_text()
    lines = text.splitlines()
    motion_at = lines.index("MOTION")
    # exponents and -0.0000 in the first frame row
    row = lines[motion_at + 3].split()
    row[0], row[1] = "1e-05", "-0.0000"
    lines[motion_at + 3] = "\t".join(row)
    variant = tmp_path / "variant.bvh"
    variant.write_bytes(("\r\n".join(line.replace("  ", "\t") for line in lines) + "\r\n").encode())
    scene = read_bvh(variant)
    original = read_bvh(SMALL)
    assert scene.skeleton.names == original.skeleton.names
    assert scene.motion.values[0, 0] == 1e-05 and scene.motion.values[0, 1] == 0.0
    assert np.array_equal(scene.motion.values[1:], original.motion.values[1:])


def test_any_channel_layout_and_rotation_order(tmp_path):
    text = """HIERARCHY
ROOT root
{
  OFFSET 0 0 0
  CHANNELS 3 Yrotation Xposition Zrotation
  JOINT a
  {
    OFFSET 1 0 0
    CHANNELS 6 Zrotation Xposition Yposition Zposition Xrotation Yrotation
    End Site
    {
      OFFSET 0 1 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.01
1 2 3 4 5 6 7 8 9
-1 -2 -3 -4 -5 -6 -7 -8 -9
"""
    path = tmp_path / "layout.bvh"
    path.write_text(text)
    scene = read_bvh(path)
    assert scene.skeleton.channels[0] == ("Yrotation", "Xposition", "Zrotation")
    assert scene.skeleton.channels[1][0] == "Zrotation"
    assert list(scene.skeleton.channel_starts) == [0, 3]
    assert scene.skeleton.end_site_offsets.tolist() == [[0, 1, 0]]
    write_bvh(scene, tmp_path / "again.bvh")
    assert read_bvh(tmp_path / "again.bvh").skeleton.channels == scene.skeleton.channels


@pytest.mark.parametrize("path", shared_bvh_files(), ids=lambda p: p.name)
def test_every_shared_take_loads(path, shared):
    scene = read_bvh(path)
    header = next(line for line in path.read_text(errors="replace").splitlines() if line.startswith("Frames:"))
    assert scene.motion.frame_count == int(header.split()[1])


# --- malformed input: one exception type, naming file and line; the CLI exits 2 without a traceback


def _lines():
    return SMALL.read_text().splitlines()


def _motion_index(lines):
    return lines.index("MOTION")


def _case_missing_motion():
    lines = _lines()
    return lines[:_motion_index(lines)], len(_lines()[:_motion_index(lines)]), "missing MOTION"


def _case_motion_line_deleted():
    lines = _lines()
    m = _motion_index(lines)
    del lines[m]
    return lines, m + 1, "missing MOTION before 'Frames:'"


def _case_frames_mismatch():
    lines = _lines()
    m = _motion_index(lines)
    return lines[:-3], m + 2, "Frames: 79 in the header but 76 frame rows follow"


def _case_row_too_short():
    lines = _lines()
    m = _motion_index(lines)
    lines[m + 7] = " ".join(lines[m + 7].split()[:-1])
    return lines, m + 8, "frame 5 has 62 values, expected 63"


def _case_row_too_long():
    lines = _lines()
    m = _motion_index(lines)
    lines[m + 3] += " 1.0"
    return lines, m + 4, "frame 1 has 64 values, expected 63"


def _with_value(frame: int, value: int, token: str) -> tuple[list[str], int]:
    """The sample's lines with value ``value`` of frame ``frame`` (both 1-based) replaced; its line."""
    lines = _lines()
    at = _motion_index(lines) + 2 + frame
    row = lines[at].split()
    row[value - 1] = token
    lines[at] = " ".join(row)
    return lines, at + 1


def _case_non_numeric():
    return *_with_value(8, 5, "abc"), "non-numeric token 'abc' in frame 8, value 5"


def _case_frame_time_zero():
    lines = _lines()
    m = _motion_index(lines)
    lines[m + 2] = "Frame Time:\t0"
    return lines, m + 3, "Frame Time must be > 0"


def _case_frame_time_negative():
    lines = _lines()
    m = _motion_index(lines)
    lines[m + 2] = "Frame Time: -0.03"
    return lines, m + 3, "Frame Time must be > 0"


def _case_unclosed_brace():
    lines = _lines()
    m = _motion_index(lines)
    del lines[m - 1]  # the root's closing brace
    return lines, 2, "unbalanced braces: 1 '{' not closed before MOTION"


def _case_extra_closing_brace():
    lines = _lines()
    m = _motion_index(lines)
    lines.insert(m, "}")
    return lines, m + 1, "unbalanced braces: '}' without a matching '{'"


def _case_duplicate_name():
    lines = _lines()
    at = next(i for i, line in enumerate(lines) if line.strip() == "JOINT LeftLeg")
    lines[at] = lines[at].replace("LeftLeg", "LeftUpLeg")
    first = next(i for i, line in enumerate(lines) if line.strip() == "JOINT LeftUpLeg")
    return lines, at + 1, f"duplicate joint name 'LeftUpLeg' (first at line {first + 1})"


def _case_no_channels():
    lines = _lines()
    at = next(i for i, line in enumerate(lines) if line.strip() == "JOINT LeftLeg")
    channels = next(i for i in range(at, len(lines)) if lines[i].strip().startswith("CHANNELS"))
    del lines[channels]
    return lines, at + 1, "joint 'LeftLeg' has no CHANNELS"


def _case_zero_channels():
    lines = _lines()
    at = next(i for i, line in enumerate(lines) if line.strip() == "JOINT LeftLeg")
    channels = next(i for i in range(at, len(lines)) if lines[i].strip().startswith("CHANNELS"))
    lines[channels] = "    CHANNELS 0"
    return lines, channels + 1, "joint 'LeftLeg' has no channels"


def _case_unicode_digit_frames():
    lines = _lines()
    m = _motion_index(lines)
    lines[m + 1] = "Frames: \u00b9"  # a superscript one: str.isdigit() says yes, int() says no
    return lines, m + 2, "Frames: needs a whole number"


def _case_nan_value():
    return *_with_value(3, 3, "nan"), "frame 3, value 3 is nan"


def _case_nan_channel():
    """A channel nan in every frame (a Kinect recorder's untracked joint)."""
    lines = _lines()
    first = _motion_index(lines) + 3
    for at in range(first, len(lines)):
        if lines[at].strip():
            row = lines[at].split()
            row[32] = "nan"
            lines[at] = " ".join(row)
    return lines, first + 1, "frame 1, value 33 is nan"


def _case_huge_offset():
    lines = _lines()
    at = next(i for i, line in enumerate(lines) if line.strip().startswith("OFFSET") and i > 3)
    lines[at] = "OFFSET 0 1e300 0"
    return lines, at + 1, "OFFSET value '1e300' is not a finite number"


MALFORMED = {name[6:]: case for name, case in globals().items() if name.startswith("_case_")}


# Cases a tolerant read repairs (with this warning); --strict refuses them as above.
REPAIRED = {
    "frames_mismatch": "header says 79 frames, 76 follow; reading 76",
    "nan_value": "1 nan values (lost tracking) in 1 channels, filled from the neighbouring frames",
    "row_too_long": "frame 1 has 64 values for 63 channels; values past 63 ignored",
    "nan_channel": "value 33 is nan in every frame (an untracked joint); read as 0, its rest value",
    "duplicate_name": _case_duplicate_name()[2] + "; read as LeftUpLeg.1",
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_input_names_file_and_line(case, tmp_path):
    lines, line_no, what = MALFORMED[case]()
    path = tmp_path / f"{case}.bvh"
    path.write_text("\n".join(lines) + "\n")
    strict = ["--strict"] if case in REPAIRED or case == "zero_channels" else []
    with pytest.raises(MocapFormatError) as info:
        load_scene(path, Reading(strict=bool(strict)))
    error = info.value
    assert error.path == str(path)
    assert error.line == line_no, str(error)
    assert what in error.what
    assert str(error).startswith(f"{path}:{line_no}: ")

    result = run_cli("info", *strict, path)
    assert result.returncode == 2
    assert result.stderr.strip() == f"mocapclass: error: {error}"
    assert "Traceback" not in result.stderr + result.stdout


def test_missing_file_and_unknown_extension(tmp_path):
    with pytest.raises(MocapFormatError, match="cannot read"):
        load_scene(tmp_path / "nope.bvh")
    (tmp_path / "take.trc").write_bytes(b"\0")
    with pytest.raises(MocapFormatError, match="unsupported file type '.trc'"):
        load_scene(tmp_path / "take.trc")
    result = run_cli("info", tmp_path / "nope.bvh")
    assert result.returncode == 2 and "Traceback" not in result.stderr


@pytest.mark.parametrize("case", sorted(REPAIRED))
def test_repairable_input_is_read_with_one_warning(case, tmp_path):
    lines, line_no, _ = MALFORMED[case]()
    path = tmp_path / f"{case}.bvh"
    path.write_text("\n".join(lines) + "\n")
    with pytest.warns(RepairWarning) as caught:
        scene = load_scene(path)
    assert scene.warnings == [f"{path}:{line_no}: {REPAIRED[case]}"]
    assert [str(w.message) for w in caught] == scene.warnings
    assert np.isfinite(scene.motion.values).all()
    result = run_cli("info", path)
    assert result.returncode == 0
    assert result.stderr.strip() == f"mocapclass: warning: {scene.warnings[0]}"
    assert json.loads(run_cli("info", "--json", path).stdout)["repairs"] == scene.warnings


def test_zero_channels_is_a_fixed_joint_unless_its_values_are_there(tmp_path):
    lines, channels_line, _ = _case_zero_channels()
    path = tmp_path / "values_left_in.bvh"
    path.write_text("\n".join(lines) + "\n")  # LeftLeg's 3 values still in every row: ambiguous
    with pytest.raises(MocapFormatError, match="has 63 values, expected 60 \\(joint 'LeftLeg' has CHANNELS 0\\)"):
        load_scene(path)
    original = read_bvh(SMALL)
    start = original.skeleton.channel_starts[original.skeleton.index("LeftLeg")]
    motion_at = _motion_index(lines)
    for k in range(motion_at + 3, len(lines)):
        row = lines[k].split()
        lines[k] = " ".join(row[:start] + row[start + 3:])
    path = tmp_path / "fixed_joint.bvh"
    path.write_text("\n".join(lines) + "\n")
    with pytest.warns(RepairWarning, match="joint 'LeftLeg' has CHANNELS 0; read as fixed at its offset"):
        scene = load_scene(path)
    assert scene.skeleton.channels[scene.skeleton.index("LeftLeg")] == ()
    keep = np.r_[0:start, start + 3:original.skeleton.channel_count]
    assert np.array_equal(scene.motion.values, original.motion.values[:, keep])


def _bent(kind: str) -> tuple[bytes, str]:
    """The small sample bent the way real exporters bend BVH, and the repair the reader reports."""
    text = SMALL.read_text()
    lines = text.splitlines()
    m = _motion_index(lines)
    if kind == "trailer":
        return (text + "Exported by a tool 1.0\n").encode(), "text after the last frame ignored: 'Exported by a tool 1.0'"
    if kind == "cr_only":
        return text.replace("\n", "\r").encode(), "lines end in CR alone (old Mac); read as line ends"
    if kind == "frames_time":
        return text.replace("Frame Time:", "Frames Time:").encode(), "'Frames Time:' read as 'Frame Time:'"
    if kind == "frame_time_lower":
        return text.replace("Frame Time:", "frame time:").encode(), "'frame time:' read as 'Frame Time:'"
    if kind == "no_frames_line":
        del lines[m + 1]
        return ("\n".join(lines) + "\n").encode(), "no 'Frames:' line; counting the frame rows"
    if kind == "root_joint":
        return text.replace("ROOT ", "JOINT ", 1).encode(), "the root is written JOINT"
    if kind == "cut_short":
        return text.rstrip()[:-12].encode(), "values (the file is cut short); dropped"
    if kind == "utf16":  # C# tools writing Encoding.Unicode
        return text.encode("utf-16"), "UTF-16 text; read as UTF-8"
    if kind == "end_site_lower":
        return text.replace("End Site", "End site").encode(), "'End site' read as 'End Site'"
    if kind == "endsite":
        return text.replace("End Site", "EndSite").encode(), "'EndSite' read as 'End Site'"
    if kind == "keywords_lower":
        return text.replace("HIERARCHY", "hierarchy").replace("MOTION", "motion").replace("OFFSET", "Offset").encode(), \
            "'motion' read as 'MOTION'"
    if kind == "rows_after_frames":  # QAvimator appends short numeric lines after the declared frames
        return (text + "1 1\n0\n1 1\n").encode(), "3 lines after the 79 frames the header declares are not frames"
    raise KeyError(kind)


BENT = ["trailer", "cr_only", "frames_time", "frame_time_lower", "no_frames_line", "root_joint", "cut_short",
        "rows_after_frames", "utf16", "end_site_lower", "endsite", "keywords_lower"]


def test_a_utf8_byte_order_mark_is_no_repair(tmp_path):
    """Windows tools (C#'s default UTF-8 writer) start files with a byte order mark: read as text, no warning."""
    path = tmp_path / "bom.bvh"
    path.write_bytes(b"\xef\xbb\xbf" + SMALL.read_bytes())
    scene = load_scene(path, Reading(strict=True))
    assert scene.warnings == [] and np.array_equal(scene.motion.values, read_bvh(SMALL).motion.values)


@pytest.mark.parametrize("kind", BENT)
def test_bent_files_are_read_and_the_repair_said(kind, tmp_path):
    data, repair = _bent(kind)
    path = tmp_path / f"{kind}.bvh"
    path.write_bytes(data)
    with pytest.warns(RepairWarning):
        scene = load_scene(path)
    assert any(repair in w for w in scene.warnings), scene.warnings
    assert all(w.startswith(str(path)) for w in scene.warnings)
    original = read_bvh(SMALL)
    rows = original.motion.frame_count - (kind == "cut_short")
    assert np.array_equal(scene.motion.values, original.motion.values[:rows])
    with pytest.raises(MocapFormatError):
        load_scene(path, Reading(strict=True))
    result = run_cli("info", "--strict", path)
    assert result.returncode == 2 and result.stderr.startswith("mocapclass: error: ") and "Traceback" not in result.stderr
