"""How long headless Chromium takes to open the HTML report of the shipped 20 s RS2 gait, against an empty page in
the same run (Chromium's own start-up), and the page's size.

Run: python benchmarks/report_render.py [--repeats 3]   (needs the report extra and Debian's chromium)
"""
from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

from scone_py import api

ROOT = Path(__file__).resolve().parents[1]
GAIT = ROOT / "scenarios" / "gait"


def open_page(chromium: str, page: Path) -> float:
    """Seconds until Chromium has loaded the page, run its scripts and printed the DOM."""
    t = time.perf_counter()
    subprocess.run([chromium, "--headless=new", "--no-sandbox", "--disable-gpu", "--dump-dom", page.as_uri()],
                   capture_output=True, check=True, timeout=300)
    return time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        raise SystemExit("Chromium is not installed (Debian: apt-get install chromium)")
    with tempfile.TemporaryDirectory() as tmp:
        page, empty = Path(tmp) / "gait.html", Path(tmp) / "empty.html"
        t = time.perf_counter()
        page.write_text(api.report(GAIT / "init" / "H0918v3_RS2.par", GAIT / "H0918v3_RS2.scone"))
        made = time.perf_counter() - t
        size = page.stat().st_size
        empty.write_text("<!DOCTYPE html><html><body>empty</body></html>")
        gait = statistics.median(open_page(chromium, page) for _ in range(args.repeats))
        blank = statistics.median(open_page(chromium, empty) for _ in range(args.repeats))
    print(f"report of the 20 s RS2 gait: {size / 1e6:.1f} MB written in "
          f"{made:.1f} s (simulation and analysis included)")
    print(f"Chromium, median of {args.repeats}: the report {gait:.2f} s, an empty page {blank:.2f} s; the report's "
          f"own share {gait - blank:.2f} s")


if __name__ == "__main__":
    main()
