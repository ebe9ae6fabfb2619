"""A picture of a recognition: the take's timeline as SVG (plain XML, no plotting dependency).

One lane per class with its segments (hover shows frames, seconds and score), a lane marking the
unknown stretches, and below them each class's window score over time with its limit dashed in
the same colour; seconds along the bottom.
"""

from __future__ import annotations

import os

import numpy as np
from lxml import etree

from ..io.files import write_atomic
from ..recognition.results import Recognition

SVG = "http://www.w3.org/2000/svg"
COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22")
WIDTH, LEFT, RIGHT, LANE, CHART = 1000, 110, 20, 26, 160


def _ticks(duration: float) -> np.ndarray:
    step = next((s for s in (0.5, 1, 2, 5, 10, 20, 30, 60, 120, 300, 600) if duration / s <= 12), 1200)
    return np.arange(0, duration + 1e-9, step)


def class_colours(result: Recognition) -> dict[str, str]:
    """Each class's colour in a recognition's pictures, in the order of its classes."""
    classes = list(result.limits) or sorted({s.class_path for s in result.segments})
    return {c: COLOURS[k % len(COLOURS)] for k, c in enumerate(classes)}


def timeline_svg(result: Recognition) -> etree._Element:
    """The SVG element of ``result``'s timeline."""
    colour = class_colours(result)
    classes = list(colour)
    start_s = result.first_frame / result.fps
    duration = max(result.duration_s, 1e-6)
    plot_width = WIDTH - LEFT - RIGHT

    def x(seconds: float) -> float:
        return LEFT + plot_width * (seconds - start_s) / duration

    lanes_top = 40
    chart_top = lanes_top + LANE * (len(classes) + 1) + 20
    height = chart_top + CHART + 40
    svg = etree.Element(f"{{{SVG}}}svg", nsmap={None: SVG}, width=str(WIDTH), height=str(height),
                        viewBox=f"0 0 {WIDTH} {height}", **{"font-family": "sans-serif", "font-size": "12"})
    etree.SubElement(svg, f"{{{SVG}}}rect", width=str(WIDTH), height=str(height), fill="white")
    best = f"best: {result.best.cls} ({result.best.score:.2f})" if result.best else "best: none (unknown)"
    title = etree.SubElement(svg, f"{{{SVG}}}text", x=str(LEFT), y="22", **{"font-size": "14"})
    title.text = f"{os.path.basename(result.source)}: {result.frames} frames, {result.fps:g} fps, {best}"

    for k, name in enumerate(classes + ["unknown"]):
        top = lanes_top + k * LANE
        lane = etree.SubElement(svg, f"{{{SVG}}}g", **{"class": "lane", "data-class": name})
        label = etree.SubElement(lane, f"{{{SVG}}}text", x=str(LEFT - 22), y=str(top + LANE * 0.65),
                                 **{"text-anchor": "end"})
        label.text = name
        etree.SubElement(lane, f"{{{SVG}}}rect", x=str(LEFT - 17), y=str(top + 8), width="10", height="10",
                         fill=colour.get(name, "#999999"))  # the colour of its segments and score line
        etree.SubElement(lane, f"{{{SVG}}}rect", x=str(LEFT), y=str(top + 2), width=str(plot_width),
                         height=str(LANE - 4), fill="#f2f2f2")
        if name == "unknown":
            stretches = [(a, b) for a, b in result.unknown_stretches(min_s=0.0)]
            spans = [(a, a / result.fps, (b + 1) / result.fps, f"unknown {a}-{b}") for a, b in stretches]
            fill = "#999999"
        else:
            spans = [(s.start_frame, s.start_s, s.end_s, f"{name} {s.start_frame}-{s.end_frame} "
                      f"({s.start_s:.2f}-{s.end_s:.2f} s) score {s.score:.2f}"
                      + (f", on {'+'.join(s.parts)}" if s.parts else ""))
                     for s in result.segments if s.class_path == name]
            fill = colour[name]
        for start_frame, a, b, text in spans:
            rect = etree.SubElement(lane, f"{{{SVG}}}rect", x=f"{x(a):.1f}", y=str(top + 4),
                                    width=f"{max(x(b) - x(a), 1.0):.1f}", height=str(LANE - 8), fill=fill,
                                    **{"class": "segment" if name != "unknown" else "unknown",
                                       "data-start-s": f"{a:.3f}", "data-end-s": f"{b:.3f}",
                                       "data-start-frame": str(start_frame)})
            etree.SubElement(rect, f"{{{SVG}}}title").text = text

    # score over time, with each class's limit
    chart = etree.SubElement(svg, f"{{{SVG}}}g", **{"class": "scores"})
    etree.SubElement(chart, f"{{{SVG}}}rect", x=str(LEFT), y=str(chart_top), width=str(plot_width),
                     height=str(CHART), fill="none", stroke="#cccccc")
    label = etree.SubElement(chart, f"{{{SVG}}}text", x=str(LEFT - 40), y=str(chart_top + CHART * 0.5 + 4),
                             **{"text-anchor": "end"})
    label.text = "score"
    note = etree.SubElement(chart, f"{{{SVG}}}text", x=str(LEFT + plot_width), y=str(chart_top - 6),
                            **{"text-anchor": "end", "fill": "#666666"})
    note.text = "best window score ending at each key pose; dashed: the class's limit"

    def y(score: float) -> float:
        return chart_top + CHART * (1 - min(max(score, 0.0), 1.0))

    for value in (0.0, 0.5, 1.0):
        text = etree.SubElement(chart, f"{{{SVG}}}text", x=str(LEFT - 8), y=f"{y(value) + 4:.1f}",
                                **{"text-anchor": "end", "fill": "#666666"})
        text.text = f"{value:g}"
    times = result.key_poses.times_s + start_s if result.key_poses is not None else np.zeros(0)
    for name in classes:
        curve = result.score_curves.get(name)
        if curve is not None and len(curve) == len(times) and len(times):
            points = " ".join(f"{x(t):.1f},{y(v):.1f}" for t, v in zip(times, curve))
            etree.SubElement(chart, f"{{{SVG}}}polyline", points=points, fill="none", stroke=colour[name],
                             **{"stroke-width": "1.5", "class": "score", "data-class": name})
        if name in result.limits:
            etree.SubElement(chart, f"{{{SVG}}}line", x1=str(LEFT), x2=str(LEFT + plot_width),
                             y1=f"{y(result.limits[name]):.1f}", y2=f"{y(result.limits[name]):.1f}",
                             stroke=colour[name], **{"stroke-dasharray": "5,4", "class": "limit", "data-class": name})

    axis_y = chart_top + CHART
    for t in _ticks(duration):
        etree.SubElement(svg, f"{{{SVG}}}line", x1=f"{x(start_s + t):.1f}", x2=f"{x(start_s + t):.1f}",
                         y1=str(lanes_top), y2=str(axis_y + 4), stroke="#dddddd")
        tick = etree.SubElement(svg, f"{{{SVG}}}text", x=f"{x(start_s + t):.1f}", y=str(axis_y + 18),
                                **{"text-anchor": "middle", "class": "tick"})
        tick.text = f"{start_s + t:g}"
    axis = etree.SubElement(svg, f"{{{SVG}}}text", x=str(LEFT + plot_width / 2), y=str(axis_y + 34),
                            **{"text-anchor": "middle"})
    axis.text = "seconds"
    return svg


def write_timeline(result: Recognition, path: str | os.PathLike) -> None:
    """Write the timeline of ``result`` as an SVG file."""
    write_atomic(path, etree.tostring(timeline_svg(result), xml_declaration=True, encoding="UTF-8",
                                      pretty_print=True))
