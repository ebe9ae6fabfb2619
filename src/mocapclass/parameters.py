"""The recognition's operating point: every constant a recognition decides by, in one object with
its unit and what it means.

:class:`Parameters` is passed to :class:`~mocapclass.recognition.recognizer.Recognizer` (and through it to
:class:`~mocapclass.recognition.stretches.StretchClassifier`), kept in a store by ``learn`` (the values its
leave-one-out figures were measured with) and read back by every command that recognizes with
the store, so a benchmark varies one (``--set merge_ratio=1.3``) without editing source. The
defaults were chosen on the tune half of ``benchmarks/bench_generalize.py`` and
``benchmarks/bench_vocabulary.py`` (docs/experiments.md says how).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

# Defaults a command line shows (here, where reading them costs a process nothing): the store folder,
# the key-pose extractors and their thresholds, a live capture's port.
DEFAULT_STORE = "learned"
EXTRACTOR_NAMES = ("cluster", "reversal")
DEFAULT_TAU = 0.06  # reversal: the smallest swing that makes a key pose, leg lengths
DEFAULT_DELTA = 0.10  # cluster: the pose distance that opens a new key pose, leg lengths
AXIS_PORT = 7001  # Axis Neuron / Axis Studio's BVH broadcasting server, by default


def _p(default, unit: str, doc: str):
    return field(default=default, metadata={"unit": unit, "doc": doc})


@dataclass(frozen=True)
class Parameters:
    """The operating point of a recognition (frozen: :meth:`with_` makes a changed copy)."""

    # is a window a learned motion? (recognize.class_limit, background_level)
    thesis_limit: float = _p(0.5, "score", "the limit of a class learned from one take (the thesis's)")
    limit_margin: float = _p(0.05, "score", "a class's limit below the lowest leave-one-out score of its own samples")
    lowest_limit: float = _p(0.3, "score", "no class's limit is lower")
    background_quantile: float = _p(0.9, "share", "of the background's window scores against a class: its negative evidence")
    # which class? (Recognizer.which_one)
    describe_s: float = _p(2.0, "s", "a window is described to the discriminant over at least this long")
    moving_lead: float = _p(0.5, "share", "a window this much more often moving than the other describes the key pose")
    still_share: float = _p(0.4, "share", "a run's end frames moving less than this share of its brisk (90th percentile) frames are still")
    min_pause_s: float = _p(0.5, "s", "standing this long inside a run of one class separates two motions")
    standing_speed: float = _p(0.1, "body heights/s", "mean joint speed below which a frame is standing still")
    # segments and the take's answer
    min_segment_s: float = _p(0.3, "s", "shorter segments are a window's edge, not a motion: left unknown")
    gap_s: float = _p(1.0, "s", "a moving stretch no window found, at least this long, is judged whole")
    whole_ratio: float = _p(1.35, "ratio", "the take is one motion when its moving part judged whole is this near its class as the segments are to theirs")
    merge_ratio: float = _p(1.2, "ratio", "a segment keeps a class other than the whole take's only this much nearer it")
    best_coverage: float = _p(0.4, "share", "the best class must cover this share of the take's moving frames, else unknown")
    # naming a stretch whole (stretches.StretchClassifier)
    fusion_weight: float = _p(10.0, "weight", "the fused decider's weight of the squared track distance against the log posterior")
    limit_factor: float = _p(2.0, "ratio", "a stretch is a learned motion within this times the samples' leave-one-out distance quantile")
    limit_quantile: float = _p(0.95, "share", "the quantile of the samples' leave-one-out nearest same-class distances")
    background_margin: float = _p(1.15, "ratio", "a class's distance may be this times the nearest background piece's")
    sideways_share: float = _p(0.25, "share", "a class whose mean leftward speed is this share of its speed travels to one side")
    turning_rate: float = _p(0.3, "rad/s", "a class whose samples turn one way this fast on average turns one way")
    turning_angle: float = _p(0.5, "rad", "... or whose samples' heading turns this far one way on average (a walk in a wide circle)")
    lateral_share: float = _p(0.3, "share", "a class moving one side's hand or foot this much more is one-sided")
    tempo_factors: tuple[float, ...] = _p((0.7, 1.4), "times", "every sample also counts done this many times as fast")
    min_lead: int = _p(2, "samples", "another decider than the first only where it names this many more left-out samples right")
    confidence_floor: float = _p(0.01, "score", "the least score of a stretch named beyond the limit")
    single_scale: float = _p(0.35, "ratio", "the fusion's unit where no class has two samples, of the median nearest other-class distance")

    def with_(self, **changes) -> "Parameters":
        """A copy with ``changes`` (names of fields; a ValueError names an unknown one)."""
        known = {f.name for f in fields(self)}
        unknown = sorted(set(changes) - known)
        if unknown:
            raise ValueError(f"no recognition parameter {', '.join(unknown)} (known: {', '.join(sorted(known))})")
        return replace(self, **changes)

    def items(self) -> list[tuple[str, object, str, str]]:
        """(name, value, unit, meaning) of every parameter."""
        return [(f.name, getattr(self, f.name), f.metadata["unit"], f.metadata["doc"]) for f in fields(self)]

    def as_strings(self) -> dict[str, str]:
        """Each value as text (a tuple's items separated by spaces), as a store keeps them."""
        return {name: " ".join(map(repr, value)) if isinstance(value, tuple) else repr(value)
                for name, value, _, _ in self.items()}

    @classmethod
    def from_strings(cls, values: dict[str, str]) -> tuple["Parameters", list[str]]:
        """Parameters from text (:meth:`as_strings`, ``--set NAME=VALUE``); missing ones keep their
        defaults. Returns them and what was ignored (an unknown name, a value that does not read)."""
        kinds = {f.name: f for f in fields(cls)}
        changes, ignored = {}, []
        for name, text in values.items():
            if name not in kinds:
                ignored.append(f"unknown recognition parameter {name!r} ignored")
                continue
            default = kinds[name].default
            try:
                if isinstance(default, tuple):
                    value = tuple(float(v) for v in text.split())
                else:
                    value = type(default)(float(text)) if isinstance(default, int) else float(text)
                    if isinstance(default, int) and value != float(text):
                        raise ValueError("not a whole number")
            except ValueError:
                ignored.append(f"recognition parameter {name}={text!r} does not read; {default!r} used")
                continue
            changes[name] = value
        return cls().with_(**changes), ignored


DEFAULT = Parameters()
