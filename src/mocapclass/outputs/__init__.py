"""What recognition is written as: text lines, JSON and MPEG-7 (:mod:`~mocapclass.outputs.records`),
label files both ways (CSV, ELAN, EDL; read back to learn from), the timeline picture and the
report pages."""

from .._faces import face

__getattr__, __dir__, __all__ = face(__name__, {
    "text_lines": "records",
    "json_record": "records",
    "json_line": "records",
    "write_mpeg7": "records",
    "write_labels": "labels",
    "read_labels": "labels",
    "Label": "labels",
    "LabelsError": "labels",
    "timeline_svg": "timeline",
    "write_timeline": "timeline",
    "write_reports": "report",
    "take_page": "report",
})
