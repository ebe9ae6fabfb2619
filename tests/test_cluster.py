"""describe, recognize and evaluate on a real dask.distributed LocalCluster of two worker processes."""

from __future__ import annotations

import json
import logging
import os
import shutil
import signal
import sqlite3
import subprocess
import sys

import pytest

from conftest import ROOT, SAMPLES, run_cli, sample_labels

distributed = pytest.importorskip("distributed", reason="dask.distributed not installed (pip install '.[cluster]')")

from mocapclass.library.evaluation import evaluate  # noqa: E402
from mocapclass.store.learned import LearnedStore  # noqa: E402
from mocapclass.library.dispatch import Scheduler  # noqa: E402
from mocapclass.library.search import describe  # noqa: E402

DEFAULT = LearnedStore(ROOT / "learned")


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=logging.ERROR) as local:
        yield local


@pytest.fixture
def library(tmp_path):
    folder = tmp_path / "captures"
    shutil.copytree(SAMPLES, folder, ignore=shutil.ignore_patterns("*.md", "*.csv", "background"))
    return folder


def _contents(catalog) -> dict:
    """Everything a catalog records, by take path (ids aside)."""
    with sqlite3.connect(catalog) as db:
        takes = {row[0]: row[1:] for row in db.execute(
            "SELECT path, size, mtime, frames, fps, duration_s, store, best, best_score, unknown_frames, description "
            "FROM takes")}
        segments = sorted(db.execute("SELECT t.path, s.class_path, s.first_frame, s.last_frame, s.start_s, s.end_s, "
                                     "s.score, s.steps FROM segments s JOIN takes t ON t.id = s.take"))
        poses = sorted(db.execute("SELECT t.path, k.count, k.frames, k.vals FROM key_poses k JOIN takes t ON t.id = k.take"))
    return {"takes": takes, "segments": segments, "key_poses": poses}


def test_describe_on_the_cluster_writes_the_same_catalog(cluster, library, tmp_path):
    local = tmp_path / "local.sqlite"
    remote = tmp_path / "remote.sqlite"
    here = describe([str(library)], DEFAULT, catalog=local, mpeg7=False)
    assert here["failed"] == [] and here["described"] > 10
    summary = describe([str(library)], DEFAULT, catalog=remote, mpeg7=False,
                       scheduler=Scheduler(cluster.scheduler_address))
    assert summary == here
    assert _contents(remote) == _contents(local)


def test_a_worker_killed_mid_run_changes_nothing(cluster, library, tmp_path):
    """One worker process is killed (SIGKILL) after the third take comes back; the scheduler runs its
    takes again on the other (and on the restarted one): the catalog is that of a run on one machine,
    every take recorded once."""
    local = tmp_path / "local.sqlite"
    here = describe([str(library)], DEFAULT, catalog=local, mpeg7=False)
    with distributed.Client(cluster.scheduler_address, set_as_default=False) as client:
        pids = client.run(os.getpid)
    victim = sorted(pids.values())[0]
    killed = []

    def progress(done, total, spec):
        if done == 3 and not killed:
            os.kill(victim, signal.SIGKILL)
            killed.append(spec)

    remote = tmp_path / "remote.sqlite"
    summary = describe([str(library)], DEFAULT, catalog=remote, mpeg7=False, progress=progress,
                       scheduler=Scheduler(cluster.scheduler_address))
    assert killed and summary == here
    assert _contents(remote) == _contents(local)
    with distributed.Client(cluster.scheduler_address, set_as_default=False) as client:
        client.wait_for_workers(2, timeout=60)  # the nanny restarted it, for the tests after this one


def test_recognize_and_evaluate_on_the_cluster_answer_as_locally(cluster):
    takes = [SAMPLES / name for name in ("m21_walk.bvh", "xia_angry_13_000.bvh", "snu_wd2_long_broad_jump.bvh")]
    here = run_cli("recognize", "--json", "--store", ROOT / "learned", *takes)
    there = run_cli("recognize", "--json", "--store", ROOT / "learned", "--scheduler", cluster.scheduler_address, *takes)
    assert there.returncode == 0, there.stderr
    assert [json.loads(line) for line in there.stdout.splitlines()] == [json.loads(line) for line in here.stdout.splitlines()]
    rows = [dict(r, path=str(SAMPLES / r["file"])) for r in sample_labels() if r["class"] in ("walk", "run")][:8]
    local = evaluate(rows, cyclic={"walk", "run"})
    remote = evaluate(rows, cyclic={"walk", "run"}, scheduler=Scheduler(cluster.scheduler_address))
    assert remote.predictions == local.predictions and remote.folds == local.folds == len(rows)


def test_a_scheduler_that_is_not_there_is_a_one_line_error():
    # Dask retries a refused connection for its connect timeout (30 s by default); 2 s here
    env = dict(os.environ, DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT="2s")
    out = subprocess.run([sys.executable, "-m", "mocapclass", "recognize", "--store", str(ROOT / "learned"),
                          "--scheduler", "tcp://127.0.0.1:9", str(SAMPLES / "m21_walk.bvh")],
                         capture_output=True, text=True, env=env)
    assert out.returncode != 0 and out.stderr.startswith("mocapclass: error: ") and "Traceback" not in out.stderr


def test_report_on_the_cluster_writes_the_same_pages(cluster, tmp_path):
    """The pages are made where the takes are recognized: on the cluster's workers, the same."""
    takes = [SAMPLES / "m21_walk.bvh", SAMPLES / "m21_jump-across.bvh"]
    here = run_cli("report", *takes, "--out", tmp_path / "local")
    there = run_cli("report", *takes, "--out", tmp_path / "remote", "--scheduler", cluster.scheduler_address)
    assert here.returncode == 0 and there.returncode == 0, there.stderr
    for name in ("m21_walk.html", "m21_jump-across.html", "index.html"):
        assert (tmp_path / "local" / name).read_text() == (tmp_path / "remote" / name).read_text()
