"""Takes from files and streams: the format readers and writers (:mod:`~mocapclass.io.formats`),
safe file handling, the thesis's annotation files, a take as the user names it (file, annotation,
``FILE:START-END``, folder), and frames as they arrive (a TCP stream, a file still being written)."""

from .._faces import face

__getattr__, __dir__, __all__ = face(__name__, {
    "load_scene": "formats",
    "read_bvh": "formats",
    "write_bvh": "formats",
    "convert": "formats",
    "export_annotation": "annotation",
    "Take": "takes",
    "load_take": "takes",
    "read_take": "takes",
    "collect_takes": "takes",
    "parse_take_spec": "takes",
    "write_atomic": "files",
})
