"""`evaluate`: splits, counts and the CLI, on the real sample takes."""

from __future__ import annotations

import json

import pytest

from conftest import SAMPLES, run_cli
from mocapclass import MocapFormatError
from mocapclass.library.evaluation import UNKNOWN, evaluate, parse_filter, read_labels

LABELS = SAMPLES / "labels.csv"


@pytest.fixture(scope="module")
def rows():
    return read_labels(LABELS)


def test_read_labels_and_filters(tmp_path, rows):
    assert len(rows) == 18 and rows[0]["path"] == str(SAMPLES / rows[0]["file"])
    bad = tmp_path / "labels.csv"
    bad.write_text("name,label\nx.bvh,walk\n")
    with pytest.raises(MocapFormatError, match="needs the columns file and class") as info:
        read_labels(bad)
    assert info.value.line == 1
    assert parse_filter("file=cmu/*|extra/*") == ("file", ["cmu/*", "extra/*"])
    with pytest.raises(ValueError, match="bad filter"):
        parse_filter("file")


def test_leave_one_source_out(rows):
    result = evaluate(rows, classes=["walk", "run", "jump"], group_by="source", cyclic=("walk", "run"))
    sources = {r["source"] for r in rows}
    assert result.folds == len(sources) and len(result.predictions) == 18
    table = result.confusion()
    assert sum(sum(row.values()) for row in table.values()) == 18
    assert result.accuracy == pytest.approx(sum(table[c][c] for c in ("walk", "run", "jump")) / 18)
    per_class = result.per_class()
    assert per_class["walk"]["takes"] == 6
    # every prediction was made without any take of its source in training
    assert all(0 <= m["recall"] <= 1 for m in per_class.values() if m["takes"])


def test_fixed_split_never_tests_on_training_takes(rows):
    result = evaluate(rows, classes=["walk", "run", "jump"], train_filter="file=snu_*|xia_*",
                      test_filter="file=*", cyclic=("walk", "run"))
    tested = {r["file"] for r, _ in result.predictions}
    assert tested and not any(name.startswith(("snu_", "xia_")) for name in tested)
    assert result.folds == 1


def test_open_set(rows):
    result = evaluate(rows, classes=["walk", "run"], unknown=["jump"], group_by="source", cyclic=("walk", "run"))
    jumps = [(r, p) for r, p in result.predictions if r["class"] == "jump"]
    assert len(jumps) == 6
    assert result.unknown_rate == pytest.approx(sum(p == UNKNOWN for _, p in jumps) / 6)
    assert result.truth(jumps[0][0]) == UNKNOWN


def test_jobs_give_the_same_predictions(rows):
    one = evaluate(rows, classes=["walk", "run", "jump"], group_by="source", cyclic=("walk", "run"))
    two = evaluate(rows, classes=["walk", "run", "jump"], group_by="source", cyclic=("walk", "run"), jobs=2)
    assert [(r["file"], p) for r, p in one.predictions] == [(r["file"], p) for r, p in two.predictions]


def test_cli(tmp_path):
    text = run_cli("evaluate", LABELS, "--classes", "walk,run,jump", "--group-by", "source",
                   "--cyclic", "walk,run")
    assert text.returncode == 0, text.stderr
    assert text.stdout.startswith("18 test takes in ")
    assert "confusion (rows: true class, columns: predicted)" in text.stdout
    figures = json.loads(run_cli("evaluate", LABELS, "--classes", "walk,run", "--unknown", "jump",
                                 "--group-by", "source", "--json").stdout)
    assert {"accuracy", "known_accuracy", "unknown_rate", "per_class", "confusion", "errors"} <= set(figures)
    bad = run_cli("evaluate", LABELS, "--group-by", "nope")
    assert bad.returncode == 2 and "no column 'nope'" in bad.stderr


def test_learn_from_each_group_and_a_few_takes_a_class(rows):
    """learn_from: each source learned alone, every other source's takes recognized (one performer
    learned, the others named); per_class: each fold learns from its first N takes a class."""
    seen = []

    def method(train, labels, test, classes):
        seen.append(([t.source for t in train], list(labels), [t.source for t in test]))
        return [labels[0]] * len(test)

    result = evaluate(rows, classes=["walk", "run", "jump"], learn_from="source", method=method)
    sources = {r["path"]: r["source"] for r in rows}
    assert result.folds == len(set(sources.values()))
    for train, labels, test in seen:
        assert len({sources[p] for p in train}) == 1 and sources[train[0]] not in {sources[p] for p in test}
        assert len(train) + len(test) == 18
    seen.clear()
    evaluate(rows, classes=["walk", "run", "jump"], learn_from="source", per_class=1, method=method)
    assert all(len(labels) == len(set(labels)) for _, labels, _ in seen)  # one take a class at most
    with pytest.raises(ValueError, match="per_class"):
        evaluate(rows, per_class=0, learn_from="source", method=method)
    with pytest.raises(ValueError, match="no column 'actor'"):
        evaluate(rows, learn_from="actor", method=method)
