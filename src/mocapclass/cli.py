"""The ``mocapclass`` command: argument parsing and printing only; the work is in the library."""

from __future__ import annotations

import argparse
import json
import os
import sys

from . import __version__
from .annotation import annotation_path, export_annotation, load_take, take_info
from .errors import MocapFormatError
from .formats import load_scene

EXIT_BAD_INPUT = 2


def _error(message: str) -> None:
    print(f"mocapclass: error: {message}", file=sys.stderr)


def _each_file(files, work) -> int:
    """Run ``work(path)`` on every file; a bad file is reported and the others still run."""
    status = 0
    for path in files:
        try:
            work(path)
        except MocapFormatError as exc:
            _error(str(exc))
            status = EXIT_BAD_INPUT
        except BrokenPipeError:
            raise
        except OSError as exc:
            _error(f"{path}: {exc.strerror or exc}")
            status = max(status, 1)
    return status


def cmd_export(args) -> int:
    def work(path):
        target = annotation_path(path, args.out)
        if target.exists() and not args.force:
            print(f"{target}: exists, kept (use --force to overwrite)", file=sys.stderr)
            return
        written = export_annotation(load_scene(path), target, empty=args.empty)
        print(written)

    return _each_file(args.files, work)


def cmd_info(args) -> int:
    rows = []

    def work(path):
        info = take_info(*load_take(path))
        if args.json:
            rows.append(info)
            return
        print(f"{path}: {info['frames']} frames, {info['frame_rate_hz']:.4g} fps, {info['duration_s']:g} s, "
              f"{info['joints']} joints, up {info['up_axis']}, canonical {info['canonical_mapped']}/"
              f"{info['canonical_total']} (core {info['core_mapped']}/{info['core_total']})")
        if info["missing_core"]:
            print(f"  missing core joints: {', '.join(info['missing_core'])}")
        if info["unmapped_joints"] and args.verbose:
            print(f"  unmapped joints: {', '.join(info['unmapped_joints'])}")

    status = _each_file(args.files, work)
    if args.json:
        json.dump(rows, sys.stdout, indent=2)
        print()
    return status


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mocapclass", description="Learn classes of human motion from motion-capture takes and find them in new takes.")
    parser.add_argument("--version", action="version", version=f"mocapclass {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("export", help="write each take's annotation XML (node tree + joint mapping) and its DTD")
    p.add_argument("files", nargs="+", metavar="FILE", help="motion files (.bvh)")
    p.add_argument("--out", metavar="DIR", help="write into DIR instead of beside each take")
    p.add_argument("--empty", action="store_true", help="leave <annotation> empty (the thesis's behaviour)")
    p.add_argument("--force", action="store_true", help="overwrite existing annotation files")
    p.set_defaults(run=cmd_export)

    p = sub.add_parser("info", help="frames, rate, duration, joints, up axis and joint-mapping coverage")
    p.add_argument("files", nargs="+", metavar="FILE", help="motion files (.bvh) or annotation files (.xml)")
    p.add_argument("--json", action="store_true", help="print one JSON list for scripts")
    p.add_argument("-v", "--verbose", action="store_true", help="also list the joints left unmapped")
    p.set_defaults(run=cmd_info)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except KeyboardInterrupt:
        _error("interrupted")
        return 130
    except BrokenPipeError:  # output piped into e.g. `head`, which stopped reading
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
