"""A report a person reviews by looking: the take's skeleton playing beside its recognized segments.

One self-contained HTML file per take (:func:`take_page`): its canonical joints drawn in 3D on a
ground grid by a small canvas renderer of our own (``report_player.js``, shipped in the package),
playing at the take's rate, under it the timeline of ``recognize --plot``
(:func:`~mocapclass.outputs.timeline.timeline_svg`: a lane per class, the unknown stretches, the scores
and limits) with a cursor that follows playback. Everything is inside the file: it opens from a
file share or an e-mail, with no network. The joints are sent at :data:`DISPLAY_RATE_HZ` at most,
as 16-bit integers in base64, so a 10-minute 120 fps take stays a few MB.

For several takes, :func:`index_page` lists each with its best class, segments and unknown share,
and the one-line error of a take that could not be read.
"""

from __future__ import annotations

import base64
import html
import json
import os
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np
from lxml import etree

from ..io.files import packaged_text, write_atomic
from ..body.kinematics import forward_kinematics
from .records import counted, json_record, take_file_name
from ..recognition.results import Recognition, TakeResult
from ..body.scene import Motion
from ..io.takes import Take, parse_take_spec
from .timeline import LEFT, RIGHT, WIDTH, class_colours, timeline_svg

DISPLAY_RATE_HZ = 30.0  # frames a second sent to the page (the take plays at its own rate)
BONES = [("hips", "chest"), ("chest", "head")] + [
    pair for side in ("left", "right") for pair in (
        ("chest", f"{side}_upper_arm"), (f"{side}_upper_arm", f"{side}_forearm"), (f"{side}_forearm", f"{side}_hand"),
        ("hips", f"{side}_thigh"), (f"{side}_thigh", f"{side}_shin"), (f"{side}_shin", f"{side}_foot"),
        (f"{side}_foot", f"{side}_toe"))]


def _view_axes(up_axis: str | None) -> np.ndarray:
    """Rows: the take's axes that become the page's x (right), y (up), z (towards the viewer)."""
    up = np.zeros(3)
    axis = up_axis or "+Y"
    up["XYZ".index(axis[1])] = 1.0 if axis[0] == "+" else -1.0
    side = np.roll(np.abs(up), 1)  # another axis, at right angles
    depth = np.cross(side, up)
    return np.stack([side, up, depth])


def page_data(take: Take, result: Recognition) -> dict:
    """What the page plays and shows: the canonical joints at the display rate (in the page's
    axes, y up), the bones between them, the segments as ``recognize --json`` gives them, the
    classes' colours, and where the timeline's seconds are."""
    scene, mapping = take.scene, take.mapping
    fps = 1.0 / scene.motion.frame_time_s
    first = result.first_frame
    step = max(1, int(round(fps / DISPLAY_RATE_HZ)))
    frames = np.arange(first, first + result.frames, step)
    names = [c for c in mapping.joints if any(c in bone for bone in BONES)]
    indices = mapping.indices(scene.skeleton)
    world = forward_kinematics(scene.skeleton, Motion(scene.motion.frame_time_s, scene.motion.values[frames]),
                               [indices[c] for c in names])
    positions = world @ _view_axes(mapping.up_axis).T
    scale = max(float(np.abs(positions).max()), 1e-9) / 32000.0
    quantized = np.rint(positions / scale).astype("<i2")
    record = json_record(result)
    return {
        "take": os.path.basename(result.source), "source": result.source, "fps": fps, "first_frame": first,
        "path": os.path.abspath(parse_take_spec(result.source)[0]),  # what a saved labels CSV names
        "classes": sorted(set(result.limits) | set(result.class_scores) | {s.class_path for s in result.segments}),
        "frames": result.frames, "step": step, "joints": names,
        "bones": [[names.index(a), names.index(b)] for a, b in BONES if a in names and b in names],
        "scale": scale, "positions": base64.b64encode(quantized.tobytes()).decode("ascii"),
        "segments": record["segments"], "best": record["best"], "unknown_frames": record["unknown_frames"],
        "colours": class_colours(result),
        "timeline": {"left": LEFT, "width": WIDTH - LEFT - RIGHT, "total": WIDTH,
                     "start_s": first / result.fps, "duration_s": max(result.duration_s, 1e-6)},
    }


def _script_json(value) -> str:
    """JSON safe inside a <script> element."""
    return json.dumps(value, separators=(",", ":")).replace("</", "<\\/")


def take_page(take: Take, result: Recognition) -> str:
    """The take's report as one self-contained HTML document."""
    data = page_data(take, result)
    svg = etree.tostring(timeline_svg(result), encoding="unicode")
    best = f"{result.best.cls} (score {result.best.score:.2f})" if result.best else "unknown"
    return packaged_text("outputs/report_page.html").format(
        title=html.escape(data["take"]), summary=html.escape(
            f"{result.frames} frames, {data['fps']:.6g} fps, {result.duration_s:.2f} s; best: {best}; "
            f"{counted(len(result.segments), 'segment')}, {counted(result.unknown_frames, 'frame')} unknown"),
        style=packaged_text("outputs/report.css"), timeline=svg, data=_script_json(data),
        player=packaged_text("outputs/report_player.js"))


def index_page(rows: list[tuple[str, str | None, Recognition | None, str | None]]) -> str:
    """The index of several takes' reports: ``rows`` of (take, page file or None, recognition or
    None, error or None)."""
    lines = []
    for source, page, result, error in rows:
        name = html.escape(os.path.basename(source))
        if error is not None:
            lines.append(f'<tr class="failed"><td>{name}</td><td colspan="3">{html.escape(error)}</td></tr>')
            continue
        best = html.escape(f"{result.best.cls} ({result.best.score:.2f})") if result.best else "unknown"
        segments = ", ".join(f"{html.escape(s.class_path)} {s.start_frame}-{s.end_frame}"
                             for s in result.segments if "/" not in s.class_path)
        share = result.unknown_frames / max(result.frames, 1)
        lines.append(f'<tr><td><a href="{html.escape(page)}">{name}</a></td><td>{best}</td>'
                     f'<td>{segments or "none"}</td><td>{share:.0%}</td></tr>')
    return listing_page(counted(len(rows), "take"), ["take", "best class", "segments (frames)", "unknown"], lines)


def listing_page(title: str, columns: list[str], rows: list[str], table: str = "takes") -> str:
    """A page of one table: ``columns`` its heads, ``rows`` its ``<tr>`` elements (HTML)."""
    return packaged_text("outputs/report_index.html").format(
        style=packaged_text("outputs/report.css"), title=html.escape(title), table=table,
        columns="".join(f"<th>{html.escape(c)}</th>" for c in columns), rows="\n".join(rows))


def report_path(specs: list[str], out: str | os.PathLike | None) -> Path:
    """Where the report of ``specs`` goes: ``out`` (a page for one take, a folder for several), by
    default ``TAKE.html`` or ``./report``. Refuses a page named for several takes (ValueError)."""
    several = len(specs) > 1
    if out is None:
        return Path("report") if several else Path(Path(parse_take_spec(specs[0])[0]).stem + ".html")
    if several and Path(out).suffix.lower() == ".html":
        raise ValueError(f"{out}: one page for {len(specs)} takes; give a folder (it gets index.html and a page a take)")
    return Path(out)


def write_reports(results: Iterable[TakeResult], out: Path, several: bool) -> Iterator[tuple[str, Path | None, str | None]]:
    """Write the page of each take recognized with ``page=take_page`` (into the folder ``out`` when
    ``several``, else as ``out``), and, for several, the index last; yield (take, page written or
    None, error or None) as they go, the index as ("", its path, None)."""
    rows, names = [], set()
    for outcome in results:
        if outcome.error is not None:
            rows.append((outcome.spec, None, None, outcome.error))
            yield outcome.spec, None, outcome.error
            continue
        name = take_file_name(parse_take_spec(outcome.spec)[0], ".html", names)
        target = out / name if several else out
        write_atomic(target, outcome.page.encode("utf-8"))
        rows.append((outcome.spec, name, outcome.recognition, None))
        yield outcome.spec, target, None
    if several:
        write_atomic(out / "index.html", index_page(rows).encode("utf-8"))
        yield "", out / "index.html", None
