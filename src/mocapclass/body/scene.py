"""The scene model every reader produces: a skeleton, its motion and where they came from."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")
ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")


@dataclass
class Skeleton:
    """A joint tree in hierarchy order (a parent always comes before its children).

    ``channels[j]`` lists joint j's channel names in file order, e.g.
    ``("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")``; the
    rotation is the product of the listed axes in that order (intrinsic). End sites are leaf points
    with no channels, attached to ``end_site_parents`` at ``end_site_offsets``.
    """

    names: list[str]
    parents: np.ndarray  # (J,) int, -1 for a root
    offsets: np.ndarray  # (J, 3) rest offset from the parent, file units
    channels: list[tuple[str, ...]]
    end_site_parents: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    end_site_offsets: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    def __post_init__(self):
        self.parents = np.asarray(self.parents, dtype=int)
        self.offsets = np.asarray(self.offsets, dtype=float).reshape(-1, 3)
        self.end_site_parents = np.asarray(self.end_site_parents, dtype=int)
        self.end_site_offsets = np.asarray(self.end_site_offsets, dtype=float).reshape(-1, 3)
        counts = [len(c) for c in self.channels]
        self.channel_starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(int) if counts else np.zeros(0, int)

    @property
    def joint_count(self) -> int:
        return len(self.names)

    @property
    def channel_count(self) -> int:
        return sum(len(c) for c in self.channels)

    def index(self, name: str) -> int:
        return self.names.index(name)

    def depths(self) -> np.ndarray:
        depth = np.zeros(self.joint_count, dtype=int)
        for j, p in enumerate(self.parents):
            depth[j] = 0 if p < 0 else depth[p] + 1
        return depth


def stated_rate(frame_time_s: float) -> float:
    """The frame rate a frame time states: the rate with the fewest decimals whose frame time
    rounds to the digits the time was written with (read from the float's shortest form, which is
    the file's text): ``Frame Time: 0.0333333`` states 30 fps, ``0.008333`` 120, ``0.0333667`` 29.97;
    a time with no such rate states its own. What outputs report; the analysis keeps the file's time."""
    text = repr(float(frame_time_s)).lower()
    mantissa, _, exponent = text.partition("e")
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    half = 0.5 * 10.0 ** (int(exponent or 0) - decimals)
    if not 0 < half < frame_time_s:
        return 1.0 / frame_time_s
    low, high = 1.0 / (frame_time_s + half), 1.0 / (frame_time_s - half)
    for places in range(7):
        rate = round(1.0 / frame_time_s, places)
        if low <= rate <= high:
            return rate
    return 1.0 / frame_time_s


@dataclass
class Motion:
    """Channel values, one row per frame, columns in the skeleton's channel order."""

    frame_time_s: float
    values: np.ndarray  # (frames, channels)

    @property
    def frame_count(self) -> int:
        return int(self.values.shape[0])

    @property
    def frame_rate_hz(self) -> float:
        return 1.0 / self.frame_time_s

    @property
    def duration_s(self) -> float:
        return self.frame_count * self.frame_time_s


@dataclass
class Scene:
    """A take: skeleton, motion, the file it came from, and what the reader repaired in that file
    (``"file:line: what"`` lines; empty for a file that follows its format); ``contents``: where the
    file holds several takes (a glTF file's animations), each as ``{"name", "frames",
    "frame_rate_hz"}``."""

    skeleton: Skeleton
    motion: Motion
    source_path: str
    warnings: list[str] = field(default_factory=list)
    contents: list[dict] = field(default_factory=list)
