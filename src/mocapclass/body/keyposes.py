"""Key poses: a take's motion reduced to the frames that characterise it (the thesis's two ways).

- :class:`ReversalKeyPoses`: a key pose where a limb's swing changes direction (right leg forward,
  then left leg forward; the same for arms; the pelvis going down then up in a jump). Swing signals
  are low-pass filtered first; turns whose swing is smaller than ``tau`` (leg lengths) are jitter.
- :class:`ClusterKeyPoses`: consecutive frames form a cluster while they stay within ``delta`` (leg
  lengths, root-mean-square over the joints) of the cluster's key frame; then a new cluster starts.

Both work on :class:`~mocapclass.body.features.TakeFeatures` and give :class:`KeyPoses`. The defaults
were chosen by measurement on the shared takes (``python benchmarks/tune_keyposes.py``, see
``docs/keyposes.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kernels import compiled, filters
from .features import FEATURE_JOINTS, TakeFeatures, column, columns
from ..parameters import DEFAULT_DELTA, DEFAULT_TAU

MIN_GAP_S = 0.067  # key poses closer than this (two frames at 30 Hz) are one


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


@compiled.njit()
def _prominent_peaks(x, tau):
    """:func:`prominent_peaks` in one compiled pass."""
    n = len(x)
    out = np.empty(n, dtype=np.int64)
    count, i = 0, 1
    while i < n - 1:
        if x[i - 1] < x[i]:
            ahead = i + 1
            while ahead < n - 1 and x[ahead] == x[i]:
                ahead += 1
            if x[ahead] < x[i]:
                peak = (i + ahead - 1) // 2
                left, j = x[peak], peak
                while j >= 0 and x[j] <= x[peak]:
                    left = min(left, x[j])
                    j -= 1
                right, j = x[peak], peak
                while j <= n - 1 and x[j] <= x[peak]:
                    right = min(right, x[j])
                    j += 1
                if x[peak] - max(left, right) >= tau:
                    out[count] = peak
                    count += 1
                i = ahead
        i += 1
    return out[:count]


PEAK_COMPILED_SAMPLES = 20_000  # signal samples from which the compiled loop finds the peaks (docs/speed.md)


def _prominent_peaks_numpy(x: np.ndarray, tau: float) -> np.ndarray:
    """:func:`_prominent_peaks` with numpy: the runs of equal samples that rise from the one before
    and fall to the one after (not touching the ends), their middles, and each one's prominence."""
    n = len(x)
    if n < 3:
        return np.zeros(0, dtype=np.int64)
    starts = np.flatnonzero(np.concatenate([[True], x[1:] != x[:-1]]))  # runs of equal samples
    ends = np.concatenate([starts[1:], [n]]) - 1
    inner = (starts >= 1) & (ends <= n - 2)
    starts, ends = starts[inner], ends[inner]
    rising = x[starts - 1] < x[starts]
    falling = x[np.minimum(ends + 1, n - 1)] < x[starts]
    peaks = ((starts + ends) // 2)[rising & falling]
    out = []
    for peak in peaks:
        height = x[peak]
        higher = np.flatnonzero(~(x[:peak] <= height))  # a higher sample or a missing one ends the search
        left = x[(higher[-1] + 1 if len(higher) else 0):peak + 1].min()
        higher = np.flatnonzero(~(x[peak:] <= height))
        right = x[peak:(peak + higher[0] if len(higher) else n)].min()
        if height - max(left, right) >= tau:
            out.append(peak)
    return np.array(out, dtype=np.int64)


def prominent_peaks(x: np.ndarray, tau: float) -> np.ndarray:
    """The peaks of ``scipy.signal.find_peaks(x, prominence=tau)``, the same way (importing
    scipy.signal costs every process a second): a sample higher than the one before and, after a
    plateau of equal ones, the one after (a plateau's middle sample, rounded down), kept where its
    prominence reaches ``tau``: its height over the higher of the lowest samples either side before
    the signal rises above it again (or ends)."""
    x = np.ascontiguousarray(x, dtype=float)
    return (_prominent_peaks if compiled.large(len(x), PEAK_COMPILED_SAMPLES) else _prominent_peaks_numpy)(x, tau)


def _merge_close(frames: np.ndarray, last: int, rate_hz: float) -> np.ndarray:
    """Sorted unique frames, always the first and last, none closer than MIN_GAP_S to the one before."""
    frames = np.unique(np.concatenate([[0], frames, [last]]).astype(int))
    gap = max(1, int(round(MIN_GAP_S * rate_hz)))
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
