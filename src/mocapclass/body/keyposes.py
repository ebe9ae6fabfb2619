"""Key poses: a take's motion reduced to the frames that characterise it (the thesis's two ways).

- :class:`ReversalKeyPoses`: a key pose where a limb's swing changes direction (right leg forward,
  then left leg forward; the same for arms; the pelvis going down then up in a jump). Swing signals
  are low-pass filtered first; turns whose swing is smaller than ``tau`` (leg lengths) are jitter.
- :class:`ClusterKeyPoses`: consecutive frames form a cluster while they stay within ``delta`` (leg
  lengths, root-mean-square over the joints) of the cluster's key frame; then a new cluster starts.

Both work on :class:`~mocapclass.body.layout.TakeFeatures` and give :class:`KeyPoses`. The defaults
were chosen by measurement on the shared takes (``python benchmarks/tune_keyposes.py``, see
``docs/keyposes.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..parameters import REPRESENTATION as R
from ..kernels import compiled, filters, signals
from .layout import FEATURE_JOINTS, TakeFeatures, column, columns
from ..parameters import DEFAULT_DELTA, DEFAULT_TAU



@dataclass
class KeyPoses:
    """Key poses of one take: feature-frame indices, their feature vectors, and the take's length."""

    frames: np.ndarray  # (K,) int, indices into the take's feature frames
    values: np.ndarray  # (K, FEATURE_COUNT)
    rate_hz: float
    duration_s: float

    @property
    def times_s(self) -> np.ndarray:
        return self.frames / self.rate_hz

    def __len__(self) -> int:
        return len(self.frames)


def prominent_peaks(x: np.ndarray, tau: float) -> np.ndarray:
    """The peaks of ``scipy.signal.find_peaks(x, prominence=tau)``, the same way (importing
    scipy.signal costs every process a second): a sample higher than the one before and, after a
    plateau of equal ones, the one after (a plateau's middle sample, rounded down), kept where its
    prominence reaches ``tau``: its height over the higher of the lowest samples either side before
    the signal rises above it again (or ends)."""
    x = np.ascontiguousarray(x, dtype=float)
    return (signals.prominent_peaks_loop if compiled.large(len(x), compiled.PEAK_SAMPLES) else signals.prominent_peaks_numpy)(x, tau)


def _merge_close(frames: np.ndarray, last: int, rate_hz: float) -> np.ndarray:
    """Sorted unique frames, always the first and last, none closer than R.min_key_pose_gap_s to the one before."""
    frames = np.unique(np.concatenate([[0], frames, [last]]).astype(int))
    gap = max(1, int(round(R.min_key_pose_gap_s * rate_hz)))
    kept = [frames[0]]
    for f in frames[1:]:
        if f - kept[-1] >= gap:
            kept.append(f)
        elif f == last:
            kept[-1] = f
    return np.array(kept, dtype=int)


def _pose_columns() -> np.ndarray:
    """Columns of the joint positions (not velocities) within a feature vector."""
    return np.array([c for j in FEATURE_JOINTS for c in columns(j, "forward", "left", "up")])


class ReversalKeyPoses:
    """Key poses where a limb's swing changes direction by at least ``tau`` leg lengths."""

    name = "reversal"

    def __init__(self, tau: float = DEFAULT_TAU, smoothing_s: float = 0.1):
        self.tau = tau
        self.smoothing_s = smoothing_s

    @property
    def params(self) -> dict[str, float]:
        return {"tau": self.tau, "smoothing_s": self.smoothing_s}

    @staticmethod
    def swing_signals(values: np.ndarray) -> np.ndarray:
        """(frames, 13): feet forward/up from the hips (leg lengths), hands forward/left/up from the
        shoulders (arm lengths), pelvis height (leg lengths), head forward/up (torso lengths)."""
        picked = [column("root", "height")] + columns("head", "forward", "up")  # head from the pelvis: bows, crouches
        for side in ("left", "right"):  # feet are measured from the hip, hands from the shoulder
            picked += columns(f"{side}_foot", "forward", "up") + columns(f"{side}_hand", "forward", "left", "up")
        return values[:, picked]

    def key_frames(self, features: TakeFeatures) -> np.ndarray:
        signals = self.swing_signals(features.values)
        if self.smoothing_s > 0 and len(signals) > 1:
            signals = filters.gaussian(signals, self.smoothing_s * features.rate_hz)
        turns = []
        for signal in signals.T:
            for sign in (1.0, -1.0):
                turns.append(prominent_peaks(sign * signal, self.tau))
        return _merge_close(np.concatenate(turns), features.frame_count - 1, features.rate_hz)

    def extract(self, features: TakeFeatures) -> KeyPoses:
        frames = self.key_frames(features)
        return KeyPoses(frames, features.values[frames], features.rate_hz, features.duration_s)


class ClusterKeyPoses:
    """Key poses that open a new cluster when the pose moves ``delta`` leg lengths (RMS) away."""

    name = "cluster"

    def __init__(self, delta: float = DEFAULT_DELTA):
        self.delta = delta

    @property
    def params(self) -> dict[str, float]:
        return {"delta": self.delta}

    def key_frames(self, features: TakeFeatures) -> np.ndarray:
        poses = features.values[:, _pose_columns()].reshape(features.frame_count, -1, 3)
        keys, key_pose, i = [0], poses[0], 1
        while i < len(poses):  # look ahead a chunk at a time for the first frame beyond delta
            end = min(len(poses), i + 64)
            rms = np.sqrt(np.mean(np.sum((poses[i:end] - key_pose) ** 2, axis=2), axis=1))
            beyond = np.flatnonzero(rms > self.delta)
            if len(beyond):
                keys.append(i + int(beyond[0]))
                key_pose, i = poses[keys[-1]], keys[-1] + 1
            else:
                i = end
        return _merge_close(np.array(keys), features.frame_count - 1, features.rate_hz)

    def extract(self, features: TakeFeatures) -> KeyPoses:
        frames = self.key_frames(features)
        return KeyPoses(frames, features.values[frames], features.rate_hz, features.duration_s)


EXTRACTORS = {"reversal": ReversalKeyPoses, "cluster": ClusterKeyPoses}


def make_extractor(name: str = "reversal", **params) -> ReversalKeyPoses | ClusterKeyPoses:
    """An extractor by name, with the parameters it takes (None for a parameter means its default;
    a parameter the extractor does not take is refused)."""
    if name not in EXTRACTORS:
        raise ValueError(f"unknown key-pose extractor {name!r} (choose from {', '.join(EXTRACTORS)})")
    accepted = {"reversal": ("tau", "smoothing_s"), "cluster": ("delta",)}[name]
    refused = [k for k, v in params.items() if k not in accepted and v is not None]
    if refused:
        raise ValueError(f"{refused[0]}: not a parameter of the {name!r} key poses (it takes {', '.join(accepted)})")
    return EXTRACTORS[name](**{k: v for k, v in params.items() if v is not None})
