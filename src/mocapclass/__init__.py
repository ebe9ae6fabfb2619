"""mocapclass: learn classes of human motion from motion-capture takes and find them in new takes.

>>> import mocapclass
>>> walks = mocapclass.learn(["a.bvh", "b.bvh"], "walk", cyclic={"walk"})
>>> walks.recognize("c.bvh").best          # Best(cls='walk', score=0.83), or None: unknown

The modules follow the data flow; each imports only the ones before it:

- reading: ``formats`` (readers, writers) -> ``scene`` (what they produce) -> ``kinematics`` ->
  ``canonical`` (shared joint names) -> ``annotation`` (the thesis's XML export) -> ``takes``
  (a take as the user names it: file, annotation, ``FILE:START-END``, folder) -> ``sources``
  (frames as they arrive: a TCP stream, a file still being written);
- computing, on what is handed to it: ``parameters`` (the operating point) and ``rocket``
  (MiniRocket and a ridge classifier, numpy only) stand alone; ``features`` -> ``keyposes`` ->
  ``compare`` -> ``discriminant`` -> ``model`` (learning) -> ``stretches`` -> ``recognize`` (the decision) ->
  ``stream`` (the same recognizer over the newest window of a stream);
- around them: ``learned_store`` (models on disk, the shipped background) -> ``outputs`` /
  ``timeline`` -> ``pipeline`` (files through the stages, many takes in processes or on a Dask
  cluster) -> ``catalog`` (a library's SQLite file) -> ``search`` / ``evaluation`` -> ``similar``
  (search by example) -> ``api`` (:class:`Classifier`, workflows) -> ``cli`` (argument parsing only).
"""

from .api import Classifier, learn
from .errors import MocapFormatError
from .features import TakeFeatures
from .formats import RepairWarning, load_scene, read_bvh, write_bvh
from .learned_store import LearnedStore, shipped_background
from .model import Background, ClassModel
from .parameters import Parameters
from .pipeline import Scheduler, TakeResult, read_features
from .recognize import Best, Recognition, Recognizer, Segment
from .scene import Motion, Scene, Skeleton
from .search import Hit, describe, search_library
from .similar import Match
from .similar import similar as find_similar  # the module keeps its name: mocapclass.similar
from .stream import StreamEvent, StreamRecognizer
from .takes import Take, collect_takes, load_take

__version__ = "0.1.0"
__all__ = ["Background", "Best", "ClassModel", "Classifier", "Hit", "LearnedStore", "Match", "MocapFormatError", "Motion",
           "Parameters",
           "Recognition", "Recognizer", "RepairWarning", "Scene", "Scheduler", "Segment", "Skeleton", "StreamEvent",
           "StreamRecognizer", "Take", "TakeFeatures",
           "TakeResult", "collect_takes", "describe", "find_similar", "learn", "load_scene", "load_take", "read_bvh", "read_features",
           "search_library", "shipped_background", "write_bvh"]
