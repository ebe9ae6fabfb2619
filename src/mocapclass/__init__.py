"""mocapclass: learn classes of human motion from motion-capture takes and find them in new takes.

>>> import mocapclass
>>> walks = mocapclass.learn(["a.bvh", "b.bvh"], "walk", cyclic={"walk"})
>>> walks.recognize("c.bvh").best          # Best(cls='walk', score=0.83), or None: unknown

The modules follow the data flow; each imports only the ones before it:

- reading: ``formats`` (readers, writers) -> ``scene`` (what they produce) -> ``kinematics`` ->
  ``canonical`` (shared joint names) -> ``annotation`` (the thesis's XML export) -> ``takes``
  (a take as the user names it: file, annotation, ``FILE:START-END``, folder) -> ``sources``
  (frames as they arrive: a TCP stream, a file still being written);
- computing, on what is handed to it: ``parameters`` (the operating point), ``rocket``
  (MiniRocket and a ridge classifier, numpy only), ``filters`` and ``compiled`` (numba, loaded
  where a large input needs it) stand alone; ``features`` -> ``keyposes`` ->
  ``compare`` -> ``discriminant`` -> ``model`` (learning) -> ``stretches`` -> ``recognize`` (the decision) ->
  ``stream`` (the same recognizer over the newest window of a stream);
- around them: ``learned_store`` (models on disk, the shipped background) -> ``outputs`` /
  ``labels`` (label files written, and read to learn from) / ``timeline`` -> ``pipeline`` (files through the stages, many takes in processes or on a Dask
  cluster) -> ``catalog`` (a library's SQLite file) -> ``search`` / ``evaluation`` -> ``similar``
  (search by example) -> ``report`` (the HTML pages) -> ``discover`` (a library's stretches in
  clusters, to name and learn) -> ``api`` (:class:`Classifier`, workflows) -> ``cli`` (argument
  parsing only).
"""

import importlib

__version__ = "0.1.0"
# Each name is imported where it is first used (PEP 562), so that ``import mocapclass`` and a
# command that needs little (``mocapclass --help``) do not pay for the recognizer's modules.
_WHERE = {
    "Classifier": "api", "learn": "api", "MocapFormatError": "errors", "RepairWarning": "errors",
    "TakeFeatures": "body.layout", "load_scene": "io.formats", "read_bvh": "io.formats", "write_bvh": "io.formats",
    "LabelsError": "outputs.labels", "read_labels": "outputs.labels", "LearnedStore": "store.learned", "shipped_background": "store.learned", "Background": "recognition.model",
    "ClassModel": "recognition.model", "Parameters": "parameters", "Scheduler": "library.pipeline", "TakeResult": "recognition.results",
    "read_features": "library.pipeline", "Best": "recognition.results", "Recognition": "recognition.results", "Recognizer": "recognition.recognizer",
    "Segment": "recognition.results", "Motion": "body.scene", "Scene": "body.scene", "Skeleton": "body.scene", "Hit": "library.search",
    "describe": "library.search", "search_library": "library.search", "Match": "library.similar", "StreamEvent": "library.stream",
    "StreamRecognizer": "library.stream", "Take": "io.takes", "collect_takes": "io.takes", "load_take": "io.takes",
}
_RENAMED = {"find_similar": ("library.similar", "similar")}  # the module keeps its name: mocapclass.library.similar
__all__ = sorted([*_WHERE, *_RENAMED])


def __getattr__(name: str):
    module, attribute = _RENAMED.get(name) or (_WHERE.get(name), name)
    if module is None:
        raise AttributeError(f"module 'mocapclass' has no attribute {name!r}")
    value = globals()[name] = getattr(importlib.import_module(f".{module}", __name__), attribute)
    return value


def __dir__():
    return sorted([*globals(), *__all__])
