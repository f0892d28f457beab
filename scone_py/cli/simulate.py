"""The commands that build and simulate scenarios: check, optimize, evaluate (with --all and --noise-trials), sweep
and results. They go through ``scone_py.api`` (and the studies layer for sweeps)."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from scone_py import api
from scone_py.cli.common import console, find_scenario_for, fmt
from scone_py.core.errors import SconeError


def cmd_check(args) -> int:
    sc = api.load(args.scenario, overrides=args.overrides, lenient=args.lenient)
    par_report = None
    if args.par:
        fit = api.fit_par(sc, args.par, strict=args.strict)
        sc.warnings.extend(fit.pop("warnings"))
        par_report = fit
    # the model file, controller and measures too, as evaluate builds them
    built = False if args.no_simulation else api.build_simulation(sc)
    if args.json:
        out = {
            "scenario": str(sc.file),
            "parameters": sc.parameter_table(),
            "components": [c.tree() for c in sc.components],
            "warnings": [w.as_dict() for w in sc.warnings],
            "included_files": [str(p) for p in sc.included_files],
            "simulation_built": built,
        }
        if par_report is not None:
            out["par"] = par_report
        print(json.dumps(out, indent=2))
        return 0
    _print_check(sc, par_report, built)
    return 0


def _print_check(sc, par_report, built: bool = False) -> None:
    from rich.table import Table
    from rich.tree import Tree

    con = console()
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
        table.add_row(str(i), p.name, fmt(p.mean), fmt(p.std), fmt(p.min), fmt(p.max))
    con.print(table)
    if par_report is not None:
        con.print(f"{par_report['file']}: {len(par_report['unknown'])} unknown, "
                  f"{len(par_report['missing'])} missing parameter name(s)")
    for w in sc.warnings:
        con.print(f"[yellow]warning[/yellow]: {w}", markup=True)
    what = "builds, and so does its simulation (model, controller, measures)" if built else "builds"
    con.print(f"[green]ok[/green]: {sc.file.name} {what} ({len(sc.warnings)} warning(s))")


def check_results_root(root: Path) -> None:
    """Refuse a results root that is a file or cannot be created, before anything is simulated."""
    if root.exists() and not root.is_dir():
        raise SconeError(f"-r names the results root folder; '{root}' is a file", hint="give a folder")
    try:
        root.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise SconeError(f"cannot create the results folder '{root}': {e.strerror}") from None


def sigterm_as_interrupt() -> None:
    """A batch scheduler's SIGTERM stops an optimisation as Ctrl-C does (state saved, --resume named); one that
    arrives inside a finalizer is delivered again (core.signals). Not in an embedding application's other threads."""
    from scone_py.core.signals import interrupt_on_signals

    interrupt_on_signals(sigint=False)


def announce_compiling() -> None:
    """On the first simulating command of a scone-py version (its kernel cache is empty), say on stderr what the
    wait before the first simulation is."""
    from scone_py.core.sources import NUMBA_CACHE as cache

    if cache.get("fresh"):
        from scone_py.plant.callback import compile_in_background

        print("compiling scone-py's kernels, once for this version (about a minute on 2 cores; cached in "
              f"{cache['folder']})", file=sys.stderr, flush=True)
        cache["fresh"] = False
        compile_in_background()  # the MuJoCo callback on a second core, the rest here


def cmd_optimize(args) -> int:
    sigterm_as_interrupt()
    announce_compiling()
    if args.results:
        check_results_root(Path(args.results))

    if args.quiet:  # only the scenario's warnings, on stderr
        result = api.optimize(args.scenario, overrides=args.overrides, results=args.results, jobs=args.jobs,
                          resume=args.resume,
                          log=lambda msg: print(msg, file=sys.stderr) if msg.startswith("warning: ") else None)
    elif sys.stdout.isatty():
        result = _optimize_with_progress_bar(args)
    else:
        result = api.optimize(args.scenario, overrides=args.overrides, results=args.results, jobs=args.jobs,
                          resume=args.resume, log=lambda msg: print(msg, flush=True))
    print(f"results: {result.folder}")
    if result.error:
        print(f"error: {result.stop_reason}", file=sys.stderr)
        return 1
    return 130 if result.stop_reason == "interrupted" else 0


def _optimize_with_progress_bar(args):
    """optimize() with a rich progress bar: generation, best, median, evaluations per second, elapsed, estimate."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    columns = (TextColumn("gen {task.completed:.0f}"), BarColumn(), TextColumn("{task.fields[info]}"),
               TimeElapsedColumn(), TimeRemainingColumn())
    with Progress(*columns, console=console()) as progress:
        task = progress.add_task("optimize", total=None, info="starting")

        def on_generation(info):
            total = info["max_generations"] if info["max_generations"] < 10 ** 5 else None
            progress.update(task, completed=info["generation"] + 1, total=total,
                            info=f"best {info['all_time_best']:.4f} (gen {info['best']:.4f}, median "
                                 f"{info['median']:.4f}) {info['evaluations_per_second']:.1f} eval/s, "
                                 f"{info.get('simulated_per_second', 0.0):.1f} simulated s/s")

        return api.optimize(args.scenario, overrides=args.overrides, results=args.results, jobs=args.jobs,
                        resume=args.resume, log=lambda msg: progress.console.print(msg, markup=False, highlight=False),
                        on_generation=on_generation)


def cmd_evaluate_all(args) -> int:
    """scone-py evaluate FOLDER --all: every .par of a results folder, in file order."""
    announce_compiling()
    folder = Path(args.par)
    pars = sorted(folder.glob("*.par"))
    if not pars:
        raise SconeError(f"no .par files in {folder}")
    scenario = Path(args.scenario) if args.scenario else find_scenario_for(pars[0])
    out_dir = Path(args.results) if args.results else folder
    rows, failed = [], 0
    for par in pars:
        ev = api.evaluate(scenario, par=par, overrides=args.overrides, strict=args.strict, use_mean=args.mean)
        sto = api.write_sto(out_dir / (par.name + ".sto"), ev.channels, f"{folder.name}/{par.stem}")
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
    first_seed + k (``api.noise_trials``), without the objective's own robustness copies."""
    report = api.noise_trials(scenario, par, args.noise_trials, args.noise, args.first_seed, args.jobs,
                              overrides=args.overrides, strict=args.strict, use_mean=args.mean)
    end, full = report["end_times"], report["full_duration"]
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(f"{full} of {len(end)} trials with {args.noise:g} relative parameter noise (seeds {args.first_seed}-"
              f"{args.first_seed + len(end) - 1}) simulated the full {report['duration']:g} s; end times [s]: "
              + " ".join(f"{t:.2f}" for t in end))
        for note in report["resimulated"]:
            print(f"note: trial {note}", file=sys.stderr)
    return 0


def cmd_evaluate(args) -> int:
    announce_compiling()
    if Path(args.par).is_dir():
        if not args.all:
            raise SconeError(f"'{args.par}' is a folder", hint="add --all to evaluate every .par in it, or name "
                             "one .par file")
        if args.noise_trials:
            raise SconeError("--noise-trials checks one .par file, not a folder", hint="name one .par file")
        return cmd_evaluate_all(args)
    par = Path(args.par)
    at_means = par.suffix == ".scone"  # a scenario: simulated at its parameters' initial means (SCONE's Ctrl+T)
    if at_means and args.scenario:
        raise SconeError(f"'{par}' is a scenario: it is simulated at its parameters' means, so --scenario has no "
                         "use", hint="name a .par file with --scenario, or leave --scenario out")
    scenario = par if at_means else Path(args.scenario) if args.scenario else find_scenario_for(par)
    if args.noise_trials:
        if at_means:
            raise SconeError("--noise-trials checks a .par file", hint="name a .par file")
        return cmd_noise_trials(args, scenario, par)
    ev = api.evaluate(scenario, par=None if at_means else par, overrides=args.overrides, strict=args.strict,
                      use_mean=args.mean)
    for w in ev.warnings:
        print(f"warning: {w}", file=sys.stderr)
    out_dir = Path(args.results) if args.results else par.parent
    sto = out_dir / (par.name + ".sto")
    title = f"{par.parent.name}/{par.stem}"
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        api.write_sto(sto, ev.channels, title)
        where = f"wrote {sto}"
    except OSError:
        import tempfile

        sto = Path(tempfile.gettempdir()) / (par.name + ".sto")
        api.write_sto(sto, ev.channels, title)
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
    print(f"fitness {ev.fitness:.8g}; simulated {ev.sim_time:.3f} s in {ev.simulation_time:.2f} s "
          f"({ev.sim_time / max(ev.simulation_time, 1e-9):.1f}x real time; start-up {ev.startup_time:.2f} s); "
          f"{'fell; ' if ev.fell else ''}"
          f"distance {ev.distance:.3f} m, speed {ev.speed:.3f} m/s")
    print(where)
    return 1 if ev.error else 0


def cmd_sweep(args) -> int:
    """Each sweep file in turn (all of them loaded and checked first, so that a mistake in the last one stops
    nothing half-way): its status, its pruning, or its runs."""
    from scone_py.studies.sweep import load_spec  # the studies layer, above the API

    if len(args.spec) > 1 and (args.output or args.json):
        raise SconeError(f"{'-o/--output' if args.output else '--json'} takes one sweep file",
                         hint="give one sweep file with it, or leave it out (each sweep's folder is beside its file)")
    specs = [load_spec(path) for path in args.spec]
    code = 0
    for k, spec in enumerate(specs):
        if len(specs) > 1:
            print(f"sweep {k + 1} of {len(specs)}: {spec.file}")
        one = _one_sweep(args, spec)
        if one == 130:  # interrupted: the next sweeps wait for the same command again
            return one
        code = max(code, one)
    return code


def _one_sweep(args, spec) -> int:
    from scone_py.studies.sweep import cpu_hours, prune_sweep, run_sweep, sweep_folder, sweep_status

    spec.retry_errors = bool(args.retry_errors)
    for w in spec.warnings:
        print(f"warning: {w}", file=sys.stderr)
    if args.status:
        return _print_sweep_status(sweep_status(spec, args.output), args.json)
    if args.prune:
        folder = sweep_folder(spec, args.output)
        removed = prune_sweep(folder) if folder.is_dir() else 0
        print(f"{folder}: {removed} intermediate .par file(s) deleted; {cpu_hours(folder):.2f} core-hours recorded")
        return 0
    log = (lambda m: None) if args.json else print
    announce_compiling()
    try:
        out = run_sweep(spec, args.output, args.backend, args.cores, args.address, log)
    except KeyboardInterrupt:
        print("interrupted; run the same command again to continue (finished runs are kept, interrupted rounds "
              "resume)")
        return 130
    if args.json:
        print(json.dumps({k: (str(v) if isinstance(v, Path) else v) for k, v in out.items()}, indent=2))
    else:
        print(f"{out['finished']} of {out['runs']} runs finished; summary {out['summary']}; "
              f"{cpu_hours(out['folder']):.2f} core-hours recorded")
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


def _print_sweep_status(st: dict, as_json: bool) -> int:
    if as_json:
        print(json.dumps(st, indent=2))
        return 0
    from rich.console import Console
    from rich.table import Table

    table = Table(title=st["folder"])
    for col in ("run", "round", "state", "generations", "best fitness", "core-hours"):
        table.add_column(col, justify="left" if col in ("run", "state") else "right", no_wrap=True)
    for r in st["rounds"]:
        best = "" if r["best_fitness"] is None else f"{r['best_fitness']:.6g}"
        table.add_row(r["run"], str(r["round"]), r["state"], str(r["generations"]), best, f"{r['core_hours']:.2f}")
    console = Console()
    console.print(table)
    done = sum(r["state"] == "finished" for r in st["rounds"])
    line = (f"{done} of {len(st['rounds'])} rounds finished; {st['generations']} generations, "
            f"{st['core_hours']:.2f} core-hours recorded")
    if st["cap"] is not None:
        line += f"; at most {st['cap']} generations a round: {st['remaining_generations']} to go"
        if st["remaining_core_hours"] is not None:
            line += (f", about {st['remaining_core_hours']:.1f} core-hours at the "
                     f"{st['core_seconds_per_generation']:.1f} core-s a generation measured so far")
    console.print(line)
    errors = sum(r["state"] == "error" for r in st["rounds"])
    if errors:
        console.print(f"{errors} round(s) stopped with an error (more failed evaluations than max_errors); after a "
                      "fix, scone-py sweep FILE --retry-errors resumes them from their saved state")
    return 0


def cmd_results(args) -> int:
    root = Path(args.root)
    if not root.is_dir():
        raise SconeError(f"'{root}' is not a folder", hint="give the results root (scone-py optimize -r ROOT)")
    folders = api.results_folders(root)
    if args.plot:
        paths = [root] if (root / "history.txt").is_file() else [root / f.folder for f in folders]
        if not paths:
            raise SconeError(f"no results folders in {root} to plot")
        out = api.plot_history(paths, args.plot, str(root))
        if not args.json:
            print(f"wrote {out}")
    if args.json:
        print(json.dumps([f.as_dict() for f in folders], indent=2))
        return 0
    if not folders:
        print(f"no results folders in {root}")
        return 0
    con = console()
    from rich.table import Table

    table = Table(title=f"results in {root}")
    for col in ("folder", "scenario", "generations", "best fitness", "last improvement", "status"):
        table.add_column(col)
    for f in folders:
        best = "" if f.best_fitness is None else fmt(f.best_fitness)
        improved = "" if f.best_generation is None else f"generation {f.best_generation}"
        table.add_row(f.folder, f.scenario, str(f.generations), best, improved,
                      f.status + (f" ({f.reason})" if f.reason else ""))
    con.print(table)
    return 0
