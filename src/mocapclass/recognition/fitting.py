"""A recognizer's fit: everything recognition needs that is measured on the models (the classes'
limits, the discriminants, the stretch classifier and the decider it chooses, the lanes'
classifiers), as one explicit object, :class:`Fitted`, that a store keeps beside its models
(:meth:`Fitted.arrays`) and hands back (:class:`SavedFit`). Its key (:func:`fit_key`) hashes the
models, the background and the operating point with the package's version and :data:`FIT_FORMAT`:
a fit saved by another version, or by code that fits otherwise, is refused and measured again."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .. import __version__
from ..body.keyposes import KeyPoses
from ..parameters import DEFAULT, REPRESENTATION, Parameters
from . import calibration as calibrating
from .compare import match_references
from .discriminant import ANATOMY_COLUMNS, Discriminant
from .lanes import composing, lane_discriminant, lane_samples, parent_of
from .model import Background, ClassModel, fingerprint
from .naming import NONE
from .rocket import Rocket
from .stretches import StretchClassifier, sample_groups
from .windows import DEFAULT_EXTRACTOR, extractor_key, trimmed_windows

FIT_FORMAT = 3  # the layout of Fitted.arrays; raise it when fitting changes what it measures


def fit_key(models: Mapping[str, ClassModel], background: Background, min_score: float | None,
            parameters: Parameters) -> str:
    """What a fit is found by: the package version, :data:`FIT_FORMAT`, the models, the background,
    ``min_score``, the operating point and the representation's constants, hashed."""
    return fingerprint(("mocapclass", __version__, FIT_FORMAT), dict(models), background, min_score, parameters,
                       REPRESENTATION)


def class_limit(model: ClassModel, parameters: Parameters = DEFAULT) -> float:
    # a sample no other sample matches at all (score 0) is an outlier, not a measure of the class
    scores = [e.score for e in model.exemplars if np.isfinite(e.score) and e.score > 0]
    if not scores:
        return parameters.thesis_limit
    return float(np.clip(min(scores) - parameters.limit_margin, parameters.lowest_limit, 0.95))


def background_level(references: list, importances: np.ndarray, background: list[KeyPoses],
                     quantile: float = DEFAULT.background_quantile) -> float:
    """How well motion that is none of the learned classes matches a class: the ``quantile`` of
    the class's window scores over the background takes (0 when no window there matches at all)."""
    scores = np.concatenate([match_references(references, kp.values, kp.times_s, importances)[0]
                             for kp in background])
    scores = scores[scores > 0]
    return float(np.quantile(scores, quantile)) if len(scores) else 0.0


@dataclass(frozen=True)
class SavedFit:
    """What a store kept of a recognizer's fit: the arrays of :meth:`Fitted.arrays`, or (a store of
    format 3) the rocket decider's classifier alone."""

    arrays: Mapping[str, np.ndarray] | None = None
    rocket: Rocket | None = None
    # a store grown from another (the shipped model): the fit of the classes it started with, which
    # answer a take on their own wherever none of the classes added to them is found
    base: "SavedFit | None" = None
    base_classes: tuple[str, ...] = ()

    @property
    def key(self) -> str | None:
        return str(self.arrays["fingerprint"]) if self.arrays is not None and "fingerprint" in self.arrays else None


@dataclass
class Fitted:
    """A recognizer's fit (see the module): found by ``key``; ``limits`` and ``background_levels``
    per class; the discriminant of each level of nesting (by parent, "" the top level); ``none``,
    the top-level classes against the background's motion; the stretch classifier; per lane its
    classifier and the discriminant that names its classes; ``validation``, the chosen decider's
    leave-one-out as segments are scored, (scores, right, class named), where measured
    (:meth:`~mocapclass.recognition.stretches.StretchClassifier.validation`)."""

    key: str
    limits: dict[str, float]
    background_levels: dict[str, float]
    discriminants: dict[str, Discriminant]
    none: Discriminant | None
    stretches: StretchClassifier
    lanes: dict
    lane_names: dict
    validation: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    calibration: tuple[np.ndarray, np.ndarray] | None = None  # the top level's (weights, offsets): calibration.fit

    def arrays(self) -> dict[str, np.ndarray]:
        """The fit as arrays a store saves beside its models (:func:`restore` reads them back)."""
        out = {"fingerprint": np.array(self.key),
               "limits.names": np.array(list(self.limits)), "limits.values": np.array(list(self.limits.values())),
               "levels.names": np.array(list(self.background_levels), dtype=str),
               "levels.values": np.array(list(self.background_levels.values()), dtype=float),
               "discriminants": np.array(list(self.discriminants), dtype=str)}
        for k, discriminant in enumerate(self.discriminants.values()):
            out.update({f"discriminant{k}.{key}": v for key, v in discriminant.arrays().items()})
        if self.none is not None:
            out.update({f"none.{key}": v for key, v in self.none.arrays().items()})
        out.update({f"stretches.{key}": v for key, v in self.stretches.arrays().items()})
        for lane, classifier in self.lanes.items():
            out.update({f"lane.{lane}.{key}": v for key, v in classifier.arrays().items()})
        for lane, discriminant in self.lane_names.items():
            out.update({f"names.{lane}.{key}": v for key, v in discriminant.arrays().items()})
        if self.calibration is not None:
            out["calibration.weights"], out["calibration.offsets"] = self.calibration
        if self.validation is not None:
            out["validation.scores"], out["validation.right"], out["validation.named"] = self.validation
        return out


def measure(r, background: Background, key: str, rocket: Rocket | None = None) -> Fitted:
    """The fit of recognizer ``r``'s models and operating point, measured (``rocket``: a store's
    classifier of the same samples, used rather than fitted again)."""
    models, p, min_score = r.models_, r.parameters_, r.min_score
    limits = {name: (min_score if min_score is not None else class_limit(m, p)) for name, m in models.items()}
    levels = {}
    if background.key_poses and min_score is None:
        for name, model in models.items():
            if extractor_key(model) == DEFAULT_EXTRACTOR:  # the background's key poses are of this kind
                level = background_level(r.references_[name], model.importances, background.key_poses,
                                         p.background_quantile)
                levels[name] = level
                limits[name] = max(p.lowest_limit, min(limits[name], level))
    discriminants, left_out, top_windows = {}, None, {}
    for parent in {parent_of(n) for n in models}:
        members = [n for n in models if parent_of(n) == parent]
        if len(members) > 1:
            windows = {n: [trimmed_windows(e.key_poses, p.describe_s) for e in models[n].exemplars] for n in members}
            discriminants[parent] = Discriminant(ignore=ANATOMY_COLUMNS).fit_samples(windows)
            if parent == "":
                top_windows = windows
                classes = discriminants[parent].classes_
                groups = sample_groups({n: models[n] for n in members})
                left_out = {n: [dict(zip(classes, p.tolist())) for p in ps]
                            for n, ps in discriminants[parent].left_out(windows, groups).items()}
    top = {n: m for n, m in models.items() if not parent_of(n)}
    # the top-level classes and the background's motion told apart, where every class has two
    # samples or more (with one, what is unlike it cannot be measured, as for leave-one-out):
    # a stretch judged whole that it finds likelier the background's is no learned motion
    none = None
    if background.key_poses and min_score is None and all(len(m.exemplars) >= 2 for m in top.values()):
        windows = {n: top_windows.get(n) or [trimmed_windows(e.key_poses, p.describe_s) for e in m.exemplars]
                   for n, m in top.items()}
        windows[NONE] = [trimmed_windows(kp, p.describe_s) for kp in background.key_poses]
        none = Discriminant(ignore=ANATOMY_COLUMNS).fit_samples(windows)
    stretches = StretchClassifier(decider=r.decider, parameters=p, saved_rocket=rocket).fit(
        top, background.tracks,
        None if left_out is None else {n: [np.array([p.get(c, -np.inf) for c in top]) for p in ps]
                                       for n, ps in left_out.items()})
    lanes, lane_names = {}, {}
    for lane in composing(r):
        lanes[lane] = StretchClassifier(parameters=p, decider="fused", rocket=False).fit(
            lane_samples(r, lane, background), [])
        names = lane_discriminant(r, lane, top_windows)
        if names is not None:
            lane_names[lane] = names
    calibration = calibrating.fit(r, discriminants[""], limits) if "" in discriminants and min_score is None else None
    return Fitted(key, limits, levels, discriminants, none, stretches, lanes, lane_names,
                  stretches.validation(limits), calibration)


def reliability(validation: tuple | None, named: str | None = None) -> dict | None:
    """How far a segment's score is the chance it is right, on the store's own validation (its
    samples, each left out with its group, named and scored as segments are; ``named``: only those
    named this class): the Brier score (the mean squared difference of score and outcome, 0 for a
    sure and right one), and per band of scores the samples in it and those named right. None
    where nothing was measured."""
    if validation is None:
        return None
    scores, right = np.asarray(validation[0], dtype=float), np.asarray(validation[1], dtype=bool)
    if named is not None:
        mine = np.asarray(validation[2]).astype(str) == named
        scores, right = scores[mine], right[mine]
    if not len(scores):
        return None
    bands = []
    for low, high in RELIABILITY_BANDS:
        inside = (scores >= low) & ((scores < high) if high < 1.0 else (scores <= high))
        bands.append({"from": low, "to": high, "samples": int(inside.sum()), "right": int(right[inside].sum())})
    return {"samples": int(len(scores)), "right": int(right.sum()),
            "brier": round(float(np.mean((scores - right) ** 2)), 4), "bands": bands}


RELIABILITY_BANDS = ((0.0, 0.5), (0.5, 0.7), (0.7, 0.9), (0.9, 1.0))  # the score bands reliability counts in


def restore(r, background: Background, saved: Mapping[str, np.ndarray]) -> Fitted:
    """The fit :func:`measure` made of ``r``'s models, from its :meth:`Fitted.arrays`; raises
    KeyError, ValueError or IndexError where they are not what it wrote."""
    def part(prefix):
        return {k[len(prefix):]: v for k, v in saved.items() if k.startswith(prefix)}

    limits = {str(n): float(v) for n, v in zip(saved["limits.names"], saved["limits.values"])}
    levels = {str(n): float(v) for n, v in zip(saved["levels.names"], saved["levels.values"])}
    if set(limits) != set(r.models_):
        raise ValueError("the saved limits are not of these classes")
    discriminants = {str(parent): Discriminant.from_arrays(part(f"discriminant{k}."))
                     for k, parent in enumerate(saved["discriminants"])}
    none = Discriminant.from_arrays(part("none.")) if "none.classes" in saved else None
    top = {n: m for n, m in r.models_.items() if not parent_of(n)}
    stretches = StretchClassifier(decider=r.decider, parameters=r.parameters_).restore(
        top, background.tracks, part("stretches."))
    lanes, lane_names = {}, {}
    for lane in composing(r):
        arrays = part(f"lane.{lane}.")
        if not arrays:
            raise KeyError(f"lane.{lane}")  # saved before lanes: measured again
        lanes[lane] = StretchClassifier(parameters=r.parameters_, decider="fused", rocket=False).restore(
            lane_samples(r, lane, background), [], arrays)
        if part(f"names.{lane}."):
            lane_names[lane] = Discriminant.from_arrays(part(f"names.{lane}."))
    validation = ((np.asarray(saved["validation.scores"], dtype=float), np.asarray(saved["validation.right"], dtype=bool),
                   np.asarray(saved["validation.named"]).astype(str)) if "validation.scores" in saved else None)
    calibration = ((np.asarray(saved["calibration.weights"], dtype=float), np.asarray(saved["calibration.offsets"], dtype=float))
                   if "calibration.weights" in saved else None)
    return Fitted(str(saved["fingerprint"]), limits, levels, discriminants, none, stretches, lanes, lane_names,
                  validation, calibration)
