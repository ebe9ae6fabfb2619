"""discover: a described library's moving stretches in clusters of like motion, the labels CSV
``learn --labels`` reads, and the loop discover -> rename -> learn --labels -> recognize, on the
real sample takes."""

from __future__ import annotations

import csv
import json
import shutil
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from scipy import sparse

from conftest import run_cli, sample
from mocapclass.library.discover import eigengap

SAMPLES = sample("m21_walk.bvh").parent


def _classes() -> dict[str, str]:
    with open(SAMPLES / "labels.csv", newline="") as f:
        return {r["file"]: r["class"] for r in csv.DictReader(f)}


@pytest.fixture(scope="module")
def library(tmp_path_factory) -> Path:
    """A copy of the sample takes (walks, runs, jumps of six rigs), described with the shipped model."""
    folder = tmp_path_factory.mktemp("discover") / "library"
    folder.mkdir()
    for path in SAMPLES.glob("*.bvh"):
        shutil.copy(path, folder / path.name)
    result = run_cli("describe", folder, "--no-mpeg7")
    assert result.returncode == 0, result.stderr
    return folder


def _clusters(csv_path: Path) -> dict[str, list[dict]]:
    with open(csv_path, newline="") as f:
        rows = list(csv.DictReader(f))
    out: dict[str, list[dict]] = {}
    for r in rows:
        out.setdefault(r["class"], []).append(r)
    return out


def test_discover_groups_the_sample_takes_by_their_motion(library, tmp_path):
    out = tmp_path / "found"
    result = run_cli("discover", library, "--all", "--clusters", "3", "--out", out, "--json")
    assert result.returncode == 0, result.stderr
    lines = [json.loads(line) for line in result.stdout.splitlines()]
    assert [c["cluster"] for c in lines] == ["cluster-01", "cluster-02", "cluster-03"]
    assert "moving stretches of 18 takes" in result.stderr and "clusters (given)" in result.stderr
    clusters = _clusters(out / "clusters.csv")
    assert sorted(clusters) == ["cluster-01", "cluster-02", "cluster-03"]
    truth = _classes()
    members = [[truth[Path(r["take"]).name] for r in rows] for rows in clusters.values()]
    assert sum(len(m) for m in members) == 18  # every take a stretch: none holds a pause long enough to split
    purity = sum(Counter(m).most_common(1)[0][1] for m in members) / 18
    assert purity >= 0.7, members  # walk, run and jump of six rigs, labels never seen
    for c in lines:
        page = (out / c["page"]).read_text() if not Path(c["page"]).is_absolute() else Path(c["page"]).read_text()
        assert c["cluster"] in page and "<table" in page
        played = sorted((out / c["cluster"]).glob("*.html"))
        assert 1 <= len(played) <= 4 and "report-data" in played[0].read_text()
    assert "cluster-01.html" in (out / "index.html").read_text()
    (out / "clusters.csv").write_text((out / "clusters.csv").read_text().replace("cluster-01", "leap"))
    again = run_cli("discover", library, "--all", "--clusters", "2", "--out", out)
    assert again.returncode == 2 and "--force" in again.stderr and "leap" in (out / "clusters.csv").read_text()
    again = run_cli("discover", library, "--all", "--clusters", "2", "--out", out, "--force")
    assert again.returncode == 0, again.stderr
    assert sorted(p.name for p in out.glob("cluster-*.html")) == ["cluster-01.html", "cluster-02.html"]
    assert not (out / "cluster-03").exists()


def test_discover_rename_learn_labels_recognize_is_one_loop(library, tmp_path):
    out = tmp_path / "found"
    assert run_cli("discover", library, "--all", "--clusters", "3", "--out", out).returncode == 0
    clusters = _clusters(out / "clusters.csv")
    truth = _classes()
    jumps = max(clusters, key=lambda c: sum(truth[Path(r["take"]).name] == "jump" for r in clusters[c]))
    text = (out / "clusters.csv").read_text().replace(f",{jumps},", ",leap,")
    (out / "clusters.csv").write_text(text)  # the user names the cluster of jumps
    store = tmp_path / "store"
    result = run_cli("learn", "--labels", out / "clusters.csv", "--store", store)
    assert result.returncode == 0, result.stderr
    learned = {c["class"] for c in json.loads(run_cli("classes", "--json", "--store", store).stdout)}
    assert "leap" in learned and jumps not in learned
    leaps = [r["take"] for r in clusters[jumps]]
    result = run_cli("recognize", "--json", "--store", store, *leaps)
    assert result.returncode == 0, result.stderr
    named = [json.loads(line)["best"] for line in result.stdout.splitlines()]
    assert sum(b is not None and b["class"] == "leap" for b in named) >= 0.8 * len(leaps), named


def test_discover_refuses_what_it_cannot_group(library, tmp_path):
    bare = tmp_path / "bare"
    bare.mkdir()
    result = run_cli("discover", bare)
    assert result.returncode == 2 and "describe" in result.stderr and "Traceback" not in result.stderr
    result = run_cli("discover", tmp_path / "none")
    assert result.returncode == 2 and "not a folder" in result.stderr
    result = run_cli("discover", library, "--all", "--clusters", "1", "--out", tmp_path / "out")
    assert result.returncode == 2 and "--clusters 1" in result.stderr and not (tmp_path / "out").exists()
    # the shipped model claims every sample's walk, run and jump: little or nothing is left
    result = run_cli("discover", library, "--out", tmp_path / "left")
    assert "outside the learned classes" in result.stderr and "Traceback" not in result.stderr


def test_the_eigengap_counts_the_blocks_of_a_graph():
    """Synthetic graphs (math, not captures): blocks joined strongly inside, weakly between."""
    rng = np.random.default_rng(0)
    for blocks in (2, 3, 5):
        sizes = rng.integers(8, 15, size=blocks)
        owner = np.repeat(np.arange(blocks), sizes)
        weights = np.where(owner[:, None] == owner[None, :], 1.0, 0.01) * rng.uniform(0.5, 1.0, (len(owner),) * 2)
        weights = np.maximum(weights, weights.T)
        np.fill_diagonal(weights, 0.0)
        assert eigengap(sparse.csr_matrix(weights)) == blocks
