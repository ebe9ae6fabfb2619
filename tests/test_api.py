"""The library as a pipeline engineer uses it: one import, options passed and checked, real takes."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

import mocapclass
from conftest import ROOT, SAMPLES
from mocapclass.recognition.model import ClassLearner

WALKS = [SAMPLES / "m21_walk.bvh", SAMPLES / "m21_female-walk.bvh"]


def _readme_library_code() -> list[str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text[text.index("\n## Python API"):]
    section = section[:section.index("\n## ", 1)]
    return re.findall(r"```python\n(.*?)```", section, re.S)


@pytest.mark.parametrize("block", [0, 1])
def test_the_readme_library_examples_run(block, tmp_path):
    """The README's library examples, run as written in a folder like the project's (its samples and
    shipped model linked in), learn and recognize; what they save stays in that folder."""
    for name in ("data", "learned"):
        (tmp_path / name).symlink_to(ROOT / name)
    code = _readme_library_code()[block]
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "my_store" / "learned_data.xml").exists()
    if block == 0:
        lines = out.stdout.splitlines()
        assert lines[0].startswith("walk ") and "cls='run'" in lines[-1]


def test_learn_from_two_takes_recognize_a_third():
    """Paths as str or pathlib.Path; the held-out walk is found as walk, over most of its frames."""
    walks = mocapclass.learn([WALKS[0], str(WALKS[1])], "walk", cyclic={"walk"})
    result = walks.recognize(SAMPLES / "xia_neutral_01_000.bvh")
    assert isinstance(result, mocapclass.Recognition)
    assert result.best is not None and result.best.cls == "walk" and 0 < result.best.score <= 1
    segment = result.segments[0]
    assert segment.cls == "walk" and segment.frames > 0.8 * result.frames and segment.steps >= 2
    assert walks.models_["walk"].cyclic


def test_recognize_takes_loaded_takes_and_features_alike():
    classifier = mocapclass.Classifier.from_store(ROOT / "learned")
    take = mocapclass.load_take(SAMPLES / "m21_walk.bvh")
    by_path = classifier.recognize(SAMPLES / "m21_walk.bvh")
    assert classifier.recognize(take).segments == by_path.segments
    assert classifier.recognize(mocapclass.read_features(take)).segments == by_path.segments


def test_cyclic_is_a_set_of_class_names_not_a_substring():
    takes = [SAMPLES / "m21_walk.bvh", SAMPLES / "xia_angry_13_000.bvh"]
    learned = mocapclass.Classifier(cyclic={"run"}).fit(takes, ["walk", "run"])
    assert learned.models_["run"].cyclic and not learned.models_["walk"].cyclic
    with pytest.raises(TypeError, match="cyclic"):
        mocapclass.Classifier(cyclic="walking")


@pytest.mark.parametrize("make, error, name", [
    (lambda: ClassLearner(keyposes="cluster", tau=5), ValueError, "tau"),
    (lambda: ClassLearner(tau=-1), ValueError, "tau"),
    (lambda: ClassLearner(keyposes="peaks"), ValueError, "keyposes"),
    (lambda: mocapclass.Classifier(min_score=2), ValueError, "min_score"),
    (lambda: mocapclass.Classifier(best_coverage=-0.1), ValueError, "best_coverage"),
    (lambda: mocapclass.Classifier(strict="yes"), TypeError, "strict"),
    (lambda: mocapclass.Classifier(smoothing=3), TypeError, "smoothing"),
    (lambda: mocapclass.Recognizer().fit(ClassLearner()), TypeError, "models"),
    (lambda: mocapclass.Recognizer().fit({}), ValueError, "models"),
    (lambda: mocapclass.Classifier.from_store(ROOT / "learned").recognizer.recognize("x.bvh"), TypeError, "take"),
    (lambda: mocapclass.load_take(3), TypeError, "spec"),
])
def test_bad_options_are_one_line_errors_naming_the_parameter(make, error, name):
    with pytest.raises(error) as info:
        make()
    message = str(info.value)
    assert name in message and "\n" not in message


def test_a_batch_reports_a_bad_take_and_goes_on(tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n")
    classifier = mocapclass.Classifier.from_store(ROOT / "learned")
    results = list(classifier.recognize_many([bad, SAMPLES / "m21_walk.bvh"]))
    assert results[0].recognition is None and str(bad) in results[0].error
    assert results[1].error is None and results[1].recognition.best.cls == "walk"


def _bent_copy(tmp_path: Path) -> Path:
    """A real take whose header claims three frames more than follow: read with a warning, or
    refused when strict."""
    text = (SAMPLES / "m21_walk.bvh").read_text()
    count = int(re.search(r"Frames:\s*(\d+)", text).group(1))
    bent = tmp_path / "bent.bvh"
    bent.write_text(re.sub(r"Frames:\s*\d+", f"Frames: {count + 3}", text, count=1))
    return bent


def test_strict_reaches_worker_processes_started_by_spawn(tmp_path):
    """recognize --strict -j 2 with the spawn start method (the default on macOS and Windows): the
    workers refuse the bent take as the caller asked, and read it with a warning without --strict."""
    bent = _bent_copy(tmp_path)
    script = ("import multiprocessing, sys\nmultiprocessing.set_start_method('spawn')\n"
              "from mocapclass.cli import main\nsys.exit(main(sys.argv[1:]))\n")
    args = ["recognize", "--json", "-j", "2", "--store", str(ROOT / "learned"), str(bent), str(SAMPLES / "m21_walk.bvh")]
    strict = subprocess.run([sys.executable, "-c", script, *args, "--strict"], capture_output=True, text=True)
    assert strict.returncode == 2, strict.stderr
    lines = [json.loads(line) for line in strict.stdout.splitlines()]
    assert "in the header but" in lines[0].get("error", "") and lines[1]["best"]["class"] == "walk"
    tolerant = subprocess.run([sys.executable, "-c", script, *args], capture_output=True, text=True)
    assert tolerant.returncode == 0, tolerant.stderr
    assert [json.loads(line)["best"]["class"] for line in tolerant.stdout.splitlines()] == ["walk", "walk"]
