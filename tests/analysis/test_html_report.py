"""scone-py report: self-contained HTML pages of a gait, a results folder and a sweep folder, opened in headless
Chromium (Debian's package) from file:// with the network off."""
from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from scone_py import api
from scone_py.cli import main
from tests.conftest import REPO

pytest.importorskip("plotly", reason="the report extra (plotly) is not installed")

GAIT = REPO / "scenarios" / "gait"
ORG = REPO / "scenarios" / "studies" / "afo_stiffness_pf_weakness" / "org_sweep"
SHORT = ["CmaOptimizer.SimulationObjective.max_duration=6"]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def summary_values(page: str) -> dict[str, str]:
    """The Summary table's quantity -> value cells of a page."""
    section = page[page.index('id="s-summary"'):]
    section = section[:section.index("</table>")]
    return dict(re.findall(r"<tr><td>([^<]+)</td><td>([^<]+)</td></tr>", section))


@pytest.fixture(scope="module")
def gait_pages(tmp_path_factory):
    """The report of the shipped RS2 .par (6 s) and of the .sto that evaluate writes for it, both with the
    scenario."""
    folder = tmp_path_factory.mktemp("report")
    scenario = GAIT / "H0918v3_RS2.scone"
    par_page = api.report(GAIT / "init" / "H0918v3_RS2.par", scenario, overrides=SHORT)
    ev = api.evaluate(scenario, par=GAIT / "init" / "H0918v3_RS2.par", overrides=SHORT)
    sto = api.write_sto(folder / "gait.sto", ev.channels)
    sto_page = api.report(sto, scenario, overrides=SHORT)
    (folder / "par.html").write_text(par_page)
    (folder / "sto.html").write_text(sto_page)
    return folder, par_page, sto_page


def test_the_report_of_a_par_and_of_its_sto_show_the_same_numbers(gait_pages):
    """Speed, cadence, stride, duty factor and cost of transport from the simulation and from its .sto (8
    significant digits) agree to the 5 digits the page prints; the .par's page adds the fitness and the objective."""
    _, par_page, sto_page = gait_pages
    a, b = summary_values(par_page), summary_values(sto_page)
    keys = ["speed [m/s]", "cadence [steps/min]", "stride length [m]", "duty factor", "cost of transport [J/(kg m)]"]
    assert all(k in a for k in keys), a
    assert {k: a[k] for k in keys} == {k: b[k] for k in keys}
    assert "fitness" in a and "fitness" not in b
    assert "GaitMeasure" in par_page and "Joint angles, moments and powers" in sto_page


def test_the_page_is_self_contained_and_small(gait_pages):
    """plotly.js is inline (no script or link to the network) and the page of a gait is under 10 MB."""
    _, page, _ = gait_pages
    assert "<script src=" not in page and "https://cdn" not in page.split("</script>", 1)[1]
    assert len(page.encode()) < 10e6
    meta = json.loads(re.search(r"data-report='([^']+)'", page).group(1).replace("&quot;", '"'))
    assert meta["figures"] == 4 and meta["curves"] > 40  # joints, excitations, activations, GRF (no norms given)


def _chromium(url: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([CHROMIUM, "--headless=new", "--no-sandbox", "--disable-gpu", "--enable-logging=stderr",
                           "--v=0", "--virtual-time-budget=10000", "--proxy-server=127.0.0.1:9",
                           "--window-size=1200,2400", *args, url], capture_output=True, text=True, timeout=180)


def _check_in_browser(path: Path, tmp_path: Path) -> None:
    """Opened from file:// with no network (a dead proxy): no console error, every curve drawn (plotly's
    scatter traces in the rendered DOM at least the page's count), and a screenshot that is not blank."""
    page = path.read_text()
    meta = json.loads(re.search(r"data-report='([^']+)'", page).group(1).replace("&quot;", '"'))
    dom = _chromium(path.as_uri(), "--dump-dom")
    assert dom.returncode == 0, dom.stderr[-2000:]
    errors = [line for line in dom.stderr.splitlines() if "CONSOLE" in line and ("Error" in line or "error" in line)]
    assert not errors, errors
    assert dom.stdout.count('class="trace scatter') >= meta["curves"]
    assert meta["curves"] > 0 or meta["figures"] == 0
    assert dom.stdout.count('class="main-svg"') >= meta["figures"]
    shot = tmp_path / f"{path.stem}.png"
    _chromium(path.as_uri(), f"--screenshot={shot}")
    from PIL import Image

    image = Image.open(shot).convert("L")
    lo, hi = image.getextrema()
    assert hi - lo > 100  # text and curves on a white page


@pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium is not installed (Debian: apt-get install chromium)")
def test_a_gait_page_renders_in_headless_chromium(gait_pages, tmp_path):
    folder, _, _ = gait_pages
    _check_in_browser(folder / "par.html", tmp_path)


@pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium is not installed (Debian: apt-get install chromium)")
@pytest.mark.skipif(not ORG.is_dir(), reason="the committed seed-001 ORG sweep folder is absent")
def test_the_results_folder_and_sweep_pages_render(tmp_path, capsys):
    """The committed ORG sweep (seed 001): its results folder's page (history, and the best generation's gait) and
    the sweep folder's page, written by the command line."""
    run = next((ORG / "runs" / "seed1" / "round1").glob("*/config.scone")).parent
    assert main(["report", str(run), "-o", str(tmp_path / "run.html")]) == 0
    assert main(["report", str(ORG), "-o", str(tmp_path / "sweep.html")]) == 0
    run_page = (tmp_path / "run.html").read_text()
    assert "Optimisation" in run_page and "300 generations" in run_page and "0293_" in run_page
    assert "Runs" in (tmp_path / "sweep.html").read_text() and "seed1" in (tmp_path / "sweep.html").read_text()
    for name in ("run.html", "sweep.html"):
        _check_in_browser(tmp_path / name, tmp_path)


def test_report_mistakes_are_clear_errors(tmp_path, capsys):
    assert main(["report", str(tmp_path / "nothing.par")]) == 2
    assert "not found" in capsys.readouterr().err
    assert main(["report", str(tmp_path)]) == 2
    assert "neither a results folder" in capsys.readouterr().err
    assert main(["report", str(tmp_path), "--watch"]) == 2
    assert "--watch is for the results folder" in capsys.readouterr().err
    sto = tmp_path / "x.sto"
    sto.write_text("t\nendheader\ntime\ta\n0\t1\n")
    assert main(["report", str(sto), "-o", str(tmp_path / "x.txt")]) == 2
    assert "does not end in .html" in capsys.readouterr().err


@pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium is not installed (Debian: apt-get install chromium)")
def test_the_embedded_playback_video_plays(tmp_path):
    """--video 1: the gait's first second rendered offscreen and embedded as an .mp4; Chromium loads it and plays it
    (the page's body then says data-video="loaded" and, after 0.2 s of playing, data-played="yes"). In a fresh
    process: MuJoCo picks its OpenGL back end when it is first imported."""
    import os
    import sys

    pytest.importorskip("imageio_ffmpeg", reason="the video extra (imageio-ffmpeg) is not installed")
    page = tmp_path / "video.html"
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL")}
    p = subprocess.run([sys.executable, "-m", "scone_py.cli", "report", str(GAIT / "init" / "H0918v3_RS2.par"),
                        "--scenario", str(GAIT / "H0918v3_RS2.scone"), "-o", str(page), "--video", "1",
                        "CmaOptimizer.SimulationObjective.max_duration=2"], capture_output=True, text=True, env=env,
                       timeout=600)
    if p.returncode != 0 and "cannot create an OpenGL context" in p.stderr:
        pytest.skip("no headless OpenGL (EGL or OSMesa) on this machine: " + p.stderr.strip().splitlines()[0])
    assert p.returncode == 0, p.stderr
    dom = _chromium(page.as_uri(), "--dump-dom", "--autoplay-policy=no-user-gesture-required")
    assert 'data-video="loaded"' in dom.stdout and 'data-played="yes"' in dom.stdout


@pytest.mark.skipif(not ORG.is_dir(), reason="the committed seed-001 ORG sweep folder is absent")
def test_a_study_page_links_each_runs_gait_page(tmp_path, capsys):
    """A study folder (sweep folders in it, here a copy of the committed ORG sweep): the page shows each sweep's runs;
    --pages writes each finished run's gait page and the runs table links to it. --watch on a finished
    optimisation writes the page once and returns."""
    study = tmp_path / "study"
    shutil.copytree(ORG, study / ORG.name)
    assert main(["report", str(study), "--pages", "-o", str(tmp_path / "study.html")]) == 0
    page = (tmp_path / "study.html").read_text()
    gait_page = study / ORG.name / "runs" / "seed1" / "report.html"
    assert gait_page.is_file() and "Joint angles, moments and powers" in gait_page.read_text()
    assert f'href="{ORG.name}/runs/seed1/report.html"' in page and "Study study" in page
    run = next((study / ORG.name / "runs" / "seed1" / "round1").glob("*/config.scone")).parent
    assert main(["report", str(run), "--watch", "-o", str(tmp_path / "watch.html")]) == 0
    assert (tmp_path / "watch.html").is_file() and "rewrote" not in capsys.readouterr().out
    if CHROMIUM is not None:
        _check_in_browser(tmp_path / "study.html", tmp_path)
