"""Watching a result: offscreen video rendering (``scone-py render``) and interactive playback (``scone-py view``).

Both replay the recorded coordinates (the ``.sto`` channels, 100 Hz) on the scenario's MuJoCo model: a camera that
follows the pelvis from the side, muscles coloured from blue (inactive) to red (fully active), and the ground
reaction force of each leg drawn as an arrow from its centre of pressure (1 m per body weight). Rendering needs an
OpenGL back end without a display: MuJoCo's EGL or OSMesa, chosen automatically in that order from the libraries
installed (Debian packages ``libegl1`` or ``libosmesa6``), unless ``MUJOCO_GL`` is set. Videos are written as
``.gif`` (Pillow) or ``.mp4`` (imageio-ffmpeg): ``pip install "scone-py[video]"``.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

from scone_py.core.errors import SconeError

STATE_NAMES = {0: "EarlyStance", 1: "LateStance", 2: "Liftoff", 3: "Swing", 4: "Landing"}
#: ground reaction force arrow length [m per body weight]
GRF_SCALE = 1.0


def has_display() -> bool:
    return sys.platform != "linux" or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def choose_gl_backend() -> None:
    """Pick a headless OpenGL back end for MuJoCo when there is no display and the user chose none (call before
    mujoco is imported): EGL where its library is installed, else OSMesa where that is."""
    if "MUJOCO_GL" in os.environ or has_display():
        return
    from ctypes.util import find_library

    if find_library("EGL"):
        os.environ["MUJOCO_GL"] = "egl"
    elif find_library("OSMesa"):
        os.environ["MUJOCO_GL"] = "osmesa"


class Replay:
    """The recorded channels of one simulation mapped onto a MuJoCo model, frame by frame."""

    def __init__(self, mj, channels: dict[str, np.ndarray]):
        import mujoco

        self.mj = mj
        self.data = mujoco.MjData(mj)
        self.channels = channels
        self.time = np.asarray(channels["time"], dtype=float)
        self.joints = []
        for j in range(mj.njnt):
            name = mj.joint(j).name
            if name in channels:
                self.joints.append((int(mj.jnt_qposadr[j]), np.asarray(channels[name], dtype=float)))
        if not self.joints:
            raise SconeError("the recording has no coordinate of this model", hint="use the .sto (or .par) of a "
                             "simulation of this scenario")
        self.muscles = []
        for a in range(mj.nu):
            ch = channels.get(f"{mj.actuator(a).name}.activation")
            if ch is not None and mj.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_TENDON:
                self.muscles.append((int(mj.actuator_trnid[a, 0]), np.asarray(ch, dtype=float)))
        self.legs = sorted({k.split(".")[0] for k in channels if k.startswith("leg") and k.endswith(".grf_y")})
        self.pelvis = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, "pelvis")

    @property
    def duration(self) -> float:
        return float(self.time[-1]) if self.time.size else 0.0

    def _at(self, values: np.ndarray, t: float) -> float:
        return float(np.interp(t, self.time, values))

    def set_time(self, t: float) -> None:
        """Pose, muscle colours and kinematics at time t [s] (channels interpolated linearly)."""
        import mujoco

        for adr, values in self.joints:
            self.data.qpos[adr] = self._at(values, t)
        for tendon, act in self.muscles:
            a = min(max(self._at(act, t), 0.0), 1.0)
            self.mj.tendon_rgba[tendon] = (a, 0.15, 1.0 - a, 1.0)
        mujoco.mj_forward(self.mj, self.data)

    def leg_states(self, t: float) -> str:
        parts = []
        for leg in self.legs:
            ch = self.channels.get(f"{leg}.state")
            if ch is not None and ch.size:
                k = int(np.searchsorted(self.time, t, side="right")) - 1
                parts.append(f"{leg.split('_')[-1]}: {STATE_NAMES.get(int(ch[max(k, 0)]), '-')}")
        return "  ".join(parts)

    def add_grf_arrows(self, scene, t: float) -> None:
        """Ground reaction force arrows of the legs into an MjvScene."""
        import mujoco

        for leg in self.legs:
            fx, fy = self._at(self.channels[f"{leg}.grf_x"], t), self._at(self.channels[f"{leg}.grf_y"], t)
            bw = self._at(self.channels[f"{leg}.grf_norm_y"], t)
            if bw <= 0.01 or scene.ngeom >= scene.maxgeom:
                continue
            scale = GRF_SCALE * bw / fy if fy else 0.0
            cz = self.channels.get(f"{leg}.cop_z")  # a 3D recording's; a planar one draws the legs 0.1 m apart
            cop = np.array([self._at(self.channels[f"{leg}.cop_x"], t), 0.0,
                            self._at(cz, t) if cz is not None else (0.1 if leg.endswith("_r") else -0.1)])
            fz = self._at(self.channels[f"{leg}.grf_z"], t) if f"{leg}.grf_z" in self.channels else 0.0
            geom = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), np.eye(3).ravel(),
                                np.array([0.1, 0.8, 0.1, 1.0], dtype=np.float32))
            mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_ARROW, 0.015, cop,
                                 cop + np.array([fx * scale, fy * scale, fz * scale]))
            scene.ngeom += 1

    def camera(self):
        """A side view (from the right) following the pelvis (forward, and sideways for a 3D model)."""
        import mujoco

        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = [self.data.xpos[self.pelvis, 0], 0.9, self.data.xpos[self.pelvis, 2]]
        cam.distance, cam.azimuth, cam.elevation = 3.2, 90.0, -89.9
        return cam


def frame_times(start: float, end: float, fps: float) -> np.ndarray:
    """The times of the frames of a video from start to end [s] at fps frames per second."""
    n = int(round((end - start) * fps))
    if n <= 0:
        raise SconeError(f"nothing to render between {start:g} and {end:g} s", hint="check --start and --end")
    return start + np.arange(n) / fps


def render_frames(replay: Replay, times: np.ndarray, width: int, height: int, progress=None):
    """Yield one RGB frame (height, width, 3) per time, with the time and gait states written in."""
    import mujoco
    from PIL import Image, ImageDraw

    try:
        renderer = mujoco.Renderer(replay.mj, height, width)
    except Exception as e:  # no OpenGL context: EGL / OSMesa missing
        raise SconeError(f"cannot create an OpenGL context for rendering ({type(e).__name__}: {e})",
                         hint="install EGL (libegl1) or OSMesa (libosmesa6, then set MUJOCO_GL=osmesa); a machine "
                         "with a display renders with MUJOCO_GL=glfw") from None
    try:
        for k, t in enumerate(times):
            replay.set_time(t)
            renderer.update_scene(replay.data, camera=replay.camera())
            replay.add_grf_arrows(renderer.scene, t)
            img = Image.fromarray(renderer.render())
            ImageDraw.Draw(img).text((8, 6), f"t = {t:.2f} s   {replay.leg_states(t)}", fill=(255, 255, 255))
            if progress is not None:
                progress(k + 1, len(times))
            yield np.asarray(img)
    finally:
        renderer.close()


def check_video_output(path: Path) -> None:
    """Refuse, before anything is rendered, a video file that could not be written: an unknown format, a missing
    folder, or a missing writer (Pillow for .gif, imageio-ffmpeg for .mp4: the ``video`` extra)."""
    import importlib.util

    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise SconeError(f"unknown video format '{path.suffix}'", hint="write FILE.mp4 or FILE.gif")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise SconeError(f"cannot write '{path}': there is no folder '{folder}'", hint="create it first")
    module, name = ("PIL", "Pillow") if suffix == ".gif" else ("imageio_ffmpeg", "imageio-ffmpeg")
    if importlib.util.find_spec(module) is None:
        raise SconeError(f"writing {suffix} needs {name}", hint='pip install "scone-py[video]"'
                         + (", or write a .gif" if suffix == ".mp4" else ", or write an .mp4"))


def write_video(path: Path, frames, fps: float, size: tuple[int, int]) -> int:
    """Write frames to a .gif (Pillow) or .mp4 (imageio-ffmpeg); returns the number of frames."""
    suffix = path.suffix.lower()
    tmp = path.with_name(path.name + ".tmp" + path.suffix)
    count = 0
    if suffix == ".gif":
        from PIL import Image

        images = [Image.fromarray(f) for f in frames]
        count = len(images)
        images[0].save(tmp, save_all=True, append_images=images[1:], duration=1000.0 / fps, loop=0)
    elif suffix == ".mp4":
        try:
            import imageio_ffmpeg
        except ImportError:
            raise SconeError("writing .mp4 needs imageio-ffmpeg", hint='pip install "scone-py[video]", or write a '
                             ".gif") from None
        writer = imageio_ffmpeg.write_frames(str(tmp), size, fps=fps, quality=7, macro_block_size=1,
                                             output_params=["-loglevel", "error"])
        writer.send(None)
        for f in frames:
            writer.send(np.ascontiguousarray(f))
            count += 1
        writer.close()
    else:
        raise SconeError(f"unknown video format '{path.suffix}'", hint="write FILE.mp4 or FILE.gif")
    os.replace(tmp, path)
    return count


def view(replay: Replay, speed: float = 1.0) -> None:
    """Interactive playback in MuJoCo's viewer: space pauses, R restarts, + and - change the speed."""
    import time

    if not has_display():
        raise SconeError("no display available for scone-py view",
                         hint="run it on a machine with a screen, or write a video with scone-py render -o FILE.mp4")
    import mujoco.viewer

    state = {"t": 0.0, "paused": False, "speed": speed}

    def key(code):
        if code == ord(" "):
            state["paused"] = not state["paused"]
        elif code in (ord("R"), ord("r")):
            state["t"] = 0.0
        elif code in (ord("+"), ord("=")):
            state["speed"] *= 2
        elif code == ord("-"):
            state["speed"] /= 2

    with mujoco.viewer.launch_passive(replay.mj, replay.data, key_callback=key) as v:
        last = time.perf_counter()
        while v.is_running():
            now = time.perf_counter()
            if not state["paused"]:
                state["t"] = min(state["t"] + (now - last) * state["speed"], replay.duration)
            last = now
            replay.set_time(state["t"])
            cam = replay.camera()
            v.cam.lookat[:] = cam.lookat
            v.user_scn.ngeom = 0
            replay.add_grf_arrows(v.user_scn, state["t"])
            v.sync()
            time.sleep(1 / 60)
