"""``scone-py COMMAND``: parse the arguments, run the command, and turn a user's mistake into a located message
and exit code 2 (never a traceback); an internal error is exit code 3, with the traceback under ``--debug``."""
from __future__ import annotations

import gc
import sys
import traceback

from scone_py.cli import files, simulate
from scone_py.cli.parser import build_parser
from scone_py.core.errors import SconeError

EXIT_USER_ERROR = 2
EXIT_INTERNAL = 3

#: the function that runs each command
COMMANDS = {
    "check": simulate.cmd_check, "optimize": simulate.cmd_optimize, "evaluate": simulate.cmd_evaluate,
    "sweep": simulate.cmd_sweep, "results": simulate.cmd_results, "analyze": files.cmd_analyze,
    "render": files.cmd_render, "view": files.cmd_view, "export": files.cmd_export, "convert": files.cmd_convert,
    "device-curve": files.cmd_device_curve, "examples": files.cmd_examples, "reference": files.cmd_reference,
    "report": files.cmd_report,
}


#: the commands that draw with MuJoCo's OpenGL renderer (``report`` for its ``--video``)
RENDERING_COMMANDS = ("render", "view", "report")


def choose_gl(command: str | None, standalone: bool) -> None:
    """MuJoCo's OpenGL back end for a command, before mujoco is imported, unless the user set ``MUJOCO_GL``: a
    headless one (EGL, OSMesa) on a machine without a display. In a process that runs this one command
    (``standalone``: the console script) only the commands that render get one; the others then load no OpenGL
    library with mujoco (about 0.1 s of each command's start)."""
    import os

    from scone_py.playback import choose_gl_backend

    if command in RENDERING_COMMANDS or not standalone:
        choose_gl_backend()
    elif "mujoco" not in sys.modules:
        os.environ.setdefault("MUJOCO_GL", "disable")


def main(argv: list[str] | None = None, standalone: bool = False) -> int:
    """Run one command (``argv``: the arguments after ``scone-py``; by default the process's). ``standalone``: the
    process runs only this command (see :func:`choose_gl`)."""
    ap = build_parser(COMMANDS)
    args, extra = ap.parse_known_args(argv)
    choose_gl(args.command, standalone)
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


def console_main() -> int:
    """The ``scone-py`` program (the console script and ``python -m scone_py.cli``): :func:`main`, then the end of
    the process without the interpreter's final garbage collections. Those passes walk every object the compiled
    kernels' loading made (numba's typing and code objects) and cost 0.2-0.4 s of every command that simulates; the
    objects are moved out of the collector's reach (``gc.freeze``) since the process ends next anyway. Files are
    closed by then (results are written atomically), and stdout and stderr are flushed as usual."""
    code = main(standalone=True)
    gc.freeze()
    return code
