"""The ``mocapclass`` command: parse, call the library, print; the work is in the library."""

from __future__ import annotations

import os
import sys
import warnings

from ..errors import MocapFormatError, RepairWarning
from .common import EXIT_BAD_INPUT, print_error
from .parser import build_parser

__all__ = ["build_parser", "main"]


def show_repair(message, category, filename, lineno, file=None, line=None):
    if issubclass(category, RepairWarning):
        print(f"mocapclass: warning: {message}", file=sys.stderr, flush=True)
    else:
        _python_showwarning(message, category, filename, lineno, file, line)


_python_showwarning = warnings.showwarning


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args, rest = parser.parse_known_args(argv)
    trailing = getattr(args, "trailing", None)  # the command's list of files or folders
    if rest and trailing and not any(r.startswith("-") for r in rest):
        # learn CLASS --cyclic FILE..., search walk --json DIR: argparse stops at a list after an option
        setattr(args, trailing, (getattr(args, trailing) or []) + rest)
    elif rest:
        parser.error(f"unrecognized arguments: {' '.join(rest)}")
    warnings.showwarning = show_repair
    warnings.simplefilter("default", RepairWarning)  # each repair of each file once
    try:
        return args.run(args)
    except MocapFormatError as exc:  # e.g. an unusable learned store
        print_error(str(exc))
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # output piped into e.g. `head`, which stopped reading (before OSError: a subclass)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except ImportError as exc:  # an optional extra not installed (--scheduler without mocapclass[cluster])
        print_error(str(exc))
        return EXIT_BAD_INPUT
    except OSError as exc:  # e.g. an output folder that cannot be written
        print_error(f"{str(exc.filename) + ': ' if exc.filename else ''}{exc.strerror or exc}")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print_error("interrupted")
        return 130
