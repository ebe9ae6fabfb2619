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
    "TakeFeatures": "features", "load_scene": "formats", "read_bvh": "formats", "write_bvh": "formats",
    "LabelsError": "labels", "read_labels": "labels", "LearnedStore": "learned_store", "shipped_background": "learned_store", "Background": "model",
    "ClassModel": "model", "Parameters": "parameters", "Scheduler": "pipeline", "TakeResult": "pipeline",
    "read_features": "pipeline", "Best": "recognize", "Recognition": "recognize", "Recognizer": "recognize",
    "Segment": "recognize", "Motion": "scene", "Scene": "scene", "Skeleton": "scene", "Hit": "search",
    "describe": "search", "search_library": "search", "Match": "similar", "StreamEvent": "stream",
    "StreamRecognizer": "stream", "Take": "takes", "collect_takes": "takes", "load_take": "takes",
}
_RENAMED = {"find_similar": ("similar", "similar")}  # the module keeps its name: mocapclass.similar
__all__ = sorted([*_WHERE, *_RENAMED])


def __getattr__(name: str):
    module, attribute = _RENAMED.get(name) or (_WHERE.get(name), name)
    if module is None:
        raise AttributeError(f"module 'mocapclass' has no attribute {name!r}")
    value = globals()[name] = getattr(importlib.import_module(f".{module}", __name__), attribute)
    return value


def __dir__():
    return sorted([*globals(), *__all__])
