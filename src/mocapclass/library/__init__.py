"""Many takes at once: the pipeline (files through the stages, in processes or on a Dask
cluster), evaluation, a described library's search, search by example, discovery of what a
library holds, and recognition of a stream."""

from .._faces import face

__getattr__, __dir__, __all__ = face(__name__, {
    "read_features": "pipeline",
    "learn_class": "pipeline",
    "learn_label_file": "pipeline",
    "recognize_takes": "pipeline",
    "Scheduler": "dispatch",
    "run": "dispatch",
    "evaluate": "evaluation",
    "describe": "search",
    "search_library": "search",
    "find_similar": "similar:similar",
    "cluster": "discover",
    "StreamRecognizer": "stream",
})
