"""C3D marker trajectories into the scene model, through the ``c3d`` package (pure Python: a damaged
file is an exception, where ezc3d's C++ reader looped or crashed on fuzzed files).

Reading (:func:`read_c3d`): the POINT section's markers (``POINT:LABELS``, a subject's prefix
``Name:`` left out), at ``POINT:RATE``, in ``POINT:UNITS`` (positions become centimetres); analog
channels are left out. A marker is missing in a frame where it is NaN, or its residual is negative
(occluded): gaps of up to :data:`SHORT_GAP_S` are filled by interpolation, longer ones too but
named in the scene's warnings (frames to trust less), and a marker never seen is left out.

Where the markers are Vicon's Plug-in Gait full-body set, the most used, they become joints
(:data:`PLUG_IN_GAIT`, each a marker or the centre of several): the pelvis (the four iliac spine
markers, or the two anterior ones and ``SACR``), the hip joint centres placed from the pelvis as
Bell et al. (1990) place them (from the anterior markers' midpoint: 36% of their distance to each
side, 19% back, 30% down), knees, ankles and toes, the thorax (``CLAV``, ``C7``, ``STRN``,
``T10``), neck, head (its four markers), shoulders, elbows and wrists: a skeleton the canonical
mapping reads. Any other marker set is read as its markers, each a joint under one root, so ``info``
and ``export`` list them; mapping joints to them is the user's (an annotation file). Joints
carry positions only (no rotations), which is all recognition reads. Up is inferred from the
motion, as for every rig.

``c3d`` is imported when such a file is read.
"""

from __future__ import annotations

import os

import numpy as np

from ...errors import MocapFormatError
from .bvh_hierarchy import LARGEST_VALUE
from ...body.scene import Scene
from .world import BVH_ORDER, world_scene

SHORT_GAP_S = 0.25
UNITS_CM = {"mm": 0.1, "cm": 1.0, "m": 100.0, "dm": 10.0, "in": 2.54, "ft": 30.48}

# joint -> (parent, how it is placed: markers whose centre it is, or a function of the others)
PLUG_IN_GAIT = {
    "Hips": (None, ("pelvis",)),
    "Spine": ("Hips", ("between", "Hips", "Chest")),
    "Chest": ("Spine", ("CLAV", "C7", "STRN", "T10")),
    "Neck": ("Chest", ("C7", "CLAV")),
    "Head": ("Neck", ("LFHD", "RFHD", "LBHD", "RBHD")),
    **{f"{side}{name}": (parent if parent in ("Hips", "Chest") else f"{side}{parent}", markers)
       for side, s in (("Left", "L"), ("Right", "R"))
       for name, parent, markers in (
           ("UpLeg", "Hips", ("hip",)), ("Leg", "UpLeg", (f"{s}KNE",)), ("Foot", "Leg", (f"{s}ANK",)),
           ("ToeBase", "Foot", (f"{s}TOE",)), ("Shoulder", "Chest", ("CLAV", f"{s}SHO")),
           ("Arm", "Shoulder", (f"{s}SHO",)), ("ForeArm", "Arm", (f"{s}ELB",)),
           ("Hand", "ForeArm", (f"{s}WRA", f"{s}WRB")))},
}


def _label(name: str) -> str:
    return name.rsplit(":", 1)[-1].strip()


def _filled(values: np.ndarray, seen: np.ndarray) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """One marker's (F, 3) positions with its missing frames interpolated (held before the first
    seen frame and after the last), and its gaps as (first, last) frames."""
    frames = np.arange(len(values))
    out = values.copy()
    for axis in range(3):
        out[~seen, axis] = np.interp(frames[~seen], frames[seen], values[seen, axis])
    gaps, start = [], None
    for k, ok in enumerate(np.append(seen, True)):
        if not ok and start is None:
            start = k
        elif ok and start is not None:
            gaps.append((start, k - 1))
            start = None
    return out, gaps


def _markers(path: str) -> tuple[list[str], np.ndarray, float, list[str]]:
    """The file's markers seen at least once: labels, positions (F, M, 3) in centimetres with gaps
    filled, the rate, and the warnings: a file that ends before the frames its header declares, the
    markers with long gaps."""
    import warnings
    import c3d
    with open(path, "rb") as f, warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        try:
            reader = c3d.Reader(f)
            labels = [str(n).strip() for n in reader.point_labels]
            rate = float(reader.point_rate)
            units = reader.get("POINT:UNITS")
            units = units.string_value.strip().lower() if units is not None and units.bytes_per_element == -1 else "mm"
            declared = int(reader.header.last_frame) - int(reader.header.first_frame) + 1
            points = [frame[:, :4].copy() for _, frame, _ in reader.read_frames(copy=False, analog_transform=False)]
        except Exception as exc:  # the reader's assertions, key, value and index errors alike: the file is not C3D
            message = " ".join(str(exc).split())[:160] or type(exc).__name__
            raise MocapFormatError(path, None, f"not a C3D file ({type(exc).__name__}: {message})") from None
    ended = any("end of file" in str(w.message) for w in said)
    if not 0.1 <= rate <= 100000 or not np.isfinite(rate):
        raise MocapFormatError(path, None, f"implausible POINT:RATE {rate}")
    units = units.split()[0] if units.split() else "mm"
    if units not in UNITS_CM:
        raise MocapFormatError(path, None, f"unknown POINT:UNITS {units!r} (known: {', '.join(UNITS_CM)})")
    if not points:
        raise MocapFormatError(path, None, "holds no frames")
    data = np.stack(points)  # (F, M, 4): x, y, z, residual
    count = min(len(labels), data.shape[1])
    labels = labels[:count] + [f"marker{k}" for k in range(len(labels), data.shape[1])]
    count = data.shape[1]
    with np.errstate(invalid="ignore"):
        xyz = data[:, :, :3] * UNITS_CM[units]
        seen = (np.all(np.isfinite(xyz), axis=2) & (np.abs(xyz) <= LARGEST_VALUE).all(axis=2)
                & (data[:, :, 3] >= 0) & np.any(xyz != 0, axis=2))  # (0, 0, 0): how older writers mark an unseen one
    frames = xyz.shape[0]
    ends_early = ([f"{path}: holds {frames} of the {declared} frames its header declares (the file ends early)"]
                  if ended and frames < declared else [])
    names, columns, gaps = [], [], []
    shortest = max(1, int(round(SHORT_GAP_S * rate)))
    for m in range(count):
        if not seen[:, m].any():
            continue
        filled, missing = _filled(xyz[:, m], seen[:, m])
        long = [(a, b) for a, b in missing if b - a + 1 > shortest]
        if long:
            gaps.append(f"{labels[m]} " + ",".join(f"{a}-{b}" for a, b in long[:3]) + ("..." if len(long) > 3 else ""))
        names.append(labels[m])
        columns.append(filled)
    if not names:
        raise MocapFormatError(path, None, "no marker is seen in any frame")
    notes = [f"{path}: {len(gaps)} of {len(names)} markers missing longer than {SHORT_GAP_S:g} s, filled by "
             f"interpolation (frames): {'; '.join(gaps[:6])}{'; ...' if len(gaps) > 6 else ''}"] if gaps else []
    return names, np.stack(columns, axis=1), rate, ends_early + notes


def _plug_in_gait(markers: dict[str, np.ndarray]) -> dict[str, np.ndarray] | None:
    """Plug-in Gait's joints (:data:`PLUG_IN_GAIT`) from its markers by label, those whose markers
    the file holds (a lower-body set places no arms), or None where its pelvis markers are absent:
    another set."""
    if not ({"LASI", "RASI"} <= set(markers) and ({"LPSI", "RPSI"} <= set(markers) or "SACR" in markers)):
        return None
    lasi, rasi = markers["LASI"], markers["RASI"]
    back = (markers["LPSI"] + markers["RPSI"]) / 2 if {"LPSI", "RPSI"} <= set(markers) else markers["SACR"]
    front = (lasi + rasi) / 2
    width = np.linalg.norm(rasi - lasi, axis=1, keepdims=True)
    right = (rasi - lasi) / np.maximum(width, 1e-9)
    ahead = front - back
    ahead -= np.sum(ahead * right, axis=1, keepdims=True) * right
    ahead /= np.maximum(np.linalg.norm(ahead, axis=1, keepdims=True), 1e-9)
    up = np.cross(right, ahead)
    out = {}
    for name, (_, how) in PLUG_IN_GAIT.items():
        if how[0] == "pelvis":
            out[name] = (lasi + rasi + 2 * back) / 4
        elif how[0] == "hip":  # Bell et al. (1990), from the anterior markers' midpoint
            sign = -1.0 if name.startswith("Left") else 1.0
            out[name] = front + width * (0.36 * sign * right - 0.19 * ahead - 0.30 * up)
        elif how[0] != "between":
            present = [markers[m] for m in how if m in markers]
            if present:
                out[name] = np.mean(present, axis=0)
    if "Chest" in out:
        out["Spine"] = (out["Hips"] + out["Chest"]) / 2
    return out


def read_c3d(path: str | os.PathLike, strict: bool = False) -> Scene:
    """Read a C3D file's markers into the scene model (see the module docstring): Plug-in Gait's
    joints where it is that set, else its markers. A file that ends before the frames its header
    declares is read as far as it goes, with a warning (``strict`` refuses it); gaps are filled
    and named in the warnings."""
    path = os.fspath(path)
    labels, xyz, rate, notes = _markers(path)
    if strict and notes and "ends early" in notes[0]:
        raise MocapFormatError(path, None, notes[0].removeprefix(f"{path}: ") + "; refused (strict)")
    by_label = {}
    for k, label in enumerate(labels):
        by_label.setdefault(_label(label).upper(), xyz[:, k])
    joints = _plug_in_gait(by_label)
    if joints is not None:
        names = [n for n in PLUG_IN_GAIT if n in joints]
        index = {n: k for k, n in enumerate(names)}

        def placed_parent(name):  # the nearest ancestor placed (the chest where the shoulder is not)
            parent = PLUG_IN_GAIT[name][0]
            while parent is not None and parent not in index:
                parent = PLUG_IN_GAIT[parent][0]
            return -1 if parent is None else index[parent]

        parents = np.array([placed_parent(n) for n in names])
        positions = np.stack([joints[n] for n in names], axis=1)
    else:  # any other set: its markers, each a joint under a root at the origin
        names = ["markers"] + labels
        parents = np.array([-1] + [0] * len(labels))
        positions = np.concatenate([np.zeros((len(xyz), 1, 3)), xyz], axis=1)
    rotations = np.broadcast_to(np.eye(3), positions.shape[:2] + (3, 3))
    layouts = [(BVH_ORDER, False, None) for _ in names]
    return world_scene(path, names, parents, positions, rotations, rate, layouts, [], notes)
