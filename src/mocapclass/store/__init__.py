"""What is kept on disk: the learned store (the class tree, one data file per model, what the last
learn measured; the shipped background) and a capture library's SQLite catalog."""

from .._faces import face

__getattr__, __dir__, __all__ = face(__name__, {
    "LearnedStore": "learned",
    "default_store": "learned",
    "shipped_background": "learned",
    "Catalog": "catalog",
    "read_model": "motion_file",
    "load_model": "motion_file",
})
