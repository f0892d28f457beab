"""The ``scone-py`` command line.

``scone-py check SCENARIO`` parses, resolves and builds a scenario and prints its components and free parameters;
``scone-py examples DIR`` copies the shipped scenarios out for editing; ``scone-py reference`` writes the block
reference. Mistakes in the input are reported with file, line and column and a non-zero exit, never a traceback.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import traceback
from pathlib import Path

from scone_py.core.errors import SconeError
from scone_py.core.version import __version__

EXIT_USER_ERROR = 2
EXIT_INTERNAL = 3


def _console(stderr: bool = False):
    from rich.console import Console

    con = Console(stderr=stderr, highlight=False)
    if not con.is_terminal:
        con = Console(stderr=stderr, highlight=False, width=200)
    return con


def _fmt(x: float) -> str:
    return "%.8g" % x


def cmd_check(args) -> int:
    from scone_py.core.parfile import read_par
    from scone_py.scenario.init import values_from_par
    from scone_py.scenario.load import load_scenario

    sc = load_scenario(args.scenario, overrides=args.overrides, lenient=args.lenient)
    par_report = None
    if args.par:
        entries = read_par(args.par)
        vals = values_from_par(sc.params, entries, str(args.par), strict=args.strict)
        sc.warnings.extend(vals.warnings(str(args.par)))
        par_report = {"file": str(args.par), "unknown": vals.unknown, "missing": vals.missing}
    if args.json:
        out = {
            "scenario": str(sc.file),
            "parameters": sc.parameter_table(),
            "components": [c.tree() for c in sc.components],
            "warnings": [w.as_dict() for w in sc.warnings],
            "included_files": [str(p) for p in sc.included_files],
        }
        if par_report is not None:
            out["par"] = par_report
        print(json.dumps(out, indent=2))
        return 0
    _print_check(sc, par_report)
    return 0


def _print_check(sc, par_report) -> None:
    from rich.table import Table
    from rich.tree import Tree

    con = _console()
    con.print(f"[bold]{sc.file.name}[/bold]  ({sc.file})")
    tree = Tree("components")

    def add(branch, comp):
        label = comp.label.replace("[", "\\[")
        if not comp.runnable:
            label += " [dim]\u2020[/dim]"
        sub = branch.add(label)
        for c in comp.children:
            add(sub, c)

    for c in sc.components:
        add(tree, c)
    con.print(tree)
    if sc.not_runnable():
        con.print("[dim]\u2020 declared, not yet runnable in this version of scone-py[/dim]")
    table = Table(title=f"{len(sc.params)} free parameters (creation order = .par order)")
    for col in ("#", "name", "mean", "std", "min", "max"):
        table.add_column(col, justify="right" if col != "name" else "left")
    for i, p in enumerate(sc.params, start=1):
        table.add_row(str(i), p.name, _fmt(p.mean), _fmt(p.std), _fmt(p.min), _fmt(p.max))
    con.print(table)
    if par_report is not None:
        con.print(f"{par_report['file']}: {len(par_report['unknown'])} unknown, "
                  f"{len(par_report['missing'])} missing parameter name(s)")
    for w in sc.warnings:
        con.print(f"[yellow]warning[/yellow]: {w}", markup=True)
    con.print(f"[green]ok[/green]: {sc.file.name} builds ({len(sc.warnings)} warning(s))")


def _sigterm_as_interrupt() -> None:
    """A batch scheduler's SIGTERM stops an optimisation as Ctrl-C does (state saved, --resume named)."""
    import signal

    def handler(signum, frame):
        raise KeyboardInterrupt

    try:
        signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread (an embedding application): leave signals alone
        pass


def cmd_optimize(args) -> int:
    from scone_py.optim.run import optimize

    _sigterm_as_interrupt()

    if args.quiet:  # only the scenario's warnings, on stderr
        result = optimize(args.scenario, overrides=args.overrides, output_root=args.results, jobs=args.jobs,
                          resume=args.resume,
                          log=lambda msg: print(msg, file=sys.stderr) if msg.startswith("warning: ") else None)
    elif sys.stdout.isatty():
        result = _optimize_with_progress_bar(args, optimize)
    else:
        result = optimize(args.scenario, overrides=args.overrides, output_root=args.results, jobs=args.jobs,
                          resume=args.resume, log=lambda msg: print(msg, flush=True))
    print(f"results: {result.folder}")
    if result.error:
        print(f"error: {result.stop_reason}", file=sys.stderr)
        return 1
    return 130 if result.stop_reason == "interrupted" else 0


def _optimize_with_progress_bar(args, optimize):
    """optimize() with a rich progress bar: generation, best, median, evaluations per second, elapsed, estimate."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    columns = (TextColumn("gen {task.completed:.0f}"), BarColumn(), TextColumn("{task.fields[info]}"),
               TimeElapsedColumn(), TimeRemainingColumn())
    with Progress(*columns, console=_console()) as progress:
        task = progress.add_task("optimize", total=None, info="starting")

        def on_generation(info):
            total = info["max_generations"] if info["max_generations"] < 10 ** 5 else None
            progress.update(task, completed=info["generation"] + 1, total=total,
                            info=f"best {info['all_time_best']:.4f} (gen {info['best']:.4f}, median "
                                 f"{info['median']:.4f}) {info['evaluations_per_second']:.1f} eval/s")

        return optimize(args.scenario, overrides=args.overrides, output_root=args.results, jobs=args.jobs,
                        resume=args.resume, log=lambda msg: progress.console.print(msg, markup=False, highlight=False),
                        on_generation=on_generation)


def find_scenario_for(par: Path) -> Path:
    """SCONE's FindScenario: the .scone of the same name, else config.scone in the .par's folder."""
    same = par.with_suffix(".scone")
    if same.is_file():
        return same
    config = par.parent / "config.scone"
    if config.is_file():
        return config
    raise SconeError(f"cannot find the scenario of {par.name}", None,
                     f"looked for {same.name} and config.scone in {par.parent}; pass --scenario FILE")


def cmd_evaluate_all(args) -> int:
    """scone-py evaluate FOLDER --all: every .par of a results folder, in file order."""
    from scone_py.analysis.storage import write_sto
    from scone_py.api import evaluate

    folder = Path(args.par)
    pars = sorted(folder.glob("*.par"))
    if not pars:
        raise SconeError(f"no .par files in {folder}")
    scenario = Path(args.scenario) if args.scenario else find_scenario_for(pars[0])
    out_dir = Path(args.results) if args.results else folder
    rows, failed = [], 0
    for par in pars:
        ev = evaluate(scenario, par=par, overrides=args.overrides, strict=args.strict, use_mean=args.mean)
        sto = write_sto(out_dir / (par.name + ".sto"), ev.channels, f"{folder.name}/{par.stem}")
        failed += ev.error is not None
        rows.append(dict(ev.as_json(), par=str(par), sto=str(sto)))
        if not args.json:
            print(f"{par.name}: fitness {ev.fitness:.8g}; {ev.sim_time:.3f} s{' (fell)' if ev.fell else ''}, "
                  f"{ev.speed:.3f} m/s" + (f"; error: {ev.error}" if ev.error else ""))
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        print(f"evaluated {len(pars)} .par files of {folder}; .sto files in {out_dir}")
    return 1 if failed else 0


def cmd_noise_trials(args, scenario: Path, par: Path) -> int:
    """scone-py evaluate PAR --noise-trials N: does the gait survive parameter noise? N simulations of the .par's
    values with every parameter but the initial-state offsets times (1 + noise N(0, 1)), trial k seeded
    first_seed + k (``simulation.noise_trials``), without the objective's own robustness copies."""
    from scone_py.scenario.init import par_point
    from scone_py.scenario.load import load_scenario
    from scone_py.simulation.batch import BatchSimulation, noise_trials

    sc = load_scenario(scenario, overrides=args.overrides)
    base = par_point(sc.params, par, args.strict, args.mean)
    values = noise_trials(sc, base, args.noise_trials, args.noise, args.first_seed)
    sim = BatchSimulation(scenario, values, nthread=args.jobs or os.cpu_count() or 1, overrides=args.overrides,
                          copies=False)
    sim.run()
    end = [float(t) for t in sim.end_time]
    full = sum(t >= sim.max_duration - 1e-9 for t in end)
    report = {"par": str(par), "trials": len(end), "noise": args.noise, "first_seed": args.first_seed,
              "duration": sim.max_duration, "full_duration": int(full), "end_times": end}
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(f"{full} of {len(end)} trials with {args.noise:g} relative parameter noise (seeds {args.first_seed}-"
              f"{args.first_seed + len(end) - 1}) simulated the full {sim.max_duration:g} s; end times [s]: "
              + " ".join(f"{t:.2f}" for t in end))
    return 0


def cmd_evaluate(args) -> int:
    from scone_py.analysis.storage import write_sto
    from scone_py.api import evaluate

    if Path(args.par).is_dir():
        if not args.all:
            raise SconeError(f"'{args.par}' is a folder", hint="add --all to evaluate every .par in it, or name "
                             "one .par file")
        if args.noise_trials:
            raise SconeError("--noise-trials checks one .par file, not a folder", hint="name one .par file")
        return cmd_evaluate_all(args)
    par = Path(args.par)
    scenario = Path(args.scenario) if args.scenario else find_scenario_for(par)
    if args.noise_trials:
        return cmd_noise_trials(args, scenario, par)
    ev = evaluate(scenario, par=par, overrides=args.overrides, strict=args.strict, use_mean=args.mean)
    for w in ev.warnings:
        print(f"warning: {w}", file=sys.stderr)
    out_dir = Path(args.results) if args.results else par.parent
    sto = out_dir / (par.name + ".sto")
    title = f"{par.parent.name}/{par.stem}"
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        write_sto(sto, ev.channels, title)
        where = f"wrote {sto}"
    except OSError:
        import tempfile

        sto = Path(tempfile.gettempdir()) / (par.name + ".sto")
        write_sto(sto, ev.channels, title)
        where = f"{out_dir} is not writable; wrote {sto} (use -r DIR to choose)"
    if args.json:
        print(json.dumps(dict(ev.as_json(), sto=str(sto)), indent=2))
        return 1 if ev.error else 0

    def show(name, node, depth=0):
        print("  " * depth + f"{name}: {node['weighted']:.6g} (raw {node['raw']:.6g})")
        for k, c in node["children"].items():
            show(k, c, depth + 1)

    for name, node in ev.measures.items():
        show(name, node)
    if ev.error:
        print(f"error: {ev.error}", file=sys.stderr)
    print(f"fitness {ev.fitness:.8g}; simulated {ev.sim_time:.3f} s in {ev.wall_time:.2f} s "
          f"({ev.sim_time / max(ev.wall_time, 1e-9):.1f}x real time); {'fell; ' if ev.fell else ''}"
          f"distance {ev.distance:.3f} m, speed {ev.speed:.3f} m/s")
    print(where)
    return 1 if ev.error else 0


def cmd_analyze(args) -> int:
    from scone_py.analysis.report import analyze

    src = Path(args.input)
    channels = _recording(src, args.scenario, args.overrides, args.mean)
    norms = []
    if args.norms:
        from scone_py.analysis.norms import load_norms

        norms = load_norms(args.norms)
    info, no_model = None, ""
    try:
        from scone_py.analysis.inverse_dynamics import model_info

        info = model_info(_scenario_of(src, args.scenario), args.overrides)
    except SconeError as e:
        if src.suffix != ".sto":
            raise
        no_model = f"joint kinetics, energetics and features need the scenario ({e.message}); pass --scenario"
    induced = [n for n in (args.induced or "").split(",") if n]
    if induced and info is None:
        raise SconeError("--induced needs the scenario's model", None, "pass --scenario")
    result = analyze(channels, norms, info, induced)
    if args.plots:
        result["plots"] = _analysis_plots(result, channels, norms, info, Path(args.plots), src.name,
                                          args.device_curve)
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    if no_model:
        print(no_model)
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
                  f"(muscles only, no basal rate; {info.mass:.1f} kg)")
        for side, f in result["features"].items():
            shown = ", ".join(f"{k} {v:.3g}" for k, v in f.items() if isinstance(v, float))
            print(f"features {side}: {shown}")
        for dof, j in result["joints"].items():
            w = j["work_per_phase"]
            print(f"{dof}: peak moment {j['peak_moment']:.3g} N m, work per stride {j['net_work_per_stride']:.3g} J ("
                  + ", ".join(f"{p.replace('_', ' ')} +{v['positive']:.2g}/{v['negative']:.2g}" for p, v in w.items())
                  + ")")
    for path in result.get("plots", []):
        print(f"wrote {path}")
    return 0


def _analysis_plots(result, channels, norms, info, folder: Path, name: str, device_curve) -> list[str]:
    """Every figure the analysis can draw: norm curves, joint curves, muscle energy, device loops."""
    from scone_py.analysis import plots

    out = []
    if norms:
        out.append(plots.gait_curves(result, norms, folder / f"{name}.gait.png", name))
    if result.get("joints"):
        out.append(plots.joint_curves(result, folder / f"{name}.joints.png", info.mass, norms, name))
    if result.get("muscles"):
        out.append(plots.muscle_energy(result, folder / f"{name}.muscle_energy.png", name))
    if result.get("devices"):
        out.append(plots.device_loops(channels, folder / f"{name}.devices.png", device_curve, name))
    return [str(p) for p in out]


def _scenario_of(src: Path, scenario_arg) -> Path:
    """The scenario of a .par, or of a .sto that evaluate wrote beside its .par (X.par.sto)."""
    if scenario_arg:
        return Path(scenario_arg)
    if src.name.endswith(".par.sto"):
        return find_scenario_for(src.with_suffix(""))
    return find_scenario_for(src)


def _recording(src: Path, scenario_arg, overrides, use_mean: bool = False) -> dict:
    """The channels of a .sto, or of a .par simulated on its scenario."""
    if src.suffix == ".sto":
        from scone_py.analysis.storage import read_sto

        if not src.is_file():
            raise SconeError(f"{src} not found")
        return read_sto(src)
    from scone_py.api import evaluate

    return evaluate(_scenario_of(src, scenario_arg), par=src, overrides=overrides, use_mean=use_mean).channels


def _plant_model(src: Path, scenario_arg, overrides):
    """The MuJoCo model of the scenario of a .par or .sto."""
    from scone_py.plant.compile import compile_model
    from scone_py.scenario.load import load_scenario

    return compile_model(load_scenario(_scenario_of(src, scenario_arg), overrides=overrides).model)[0].mj


def cmd_sweep(args) -> int:
    from scone_py.studies.sweep import load_spec, run_sweep

    spec = load_spec(args.spec)
    log = (lambda m: None) if args.json else print
    try:
        out = run_sweep(spec, args.output, args.backend, args.cores, args.address, log)
    except KeyboardInterrupt:
        print("interrupted; run the same command again to continue (finished runs are kept, interrupted rounds "
              "resume)")
        return 130
    if args.json:
        print(json.dumps({k: (str(v) if isinstance(v, Path) else v) for k, v in out.items()}, indent=2))
    else:
        print(f"{out['finished']} of {out['runs']} runs finished; summary {out['summary']}")
        for f in out["fits"]:
            if f.get("error"):
                print(f"fit {f['y']} ~ {f['x']}: {f['error']}")
                continue
            extra = f", optimum {f['x']} = {f['optimum']:.4g}" if f.get("optimum") is not None else ""
            extra += f", slope {f['slope']:.4g}" if "slope" in f else ""
            if "reaches_target_at" in f:
                at = ", ".join(f"{x:.4g}" for x in f["reaches_target_at"]) or "no x in range"
                extra += f", reaches {f['target']:g} at {at}"
            print(f"fit {f['y']} ~ {f['x']} (degree {f['degree']}, {f['use']} runs): R^2 = {f['r2']:.3f}{extra}")
        for p in out["plots"]:
            print(f"wrote {p}")
    for run, message in out["failed"]:
        print(f"run {run} failed: {message}", file=sys.stderr)
    return 1 if out["failed"] else 0


def cmd_results(args) -> int:
    from scone_py.optim.results import scan

    root = Path(args.root)
    if not root.is_dir():
        raise SconeError(f"'{root}' is not a folder", hint="give the results root (scone-py optimize -r ROOT)")
    folders = scan(root)
    if args.plot:
        from scone_py.analysis.plots import optimization_history

        paths = [root] if (root / "history.txt").is_file() else [root / f.folder for f in folders]
        if not paths:
            raise SconeError(f"no results folders in {root} to plot")
        out = optimization_history(paths, args.plot, str(root))
        if not args.json:
            print(f"wrote {out}")
    if args.json:
        print(json.dumps([f.as_dict() for f in folders], indent=2))
        return 0
    if not folders:
        print(f"no results folders in {root}")
        return 0
    con = _console()
    from rich.table import Table

    table = Table(title=f"results in {root}")
    for col in ("folder", "scenario", "generations", "best fitness", "last improvement", "status"):
        table.add_column(col)
    for f in folders:
        best = "" if f.best_fitness is None else _fmt(f.best_fitness)
        improved = "" if f.best_generation is None else f"generation {f.best_generation}"
        table.add_row(f.folder, f.scenario, str(f.generations), best, improved,
                      f.status + (f" ({f.reason})" if f.reason else ""))
    con.print(table)
    return 0


def _playback(args):
    """The Replay of a .par (simulated first) or .sto on its scenario's model."""
    from scone_py.playback import Replay

    src = Path(args.input)
    channels = _recording(src, args.scenario, args.overrides)
    return Replay(_plant_model(src, args.scenario, args.overrides), channels)


def cmd_render(args) -> int:
    from scone_py.playback import frame_times, render_frames, write_video

    replay = _playback(args)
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

    view(_playback(args), speed=args.speed)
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
    from scone_py.analysis.motion import write_mot

    src = Path(args.input)
    if not (args.mot or args.mean_par):
        raise SconeError("nothing to export", hint="give --mot FILE (coordinates) or --mean-par FILE (search mean)")
    if args.mean_par:
        _export_mean_par(src, Path(args.mean_par))
        if not args.mot:
            return 0
    channels = _recording(src, args.scenario, args.overrides)
    rotational = None  # a .sto alone: OpenSim's naming tells the translations
    if src.suffix != ".sto":
        import mujoco

        mj = _plant_model(src, args.scenario, args.overrides)
        rotational = {mj.joint(i).name: mj.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE for i in range(mj.njnt)}
    out = write_mot(args.mot, channels, rotational, title=src.stem)
    print(f"wrote {out} ({len(channels['time'])} frames)")
    return 0


def cmd_convert(args) -> int:
    from scone_py.core.parfile import write_atomic
    from scone_py.model.hfd import hfd_to_mjcf

    src = Path(args.model)
    if not src.is_file():
        raise SconeError(f"cannot find model file '{src}'")
    ext = src.suffix.lower()
    if ext not in (".hfd", ".osim"):
        raise SconeError(f"scone-py converts Hyfydy .hfd and OpenSim .osim models, not '{src.suffix}'")
    out = Path(args.output) if args.output else src.with_suffix(".xml")
    if ext == ".hfd":
        xml, notes = hfd_to_mjcf(src, args.transition_velocity), []
    else:
        from scone_py.model.osim import osim_to_mjcf

        xml, notes = osim_to_mjcf(src)
    write_atomic(out, xml)
    for note in notes:
        print(f"note: {note}")
    print(f"wrote {out}")
    return 0


def cmd_device_curve(args) -> int:
    from scone_py.analysis.device_curve import device_curve, format_csv, parse_grid
    from scone_py.core.parfile import write_atomic

    points = device_curve(args.scenario, parse_grid(args.angles, "angle"), parse_grid(args.velocities, "velocity"),
                          device=args.device, overrides=args.overrides)
    text = format_csv(points)
    if args.output:
        write_atomic(Path(args.output), text)
        print(f"wrote {args.output} ({len(points)} points)")
    else:
        sys.stdout.write(text)
    return 0


def cmd_examples(args) -> int:
    from scone_py.core.resources import data_path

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
        from scone_py.core.parfile import write_atomic

        write_atomic(args.output, text)
        print(f"wrote {args.output}")
    else:
        sys.stdout.write(text)
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="scone-py", description="Predictive gait simulation in SCONE's scenario "
                                 "format, on MuJoCo.")
    ap.add_argument("--version", action="version", version=f"scone-py {__version__}")
    ap.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("check", help="parse and build a scenario; list its components and free parameters")
    p.add_argument("scenario", help=".scone file (or any file of scone-py blocks)")
    p.add_argument("overrides", nargs="*", metavar="key.path=value", help="override scenario properties")
    p.add_argument("--json", action="store_true", help="print parameters, components and warnings as JSON")
    p.add_argument("--lenient", action="store_true", help="unknown keys are warnings (as in SCONE), not errors")
    p.add_argument("--par", metavar="FILE", help="also check that this .par file fits the scenario")
    p.add_argument("--strict", action="store_true", help="with --par: a misfit is an error")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("optimize", help="optimise a scenario with CMA-ES into a SCONE-style results folder")
    p.add_argument("scenario", nargs="?", help=".scone file")
    p.add_argument("overrides", nargs="*", metavar="key.path=value", help="override scenario properties")
    p.add_argument("-r", "--results", metavar="DIR", help="results root folder (default: ./results)")
    p.add_argument("-j", "--jobs", type=int, default=0, help="threads for the batched simulations (0: all cores)")
    p.add_argument("--resume", metavar="FOLDER", help="continue an interrupted optimisation in its folder")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    p.set_defaults(func=cmd_optimize)

    p = sub.add_parser("evaluate", help="simulate a .par file (or with --all every .par of a folder) and report")
    p.add_argument("par", help=".par file, or a results folder with --all")
    p.add_argument("overrides", nargs="*", metavar="key.path=value", help="override scenario properties")
    p.add_argument("--scenario", help="scenario file (default: same name .scone, or config.scone beside the .par)")
    p.add_argument("-r", "--results", metavar="DIR", help="where to write the .sto (default: beside the .par)")
    p.add_argument("--strict", action="store_true", help="a .par that does not fit the scenario is an error")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--all", action="store_true", help="PAR is a results folder: evaluate every .par in it")
    p.add_argument("--noise-trials", type=int, default=0, metavar="N",
                   help="robustness check: simulate N copies with every parameter but the initial-state offsets "
                        "times (1 + NOISE N(0,1)) and report how many last the full duration")
    p.add_argument("--noise", type=float, default=0.005, help="relative parameter noise of --noise-trials "
                   "(default 0.005)")
    p.add_argument("--first-seed", type=int, default=0, help="trial k of --noise-trials draws from seed "
                   "FIRST_SEED + k (default 0)")
    p.add_argument("-j", "--jobs", type=int, default=0, help="threads for --noise-trials (0: all cores)")
    p.add_argument("--mean", action="store_true", help="simulate the .par's search mean (column 3) instead of its "
                   "best sample (column 2)")
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser("analyze", help="gait parameters and gait-cycle curves of a .par (simulated) or .sto")
    p.add_argument("input", help=".par file (simulated first) or .sto file")
    p.add_argument("overrides", nargs="*", metavar="key.path=value", help="override scenario properties (.par)")
    p.add_argument("--scenario", help="scenario of the .par (default: as evaluate finds it)")
    p.add_argument("--norms", metavar="FILE", help="normative curves: SCONE Studio's gaitanalysis .zml, or a CSV "
                   "(percent, '<channel> mean', '<channel> sd' columns)")
    p.add_argument("--plots", metavar="DIR", help="write the figures here: norm curves, joint angles / moments / "
                   "powers, muscle energy, device loops (needs the plot extra: matplotlib)")
    p.add_argument("--induced", metavar="NAMES", help="comma-separated muscles or devices (afo_r) whose induced "
                   "accelerations M(q)^-1 T to report")
    p.add_argument("--device-curve", metavar="CSV", help="scone-py device-curve output to draw in the device loops")
    p.add_argument("--json", action="store_true", help="print the analysis as JSON")
    p.add_argument("--mean", action="store_true", help="simulate the .par's search mean (column 3) instead of its "
                   "best sample (column 2)")
    p.set_defaults(func=cmd_analyze)

    for name, helptext in (("render", "write a video (.mp4 or .gif) of a .par (simulated first) or .sto, offscreen"),
                           ("view", "play a .par (simulated first) or .sto back in MuJoCo's viewer")):
        p = sub.add_parser(name, help=helptext)
        p.add_argument("input", help=".par file (simulated first) or .sto file")
        p.add_argument("overrides", nargs="*", metavar="key.path=value", help="override scenario properties")
        p.add_argument("--scenario", help="scenario (default: as evaluate finds it)")
        if name == "render":
            p.add_argument("-o", "--output", required=True, metavar="FILE", help="video file: .mp4 or .gif")
            p.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30)")
            p.add_argument("--width", type=int, default=640, help="frame width in pixels (default 640)")
            p.add_argument("--height", type=int, default=360, help="frame height in pixels (default 360)")
            p.add_argument("--start", type=float, default=0.0, help="start time [s] (default 0)")
            p.add_argument("--end", type=float, default=None, help="end time [s] (default: the whole recording)")
            p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
            p.set_defaults(func=cmd_render)
        else:
            p.add_argument("--speed", type=float, default=1.0, help="playback speed (default 1; + and - change it)")
            p.set_defaults(func=cmd_view)

    p = sub.add_parser("sweep", help="optimise a scenario for every combination of varied properties, seeds and "
                       "rounds; summary table, fits and plots (re-run to resume)")
    p.add_argument("spec", help="sweep file: a Sweep { scenario = ... Vary { ... } } block (docs/sweeps.md)")
    p.add_argument("-o", "--output", metavar="DIR", help="sweep folder (default: <spec name>_sweep beside the spec)")
    p.add_argument("--backend", choices=("local", "ray"), default="local", help="local process pool (default) or "
                   "a Ray cluster (the ray extra)")
    p.add_argument("--address", help="ray: address of a running cluster (default: start a local one)")
    p.add_argument("--cores", type=int, default=0, help="cores the runs may use (default: all of this machine; "
                   "runs at once = cores / threads_per_run)")
    p.add_argument("--json", action="store_true", help="print the result (fits, failures) as JSON")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("results", help="a table of results folders: scenario, generations, best fitness, status")
    p.add_argument("root", nargs="?", default="results", help="results root folder (default: ./results)")
    p.add_argument("--json", action="store_true", help="print the table as JSON")
    p.add_argument("--plot", metavar="PNG", help="also draw the best and median fitness per generation of the folders "
                   "(needs the plot extra)")
    p.set_defaults(func=cmd_results)

    p = sub.add_parser("export", help="write the coordinates of a .par (simulated first) or .sto as an OpenSim .mot, "
                       "or a .par's search mean as a .par")
    p.add_argument("input", help=".par file (simulated first) or .sto file")
    p.add_argument("overrides", nargs="*", metavar="key.path=value", help="override scenario properties (.par)")
    p.add_argument("--scenario", help="scenario of the .par (default: as evaluate finds it)")
    p.add_argument("--mot", metavar="FILE", help="motion file to write (rotations in degrees)")
    p.add_argument("--mean-par", metavar="FILE", help="write the .par's search mean (its third column) as a .par with "
                   "it in both the best and the mean column, the form a shipped gait takes; no simulation")
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("convert", help="write a .hfd or .osim model as a scone-py MJCF model file")
    p.add_argument("model", help=".hfd (Hyfydy) or .osim (OpenSim 3 or 4) model file")
    p.add_argument("-o", "--output", help="MJCF file to write (default: the model's name with .xml)")
    p.add_argument("--transition-velocity", type=float, default=0.1,
                   help="friction transition velocity [m/s] (Hyfydy's contact_force_hunt_crossley_sb default 0.1)")
    p.set_defaults(func=cmd_convert)

    p = sub.add_parser("device-curve", help="write a device's moment over a grid of angles and velocities as CSV")
    p.add_argument("scenario", help=".scone file with the device in its model")
    p.add_argument("overrides", nargs="*", metavar="key.path=value", help="override scenario properties")
    p.add_argument("--device", help="device name, with or without side (default: all)")
    p.add_argument("--angles", default="-30:30:1",
                   help="angles [deg]: start:stop:step or a list; write --angles=-30:30:5 when it starts with a minus "
                        "(default -30:30:1)")
    p.add_argument("--velocities", default="-120,-30,-5,0,5,30,120", help="velocities [deg/s] (default "
                   "-120,-30,-5,0,5,30,120)")
    p.add_argument("-o", "--output", help="CSV file to write (default: print)")
    p.set_defaults(func=cmd_device_curve)

    p = sub.add_parser("examples", help="copy the shipped scenarios into DIR for editing")
    p.add_argument("dir")
    p.add_argument("--force", action="store_true", help="write into a folder that is not empty")
    p.set_defaults(func=cmd_examples)

    p = sub.add_parser("reference", help="write the block reference (docs/reference.md)")
    p.add_argument("-o", "--output", help="file to write (default: print)")
    p.set_defaults(func=cmd_reference)
    return ap


def main(argv: list[str] | None = None) -> int:
    from scone_py.playback import choose_gl_backend

    choose_gl_backend()  # before mujoco is imported: headless rendering needs EGL when there is no display
    ap = build_parser()
    args, extra = ap.parse_known_args(argv)
    # key.path=value overrides may come after options (argparse stops collecting positionals at an option)
    bad = [e for e in extra if e.startswith("-") or "=" not in e]
    if bad or (extra and not hasattr(args, "overrides")):
        ap.error("unrecognized arguments: " + " ".join(bad or extra))
    if extra:
        args.overrides = list(args.overrides or []) + extra
    if not args.command:
        ap.print_help()
        return EXIT_USER_ERROR
    if args.command == "optimize" and args.resume and args.scenario and "=" in args.scenario:
        args.overrides = [args.scenario] + list(args.overrides or [])  # --resume FOLDER key=value ...
        args.scenario = None
    if args.command == "optimize" and not (args.scenario or args.resume):
        ap.error("optimize needs a scenario (or --resume FOLDER)")
    try:
        return args.func(args)
    except SconeError as e:
        print(e.format(), file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except Exception as e:  # an internal error: short message, traceback only on request
        if args.debug:
            traceback.print_exc()
        else:
            print(f"internal error: {type(e).__name__}: {e}\n(run with --debug for the traceback; this is a "
                  "scone-py bug, please report it with the input that caused it)", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
