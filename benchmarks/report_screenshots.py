"""The README's pictures of a report: a sample take's page in headless Chromium at two frames.

Usage: python benchmarks/report_screenshots.py [--out docs]

Writes the page of data/samples/cmu_01_01_forward_jumps_turn_around_frames720-879.bvh (the shipped
model) and saves docs/report_frame_0.png (standing before the jump) and docs/report_frame_75.png
(in the jump). Needs Debian's chromium and chromium-driver, and selenium (the test extra).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

from selenium import webdriver
from selenium.webdriver.chrome.service import Service

ROOT = Path(__file__).resolve().parent.parent
TAKE = ROOT / "data" / "samples" / "cmu_01_01_forward_jumps_turn_around_frames720-879.bvh"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        page = Path(folder) / "page.html"
        subprocess.run([sys.executable, "-m", "mocapclass", "report", str(TAKE), "--out", str(page)], check=True)
        options = webdriver.ChromeOptions()
        for argument in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1040,1010",
                         "--hide-scrollbars"):
            options.add_argument(argument)
        options.binary_location = "/usr/bin/chromium"
        driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=options)
        try:
            driver.get(page.as_uri())
            for frame in (0, 75):
                driver.execute_script(f"window.mocapclassReport.seek({frame})")
                target = args.out / f"report_frame_{frame}.png"
                driver.save_screenshot(str(target))
                print(target)
        finally:
            driver.quit()


if __name__ == "__main__":
    main()
