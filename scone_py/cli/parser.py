"""The command line's parser. Arguments that several commands take are declared once, here, as parent parsers or
helpers, and each command adds its own."""
from __future__ import annotations

import argparse

from scone_py.core.version import __version__

INPUT_HELP = ".par file (simulated first) or .sto file"


def _parent(*args, **kw) -> argparse.ArgumentParser:
    """A parent parser with one argument (argparse's way to share an argument between subcommands)."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument(*args, **kw)
    return p


#: --debug after the subcommand as well as before it (default suppressed so that the top level's value stays)
DEBUG = _parent("--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks of internal errors")
JSON = _parent("--json", action="store_true", help="print the result as JSON")
SCENARIO_OF_PAR = _parent("--scenario", help="scenario of the .par (default: the .scone of the same name, or "
                          "config.scone beside the .par)")
STRICT = _parent("--strict", action="store_true", help="a .par that does not fit the scenario is an error")
MEAN = _parent("--mean", action="store_true", help="simulate the .par's search mean (column 3) instead of its best "
               "sample (column 2)")
JOBS = _parent("-j", "--jobs", type=int, default=0, help="threads for the batched simulations (0: all cores)")
INPUT = _parent("input", help=INPUT_HELP)


def overrides(p: argparse.ArgumentParser, help: str = "override scenario properties") -> None:
    """The trailing ``key.path=value`` arguments (a positional, so it comes after the command's own)."""
    p.add_argument("overrides", nargs="*", metavar="key.path=value", help=help)


def build_parser(commands) -> argparse.ArgumentParser:
    """The parser; ``commands`` maps each command name to the function that runs it."""
    ap = argparse.ArgumentParser(prog="scone-py", description="Predictive gait simulation in SCONE's scenario "
                                 "format, on MuJoCo.")
    ap.add_argument("--version", action="version", version=f"scone-py {__version__}")
    ap.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")

    def command(name: str, help: str, *parents: argparse.ArgumentParser) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help, parents=[DEBUG, *parents])
        p.set_defaults(func=commands[name])
        return p

    p = command("check", "parse and build a scenario; list its components and free parameters", JSON, STRICT)
    p.add_argument("scenario", help=".scone file (or any file of scone-py blocks)")
    overrides(p)
    p.add_argument("--lenient", action="store_true", help="unknown keys are warnings (as in SCONE), not errors")
    p.add_argument("--par", metavar="FILE", help="also check that this .par file fits the scenario")
    p.add_argument("--no-simulation", action="store_true", help="check the scenario and its model's names only, "
                   "without building its simulation (the model file's muscles, contact and joints)")

    p = command("optimize", "optimise a scenario with CMA-ES into a SCONE-style results folder", JOBS)
    p.add_argument("scenario", nargs="?", help=".scone file")
    overrides(p)
    p.add_argument("-r", "--results", metavar="DIR", help="results root folder (default: ./results)")
    p.add_argument("--resume", metavar="FOLDER", help="continue an interrupted optimisation in its folder")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress output")

    p = command("evaluate", "simulate a .par file (or with --all every .par of a folder, or a .scone at its "
                "parameters' initial means) and report", SCENARIO_OF_PAR, STRICT, JSON, JOBS, MEAN)
    p.add_argument("par", help=".par file, a results folder with --all, or a .scone (simulated at its means)")
    overrides(p)
    p.add_argument("-r", "--results", metavar="DIR", help="where to write the .sto (default: beside the .par)")
    p.add_argument("--all", action="store_true", help="PAR is a results folder: evaluate every .par in it")
    p.add_argument("--noise-trials", type=int, default=0, metavar="N",
                   help="robustness check: simulate N copies with every parameter but the initial-state offsets "
                        "times (1 + NOISE N(0,1)) and report how many last the full duration")
    p.add_argument("--noise", type=float, default=0.005, help="relative parameter noise of --noise-trials "
                   "(default 0.005)")
    p.add_argument("--first-seed", type=int, default=0, help="trial k of --noise-trials draws from seed "
                   "FIRST_SEED + k (default 0)")

    p = command("analyze", "gait parameters and gait-cycle curves of a .par (simulated) or .sto",
                INPUT, SCENARIO_OF_PAR, JSON, MEAN)
    overrides(p, "override scenario properties (.par)")
    p.add_argument("--norms", metavar="FILE", help="normative curves: SCONE Studio's gaitanalysis .zml, or a CSV "
                   "(percent, '<channel> mean', '<channel> sd' columns)")
    p.add_argument("--plots", metavar="DIR", help="write the figures here: norm curves, joint angles / moments / "
                   "powers, muscle energy, device loops (needs the plot extra: matplotlib)")
    p.add_argument("--induced", metavar="NAMES", help="comma-separated muscles or devices (afo_r) whose induced "
                   "accelerations M(q)^-1 T to report")
    p.add_argument("--device-curve", metavar="CSV", help="scone-py device-curve output to draw in the device loops")

    p = command("render", "write a video (.mp4 or .gif) of a .par (simulated first) or .sto, offscreen",
                INPUT, SCENARIO_OF_PAR)
    overrides(p)
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="video file: .mp4 or .gif")
    p.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30)")
    p.add_argument("--width", type=int, default=640, help="frame width in pixels (default 640)")
    p.add_argument("--height", type=int, default=360, help="frame height in pixels (default 360)")
    p.add_argument("--start", type=float, default=0.0, help="start time [s] (default 0)")
    p.add_argument("--end", type=float, default=None, help="end time [s] (default: the whole recording)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")

    p = command("view", "play a .par (simulated first) or .sto back in MuJoCo's viewer", INPUT, SCENARIO_OF_PAR)
    overrides(p)
    p.add_argument("--speed", type=float, default=1.0, help="playback speed (default 1; + and - change it)")

    p = command("report", "one self-contained HTML page (plots, tables) of a .par, a .sto, a results folder or a "
                "sweep folder; opens offline (the report extra: plotly)", SCENARIO_OF_PAR)
    p.add_argument("target", help=".par, .sto, results folder or sweep folder")
    overrides(p)
    p.add_argument("--norms", metavar="FILE", help="normative curves (SCONE Studio's gaitanalysis .zml or a CSV)")
    p.add_argument("-o", "--output", metavar="HTML", help="the page (default: TARGET.html beside the target)")
    p.add_argument("--video", type=float, metavar="SECONDS", help="embed a playback video of the gait's first "
                   "SECONDS (a .par or .sto; 640 x 360 at 25 fps; the video extra and an OpenGL context)")
    p.add_argument("--watch", action="store_true", help="a results folder of a running optimisation: rewrite the "
                   "page after each new generation until the run stops")
    p.add_argument("--pages", action="store_true", help="a sweep or study folder: also write each finished run's "
                   "gait page (runs/<run>/report.html), linked from the runs table")

    p = command("sweep", "optimise a scenario for every combination of varied properties, seeds and rounds; "
                "summary table, fits and plots (re-run to resume)", JSON)
    p.add_argument("spec", nargs="+", help="sweep file: a Sweep { scenario = ... Vary { ... } } block "
                                            "(docs/sweeps.md); several run one after the other, in the order given")
    p.add_argument("-o", "--output", metavar="DIR", help="sweep folder (default: <spec name>_sweep beside the spec; "
                                                          "one sweep file only)")
    p.add_argument("--backend", choices=("local", "ray"), default="local", help="local process pool (default) or "
                   "a Ray cluster (the ray extra)")
    p.add_argument("--address", help="ray: address of a running cluster (default: start a local one)")
    p.add_argument("--cores", type=int, default=0, help="cores the runs may use (default: all of this machine; "
                   "runs at once = cores / threads_per_run)")
    p.add_argument("--status", action="store_true", help="only say where the sweep stands: each run's rounds "
                   "(state, generations, best fitness, core-hours), the totals and, with a generation cap, the "
                   "core-hours still to run; nothing runs")
    p.add_argument("--retry-errors", action="store_true", help="resume the rounds that stopped with an error "
                   "(more failed evaluations than max_errors) from their saved state, as optimize --resume does")
    p.add_argument("--prune", action="store_true", help="only delete the intermediate .par files of every round "
                   "(each keeps its best and its newest), print the core-hours spent, and stop")

    p = command("results", "a table of results folders: scenario, generations, best fitness, status", JSON)
    p.add_argument("root", nargs="?", default="results", help="results root folder (default: ./results)")
    p.add_argument("--plot", metavar="PNG", help="also draw the best and median fitness per generation of the folders "
                   "(needs the plot extra)")

    p = command("export", "write the coordinates of a .par (simulated first) or .sto as an OpenSim .mot, or a .par's "
                "search mean as a .par", INPUT, SCENARIO_OF_PAR)
    overrides(p, "override scenario properties (.par)")
    p.add_argument("--mot", metavar="FILE", help="motion file to write (rotations in degrees)")
    p.add_argument("--mean-par", metavar="FILE", help="write the .par's search mean (its third column) as a .par with "
                   "it in both the best and the mean column, the form a shipped gait takes; no simulation")

    p = command("convert", "write a .hfd or .osim model as a scone-py MJCF model file")
    p.add_argument("model", help=".hfd (Hyfydy) or .osim (OpenSim 3 or 4) model file")
    p.add_argument("-o", "--output", help="MJCF file to write (default: the model's name with .xml)")
    p.add_argument("--transition-velocity", type=float, default=0.1,
                   help="friction transition velocity [m/s] (Hyfydy's contact_force_hunt_crossley_sb default 0.1)")
    p.add_argument("--joint-compliance", action="store_true",
                   help="a .hfd model's joints as Hyfydy's compliant joint constraints (translational springs of "
                   "its joint_stiffness), not rigid")

    p = command("device-curve", "write a device's moment over a grid of angles and velocities as CSV")
    p.add_argument("scenario", help=".scone file with the device in its model")
    overrides(p)
    p.add_argument("--device", help="device name, with or without side (default: all)")
    p.add_argument("--angles", default="-30:30:1",
                   help="angles [deg]: start:stop:step or a list; write --angles=-30:30:5 when it starts with a minus "
                        "(default -30:30:1)")
    p.add_argument("--velocities", default="-120,-30,-5,0,5,30,120", help="velocities [deg/s] (default "
                   "-120,-30,-5,0,5,30,120)")
    p.add_argument("-o", "--output", help="CSV file to write (default: print)")

    p = command("examples", "copy the shipped scenarios into DIR for editing")
    p.add_argument("dir")
    p.add_argument("--force", action="store_true", help="write into a folder that is not empty")

    p = command("reference", "write the block reference (docs/reference.md)")
    p.add_argument("-o", "--output", help="file to write (default: print)")
    return ap
