"""The command line's grammar: every command, its arguments and its help."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from .. import __version__
from ..parameters import AXIS_PORT, DEFAULT_DELTA, DEFAULT_STORE, DEFAULT_TAU, EXTRACTOR_NAMES
from .common import positive
from .learning import cmd_check, cmd_classes, cmd_forget, cmd_init, cmd_learn, cmd_undo
from .library import cmd_describe, cmd_discover, cmd_evaluate, cmd_search, cmd_similar
from .recognizing import cmd_cut, cmd_demo, cmd_listen, cmd_recognize, cmd_report
from .takes import cmd_blender_addon, cmd_convert, cmd_export, cmd_info

if TYPE_CHECKING:  # annotations only; each command imports what it runs, so --help imports none of it
    pass

def store_option(p):
    p.add_argument("--store", metavar="DIR", default=DEFAULT_STORE,
                   help=f"the learned store folder (default: ./{DEFAULT_STORE})")


def recursive_option(p):
    p.add_argument("-r", "--recursive", action="store_true", help="take the takes in the given folders' subfolders too")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mocapclass", description="Learn classes of human motion from motion-capture takes and find them in new takes.")
    parser.add_argument("--version", action="version", version=f"mocapclass {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("export", help="write each take's annotation XML (node tree + joint mapping) and its DTD")
    p.add_argument("files", nargs="+", metavar="FILE", help="motion files or folders (their takes; -r with their "
                   "subfolders)")
    recursive_option(p)
    p.add_argument("--out", metavar="DIR", help="write into DIR instead of beside each take")
    p.add_argument("--empty", action="store_true", help="leave <annotation> empty (the thesis's behaviour)")
    p.add_argument("--force", action="store_true", help="overwrite existing annotation files")
    p.set_defaults(run=cmd_export)

    p = sub.add_parser("info", help="frames, rate, duration, joints, up axis and joint-mapping coverage")
    p.add_argument("files", nargs="+", metavar="FILE", help="motion files, annotation files (.xml) or folders (their takes; -r with their subfolders)")
    recursive_option(p)
    p.add_argument("--json", action="store_true", help="print one JSON object a take a line, for scripts")
    p.add_argument("-v", "--verbose", action="store_true", help="also list the joints left unmapped")
    p.set_defaults(run=cmd_info)

    p = sub.add_parser("convert", help="write a take in another format: BVH, FBX (as ASCII), glTF (.glb, .gltf) or "
                       "USD (.usda, .usdc, .usd), from any format read")
    p.add_argument("source", metavar="IN", help="a take of any format read (.bvh, .fbx, .amc, .glb, .usd, .c3d, ...)")
    p.add_argument("target", metavar="OUT", help="the .bvh, .fbx, .glb, .gltf, .usda, .usdc or .usd file to write")
    p.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    p.set_defaults(run=cmd_convert)

    p = sub.add_parser("blender-addon", help="write the Blender add-on (4.2 or later: Preferences > Add-ons > "
                       "Install) that recognizes the active action and learns from marked ranges")
    p.add_argument("target", metavar="OUT.zip", help="the zip to write")
    p.add_argument("--force", action="store_true", help="overwrite OUT.zip if it exists")
    p.set_defaults(run=cmd_blender_addon)

    p = sub.add_parser("learn", help="learn a motion class from takes, or every class a label file names, "
                       "and save it in the store",
                       usage="mocapclass learn CLASS FILE... [options]\n       mocapclass learn --labels "
                             "FILE.csv|FILE.eaf [--take FILE] [options]")
    p.add_argument("class_path", nargs="?", metavar="CLASS", help="class name; walk/step_left nests step_left in walk")
    p.add_argument("files", nargs="*", metavar="FILE",
                   help="motion files, annotation files (.xml), FILE:START-END frame ranges (inclusive), or "
                        "folders (their takes; -r with their subfolders)")
    recursive_option(p)
    p.add_argument("--labels", metavar="FILE.csv|FILE.eaf",
                   help="learn every class this label file names from the frames it gives: the CSV recognize "
                        "--labels writes (edited), or an ELAN document (a tier per class)")
    p.add_argument("--take", metavar="FILE", help="with an ELAN --labels: the take it labels, over the one it names")
    store_option(p)
    p.add_argument("--cyclic", action="store_true", help="mark the class cyclic (walk, run); with --labels, every class")
    p.add_argument("--cyclic-classes", metavar="A,B", help="with --labels: the classes to mark cyclic")
    p.add_argument("--parts", metavar="P,Q", help="the body parts the class is about, over the ones learned from "
                   "its samples: legs, torso, left_arm, right_arm, arms (both); a class on the legs and one on "
                   "the arms are found together (walking while waving)")
    p.add_argument("--add", action="store_true", help="add the takes (with --labels: each class's stretches) as "
                   "samples of the class the store has, instead of replacing it")
    p.add_argument("--no-save", action="store_true", help="learn and report without writing the store")
    p.add_argument("--keyposes", choices=EXTRACTOR_NAMES,
                   help="key-pose extractor (default: reversal)")
    p.add_argument("--tau", type=positive, help=f"reversal: smallest swing in leg lengths (default {DEFAULT_TAU})")
    p.add_argument("--delta", type=positive,
                   help=f"cluster: pose distance in leg lengths (default {DEFAULT_DELTA})")
    p.add_argument("--top", type=int, default=6, metavar="N", help="how many important joints to print")
    p.set_defaults(run=cmd_learn, trailing="files")

    p = sub.add_parser("recognize", help="find the learned classes in takes, with frame ranges")
    p.add_argument("files", nargs="+", metavar="FILE", help="takes, annotation files, FILE:START-END, or folders (their takes; -r with their subfolders)")
    p.add_argument("--store", metavar="DIR",
                   help=f"the learned store (default: ./{DEFAULT_STORE}, else the shipped walk/run/jump model)")
    recursive_option(p)
    p.add_argument("--json", action="store_true", help="one JSON object per take per line on stdout")
    p.add_argument("--mpeg7", metavar="DIR", help="also write an MPEG-7 description per take into DIR")
    p.add_argument("--min-score", type=float, metavar="S", help="one limit for every class instead of learned ones")
    p.add_argument("--learn-unknown", metavar="NAME", help="learn what nothing matched as the new class NAME")
    p.add_argument("--plot", metavar="OUT.svg|DIR", help="draw each take's timeline as SVG (a folder for several takes)")
    p.add_argument("--labels", metavar="OUT.csv|OUT.eaf|OUT.edl",
                   help="also write every take's segments for other tools: a CSV table, ELAN (one file a take), "
                        "a CMX 3600 EDL")
    p.add_argument("-j", "--jobs", type=int, default=1, metavar="N", help="worker processes (default 1)")
    p.add_argument("-v", "--verbose", action="store_true", help="also print each class's best score and limit")
    p.add_argument("--follow", action="store_true",
                   help="FILE is still being written: recognize as it grows, one JSON event a line, until it "
                        "has not grown for --idle seconds")
    p.add_argument("--idle", type=positive, default=5.0, metavar="S", help="with --follow: seconds without growth "
                   "that end it (default 5)")
    p.set_defaults(run=cmd_recognize)

    p = sub.add_parser("report", help="a page per take that plays its skeleton beside its segments (HTML, "
                       "self-contained), and an index of several")
    p.add_argument("files", nargs="+", metavar="FILE", help="takes, annotation files, FILE:START-END, or folders (their takes; -r with their subfolders)")
    p.add_argument("--out", metavar="report.html|DIR",
                   help="the page of one take (default TAKE.html), or the folder of several (default ./report: "
                        "index.html and a page a take)")
    p.add_argument("--store", metavar="DIR",
                   help=f"the learned store (default: ./{DEFAULT_STORE}, else the shipped walk/run/jump model)")
    recursive_option(p)
    p.add_argument("--min-score", type=float, metavar="S", help="one limit for every class instead of learned ones")
    p.add_argument("-j", "--jobs", type=int, default=1, metavar="N", help="worker processes (default 1)")
    p.set_defaults(run=cmd_report)

    p = sub.add_parser("cut", help="write each recognized segment of takes as a take of its own")
    p.add_argument("files", nargs="+", metavar="FILE", help="takes, annotation files, FILE:START-END, or folders "
                   "(their takes; -r with their subfolders)")
    recursive_option(p)
    p.add_argument("--out", required=True, metavar="DIR",
                   help="where the clips go: TAKE_CLASS_START-END.bvh|.fbx, as the take (first and last frame)")
    p.add_argument("--class", dest="cls", metavar="C", help="only segments of this class (and classes nested in it)")
    p.add_argument("--min-s", type=float, default=0.0, metavar="S", help="only segments at least S seconds long")
    p.add_argument("--store", metavar="DIR",
                   help=f"the learned store (default: ./{DEFAULT_STORE}, else the shipped walk/run/jump model)")
    p.add_argument("--min-score", type=float, metavar="S", help="one limit for every class instead of learned ones")
    p.add_argument("--force", action="store_true", help="overwrite clips already there")
    p.set_defaults(run=cmd_cut)

    p = sub.add_parser("listen", help="recognize a live capture: BVH frame rows from a TCP server (Axis Neuron / "
                       "Axis Studio BVH broadcasting, or one frame a line), one JSON event a line")
    p.add_argument("address", nargs="?", default=f"tcp://localhost:{AXIS_PORT}",
                   help=f"tcp://HOST:PORT of the capture program's server (default tcp://localhost:{AXIS_PORT})")
    p.add_argument("--skeleton", required=True, metavar="HEADER.bvh",
                   help="a BVH file whose HIERARCHY is the streamed skeleton (a take, or the header alone)")
    p.add_argument("--fps", type=positive, metavar="F", help="the frame rate, when the header has no Frame Time")
    p.add_argument("--store", metavar="DIR",
                   help=f"the learned store (default: ./{DEFAULT_STORE}, else the shipped walk/run/jump model)")
    p.add_argument("--min-score", type=float, metavar="S", help="one limit for every class instead of learned ones")
    p.add_argument("--json", action="store_true", help="the final segments as recognize --json prints them")
    p.set_defaults(run=cmd_listen)

    p = sub.add_parser("describe", help="write an MPEG-7 description beside every take under folders and a "
                                        "row in the library's SQLite catalog (skips takes already described "
                                        "since they or the store changed)")
    p.add_argument("folders", nargs="+", metavar="DIR", help="capture folders (searched with their subfolders)")
    p.add_argument("--store", metavar="DIR", help="the learned store (default: as for recognize)")
    p.add_argument("--out", metavar="DIR", help="write the descriptions under DIR (mirroring the folders) "
                                                "instead of beside the takes")
    p.add_argument("--force", action="store_true", help="describe every take again")
    p.add_argument("--catalog", metavar="PATH", help="the SQLite catalog to write (default: "
                                                     "<first folder>/.mocapclass/catalog.sqlite)")
    p.add_argument("--no-mpeg7", action="store_true", help="write no MPEG-7 files, only the catalog")
    p.add_argument("--batch", type=int, default=50, metavar="N",
                   help="takes recorded in the catalog per transaction (default 50): a killed run loses at most these")
    p.add_argument("-j", "--jobs", type=int, default=1, metavar="N", help="worker processes (default 1)")
    p.set_defaults(run=cmd_describe)

    p = sub.add_parser("search", help="find motions in the descriptions: one line per segment found; "
                                      "exit 1 when nothing matches")
    p.add_argument("query", metavar="QUERY", help="a class (walk finds walk/step_left too), or walk+wave "
                                                  "for stretches where both overlap")
    p.add_argument("paths", nargs="*", metavar="DIR",
                   help="folders (searched with subfolders) or description files (default: here)")
    p.add_argument("--min-duration", type=float, metavar="S", help="segments of at least S seconds")
    p.add_argument("--max-duration", type=float, metavar="S", help="segments of at most S seconds")
    p.add_argument("--min-score", type=float, metavar="S", help="segments scoring at least S")
    p.add_argument("--limit", type=int, metavar="N", help="the first N hits only (a page of a large library)")
    p.add_argument("--xpath", metavar="EXPR", help="instead of QUERY's classes, this XPath (m: is the MPEG-7 "
                                                   "namespace) on every description")
    p.add_argument("--json", action="store_true", help="one JSON object per hit per line")
    p.add_argument("--catalog", metavar="PATH", help="search this catalog (default: the nearest .mocapclass/"
                                                     "catalog.sqlite at or above the first folder, else the "
                                                     "MPEG-7 files)")
    p.set_defaults(run=cmd_search, trailing="paths")

    p = sub.add_parser("similar", help="the stretches of a described library most like a clip, nearest first: "
                                       "take, frames, seconds, distance")
    p.add_argument("clip", metavar="CLIP", help="a take or take.bvh:START-END")
    p.add_argument("--catalog", metavar="PATH", help="the library's catalog (default: the nearest "
                                                     ".mocapclass/catalog.sqlite at or above the clip's folder, or here)")
    p.add_argument("-k", type=int, default=10, help="how many stretches (default 10)")
    p.add_argument("--class", dest="cls", metavar="C", help="only inside segments of class C")
    p.add_argument("--others", action="store_true", help="leave out the clip's own take")
    p.add_argument("--json", action="store_true", help="one JSON object per stretch per line")
    p.set_defaults(run=cmd_similar)

    p = sub.add_parser("discover", help="group a described library's moving stretches into clusters of like "
                                        "motion: a page and a labels CSV for each, to name and learn")
    p.add_argument("folders", nargs="+", metavar="DIR", help="described folders (mocapclass describe DIR first)")
    p.add_argument("--catalog", metavar="PATH", help="the library's catalog (default: the nearest "
                                                     ".mocapclass/catalog.sqlite at or above the first folder)")
    p.add_argument("--clusters", type=int, metavar="K", help="how many clusters (default: chosen by the eigengap)")
    p.add_argument("--min-s", type=positive, default=1.0, metavar="S", help="leave out stretches shorter (default 1)")
    p.add_argument("--all", action="store_true", help="every take's moving part, also what learned classes claim")
    p.add_argument("--out", metavar="DIR", default="discovered", help="where the pages and clusters.csv go "
                                                                      "(default ./discovered)")
    p.add_argument("--shown", type=int, default=4, metavar="N", help="members a cluster's page plays (default 4)")
    p.add_argument("--force", action="store_true", help="replace an earlier run's clusters.csv and pages in --out")
    p.add_argument("--json", action="store_true", help="one JSON object per cluster per line on stdout")
    p.set_defaults(run=cmd_discover)

    p = sub.add_parser("demo", help="learn walk/run/jump from the samples and recognize held-out sample takes")
    p.add_argument("--samples", metavar="DIR", help="the sample folder (default: ./data/samples, else those "
                                                    "installed with mocapclass)")
    p.add_argument("--copy-samples", metavar="DIR", help="instead, copy the sample takes (with labels.csv and "
                                                         "their attribution) into DIR, to try every command on")
    p.set_defaults(run=cmd_demo)

    p = sub.add_parser("evaluate", help="measure accuracy: learn from labelled takes, recognize held-out ones")
    p.add_argument("labels", metavar="LABELS.csv", help="file,class columns (more allowed); files relative to it")
    p.add_argument("--classes", metavar="A,B,...", help="the classes to learn and test (default: all)")
    p.add_argument("--unknown", metavar="A,B,...", help="classes never learned: their takes should come out unknown")
    p.add_argument("--group-by", metavar="COLUMN", help="leave one group out (e.g. detail = style)")
    p.add_argument("--learn-from-each", metavar="COLUMN", help="learn from one group alone, recognize every other "
                   "group's takes, for each group (e.g. actor: one performer learned, the others recognized)")
    p.add_argument("--per-class", type=int, metavar="N", help="each fold learns from the first N takes of each class")
    p.add_argument("--train-filter", metavar="COLUMN=VALUE", help="train on these takes (shell patterns, | for or)")
    p.add_argument("--test-filter", metavar="COLUMN=VALUE", help="test on these takes")
    p.add_argument("--cyclic", metavar="A,B,...", help="classes to learn as cyclic (walk, run, ...)")
    p.add_argument("--keyposes", choices=EXTRACTOR_NAMES, default="reversal")
    p.add_argument("--tau", type=positive)
    p.add_argument("--delta", type=positive)
    p.add_argument("-j", "--jobs", type=int, default=1, metavar="N", help="worker processes for the folds")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    p.set_defaults(run=cmd_evaluate)

    p = sub.add_parser("classes", help="list the learned classes, nested as in the store")
    p.add_argument("--store", metavar="DIR", help="the learned store (default: as for recognize: ./learned, else "
                                                  "the shipped model)")
    p.add_argument("--json", action="store_true", help="print the tree as JSON")
    p.set_defaults(run=cmd_classes)

    p = sub.add_parser("check", help="verify a store: every class's data file, and files nothing refers to")
    store_option(p)
    p.set_defaults(run=cmd_check)

    p = sub.add_parser("forget", help="remove a class (and the classes nested in it) from the store")
    p.add_argument("class_path", metavar="CLASS")
    store_option(p)
    p.set_defaults(run=cmd_forget)

    p = sub.add_parser("undo", help="restore the store's version before its last change (learn, forget, undo)")
    store_option(p)
    p.set_defaults(run=cmd_undo)

    p = sub.add_parser("init", help="start a store from the shipped walk/run/jump model, to add classes to")
    store_option(p)
    p.set_defaults(run=cmd_init)

    for name in ("recognize", "describe", "evaluate", "report"):
        group = sub.choices[name].add_argument_group("cluster (pip install 'mocapclass[cluster]')")
        group.add_argument("--scheduler", metavar="ADDRESS",
                           help="run on the workers of this dask.distributed scheduler (tcp://HOST:8786, tls://...) "
                                "instead of local processes; they read the takes by path")
        group.add_argument("--tls-ca-file", metavar="PEM", help="the CA certificate of a TLS cluster")
        group.add_argument("--tls-cert", metavar="PEM", help="this client's certificate for a TLS cluster")
        group.add_argument("--tls-key", metavar="PEM", help="this client's private key for a TLS cluster")
    for name in ("export", "info", "convert", "learn", "recognize", "describe", "evaluate", "similar", "cut",
                 "report", "discover"):
        sub.choices[name].add_argument(
            "--strict", action="store_true",
            help="refuse motion files that bend their format instead of reading them with a warning")
        sub.choices[name].add_argument(
            "--skeleton", metavar="FILE.asf",
            help="the Acclaim skeleton of .amc takes (default: SUBJECT.asf beside SUBJECT_TRIAL.amc, else the "
                 "only .asf in the take's folder)")
        sub.choices[name].add_argument(
            "--fps", type=positive, metavar="N",
            help="the takes' frame rate, where the file holds none or a wrong one (AMC holds none: read at 120)")
        sub.choices[name].add_argument(
            "--up", type=up_axis, metavar="AXIS",
            help="the world's up axis of every take (+Y, -Z, ...), where the motion cannot tell it (a take "
                 "that lies or crawls: info says the up it found); an annotation file's up_axis does the same "
                 "for one take")
    return parser


def up_axis(text: str) -> str:
    """``--up``'s value: an axis as canonical.parse_up reads it, else the option's error."""
    from ..body.canonical import parse_up
    try:
        return parse_up(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
