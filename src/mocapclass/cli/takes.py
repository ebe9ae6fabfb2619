"""Commands on motion files: export, convert, info; and the Blender add-on that runs them."""

from __future__ import annotations

import json
import os
import sys
from typing import TYPE_CHECKING
from .common import EXIT_BAD_INPUT, each_file, print_error, reading, takes_of


if TYPE_CHECKING:  # annotations only; each command imports what it runs, so --help imports none of it
    pass

def cmd_export(args) -> int:
    from ..io.annotation import annotation_path, export_annotation
    from ..io.formats import load_scene
    def work(path):
        target = annotation_path(path, args.out)
        if target.exists() and not args.force:
            print(f"{target}: exists, kept (use --force to overwrite)", file=sys.stderr)
            return
        written = export_annotation(load_scene(path, reading(args)), target, empty=args.empty)
        print(written)

    takes = takes_of(args, annotations=False)
    return EXIT_BAD_INPUT if takes is None else each_file(takes, work)


def cmd_convert(args) -> int:
    from ..io.formats import convert
    if os.path.exists(args.target) and not args.force:
        print_error(f"{args.target}: exists, kept (use --force to overwrite)")
        return EXIT_BAD_INPUT
    status = each_file([args.source], lambda path: convert(path, args.target, reading(args)))
    if status == 0:
        print(args.target)
    return status


def cmd_info(args) -> int:
    from ..io.annotation import take_info
    from ..io.takes import read_take

    def work(path):
        info = take_info(*read_take(path, reading(args)))
        info["frame_rate_from"] = "--fps" if args.fps else "the file"
        if args.json:  # one object a file a line, as every --json
            print(json.dumps(info), flush=True)
            return
        print(f"{path}: {info['frames']} frames, {info['frame_rate_hz']:.4g} fps"
              f"{' (--fps)' if args.fps else ''}, {info['duration_s']:g} s, "
              f"{info['joints']} joints, up {info['up_axis']}, canonical {info['canonical_mapped']}/"
              f"{info['canonical_total']} (core {info['core_mapped']}/{info['core_total']})")
        if info["takes"]:
            print("  takes (FILE#NAME): " + ", ".join(f"{t['name']} ({t['frames']} frames, {t['frame_rate_hz']:.4g} fps)"
                                                      for t in info["takes"]))
        if info["missing_core"]:
            print(f"  missing core joints: {', '.join(info['missing_core'])}")
        if info["unmapped_joints"] and args.verbose:
            print(f"  unmapped joints: {', '.join(info['unmapped_joints'])}")

    takes = takes_of(args)
    return EXIT_BAD_INPUT if takes is None else each_file(takes, work)


def cmd_blender_addon(args) -> int:
    from ..outputs.blender_addon import write_addon
    if os.path.exists(args.target) and not args.force:
        print_error(f"{args.target}: exists, kept (use --force to overwrite)")
        return EXIT_BAD_INPUT
    print(write_addon(args.target))
    return 0
