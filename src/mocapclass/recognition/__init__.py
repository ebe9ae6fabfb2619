"""Learning and recognition: comparing key poses and tracks, class models and how they are
learned, the discriminant and the stretch classifier, the recognizer (fit on the models, its fit an
explicit object a store keeps) and what it answers (:mod:`~mocapclass.recognition.results`)."""

from .._faces import face

__getattr__, __dir__, __all__ = face(__name__, {
    "Best": "results",
    "Segment": "results",
    "Recognition": "results",
    "TakeResult": "results",
    "ClassModel": "model",
    "ClassLearner": "model",
    "Background": "model",
    "class_parts": "model",
    "Recognizer": "recognizer",
    "Fitted": "fitting",
    "SavedFit": "fitting",
    "StretchClassifier": "stretches",
    "Discriminant": "discriminant",
})
