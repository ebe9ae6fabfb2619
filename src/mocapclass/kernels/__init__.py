"""The compiled loops (numba, loaded only where an input is large enough to need them), each
beside its numpy twin that gives the same numbers, and every size from which a loop runs
(:mod:`~mocapclass.kernels.compiled`); one-dimensional filters (:mod:`~mocapclass.kernels.filters`).
Every stage above may use them; they use nothing of the project."""

from .._faces import face

__getattr__, __dir__, __all__ = face(__name__, {
    "njit": "compiled",
    "large": "compiled",
    "mapped": "compiled",
    "gaussian": "filters",
    "uniform": "filters",
    "minimum": "filters",
})
