"""mocapclass: learn classes of human motion from motion-capture takes and find them in new takes.

>>> import mocapclass
>>> walks = mocapclass.learn(["a.bvh", "b.bvh"], "walk", cyclic={"walk"})
>>> walks.recognize("c.bvh").best          # Best(cls='walk', score=0.83), or None: unknown

The stages are subpackages, each importing only those below it (docs/architecture.md):
``kernels`` (compiled loops and their numpy twins) -> ``body`` (scene, kinematics, canonical
joints, features, key poses) -> ``io`` (formats, annotation files, takes, live sources) ->
``recognition`` (comparison, class models, deciders, the recognizer, its results) -> ``store``
(the learned store, the catalog) and ``outputs`` (text, JSON, MPEG-7, labels, timeline, report) ->
``library`` (many takes: pipeline, evaluation, search, similar, discover, streams) -> ``api``
(:class:`Classifier`, workflows) -> ``cli``. ``errors`` and ``parameters`` stand beside them all.
"""

from ._faces import face

__version__ = "0.1.0"
# Each name is imported where it is first used (PEP 562), so that ``import mocapclass`` and a
# command that needs little (``mocapclass --help``) do not pay for the recognizer's modules.
__getattr__, __dir__, __all__ = face(__name__, {
    "Classifier": "api", "learn": "api", "MocapFormatError": "errors", "RepairWarning": "errors",
    "Parameters": "parameters",
    "Motion": "body.scene", "Scene": "body.scene", "Skeleton": "body.scene", "TakeFeatures": "body.layout",
    "forward_kinematics": "body.kinematics", "map_joints": "body.canonical",
    "load_scene": "io.formats", "read_bvh": "io.formats", "write_bvh": "io.formats",
    "export_annotation": "io.annotation", "Take": "io.takes", "collect_takes": "io.takes", "load_take": "io.takes",
    "Background": "recognition.model", "ClassModel": "recognition.model", "ClassLearner": "recognition.model",
    "Recognizer": "recognition.recognizer", "Best": "recognition.results", "Recognition": "recognition.results",
    "Segment": "recognition.results", "TakeResult": "recognition.results",
    "LearnedStore": "store.learned", "shipped_background": "store.learned",
    "LabelsError": "outputs.labels", "read_labels": "outputs.labels",
    "Scheduler": "library.dispatch", "read_features": "library.pipeline", "Hit": "library.search",
    "describe": "library.search", "search_library": "library.search", "Match": "library.similar",
    "find_similar": "library.similar:similar", "StreamEvent": "library.stream", "StreamRecognizer": "library.stream",
})
