"""scone-py render (offscreen video of a shipped gait) and scone-py view's message without a display."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from tests.conftest import REPO

GAIT = REPO / "scenarios" / "gait"
ARGS = [str(GAIT / "init" / "H0918v3_RS2.par"), "--scenario", str(GAIT / "H0918v3_RS2.scone"),
        "CmaOptimizer.SimulationObjective.max_duration=2.5"]


def render(tmp_path, name, *extra):
    """Run scone-py render in a fresh process (MuJoCo picks its OpenGL back end when it is first imported)."""
    out = tmp_path / name
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL")}
    p = subprocess.run([sys.executable, "-m", "scone_py.cli", "render", *ARGS, "-o", str(out), "--end", "2",
                        "--fps", "25", "--width", "320", "--height", "180", "-q", *extra],
                       capture_output=True, text=True, env=env, cwd=tmp_path)
    if p.returncode != 0 and "cannot create an OpenGL context" in p.stderr:
        pytest.skip("no headless OpenGL (EGL or OSMesa) on this machine: " + p.stderr.strip().splitlines()[0])
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr
    return out


def check_frames(frames):
    """50 frames for 2 s at 25 fps, the model moves between frames, and it is visible: above the ground the
    background is black, the body bright."""
    assert len(frames) == 50
    assert np.abs(frames[0].astype(float) - frames[25].astype(float)).mean() > 0.5
    sky = frames[10][: frames[10].shape[0] // 2]  # the upper half: background, torso and head
    bright = (sky.astype(float).mean(axis=2) > 100).sum()
    assert bright > 200 and (sky.astype(float).mean(axis=2) < 10).mean() > 0.6


def test_render_gif(tmp_path):
    from PIL import Image

    out = render(tmp_path, "gait.gif")
    im = Image.open(out)
    assert im.n_frames == 50 and im.info["duration"] == 40  # 50 x 40 ms = 2 s
    frames = []
    for k in range(im.n_frames):
        im.seek(k)
        frames.append(np.asarray(im.convert("RGB")))
    check_frames(frames)


def test_render_mp4(tmp_path):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg", reason="the video extra is not installed")
    out = render(tmp_path, "gait.mp4")
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    assert meta["fps"] == pytest.approx(25) and tuple(meta["size"]) == (320, 180)
    frames = [np.frombuffer(f, dtype=np.uint8).reshape(180, 320, 3) for f in reader]
    assert meta["duration"] == pytest.approx(2.0, abs=0.05)
    check_frames(frames)


def test_view_without_a_display_says_so(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    p = subprocess.run([sys.executable, "-m", "scone_py.cli", "view", *ARGS], capture_output=True, text=True,
                       env=env, cwd=tmp_path)
    assert p.returncode == 2 and "no display available" in p.stderr and "Traceback" not in p.stderr


def test_bad_video_format_is_a_clear_error(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL")}
    p = subprocess.run([sys.executable, "-m", "scone_py.cli", "render", *ARGS, "-o", str(tmp_path / "x.avi"),
                        "--end", "0.1", "-q"], capture_output=True, text=True, env=env, cwd=tmp_path)
    if "cannot create an OpenGL context" in p.stderr:
        pytest.skip("no headless OpenGL on this machine")
    assert p.returncode == 2 and "unknown video format '.avi'" in p.stderr


def test_view_loop_with_a_stand_in_viewer(monkeypatch):
    """view() on a display: the loop poses the model at the playback time, follows the pelvis, draws the GRF arrows
    into the viewer's scene, and its keys pause, restart and change the speed (MuJoCo's viewer replaced by a stand-in
    that runs a few frames)."""
    import mujoco
    import mujoco.viewer

    import scone_py
    from scone_py import playback
    from scone_py.plant.compile import compile_model
    from scone_py.scenario.load import load_scenario

    sc = load_scenario(GAIT / "H0918v3_RS2.scone", overrides=["CmaOptimizer.SimulationObjective.max_duration=1"])
    ev = scone_py.evaluate(sc, par=GAIT / "init" / "H0918v3_RS2.par")
    replay = playback.Replay(compile_model(sc.model)[0].mj, ev.channels)

    class StandIn:
        def __init__(self, model, data, key_callback):
            self.key, self.frames, self.cam = key_callback, 0, mujoco.MjvCamera()
            self.user_scn = mujoco.MjvScene(model, maxgeom=100)
            self.arrows = []

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def is_running(self):
            return self.frames < 12

        def sync(self):
            self.frames += 1
            self.arrows.append(self.user_scn.ngeom)
            if self.frames == 4:
                self.key(ord(" "))  # pause
            if self.frames == 8:
                self.key(ord("R"))  # restart
                self.key(ord("+"))  # and double the speed

    stand_in = {}
    monkeypatch.setattr(playback, "has_display", lambda: True)
    monkeypatch.setattr(mujoco.viewer, "launch_passive",
                        lambda m, d, key_callback: stand_in.setdefault("v", StandIn(m, d, key_callback)))
    times = []
    real_set_time = replay.set_time
    monkeypatch.setattr(replay, "set_time", lambda t: (times.append(t), real_set_time(t)))
    playback.view(replay)
    v = stand_in["v"]
    assert len(times) == 12 and times[0] >= 0.0
    assert times[3] == times[4] == times[6]  # paused after the 4th frame (time held)
    assert times[8] < times[7]  # restarted
    assert v.cam.lookat[0] == pytest.approx(replay.data.xpos[replay.pelvis, 0])  # following the pelvis
    assert max(v.arrows) >= 1  # a loaded leg's GRF arrow
