"""Which of the learned classes a matched stretch is: a discriminant over all classes at once.

The thesis's similarity (:mod:`~mocapclass.recognition.compare`) asks how close a stretch is to one class's
samples, feature group by feature group, each class alone. That is good at saying whether a
stretch is a learned motion at all, but the style of a performer (arm carriage, posture) weighs
as much in it as what separates the classes (how fast the pelvis travels, how long both feet are
off the ground). Knowing all the learned classes, a linear discriminant finds the directions that
separate them: every stretch is summarised by the mean and spread of each feature over its key
poses (:func:`describe`), and the classes are told apart by their means under the spread that
samples of one class share (pooled covariance, shrunk towards its diagonal because there are more
features than samples of a class).
"""

from __future__ import annotations

import copy

import numpy as np

from ..parameters import REPRESENTATION as R
from ..body.layout import FEATURE_COUNT, column, columns




COORDINATION = 5  # columns with_coordination adds
_FOOT = columns("root", "left_foot_height", "right_foot_height")
_TRAVEL = columns("root", "velocity_forward", "velocity_left")
_KNEE = columns("angles", "left_knee", "right_knee")


def with_coordination(values: np.ndarray) -> np.ndarray:
    """Key poses (n, D), how the legs move together and where the body travels: (n, D + 5).

    Added: the lower foot's height (off the ground in flight), the difference of the feet's
    heights and of the knee angles (large when the legs alternate, as in walking and running,
    small when they move together, as in a two-foot jump), and the direction of travel relative to
    facing (forward and left parts of the pelvis velocity divided by its speed, or by
    ``R.travel_speed`` when slower). Performers walk at their own speeds, but forward, back or
    sideways whatever their style: with it, a walk learned from one style was taken for a side step
    less often (whole-take discriminant on the tuning half: 1 style 0.682 -> 0.758).
    """
    feet, knees, travel = values[:, _FOOT], values[:, _KNEE], values[:, _TRAVEL]
    direction = travel / np.maximum(np.linalg.norm(travel, axis=1), R.travel_speed)[:, None]
    return np.column_stack([values, feet.min(axis=1), np.abs(feet[:, 0] - feet[:, 1]),
                            np.abs(knees[:, 0] - knees[:, 1]), direction])


_STEP = [column(f"{s}_foot", "forward") for s in ("left", "right")]  # feet's forward offsets


def _step_changes(values: np.ndarray) -> np.ndarray:
    """1 at key poses where the foot ahead is another than at the previous key pose, else 0."""
    ahead = values[:, _STEP[0]] > values[:, _STEP[1]]
    return np.concatenate([[0.0], (ahead[1:] != ahead[:-1]).astype(float)])


def describe(values: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Mean and standard deviation of every feature (and leg coordination) over key poses (n, D),
    and the steps per second (changes of the foot ahead)."""
    steps = _step_changes(values)[1:].sum() / max(times[-1] - times[0], 1.0 / 30)
    values = with_coordination(values)
    return np.concatenate([values.mean(axis=0), values.std(axis=0), [steps]])


def descriptor_columns(feature_columns, coordination: bool) -> np.ndarray:
    """Where :func:`describe` puts the mean and spread of these feature columns (of D), and with
    ``coordination`` those of the legs' coordination (:func:`with_coordination`) and the steps:
    what a discriminant over some body parts looks at."""
    count = FEATURE_COUNT + COORDINATION
    columns = list(feature_columns) + (list(range(FEATURE_COUNT, count)) if coordination else [])
    return np.array(sorted(columns + [count + c for c in columns] + ([2 * count] if coordination else [])))


def describe_windows(values: np.ndarray, times: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """:func:`describe` of key poses ``starts[k]..ends[k]`` (inclusive) for every k, by running sums."""
    changes = np.cumsum(_step_changes(values))
    steps = (changes[ends] - changes[starts]) / np.maximum(times[ends] - times[starts], 1.0 / 30)
    values = with_coordination(values)
    sums = np.concatenate([np.zeros((1, values.shape[1])), np.cumsum(values, axis=0)])
    squares = np.concatenate([np.zeros((1, values.shape[1])), np.cumsum(values ** 2, axis=0)])
    ends = ends + 1
    count = (ends - starts)[:, None]
    mean = (sums[ends] - sums[starts]) / count
    variance = np.maximum((squares[ends] - squares[starts]) / count - mean ** 2, 0.0)
    return np.concatenate([mean, np.sqrt(variance), steps[:, None]], axis=1)


def sample_windows(values: np.ndarray, times: np.ndarray, span_s: float) -> np.ndarray:
    """:func:`describe` of every window ``span_s`` long that fits in a sample, one starting at each
    key pose (the whole sample, once, when it is shorter): (windows, 2 D + 1)."""
    if times[-1] - times[0] <= span_s:
        return describe_windows(values, times, np.array([0]), np.array([len(times) - 1]))
    starts = np.flatnonzero(times + span_s <= times[-1] + 1e-9)
    ends = np.searchsorted(times, times[starts] + span_s, side="right") - 1
    return describe_windows(values, times, starts, ends)


# Columns of describe()'s descriptor that are the rig's anatomy, not motion: the mean place of the
# shoulders relative to the chest (where the rig's shoulder joints sit). It told CMU rigs from
# Bandai-Namco ones so well that a CMU walk was taken for a jump (all of whose other-rig samples
# were CMU rigs). Recognition leaves them out; the shoulders' movement (spread, velocities) stays.
ANATOMY_COLUMNS = tuple(c for side in ("left", "right") for c in columns(f"{side}_upper_arm", "forward", "left", "up"))


class Discriminant:
    """Linear discriminant over classes, fit on descriptors of their samples, estimator-style."""

    def __init__(self, shrinkage: float = R.shrinkage, ignore: tuple[int, ...] = ()):
        self.shrinkage = shrinkage
        self.ignore = ignore  # descriptor columns left out

    def fit(self, descriptors: dict[str, np.ndarray]) -> "Discriminant":
        """``descriptors``: class -> (samples, 2 D). Each class weighs the same in the covariance."""
        self.classes_ = list(descriptors)
        self.columns_ = np.setdiff1d(np.arange(next(iter(descriptors.values())).shape[1]), self.ignore)
        pooled = np.concatenate(list(descriptors.values()))[:, self.columns_]
        self.mean_ = pooled.mean(axis=0)
        self.scale_ = pooled.std(axis=0) + 1e-6
        moments = [_moments(self._standard(x)) for x in descriptors.values()]
        self.weights_, self.offsets_ = self._solve(*(np.stack(m) for m in zip(*moments)))
        return self

    def _standard(self, descriptors: np.ndarray) -> np.ndarray:
        return (descriptors[:, self.columns_] - self.mean_) / self.scale_

    def _solve(self, counts: np.ndarray, sums: np.ndarray, outers: np.ndarray):
        """Weights and offsets from each class's window count, sum and sum of outer products."""
        means = sums / counts[:, None]
        covariance = (outers / counts[:, None, None] - means[:, :, None] * means[:, None, :]).mean(axis=0)
        covariance = (1 - self.shrinkage) * covariance + self.shrinkage * np.diag(np.diag(covariance))
        covariance += 1e-3 * np.eye(len(covariance))
        weights = np.linalg.solve(covariance, means.T)
        return weights, -0.5 * np.sum(means.T * weights, axis=0)

    def fit_samples(self, samples: dict[str, list[np.ndarray]]) -> "Discriminant":
        """Fit on the window descriptors of every sample of every class (class -> one (windows, 2 D + 1)
        array per sample). A long take holds more than its label says (CMU 01_01's walking turns
        between its jumps): where a class has two samples or more, the windows of a sample that the
        discriminant fit without that sample gives to another class with probability above
        ``R.confident_posterior`` are left out of its class (at least its own most probable window stays).
        The fits without one sample subtract its windows' moments from its class's (standardised
        as in the fit on all), so each costs one small solve."""
        self.fit({n: np.concatenate(ws) for n, ws in samples.items()})
        standard = {n: [self._standard(w) for w in ws] for n, ws in samples.items()}
        per_sample = {n: [_moments(z) for z in zs] for n, zs in standard.items()}
        totals = [tuple(np.sum(part, axis=0) for part in zip(*per_sample[n])) for n in self.classes_]
        kept = {}
        for c, name in enumerate(self.classes_):
            windows = samples[name]
            if len(windows) < 2:
                kept[name] = windows
                continue
            kept[name] = []
            for k, own in enumerate(windows):
                rest = [list(t) for t in totals]
                rest[c] = [total - part for total, part in zip(totals[c], per_sample[name][k])]
                weights, offsets = self._solve(*(np.stack(m) for m in zip(*rest)))
                posterior = np.exp(log_softmax(standard[name][k] @ weights + offsets))
                mine = posterior[:, c]
                keep = ~((posterior.max(axis=1) > R.confident_posterior) & (mine < 1 - R.confident_posterior))
                kept[name].append(own[keep] if keep.any() else own[mine >= mine.max()])
        self._kept, self._per_sample, self._totals = kept, None, None
        return self.fit({n: np.concatenate(ws) for n, ws in kept.items()})

    def left_out(self, samples: dict[str, list[np.ndarray]],
                 groups: dict[str, list] | None = None) -> dict[str, list[np.ndarray]]:
        """Per class and sample of a :meth:`fit_samples` fit on ``samples``: the log of the mean
        posterior (classes,) of the sample's windows under the discriminant fit without it, or
        without every sample of its group (``groups``: a label per sample, class by class; by
        default each sample alone): their kept windows' moments taken from their classes', one
        small solve per group. A class left with no sample is left out of that fit (its log
        posterior -inf)."""
        groups = groups or {n: [(n, k) for k in range(len(ws))] for n, ws in samples.items()}
        per_sample = self._sample_moments()
        out = {n: [None] * len(samples[n]) for n in self.classes_}
        for group in {g for n in self.classes_ for g in groups[n]}:
            rest, alive = [], []
            for c, name in enumerate(self.classes_):
                parts = [m for m, g in zip(per_sample[name], groups[name]) if g != group]
                if parts:
                    rest.append(tuple(np.sum(part, axis=0) for part in zip(*parts)))
                    alive.append(c)
            members = [(c, k) for c, name in enumerate(self.classes_) for k, g in enumerate(groups[name]) if g == group]
            if not alive:
                for c, k in members:
                    out[self.classes_[c]][k] = np.full(len(self.classes_), -np.inf)
                continue
            weights, offsets = self._solve(*(np.stack(m) for m in zip(*rest)))
            for c, k in members:
                posterior = np.exp(log_softmax(self._standard(samples[self.classes_[c]][k]) @ weights + offsets))
                full = np.full(len(self.classes_), -np.inf)
                full[alive] = np.log(posterior.mean(axis=0) + 1e-12)
                out[self.classes_[c]][k] = full
        return out

    def _sample_moments(self) -> dict[str, list[tuple]]:
        """Per class, each sample's kept windows' moments (:meth:`fit_samples`), measured once."""
        if getattr(self, "_per_sample", None) is None:
            self._per_sample = {n: [_moments(self._standard(w)) for w in ws] for n, ws in self._kept.items()}
        return self._per_sample

    def without(self, name: str, index: int) -> "Discriminant":
        """This :meth:`fit_samples` fit without sample ``index`` of class ``name`` (its kept windows'
        moments taken out of its class's: one small solve)."""
        per_sample = self._sample_moments()
        if getattr(self, "_totals", None) is None:  # each class's moments over all its samples, once
            self._totals = {cls: tuple(np.sum(part, axis=0) for part in zip(*per_sample[cls])) for cls in self.classes_}
        totals = [tuple(t - m for t, m in zip(self._totals[cls], per_sample[cls][index])) if cls == name
                  else self._totals[cls] for cls in self.classes_]
        out = copy.copy(self)
        out.weights_, out.offsets_ = self._solve(*(np.stack(m) for m in zip(*totals)))
        return out

    def arrays(self) -> dict[str, np.ndarray]:
        """What a store keeps of a fitted discriminant (:meth:`from_arrays` reads it back)."""
        return {"classes": np.array(self.classes_), "columns": self.columns_, "mean": self.mean_,
                "scale": self.scale_, "weights": self.weights_, "offsets": self.offsets_}

    @classmethod
    def from_arrays(cls, arrays) -> "Discriminant":
        out = cls()
        out.classes_ = [str(c) for c in arrays["classes"]]
        out.columns_, out.mean_, out.scale_ = arrays["columns"], arrays["mean"], arrays["scale"]
        out.weights_, out.offsets_ = arrays["weights"], arrays["offsets"]
        if out.weights_.shape != (len(out.columns_), len(out.classes_)) or out.offsets_.shape != (len(out.classes_),):
            raise ValueError("the discriminant's weights do not fit its classes")
        return out

    def log_posteriors(self, descriptors: np.ndarray) -> np.ndarray:
        """Log-probability of every class for descriptors (n, 2 D), equal priors: (n, classes)."""
        return log_softmax(self._standard(descriptors) @ self.weights_ + self.offsets_)


def _moments(standard: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    return float(len(standard)), standard.sum(axis=0), standard.T @ standard


def log_softmax(scores: np.ndarray) -> np.ndarray:
    """Row-wise log softmax of ``scores`` (rows, classes), its largest subtracted first."""
    scores = scores - scores.max(axis=1, keepdims=True)
    return scores - np.log(np.exp(scores).sum(axis=1, keepdims=True))
