"""report: pages opened in a real browser (Debian's headless Chromium driven through its own
chromedriver by selenium): no console errors, the skeleton drawn and moving, the cursor's frame and
class those of recognize --json, segments and keys seek, the index links every take; and what is
written when a take cannot be read."""

from __future__ import annotations

import csv
import json
import shutil
import time
from pathlib import Path

import pytest

from conftest import ROOT, SAMPLES, run_cli, sample
from layering import layered

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver")
WALK = sample("xia_neutral_01_000.bvh")  # a walk, 2.7 s at 120 fps
JUMP = sample("cmu_01_01_forward_jumps_turn_around_frames720-879.bvh")  # a jump between standing
FBX = SAMPLES / "fbx" / "cmu_09_11.fbx"  # a run


@pytest.fixture(scope="module")
def browser():
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is in the test extra")
    if not (CHROMIUM and DRIVER):
        pytest.skip("Debian's chromium and chromium-driver are not installed (.ci/run installs them)")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    for argument in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1100,1200"):
        options.add_argument(argument)
    options.binary_location = CHROMIUM
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(DRIVER), options=options)
    yield driver
    driver.quit()


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    """Pages of three takes (BVH at 120 fps, FBX) and an index, with recognize --json beside them."""
    folder = tmp_path_factory.mktemp("report")
    takes = [WALK, JUMP, FBX]
    made = run_cli("report", *takes, "--out", folder / "pages", "-j", "2")  # pages made in worker processes
    assert made.returncode == 0, made.stderr
    recognized = run_cli("recognize", "--json", *takes)
    records = {Path(r["file"]).stem: r for r in map(json.loads, recognized.stdout.splitlines())}
    return folder / "pages", records


def _open(browser, page: Path):
    browser.get(page.as_uri())
    errors = [entry for entry in browser.get_log("browser") if entry["level"] == "SEVERE"]
    assert not errors, errors
    return browser


def _json_class(record: dict, frame: int) -> str:
    inside = [s["class"] for s in record["segments"] if s["start_frame"] <= frame <= s["end_frame"]]
    return max(inside, key=lambda c: c.count("/")) if inside else "unknown"


def _canvas(browser) -> str:
    return browser.execute_script("return document.getElementById('view').toDataURL()")


def test_the_page_loads_and_draws_the_skeleton_moving(browser, reports):
    pages, _ = reports
    _open(browser, pages / "xia_neutral_01_000.html")
    browser.execute_script("window.mocapclassReport.seek(10)")
    a = _canvas(browser)
    browser.execute_script("window.mocapclassReport.seek(70)")  # half a stride later
    b = _canvas(browser)
    blank = browser.execute_script(
        "var c = document.createElement('canvas'); c.width = 960; c.height = 520;"
        "var x = c.getContext('2d'); x.fillStyle = '#ffffff'; x.fillRect(0, 0, 960, 520); return c.toDataURL()")
    assert a != b and a != blank and b != blank


@pytest.mark.parametrize("stem", ["cmu_01_01_forward_jumps_turn_around_frames720-879", "cmu_09_11"])
def test_the_cursor_s_frame_and_class_are_recognize_json_s(browser, reports, stem):
    pages, records = reports
    record = records[stem]
    _open(browser, pages / f"{stem}.html")
    frames = sorted({0, record["frames"] - 1} | {f for s in record["segments"]
                                                 for f in (s["start_frame"], s["end_frame"], s["start_frame"] - 1)})
    for frame in [f for f in frames if 0 <= f < record["frames"]]:
        browser.execute_script(f"window.mocapclassReport.seek({frame})")
        shown = browser.find_element("id", "status").text
        assert shown.startswith(f"frame {frame} "), shown
        assert shown.endswith(" " + _json_class(record, frame)), (frame, shown, record["segments"])
        seconds = float(shown.split(" \u00b7 ")[1].removesuffix(" s"))
        assert abs(seconds - frame / record["fps"]) <= 0.0051, shown  # shown to 0.01 s


def test_clicking_a_segment_seeks_to_its_first_frame_and_keys_step(browser, reports):
    pages, records = reports
    stem = "cmu_01_01_forward_jumps_turn_around_frames720-879"
    record = records[stem]
    _open(browser, pages / f"{stem}.html")
    segment = browser.find_element("css selector", "#timeline rect.segment")
    segment.click()
    first = record["segments"][0]["start_frame"]
    assert browser.execute_script("return window.mocapclassReport.frame()") == first
    assert browser.find_element("css selector", "body").get_attribute("data-cls") == record["segments"][0]["class"]
    body = browser.find_element("css selector", "body")
    from selenium.webdriver.common.keys import Keys

    body.send_keys(Keys.ARROW_RIGHT)
    assert browser.execute_script("return window.mocapclassReport.frame()") == first + 1
    body.send_keys(Keys.SHIFT, Keys.ARROW_RIGHT)
    assert browser.execute_script("return window.mocapclassReport.frame()") == first + 1 + round(record["fps"])
    body.send_keys("[")
    assert browser.execute_script("return window.mocapclassReport.frame()") == first
    body.send_keys(" ")
    assert browser.execute_script("return window.mocapclassReport.playing()")
    body.send_keys(" ")
    assert not browser.execute_script("return window.mocapclassReport.playing()")
    lane = browser.find_element("css selector", "#timeline rect[fill='#f2f2f2']")  # a lane's empty background
    lane.click()  # its middle: half way through the take
    middle = browser.execute_script("return window.mocapclassReport.frame()")
    assert abs(middle - record["frames"] / 2) <= 0.02 * record["frames"], middle


def test_the_index_links_every_take(browser, reports):
    pages, records = reports
    _open(browser, pages / "index.html")
    links = browser.find_elements("css selector", "#takes a")
    assert sorted(link.text for link in links) == sorted(f"{stem}{suffix}" for stem, suffix in
                                                         ((WALK.stem, ".bvh"), (JUMP.stem, ".bvh"), (FBX.stem, ".fbx")))
    for link in links:
        assert (pages / link.get_attribute("href").rsplit("/", 1)[-1]).is_file()


def test_a_take_that_cannot_be_read_is_listed_with_its_error_and_nothing_leaves_out(tmp_path):
    broken = tmp_path / "in" / "broken.bvh"
    broken.parent.mkdir()
    broken.write_text("HIERARCHY\nROOT x\n")
    out = tmp_path / "out"
    made = run_cli("report", broken, WALK, "--out", out)
    assert made.returncode == 2 and "broken.bvh" in made.stderr and "Traceback" not in made.stderr
    assert sorted(p.name for p in out.iterdir()) == ["index.html", "xia_neutral_01_000.html"]
    index = (out / "index.html").read_text()
    assert "broken.bvh" in index and 'class="failed"' in index
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in", "out"] and [p.name for p in broken.parent.iterdir()] \
        == ["broken.bvh"]
    page = (out / "xia_neutral_01_000.html").read_text()
    assert "http://" not in page.replace("http://www.w3.org/2000/svg", "") and "https://" not in page  # no network
    one = run_cli("report", WALK, "--out", tmp_path / "walk.html")
    assert one.returncode == 0 and (tmp_path / "walk.html").is_file()
    refused = run_cli("report", WALK, JUMP, "--out", tmp_path / "two.html")
    assert refused.returncode == 2 and "give a folder" in refused.stderr and not (tmp_path / "two.html").exists()


def test_the_python_api_writes_the_same_report(tmp_path):
    from mocapclass import Classifier

    written = Classifier.from_store().report([WALK, JUMP], tmp_path / "pages")
    assert [(take, page.name if page else None, error) for take, page, error in written] == [
        (str(WALK), "xia_neutral_01_000.html", None), (str(JUMP), f"{JUMP.stem}.html", None), ("", "index.html", None)]
    cli = tmp_path / "cli.html"
    assert run_cli("report", JUMP, "--out", cli).returncode == 0
    assert cli.read_text() == (tmp_path / "pages" / f"{JUMP.stem}.html").read_text()


def test_corrections_on_the_page_are_saved_as_the_labels_csv_learn_reads(browser, tmp_path):
    """Rename a segment picked on the timeline, mark new ones between two frames, delete one, save:
    the downloaded CSV holds exactly those labels, and learn --labels learns from it."""
    from selenium.webdriver.common.keys import Keys

    take = sample("m21_jump-across.bvh")  # the shipped model: one jump
    page = tmp_path / "page.html"
    assert run_cli("report", take, "--out", page).returncode == 0
    record = json.loads(run_cli("recognize", "--json", take).stdout)
    assert [s["class"] for s in record["segments"]] == ["jump"]
    jump, = record["segments"]
    downloads = tmp_path / "downloads"
    downloads.mkdir()
    browser.execute_cdp_cmd("Browser.setDownloadBehavior", {"behavior": "allow", "downloadPath": str(downloads)})
    _open(browser, page)
    script = browser.execute_script
    assert script("return window.mocapclassReport.segments()") == [["jump", jump["start_frame"], jump["end_frame"]]]
    body = browser.find_element("css selector", "body")

    def mark(name: str, first: int, last: int) -> None:
        script(f"window.mocapclassReport.seek({last})")
        body.send_keys("o")  # its last frame first: the order does not matter
        script(f"window.mocapclassReport.seek({first})")
        browser.find_element("id", "mark-start").click()
        browser.find_element("id", "mark-class").clear()
        browser.find_element("id", "mark-class").send_keys(name)
        browser.find_element("id", "mark-add").click()

    browser.find_element("css selector", "#timeline g[data-class='jump'] rect.segment").click()  # picked on the timeline
    rename = browser.find_element("css selector", "#segments tr.selected input.rename")
    assert rename.get_attribute("value") == "jump"
    rename.send_keys(Keys.CONTROL, "a")
    rename.send_keys("bad name", Keys.TAB)  # refused: not a class name
    assert "not a class name" in browser.find_element("id", "message").text
    assert script("return window.mocapclassReport.segments()")[0][0] == "jump"
    rename.send_keys(Keys.CONTROL, "a")
    rename.send_keys("leap", Keys.TAB)
    mark("extra", 0, 5)
    segments = script("return window.mocapclassReport.segments()")
    assert sorted(map(tuple, segments)) == [("extra", 0, 5), ("leap", jump["start_frame"], jump["end_frame"])]
    for row in browser.find_elements("css selector", "#segments tr[data-segment]"):  # the table's row of it
        if row.find_element("css selector", "input.rename").get_attribute("value") == "extra":
            row.find_element("css selector", "button.delete").click()
            break
    mark("stand", 10, 40)
    assert sorted(map(tuple, script("return window.mocapclassReport.segments()"))) == [
        ("leap", jump["start_frame"], jump["end_frame"]), ("stand", 10, 40)]
    browser.find_element("id", "save").click()
    saved = downloads / "m21_jump-across.labels.csv"
    for _ in range(100):
        if saved.exists() and saved.stat().st_size:
            break
        time.sleep(0.05)
    with open(saved, newline="") as f:
        rows = list(csv.DictReader(f))
    assert sorted((r["take"], r["class"], int(r["start_frame_from_0"]), int(r["end_frame_from_0_inclusive"])) for r in rows) == [
        (str(take.resolve()), "leap", jump["start_frame"], jump["end_frame"]), (str(take.resolve()), "stand", 10, 40)]
    leap = [r for r in rows if r["class"] == "leap"][0]
    assert leap["score"] == "" and float(leap["start_s"]) == pytest.approx(jump["start_s"], abs=1e-6)
    store = tmp_path / "store"
    learned = run_cli("learn", "--labels", saved, "--store", store)
    assert learned.returncode == 0, learned.stderr
    assert {c["class"] for c in json.loads(run_cli("classes", "--json", "--store", store).stdout)} == {"leap", "stand"}


def test_walking_while_gesturing_shows_both_classes_and_their_parts(browser, tmp_path):
    """A layered take (the angry walk's legs, the angry bye's arms) under a store of walk, run, jump,
    bye and guide: both lanes on the timeline, the cursor's class names both, the table their parts."""
    gestures = SAMPLES / "gestures"
    store = tmp_path / "store"
    shutil.copytree(ROOT / "learned", store)
    for name in ("bye", "guide"):
        assert run_cli("learn", name, gestures / f"dataset-1_{name}_normal_001.bvh", "--store", store).returncode == 0
    take = tmp_path / "walk+bye.bvh"
    layered(gestures / "dataset-1_walk_angry_001.bvh", gestures / "dataset-1_bye_angry_001.bvh", take)
    record = json.loads(run_cli("recognize", "--json", "--store", store, take).stdout)
    assert run_cli("report", take, "--store", store, "--out", tmp_path / "page.html").returncode == 0
    _open(browser, tmp_path / "page.html")
    lanes = {s["class"] for s in record["segments"]}
    assert "walk" in lanes and lanes & {"bye", "guide"}, record["segments"]
    drawn = {r.get_attribute("data-class") for r in browser.find_elements("css selector", "#timeline g.lane")
             if r.find_elements("css selector", "rect.segment")}
    assert drawn == lanes
    gesture = next(s for s in record["segments"] if s["class"] != "walk")
    frame = (gesture["start_frame"] + gesture["end_frame"]) // 2
    browser.execute_script(f"window.mocapclassReport.seek({frame})")
    held = [s["class"] for s in record["segments"] if s["start_frame"] <= frame <= s["end_frame"]]
    assert len(held) == 2 and browser.find_element("id", "status").text.endswith(" " + " + ".join(held))
    rows = [[td.text for td in tr.find_elements("css selector", "td")]
            for tr in browser.find_elements("css selector", "#segments tbody tr")]
    assert sorted(row[4] for row in rows) == sorted("+".join(s["parts"]) for s in record["segments"])
