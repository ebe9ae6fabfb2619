"""Every tuned constant, each with its unit and what it means, in two objects:

- :class:`Parameters`, the recognition's operating point: what a recognition decides by, passed to
  the recognizer, kept in a store and varied per run (``--set NAME=VALUE``);
- :class:`Representation`, what a take's features, tracks and key poses are and how a class is
  learned from them, compared and discovered: fixed (a store's models were learned with them),
  one object :data:`REPRESENTATION` that every stage reads, its values hashed into a recognizer's
  fit (:func:`~mocapclass.recognition.fitting.fit_key`).

Speeds are in leg lengths per second throughout (the features' unit,
:mod:`~mocapclass.body.layout`), distances of tracks in body heights.

:class:`Parameters` is passed to :class:`~mocapclass.recognition.recognizer.Recognizer` (and through it to
:class:`~mocapclass.recognition.stretches.StretchClassifier`), kept in a store by ``learn`` (the values its
leave-one-out figures were measured with) and read back by every command that recognizes with
the store, so a benchmark varies one (``--set merge_ratio=1.3``) without editing source. The
defaults were chosen on the tune half of ``benchmarks/bench_generalize.py`` and
``benchmarks/bench_vocabulary.py`` (docs/decisions.md gives the figure behind each).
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


def _items(constants) -> list[tuple[str, object, str, str]]:
    return [(f.name, getattr(constants, f.name), f.metadata["unit"], f.metadata["doc"]) for f in fields(constants)]


@dataclass(frozen=True)
class Parameters:
    """The operating point of a recognition (frozen: :meth:`with_` makes a changed copy)."""

    # is a window a learned motion? (recognition.fitting.class_limit, background_level)
    thesis_limit: float = _p(0.5, "score", "the limit of a class learned from one take (the thesis's)")
    limit_margin: float = _p(0.05, "score", "a class's limit below the lowest leave-one-out score of its own samples")
    lowest_limit: float = _p(0.3, "score", "no class's limit is lower")
    background_quantile: float = _p(0.9, "share", "of the background's window scores against a class: its negative evidence")
    # which class? (recognition.windows.which_one)
    describe_s: float = _p(2.0, "s", "a window is described to the discriminant over at least this long")
    moving_lead: float = _p(0.5, "share", "a window this much more often moving than the other describes the key pose")
    still_share: float = _p(0.4, "share", "a run's end frames moving less than this share of its brisk (90th percentile) frames are still")
    min_pause_s: float = _p(0.5, "s", "standing this long inside a run of one class separates two motions")
    standing_speed: float = _p(0.1, "leg lengths/s", "a frame whose mean joint speed reaches this counts among the take's moving frames (the best class's coverage)")
    # segments and the take's answer
    min_segment_s: float = _p(0.3, "s", "shorter segments are a window's edge, not a motion: left unknown")
    gap_s: float = _p(1.0, "s", "a moving stretch no window found, at least this long, is judged whole")
    whole_ratio: float = _p(1.35, "ratio", "the take is one motion when its moving part judged whole is this near its class as the segments are to theirs")
    merge_ratio: float = _p(1.2, "ratio", "a segment keeps a class other than the whole take's only this much nearer it")
    best_coverage: float = _p(0.4, "share", "the best class must cover this share of the take's moving frames, else unknown")
    stepping_rate: float = _p(0.5, "steps/s", "a cyclic class whose samples step this often (median) keeps only segments with a step")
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
        return _items(self)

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


@dataclass(frozen=True)
class Representation:
    """What takes are turned into and how classes are learned, compared and discovered (see the
    module): frozen, one instance :data:`REPRESENTATION`; measured as the comments beside their
    first use say (docs/decisions.md)."""

    # moving and still (one name per meaning)
    moving_speed: float = _p(0.3, "leg lengths/s", "a frame (mean joint speed) or key pose (its motion) this fast moves; slower stands")
    min_moving_frames: int = _p(10, "frames", "a stretch with fewer moving frames is standing with a fidget")
    still_part_speed: float = _p(0.2, "leg lengths/s", "a body part a reference moves slower than this it hardly moves: a match need not move it")
    # features (body.features)
    smoothing_s: float = _p(0.05, "s", "Gaussian smoothing of positions before differentiating: removes capture jitter")
    ground_percentile: float = _p(2.0, "percent", "of the lowest foot's height: the ground")
    min_key_pose_gap_s: float = _p(0.067, "s", "key poses closer than this (two frames at 30 Hz) are one")
    # motion tracks (body.tracks)
    track_rate_hz: float = _p(10.0, "Hz", "a stretch is aligned whole at this rate (30 Hz measured the same, 9x the cost)")
    track_velocity_weight: float = _p(0.45, "body heights", "what one leg length per second of travel counts as")
    track_posture_share: float = _p(0.5, "share", "of a stretch's median posture kept (a style's held posture), the rest each frame's change from it")
    gait_window_s: float = _p(1.0, "s", "about one stride: the span the gait columns are measured over")
    flight_height: float = _p(0.03, "leg lengths", "above the local ground both feet must be for a frame in the air")
    track_gait_weights: tuple[float, ...] = _p((0.3, 1.0), "body heights", "what the gait columns' full range counts as")
    plain_yaw_weight: float = _p(0.3, "body heights", "what one radian per second of turning counts as in the plain track")
    direction_weight: float = _p(0.6, "body heights", "what the direction of travel counts as in search by example")
    direction_full_speed: float = _p(0.5, "leg lengths/s", "the direction of travel counts in full from this speed, less below")
    # class models (recognition.model)
    agreement_floor: float = _p(0.05, "leg lengths", "a feature group that barely moves still counts where the samples agree on it")
    bone_reference: float = _p(0.25, "leg lengths", "joints on bones shorter than this get proportionally less weight")
    min_piece_key_poses: int = _p(3, "key poses", "a stretch with fewer holds no swing to compare")
    cyclic_unit_s: float = _p(1.0, "s", "a cyclic class is matched in stretches of its samples this long (a gait cycle or two)")
    part_share: float = _p(0.5, "share", "a body part is a class's when it moves at least this share of its most moving part (the arms of a legs class only where they move more than the legs: arms swing with a gait)")
    # comparing key poses (recognition.compare)
    similarity_floor: float = _p(0.25, "feature units", "a learned vector's norm below this counts as this (near-zero ones make no v 0)")
    max_advance: int = _p(2, "key poses", "an alignment may advance this far between consecutive key poses of a reference")
    max_tempo_ratio: float = _p(3.0, "ratio", "a matched stretch lasts between 1/this and this times its reference")
    min_energy_ratio: float = _p(0.5, "ratio", "every body part moves at least this share of the reference's motion in it")
    # the discriminant (recognition.discriminant)
    shrinkage: float = _p(0.5, "share", "of the pooled covariance replaced by its diagonal")
    confident_posterior: float = _p(0.9, "probability", "a training window this surely another class's is not its sample's class")
    travel_speed: float = _p(0.5, "leg lengths/s", "slower, the direction of travel counts for less")
    # search by example (library.similar)
    clip_tempo_ratio: float = _p(2.0, "ratio", "a match holds at least 1/this of the clip's key poses (or the whole candidate)")
    # discovering a library's motions (library.discover)
    discover_min_s: float = _p(1.0, "s", "stretches shorter than this are left out")
    discover_candidates: int = _p(50, "stretches", "alignments a stretch gets: with its nearest by summary")
    discover_neighbours: int = _p(5, "stretches", "a stretch's edges in the graph: to its nearest by alignment")
    discover_most_clusters: int = _p(30, "clusters", "the eigengap looks for at most this many")
    # a stream's windows (library.stream)
    stream_window_s: float = _p(12.0, "s", "the stretch of the newest capture recognized each time: 3 x a 4 s motion's alignment span")
    stream_hop_s: float = _p(0.5, "s", "recognized again after this much new capture (0.25: half the throughput, latency the same)")
    stream_settle_s: float = _p(3.0, "s", "what is newer may still change (2 / 3 / 4 s: offline frames 0.920 / 0.945 / 0.817 on bench_stream, 0.940 / 0.953 / 0.933 on its real takes)")
    stream_first_s: float = _p(1.0, "s", "no recognition before this much capture (the joints' up axis is found from it)")
    stream_unknown_s: float = _p(1.0, "s", "an unclaimed moving stretch this long, settled, is reported once as unknown motion")

    def items(self) -> list[tuple[str, object, str, str]]:
        """(name, value, unit, meaning) of every constant."""
        return _items(self)


REPRESENTATION = Representation()

