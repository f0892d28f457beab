"""The ``scone-py`` command line.

``scone-py check SCENARIO`` parses, resolves and builds a scenario and prints its components and free parameters;
``scone-py examples DIR`` copies the shipped scenarios out for editing; ``scone-py reference`` writes the block
reference. Mistakes in the input are reported with file, line and column and a non-zero exit, never a traceback.
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import traceback
from pathlib import Path

from scone_py import __version__
from scone_py.errors import SconeError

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
    from scone_py.optim.init import values_from_par
    from scone_py.optim.parfile import read_par
    from scone_py.scenario import load_scenario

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


def cmd_examples(args) -> int:
    from scone_py.resources import data_path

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
        from scone_py.optim.parfile import write_atomic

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

    p = sub.add_parser("examples", help="copy the shipped scenarios into DIR for editing")
    p.add_argument("dir")
    p.add_argument("--force", action="store_true", help="write into a folder that is not empty")
    p.set_defaults(func=cmd_examples)

    p = sub.add_parser("reference", help="write the block reference (docs/reference.md)")
    p.add_argument("-o", "--output", help="file to write (default: print)")
    p.set_defaults(func=cmd_reference)
    return ap


def main(argv: list[str] | None = None) -> int:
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
