"""The commands that read and write files: analyze, render, view, export, convert, device-curve, examples and
reference. Simulations and file formats go through ``scone_py.api``."""
from __future__ import annotations

import json
import shutil
import sys
import time
from pathlib import Path

from scone_py import api
from scone_py.cli.common import recording, scenario_of
from scone_py.core.errors import SconeError
from scone_py.core.parfile import write_atomic
from scone_py.core.resources import data_path


def cmd_analyze(args) -> int:
    src = Path(args.input)
    if args.plots:
        check_plot_folder(Path(args.plots))
    channels = recording(src, args.scenario, args.overrides, args.mean)
    induced = [n for n in (args.induced or "").split(",") if n]
    no_model = ""
    try:
        result = api.analyze(channels, args.norms, scenario_of(src, args.scenario), args.overrides, induced)
    except SconeError as e:
        if src.suffix != ".sto" or e.loc is not None and e.loc.file == str(args.norms):
            raise
        if induced:
            raise SconeError("--induced needs the scenario's model", None, "pass --scenario") from None
        no_model = f"joint kinetics, energetics and features need the scenario ({e.message}); pass --scenario"
        result = api.analyze(channels, args.norms)
    if args.plots:
        result["plots"] = api.analysis_plots(result, channels, Path(args.plots), src.name, args.norms,
                                             args.device_curve)
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    if no_model:
        print(no_model)
        for what, why in result.get("not_computed", {}).items():
            print(f"  not computed: {what.replace('_', ' ')} ({why})")
    ex = result.get("excitations") or {}
    if ex:
        print("net excitation per stride [s]: " + ", ".join(f"{m} {v['net_excitation']:.3f}"
                                                           for m, v in sorted(ex.items())))
    g = result["gait"]
    if g.get("strides", 0) == 0:
        print("no complete strides found (ground reaction force channels leg*.grf_norm_y)")
    else:
        print(f"{g['strides']} strides: speed {g['speed']:.3f} m/s, stride length {g['stride_length']:.3f} m, "
              f"cadence {g['cadence']:.1f} steps/min, duty factor {g['duty_factor']:.3f}")
    for name, d in result["devices"].items():
        if "missing" in d:
            print(f"device {name}: {d['missing']}")
        else:
            print(f"device {name}: peak moment {d['peak_moment']:.3g} N m, peak power {d['peak_power']:.3g} W, work "
                  f"per stride +{d['positive_work']:.3g} / {d['negative_work']:.3g} J ({d['strides']} strides)")
    for name, c in result["curves"].items():
        if "missing" in c:
            print(f"{name}: missing {c['missing']}")
        else:
            print(f"{name}: r = {c['correlation']:.3f}, RMSE {c['rmse']:.3g} ({c['rmse_sd']:.2f} SD)")
    if "features" in result:
        cot = result["gait"].get("cost_of_transport")
        if cot is not None:
            print(f"cost of transport {cot:.3f} J/(kg m) gross, {result['gait']['net_cost_of_transport']:.3f} net "
                  f"(muscles only, no basal rate; {result['model']['mass']:.1f} kg)")
            shares = {m: v["cost_of_transport"] for m, v in result.get("muscles", {}).items()
                      if v.get("cost_of_transport") is not None}
            if shares:
                print("  per muscle [J/(kg m)]: " + ", ".join(f"{m} {v:.3f}" for m, v in shares.items()))
        for side, f in result["features"].items():
            shown = ", ".join(f"{k} {v:.3g}" for k, v in f.items() if isinstance(v, float))
            print(f"features {side}: {shown or 'none (no complete stride)'}")
        for dof, j in result["joints"].items():
            w = j["work_per_phase"]
            print(f"{dof}: peak moment {j['peak_moment']:.3g} N m, work per stride {j['net_work_per_stride']:.3g} J ("
                  + ", ".join(f"{p.replace('_', ' ')} +{v['positive']:.2g}/{v['negative']:.2g}" for p, v in w.items())
                  + ")")
    for path in result.get("plots", []):
        print(f"wrote {path}")
    if args.plots and not result.get("plots"):
        print(f"no plots written to {args.plots}: the recording has no complete strides with muscle channels, no "
              "devices, and no norms (--norms) or model (--scenario) to draw against")
    return 0


def check_plot_folder(folder: Path) -> None:
    """Refuse, before simulating, a --plots folder that is a file, cannot be created, or a missing plot extra."""
    import importlib.util

    if folder.exists() and not folder.is_dir():
        raise SconeError(f"--plots names a folder to write the figures into; '{folder}' is a file",
                         hint="give a folder (it is created if missing)")
    if importlib.util.find_spec("matplotlib") is None:
        raise SconeError("--plots needs matplotlib", hint='pip install "scone-py[plot]"')
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise SconeError(f"cannot create the folder '{folder}': {e.strerror}") from None


def playback_of(args):
    """The Replay of a .par (simulated first) or .sto on its scenario's model."""
    from scone_py.playback import Replay

    src = Path(args.input)
    channels = recording(src, args.scenario, args.overrides)
    return Replay(api.plant_model(scenario_of(src, args.scenario), args.overrides), channels)


def cmd_render(args) -> int:
    from scone_py.playback import check_video_output, frame_times, render_frames, write_video

    check_video_output(Path(args.output))  # before simulating: the folder, the format and its writer
    replay = playback_of(args)
    end = replay.duration if args.end is None else min(args.end, replay.duration)
    times = frame_times(args.start, end, args.fps)
    out = Path(args.output)
    from rich.progress import Progress

    with Progress(transient=True, disable=args.quiet) as bar:
        task = bar.add_task(f"rendering {len(times)} frames", total=len(times))
        frames = render_frames(replay, times, args.width, args.height,
                               progress=lambda k, n: bar.update(task, completed=k))
        count = write_video(out, frames, args.fps, (args.width, args.height))
    print(f"wrote {out}: {count} frames, {count / args.fps:.2f} s at {args.fps:g} fps")
    return 0


def cmd_view(args) -> int:
    from scone_py.playback import view

    view(playback_of(args), speed=args.speed)
    return 0


def _export_mean_par(src: Path, out: Path) -> None:
    """Write the search mean of a .par (its third column) into both the best and the mean column of another .par:
    the form in which a search mean is evaluated, analysed and shipped as a gait."""
    from dataclasses import replace

    from scone_py.core.parfile import read_par, write_par

    if src.suffix != ".par":
        raise SconeError(f"--mean-par reads a .par file, not '{src.name}'", hint="name the .par whose mean to write")
    if out.resolve() == src.resolve():
        raise SconeError(f"--mean-par would overwrite its input '{src}' and lose its best column",
                         hint="name another output file")
    entries = [replace(e, best=e.mean, loc=None) for e in read_par(src)]
    write_par(out, entries)
    print(f"wrote {out}: the search mean of {len(entries)} parameters as best and mean")


def cmd_export(args) -> int:
    src = Path(args.input)
    if not (args.mot or args.mean_par):
        raise SconeError("nothing to export", hint="give --mot FILE (coordinates) or --mean-par FILE (search mean)")
    if args.mean_par:
        _export_mean_par(src, Path(args.mean_par))
        if not args.mot:
            return 0
    channels = recording(src, args.scenario, args.overrides)
    rotational = None  # a .sto alone: OpenSim's naming tells the translations
    if src.suffix != ".sto":
        rotational = api.rotational_coordinates(scenario_of(src, args.scenario), args.overrides)
    out = api.write_mot(args.mot, channels, rotational, title=src.stem)
    print(f"wrote {out} ({len(channels['time'])} frames)")
    return 0


def cmd_convert(args) -> int:
    src = Path(args.model)
    xml, notes = api.convert_model(src, args.transition_velocity, args.joint_compliance)
    out = Path(args.output) if args.output else src.with_suffix(".xml")
    write_atomic(out, xml)
    for note in notes:
        print(f"note: {note}")
    print(f"wrote {out}")
    return 0


def cmd_device_curve(args) -> int:
    text, n_points = api.device_curve_csv(args.scenario, args.angles, args.velocities, device=args.device,
                                          overrides=args.overrides)
    if args.output:
        write_atomic(Path(args.output), text)
        print(f"wrote {args.output} ({n_points} points)")
    else:
        sys.stdout.write(text)
    return 0


def cmd_examples(args) -> int:
    src = data_path("scenarios")
    dest = Path(args.dir)
    if dest.exists() and any(dest.iterdir()) and not args.force:
        raise SconeError(f"'{dest}' exists and is not empty", hint="choose a new folder, or pass --force to "
                                                                    "overwrite files in it")
    shutil.copytree(src, dest, dirs_exist_ok=True, ignore=shutil.ignore_patterns("__pycache__"))
    files = sorted(p.relative_to(dest) for p in dest.rglob("*") if p.is_file())
    print(f"copied {len(files)} files to {dest}:")
    for f in files:
        print(f"  {f}")
    return 0


def cmd_reference(args) -> int:
    from scone_py.docs import reference_markdown

    text = reference_markdown()
    if args.output:
        write_atomic(args.output, text)
        print(f"wrote {args.output}")
    else:
        sys.stdout.write(text)
    return 0


def cmd_report(args) -> int:
    target = Path(args.target)
    if not target.exists():
        raise SconeError(f"{target} not found", None, "give a .par, a .sto, a results folder or a sweep folder")
    scenario = None
    if target.is_file() and target.suffix == ".par":
        scenario = scenario_of(target, args.scenario)
    elif target.is_file() and args.scenario:
        scenario = Path(args.scenario)
    out = Path(args.output) if args.output else (target / "report.html" if target.is_dir()
                                                 else target.with_name(target.name + ".html"))
    if out.suffix.lower() not in (".html", ".htm"):
        raise SconeError(f"the report is an HTML page: {out} does not end in .html", None, "pass -o NAME.html")
    if not out.parent.is_dir():
        raise SconeError(f"cannot write {out}: the folder {out.parent} does not exist", None,
                         "create the folder first, or pass -o in an existing folder")
    if args.watch and not (target / "history.txt").is_file():
        raise SconeError("--watch is for the results folder of an optimisation (a folder with history.txt)")
    if args.pages:
        _run_pages(target, args)
    video = _report_video(target, scenario, args) if args.video else None
    text = api.report(target, scenario, args.norms, args.overrides, video)
    write_atomic(out, text)
    print(f"wrote {out} ({len(text) / 1e6:.1f} MB)")
    while args.watch and not _run_stopped(target):
        seen = (target / "history.txt").stat().st_mtime_ns
        while (target / "history.txt").stat().st_mtime_ns == seen and not _run_stopped(target):
            time.sleep(2.0)
        write_atomic(out, api.report(target, scenario, args.norms, args.overrides))
        print(f"rewrote {out}: {sum(1 for _ in open(target / 'history.txt')) - 1} generation(s)")
    return 0


def _run_stopped(folder: Path) -> bool:
    """Whether an optimisation has ended: its log's last line says it stopped, or no process holds its lock."""
    from scone_py.api import results_folders

    log = folder / "optimization.log"
    last = log.read_text().strip().splitlines()[-1] if log.is_file() and log.read_text().strip() else ""
    if " stopped" in last or " interrupted" in last:
        return True
    found = [r for r in results_folders(folder.parent) if r.name == folder.name]
    return bool(found) and found[0].status != "running"


def _run_pages(target: Path, args) -> None:
    """Each finished run's gait page, for the runs table of a sweep or study page to link to."""
    sweeps = [target] if (target / "manifest.json").is_file() else sorted(p.parent for p in target.glob(
        "*/manifest.json"))
    if not sweeps:
        raise SconeError("--pages is for a sweep folder or a study folder")
    for sweep in sweeps:
        for summary in sorted(sweep.glob("runs/*/summary.json")):
            row = json.loads(summary.read_text())
            par = Path(row.get("par", ""))
            par = par if par.is_absolute() else (sweep.parent / par)
            if not par.is_file():
                par = sweep / "runs" / summary.parent.name / Path(row.get("par", "")).name
            config = par.parent / "config.scone"
            if not par.is_file() or not config.is_file():
                print(f"{summary.parent.name}: no .par to show ({row.get('par', '')})")
                continue
            page = summary.parent / "report.html"
            write_atomic(page, api.report(par, config, args.norms, args.overrides))
            print(f"wrote {page}")


def _report_video(target: Path, scenario, args) -> tuple[bytes, str]:
    """The playback of a report's gait as .mp4 bytes and a caption (rendered offscreen, as scone-py render)."""
    import tempfile

    from scone_py.playback import Replay, check_video_output, frame_times, render_frames, write_video

    if target.is_dir():
        raise SconeError("--video is for the page of a .par or a .sto", None, "leave --video out for a folder")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "playback.mp4"
        check_video_output(out)
        channels = recording(target, scenario, args.overrides)
        replay = Replay(api.plant_model(scenario_of(target, scenario), args.overrides), channels)
        end = min(float(args.video), replay.duration)
        fps = 25.0
        count = write_video(out, render_frames(replay, frame_times(0.0, end, fps), 640, 360), fps, (640, 360))
        return out.read_bytes(), f"the first {end:g} s, {count} frames at {fps:g} fps"
