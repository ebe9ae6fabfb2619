"""Every command's bad input, through the CLI as a user runs it: the exit status the README's table
gives (2 for any error, 1 for nothing found), one error line naming what to fix, no traceback,
and nothing already stored changed."""

from __future__ import annotations

import hashlib
import shutil

import pytest

from conftest import ROOT, SAMPLES, run_cli

WALK = SAMPLES / "m21_walk.bvh"
MISSING = "missing_take.bvh"
BAD = "bad.bvh"  # a header cut short in its CHANNELS line


@pytest.fixture(scope="module")
def here(tmp_path_factory):
    """A folder with a malformed take, a copy of the shipped store and a described library of two
    real takes."""
    folder = tmp_path_factory.mktemp("exit")
    (folder / BAD).write_text("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition\n")
    shutil.copytree(ROOT / "learned", folder / "store")
    library = folder / "library"
    library.mkdir()
    for name in ("m21_walk.bvh", "snu_wd2_long_broad_jump.bvh"):
        shutil.copy(SAMPLES / name, library)
    assert run_cli("describe", "--no-mpeg7", "--store", folder / "store", library).returncode == 0
    return folder


def _fingerprint(folder) -> str:
    digest = hashlib.sha256()
    for path in sorted(folder.rglob("*")):
        if path.is_file():
            digest.update(path.name.encode() + path.read_bytes())
    return digest.hexdigest()


STORE = ["--store", "store"]
CATALOG = ["--catalog", "library/.mocapclass/catalog.sqlite"]
ERRORS = [  # (argv, what the error line says)
    (["export", MISSING], "missing_take.bvh: cannot read"),
    (["export", BAD], "bad.bvh:5: CHANNELS says 3"),
    (["info", MISSING], "missing_take.bvh: cannot read"),
    (["info", BAD], "bad.bvh:5:"),
    (["convert", MISSING, "out.fbx"], "missing_take.bvh: cannot read"),
    (["convert", BAD, "out.fbx"], "bad.bvh:5:"),
    (["convert", str(WALK), "bad.bvh"], "bad.bvh: exists, kept"),
    (["learn", "walk", MISSING, *STORE], "missing_take.bvh: cannot read"),
    (["learn", "walk", BAD, *STORE], "bad.bvh:5:"),
    (["learn", "--labels", MISSING, *STORE], "missing_take.bvh"),
    (["recognize", MISSING, *STORE], "missing_take.bvh: cannot read"),
    (["recognize", BAD, str(WALK), *STORE], "bad.bvh:5:"),  # the walk is still recognized
    (["recognize", str(WALK), "--store", "nowhere"], "no learned classes in nowhere"),
    (["recognize", "--follow", MISSING, *STORE], "missing_take.bvh"),
    (["report", MISSING, *STORE], "missing_take.bvh: cannot read"),
    (["report", BAD, *STORE, "--out", "page.html"], "bad.bvh:5:"),
    (["cut", MISSING, "--out", "clips", *STORE], "missing_take.bvh"),
    (["cut", BAD, "--out", "clips", *STORE], "bad.bvh:5:"),
    (["listen", "--skeleton", MISSING, *STORE], "missing_take.bvh: cannot read"),
    (["listen", "--skeleton", BAD, *STORE], "bad.bvh"),
    (["describe", "nowhere", *STORE], "nowhere"),
    (["search", "walk", "nowhere"], "nowhere: no such file or folder"),
    (["search", "walk", "--catalog", "none.sqlite"], "none.sqlite: no catalog there"),
    (["search", "walk", "store"], "no catalog at or above it and no descriptions in it"),
    (["similar", MISSING, *CATALOG], "missing_take.bvh: cannot read"),
    (["similar", BAD, *CATALOG], "bad.bvh:5:"),
    (["similar", str(WALK), "--catalog", "none.sqlite"], "none.sqlite: not found"),
    (["discover", "nowhere"], "nowhere: not a folder"),
    (["discover", "library", "--catalog", "none.sqlite"], "none.sqlite: not found"),
    (["evaluate", MISSING], "missing_take.bvh: cannot read"),
    (["evaluate", BAD], "bad.bvh:1: needs the columns file and class"),
    (["demo", "--samples", "nowhere"], "sample takes not found"),
    (["classes", "--store", "nowhere"], "no store at nowhere/"),
    (["check", "--store", "nowhere"], "no store at nowhere/"),
    (["forget", "walk", "--store", "nowhere"], "no store at nowhere/"),
    (["forget", "wlak", *STORE], "no class 'wlak' in store/; did you mean walk?"),
]


@pytest.mark.parametrize("argv, says", ERRORS, ids=[" ".join(a[:2]) for a, _ in ERRORS])
def test_bad_input_exits_2_with_one_error_line_and_the_store_unchanged(here, argv, says):
    before = _fingerprint(here / "store")
    out = run_cli(*argv, cwd=here)
    errors = [line for line in out.stderr.splitlines() if line.startswith("mocapclass: error: ")]
    assert out.returncode == 2, (argv, out.returncode, out.stderr)
    assert len(errors) == 1 and says in errors[0], out.stderr
    assert "Traceback" not in out.stderr
    assert _fingerprint(here / "store") == before


def test_a_wrong_argument_is_2_as_argparse_gives(here):
    out = run_cli("recognize", "--no-such-option", str(WALK), cwd=here)
    assert out.returncode == 2 and "unrecognized arguments: --no-such-option" in out.stderr


NOTHING = [  # (argv, what stderr says): done, and nothing found
    (["search", "dash", "library"], "no take holds class 'dash'"),
    (["search", "walk", "library", "--min-duration", "100"], "no segments of walk in the library with --min-duration 100"),
    (["similar", str(WALK), *CATALOG, "--class", "dash"], "0 of 0 stretches aligned"),
    (["cut", str(WALK), "--out", "clips", "--class", "jump", *STORE], "no segment of jump"),
]


@pytest.mark.parametrize("argv, says", NOTHING, ids=[" ".join(a[:2]) for a, _ in NOTHING])
def test_nothing_found_exits_1_as_grep_does(here, argv, says):
    out = run_cli(*argv, cwd=here)
    assert out.returncode == 1 and out.stdout == "" and says in out.stderr, out.stderr
    assert "mocapclass: error: " not in out.stderr and not (here / "clips").exists()


def test_good_input_exits_0(here):
    for argv in (["info", str(WALK)], ["classes", *STORE], ["check", *STORE], ["search", "walk", "library"],
                 ["similar", str(WALK), *CATALOG, "-k", "1"], ["recognize", str(WALK), *STORE]):
        out = run_cli(*argv, cwd=here)
        assert out.returncode == 0, (argv, out.stderr)
