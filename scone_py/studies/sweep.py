"""Parameter sweeps (``scone-py sweep SPEC``): one scenario optimised for every combination of the varied
properties, random seeds and chained rounds, each run an ordinary results folder.

A sweep is written in the scenario language::

    Sweep {
        scenario = ../studies/afo_stiffness_pf_weakness/pf_weakness_afo.scone
        random_seeds = [1 2 3 4 5]
        rounds = 2                      # round k+1 starts from round k's best (seeds 001 and 003)
        overrides { CmaOptimizer.max_generations = 3000 }
        Vary { name = stiffness property = CmaOptimizer.SimulationObjective.ModelMuJoCo.LinearAfo.stiffness
               values = [0 2 4 6 8] }   # or range = "0:2:8"
        Fit { y = cost_of_transport degree = 2 }
        Fit { y = r.peak_ankle_dorsiflexion degree = 3 target = 17.2 }
    }

The sweep folder (default: ``<spec name>_sweep`` beside the spec) holds ``manifest.json`` (the plan and each run's
status), ``runs/<run>/round<k>/<results folder>``, ``runs/<run>/summary.json`` (the evaluation of the run's final
best), ``summary.csv`` (a row per run: the varied values, seed, status, fitness, generations, every measure's raw
value, the gait parameters, the cost of transport and the seed features), ``fits.json`` and ``plots/``.

Running the command again skips finished runs, resumes interrupted rounds from their ``optimizer.state`` and
restarts rounds that were killed before their first generation.
"""
from __future__ import annotations

import csv
import dataclasses
import io
import itertools
import json
import re
import shutil
import time
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from scone_py.core.errors import SconeError
from scone_py.scenario.registry import BuildContext, Prop, SubBlock, check_keys
from scone_py.studies.backends import idle_in_pool, make_backend
from scone_py.studies.provenance import _loaded_code, source_commit


class VaryBlock(SubBlock):
    """``Vary { property = key.path values = [...] }``: a property every run sets to one of these values."""

    type_name = "Vary"
    props = [
        Prop("property", "string", required=True, doc="full dotted path of the property (as a command-line "
             "override: CmaOptimizer.SimulationObjective...); several, separated by ';', all take the value (the "
             "max_isometric_force.factor of both sides' soleus and gastrocnemius)"),
        Prop("values", "any", None, doc="the values: numbers or words (preset names)"),
        Prop("range", "string", "", doc="start:stop:step (inclusive), instead of values"),
        Prop("name", "string", "", doc="column name in the summary (default: the property's last key)"),
        Prop("unit", "string", "", doc="unit of the values, for plot labels (N m/deg)"),
    ]


class FitBlock(SubBlock):
    """``Fit { y = cost_of_transport degree = 2 }``: a polynomial of a summary column against a varied property."""

    type_name = "Fit"
    props = [
        Prop("y", "string", required=True, doc="summary column: fitness, a measure (measure.Effort), a gait "
             "parameter (speed, cost_of_transport) or a side's feature (r.peak_ankle_dorsiflexion)"),
        Prop("x", "string", "", doc="the varied property's name (default: the first Vary with more than one "
             "numeric value)"),
        Prop("degree", "int", 2, doc="polynomial degree: 2 (seeds 001/003), 3 (seed 004), 1 (slopes)"),
        Prop("target", "number", None, doc="report where the fit reaches this value (seed 004's normative "
             "values)"),
        Prop("use", "enum", "best", choices=("best", "all"), doc="best: per varied value the run with the lowest "
             "fitness; all: every run"),
        Prop("x_min", "number", None, doc="fit only the runs with x >= x_min (seed 001 fits the ankle moment and "
             "power over 1-7 N m/deg: without the AFO its share is zero)"),
        Prop("x_max", "number", None, doc="fit only the runs with x <= x_max"),
    ]


class SweepBlock(SubBlock):
    """A parameter sweep: a scenario optimised for each combination of varied properties, random seed and round."""

    type_name = "Sweep"
    extension = True
    props = [
        Prop("scenario", "path", required=True, doc="scenario file (relative to the sweep file)"),
        Prop("random_seeds", "list", [1.0], doc="CmaOptimizer.random_seed of the runs, one run per seed"),
        Prop("rounds", "int", 1, doc="chained optimisations per run; round k+1 starts from round k's best"),
        Prop("chain", "enum", "per_seed", choices=("per_seed", "best_of_seeds", "along_values"),
             doc="how round k+1 starts: per_seed, from the same seed's round-k best with its final stds; "
                 "best_of_seeds (seeds 001 and 003), every seed from the best of all seeds' round k with the same "
                 "varied values, with the scenario's own initial stds (the same initial step size); the rounds of "
                 "all runs then go in step. along_values (seed 002's alteration levels): the first Vary's values "
                 "are levels in the order given, and each level's runs start from the previous level's final best "
                 "of the same seed (the first level from the scenario's init), with the scenario's initial stds"),
        Prop("chain_from", "enum", "same_seed", choices=("same_seed", "best_seed"),
             doc="with chain = along_values: each level's runs start from the previous level's final best of the "
                 "same seed (same_seed), or of the best run of all seeds with the same other values (best_seed: "
                 "the lowest fitness, among the runs that walk with chain_stop_on_fall); the levels then go in step"),
        Prop("chain_stop_on_fall", "bool", False, doc="with chain = along_values: a level starts only from a "
             "previous level whose final best walked the whole simulation (its summary's fell is false); the "
             "later levels of a run whose level fell are reported as not started, with the fall time"),
        Prop("threads_per_run", "int", 1, doc="simulation threads of each run"),
        Prop("keep_all_par", "bool", False, doc="keep every generation's .par of a finished round (default: only "
             "the best generation's and the last one's)"),
        Prop("retries", "int", 1, doc="how often a failed run is retried before it is reported as failed"),
        Prop("overrides", "any", None, doc="{ key.path = value ... } for every run"),
        Prop("Vary", "block", block=VaryBlock, repeat=True, doc="a varied property; several: every combination"),
        Prop("Fit", "block", block=FitBlock, repeat=True, doc="a fit of a summary column (default: quadratic "
             "cost of transport against the first varied property)"),
    ]


@dataclass
class Run:
    """One run of a sweep: its values of the varied properties and its seed."""

    id: str
    values: dict  # name -> value (float or str)
    seed: int
    overrides: list = field(default_factory=list)  # key.path=value for the scenario
    #: with chain = best_of_seeds: the one round this task carries out (0: all) and the .par it starts from
    round: int = 0
    start_par: str = ""


@dataclass
class SweepSpec:
    file: Path
    scenario: Path
    seeds: list
    rounds: int
    threads_per_run: int
    retries: int
    overrides: list
    varied: list  # [(name, property, [values])]
    units: dict  # varied name -> unit
    fits: list  # [dict(x, y, degree, target, use)]
    warnings: list = field(default_factory=list)  # located remarks about the sweep file (SconeWarning)
    chain: str = "per_seed"
    keep_all_par: bool = False
    chain_stop_on_fall: bool = False
    chain_from: str = "same_seed"
    #: resume rounds that stopped with an error (from their saved optimizer state) instead of reporting them;
    #: set by ``scone-py sweep --retry-errors``, not a sweep-file key
    retry_errors: bool = False

    def runs(self) -> list[Run]:
        out = []
        names = [v[0] for v in self.varied]
        for combo in itertools.product(*[v[2] for v in self.varied]) if self.varied else [()]:
            for seed in self.seeds:
                values = dict(zip(names, combo))
                label = "_".join(f"{n}={_fmt(v)}" for n, v in values.items())
                rid = re.sub(r"[^A-Za-z0-9_.=+-]", "-", f"{label + '_' if label else ''}seed{seed}")
                ov = list(self.overrides) + [o for (_, prop, _), v in zip(self.varied, combo)
                                             for o in _assignments(prop, v)]
                ov.append(f"{self.optimizer_key}.random_seed={seed}")
                out.append(Run(rid, values, seed, ov))
        return out

    optimizer_key: str = "CmaOptimizer"


def _fmt(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _assignments(prop: str, value) -> list[str]:
    """The overrides of one varied value: each of the ';'-separated properties gets the value, or, where the value
    is a word of as many ';'-separated parts, its own part."""
    props = [p.strip() for p in prop.split(";") if p.strip()]
    parts = str(value).split(";") if isinstance(value, str) and ";" in value else None
    if parts is not None and len(parts) == len(props):
        return [f"{p}={v.strip()}" for p, v in zip(props, parts)]
    return [f"{p}={_fmt(value)}" for p in props]


def _values(block: VaryBlock) -> list:
    v = block.settings
    node = block.child_node("values")
    if v.range:
        from scone_py.analysis.device_curve import parse_grid

        if node is not None:
            raise node.error("give values or range, not both", at_key=True)
        return [float(x) for x in parse_grid(v.range, f"range of {v.property}")]
    if node is None or not node.children:
        raise block.node.error(f"Vary {v.property} needs values = [ ... ] or range = start:stop:step",
                               at_key=True)
    out = []
    for c in node.children:
        try:
            out.append(float(c.value))
        except ValueError:
            out.append(c.value)
    return out


def load_spec(path: str | Path) -> SweepSpec:
    """Read and check a sweep file; SconeError with file, line and column on bad input."""
    from scone_py.dsl.parser import load_file
    from scone_py.scenario.params import ParamSet

    path = Path(path)
    if not path.is_file():
        raise SconeError(f"sweep file {path} not found", None, "give the path of a file with a Sweep { ... } block")
    root = load_file(path)
    blocks = [c for c in root.children if c.key == "Sweep"]
    if len(blocks) != 1:
        where = root.children[0] if root.children else None
        raise (where.error("a sweep file holds exactly one Sweep { ... } block", at_key=True) if where is not None
               else SconeError(f"{path} is empty", None, "write a Sweep { ... } block"))
    ctx = BuildContext(ParamSet(), path.parent)
    sweep = SweepBlock(blocks[0])
    sweep.build(ctx)
    check_keys(ctx, sweep)
    v = sweep.settings
    scenario = ctx.find_file(v.scenario, sweep.child_node("scenario"))
    overrides = []
    origins: dict[str, str] = {}  # override -> where the sweep file sets it (the note of an error it causes)
    if v.overrides is not None:
        for c in v.overrides.children:
            overrides += _flatten(c, c.key, origins)
    varied, units = [], {}
    for block in v.Vary or []:
        name = block.settings.name or block.settings.property.rsplit(".", 1)[-1]
        if any(name == n for n, _, _ in varied):
            raise block.node.error(f"two Vary blocks are named {name}", "give each a distinct name", at_key=True)
        varied.append((name, block.settings.property, _values(block)))
        units[name] = block.settings.unit
    for block, (name, prop, values) in zip(v.Vary or [], varied):
        n = len([p for p in prop.split(";") if p.strip()])
        for value in values:
            if isinstance(value, str) and ";" in value and len(value.split(";")) != n:
                raise block.child_node("values").error(
                    f"Vary {name}: the value {value!r} has {len(value.split(';'))} parts for {n} properties",
                    "give one part per property, separated by ';', or one value for all", at_key=True)
    if v.chain == "along_values" and not varied:
        raise sweep.child_node("chain").error("chain = along_values needs a Vary block (its values are the levels)",
                                              at_key=True)
    fits = []
    default_x = _default_fit_x(varied)
    for block in v.Fit or []:
        f = dataclasses.asdict(block.settings)
        f["x"] = f["x"] or default_x
        var = next((x for x in varied if x[0] == f["x"]), None)
        if var is None:
            raise block.node.error(f"Fit x = {f['x'] or '?'} is not a varied property",
                                   "name one of the Vary blocks (their name, or the property's last key)",
                                   at_key=True)
        if not all(isinstance(x, float) for x in var[2]):
            raise block.node.error(f"Fit x = {f['x']}: the values are not numbers", at_key=True)
        fits.append(f)
    if not fits and varied and all(isinstance(x, float) for x in _vary(varied, default_x)[2]):
        fits.append({"x": default_x, "y": "cost_of_transport", "degree": 2, "target": None, "use": "best",
                     "x_min": None, "x_max": None})
    seeds = [int(s) for s in v.random_seeds]
    if not seeds:
        raise sweep.child_node("random_seeds").error("random_seeds is empty", at_key=True)
    if v.rounds < 1:
        raise sweep.child_node("rounds").error("rounds must be at least 1", at_key=True)
    # the scenario must load with every run's overrides: fail before anything runs
    from scone_py.scenario.load import load_scenario

    spec = SweepSpec(path, scenario, seeds, int(v.rounds), max(1, int(v.threads_per_run)),
                     max(0, int(v.retries)), overrides, varied, units, fits, list(ctx.warnings), v.chain,
                     bool(v.keep_all_par), bool(v.chain_stop_on_fall), v.chain_from)
    for key, on in (("chain_stop_on_fall", spec.chain_stop_on_fall), ("chain_from", v.chain_from != "same_seed")):
        if on and spec.chain != "along_values":
            raise sweep.child_node(key).error(f"{key} needs chain = along_values", at_key=True)
    for block, (name, prop, values) in zip(v.Vary or [], varied):
        where = block.node.key_loc
        for value in values:
            for item in _assignments(prop, value):
                origins.setdefault(item, f"set by the sweep file's Vary {name} ({item}), {where}")
    probe = load_scenario(scenario, overrides=spec.runs()[0].overrides, override_origins=origins)
    spec.optimizer_key = probe.optimizer.node.key if probe.optimizer is not None else "CmaOptimizer"
    for run in spec.runs():
        load_scenario(scenario, overrides=run.overrides, override_origins=origins)
    return spec


def _flatten(node, prefix: str, origins: dict[str, str]) -> list[str]:
    """The overrides of a sweep file's ``overrides`` entry (key.path=value), each one's place noted in origins."""
    if node.children:
        return [x for c in node.children for x in _flatten(c, f"{prefix}.{c.key}", origins)]
    item = f"{prefix}={node.value}"
    origins.setdefault(item, f"set in the sweep file's overrides ({item}), {node.value_loc or node.key_loc}")
    return [item]


# -- one run ------------------------------------------------------------------------------------------------------
def results_folder(root: Path) -> Path | None:
    """The results folder an optimisation wrote under ``root`` (the newest, if several)."""
    if not root.is_dir():
        return None
    found = sorted((p for p in root.iterdir() if p.is_dir() and (p / "config.scone").is_file()),
                   key=lambda p: p.stat().st_mtime)
    return found[-1] if found else None


def _generation_pars(folder: Path) -> dict[int, tuple[float, Path]]:
    """generation -> (best fitness in the name, path) of a results folder's GGGG_MEDIAN_BEST.par files, without the
    copy of the file the optimisation started from (a chained round starts from another round's generation file,
    whose name looks the same)."""
    config = folder / "config.scone"
    files = re.findall(r'file = "?([^"\s]+)"?', config.read_text()) if config.is_file() else []
    started = {Path(f).name: Path(f) if Path(f).is_absolute() else folder / f for f in files}
    pars = {}
    for p in folder.glob("*.par"):
        m = re.fullmatch(r"(\d+)_([-0-9.e+]+)_([-0-9.e+]+)\.par", p.name)
        if m and not _is_start_copy(p, started.get(p.name)):
            pars[int(m.group(1))] = (float(m.group(3)), p)
    return pars


def _is_start_copy(par: Path, start: Path | None) -> bool:
    """Whether ``par`` is the copy of the file its optimisation started from (same name; the same bytes where the
    start file is still there): a generation's own file can carry the same name (generation 0 of a round that
    started from another round's generation 0, both with every simulation fallen, for example) and then replaced
    the copy."""
    if start is None:
        return False
    try:
        return start.resolve() == par.resolve() or start.read_bytes() == par.read_bytes()
    except OSError:
        return True  # the start file is gone: by its name, as before


def best_par(folder: Path) -> Path | None:
    """The .par of the generation with the best fitness in history.txt (the lowest, or the highest where the
    optimisation maximised; full precision: the file names GGGG_MEDIAN_BEST.par clip large values), else the best in
    the file names."""
    from scone_py.optim.results import maximizes

    high = maximizes(folder)
    pars = _generation_pars(folder)
    if not pars:
        return None
    history = []
    if (folder / "history.txt").is_file():
        for line in (folder / "history.txt").read_text().splitlines()[1:]:
            parts = line.split("\t")
            try:
                history.append((float(parts[1]), int(parts[0])))
            except (ValueError, IndexError):
                continue
    for _, g in sorted(history, key=lambda r: (-r[0] if high else r[0], r[1])):
        if g in pars:
            return pars[g][1]
    return (max if high else min)(pars.values(), key=lambda x: x[0])[1]


def prune_pars(folder: Path) -> int:
    """Delete a results folder's intermediate generation .par files, keeping the best generation's (best_par, the
    start of a chained round and the run's result) and the newest one; returns how many were deleted. A sweep's
    folders then hold what a resume and the summary need (docs/sweeps.md), not every improvement's file."""
    pars = {g: p for g, (_, p) in _generation_pars(folder).items()}
    if len(pars) <= 2:
        return 0
    keep = {best_par(folder), pars[max(pars)]}
    removed = 0
    for p in pars.values():
        if p not in keep:
            p.unlink()
            removed += 1
    return removed


def prune_sweep(folder: Path) -> int:
    """prune_pars on every round of a sweep folder; returns the number of files deleted."""
    return sum(prune_pars(f) for f in Path(folder).glob("runs/*/round*/*") if (f / "config.scone").is_file())


def best_fitness(folder: Path) -> float:
    """The best fitness in a results folder's history.txt: the lowest (inf without one), or the highest (-inf)
    where the optimisation maximised."""
    from scone_py.optim.results import maximizes

    high = maximizes(folder)
    out = -float("inf") if high else float("inf")
    history = folder / "history.txt"
    if history.is_file():
        for line in history.read_text().splitlines()[1:]:
            try:
                out = (max if high else min)(out, float(line.split("\t")[1]))
            except (ValueError, IndexError):
                continue
    return out


def _chain_overrides(scenario: Path, opt_key: str, par: Path, keep_std: bool = False) -> list[str]:
    """Overrides that make a round start from the previous round's best: the first init block's file, or the
    optimizer's init_file when it has no init block; with the .par's stds, or (``keep_std``) with the init block's
    own std settings."""
    from scone_py.dsl.parser import load_file

    root = load_file(scenario)
    if root.query(f"{opt_key}.init") is not None:
        given = [f"{opt_key}.init.file={par}", f"{opt_key}.init.use_best_as_mean=1"]
        if keep_std:
            return given
        return given + [f"{opt_key}.init.use_std=1", f"{opt_key}.init.std_factor=1", f"{opt_key}.init.std_offset=0"]
    return [f"{opt_key}.init_file={par}", f"{opt_key}.use_init_file=1", f"{opt_key}.use_init_file_best_as_mean=1"]


PROGRESS_INTERVAL_S = 60.0
"""How often (wall seconds) a running round records its session's CPU time so far in provenance.json, so that a
process cut off without a chance to close its session (a machine shut down, SIGKILL) loses at most this much."""

CUT_OFF = "cut off (the process ended without closing its session: CPU and wall time up to its last record)"


def _read_provenance(root: Path) -> dict:
    path = root / "provenance.json"
    return json.loads(path.read_text()) if path.is_file() else {"sessions": []}


def _write_provenance(root: Path, doc: dict) -> None:
    """Write ``doc`` with its ``cpu_seconds``: the closed sessions' plus the open one's so far."""
    from scone_py.core.parfile import write_atomic

    open_cpu = doc["open_session"]["cpu_seconds"] if "open_session" in doc else 0.0
    doc["cpu_seconds"] = round(sum(x["cpu_seconds"] for x in doc["sessions"]) + open_cpu, 1)
    root.mkdir(parents=True, exist_ok=True)
    write_atomic(root / "provenance.json", json.dumps(doc, indent=1))


def _session(source: dict, started: float, cpu0: float, wall0: float, outcome: str) -> dict:
    return {**source, "started": time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(started)),
            "wall_seconds": round(time.perf_counter() - wall0, 1),
            "cpu_seconds": round(time.process_time() - cpu0, 1), "outcome": outcome}


def _close_cut_off_session(root: Path) -> None:
    """A session still open in ``root/provenance.json`` belongs to a process that was cut off: keep it, with what it
    last recorded, as a closed session (outcome CUT_OFF)."""
    doc = _read_provenance(root)
    if "open_session" in doc:
        doc["sessions"].append({**doc.pop("open_session"), "outcome": CUT_OFF})
        _write_provenance(root, doc)


def _record_progress(root: Path, source: dict, started: float, cpu0: float, wall0: float) -> None:
    """Record the running session so far as ``open_session`` in ``root/provenance.json``."""
    doc = _read_provenance(root)
    doc["open_session"] = _session(source, started, cpu0, wall0, "running")
    _write_provenance(root, doc)


def _progress_recorder(root: Path, source: dict, started: float, cpu0: float, wall0: float):
    """An ``on_generation`` callback that records the session's progress at most every PROGRESS_INTERVAL_S wall
    seconds."""
    interval = PROGRESS_INTERVAL_S
    last = [time.perf_counter()]

    def on_generation(info) -> None:
        now = time.perf_counter()
        if now - last[0] >= interval:
            last[0] = now
            _record_progress(root, source, started, cpu0, wall0)

    return on_generation


def _record_session(root: Path, source: dict, started: float, cpu0: float, wall0: float, outcome: str) -> None:
    """Append one working session of a round to ``root/provenance.json``: the source commit it started on
    (``source``, source_commit() at its start), when it started, its wall time and the CPU time of the worker
    process (every thread: core-seconds), and how it ended. It replaces the session's progress record."""
    doc = _read_provenance(root)
    doc.pop("open_session", None)
    doc["sessions"].append(_session(source, started, cpu0, wall0, outcome))
    _write_provenance(root, doc)


def run_environments(run_dir: Path) -> list:
    """The numeric environment of every working session of every round of a run (from the rounds'
    provenance.json; None for a session that did not record it): what its recorded fitnesses were computed in."""
    out: list = []
    for prov in sorted(Path(run_dir).glob("round*/provenance.json")):
        out += [s.get("environment") for s in json.loads(prov.read_text()).get("sessions", [])]
    return out


def cpu_hours(folder: Path) -> float:
    """Core-hours the sweep's rounds have recorded (their provenance.json files)."""
    total = 0.0
    for p in sorted(Path(folder).glob("runs/*/round*/provenance.json")):  # one order on every file system
        total += float(json.loads(p.read_text()).get("cpu_seconds", 0.0))
    return total / 3600.0


def resumable_overrides(overrides: list[str]) -> list[str]:
    """The overrides a resumed round honours: the optimizer's stop conditions and output settings
    (``cmaes.RESUMABLE_SETTINGS``). So a sweep file's ``overrides { CmaOptimizer.max_generations = N }``, written or
    changed after a round started, caps that round too when the sweep resumes it (a round already past N stops at
    once); the objective and parameters of a started round stay those it started with."""
    from scone_py.optim.cmaes import is_resumable

    return [item for item in overrides if is_resumable(item)]


def max_generations(spec: SweepSpec) -> int | None:
    """The sweep file's generation cap (``overrides { CmaOptimizer.max_generations = N }``), else None."""
    for item in spec.overrides:
        key, _, value = item.partition("=")
        if key.strip().split(".")[-1] == "max_generations":
            try:
                return int(float(value))
            except ValueError:
                return None
    return None


def sweep_status(spec: SweepSpec, output: str | Path | None = None) -> dict:
    """Where a sweep stands, read from its folder (nothing runs): per run and round its state (finished, running,
    interrupted, error, pending), generations, best fitness and core-hours; the totals; and, where the sweep file
    caps the generations, the rounds' generations still to run and what they cost at the core-seconds per
    generation measured on the rounds whose CPU time is recorded (a round records it every minute while it runs
    and when its session ends).
    Returns {"folder", "rounds": [...], "core_hours", "generations", "cap", "remaining_generations",
    "core_seconds_per_generation", "remaining_core_hours"}."""
    from scone_py.optim.results import read_folder

    folder = sweep_folder(spec, output)
    rows = []
    total_gens, total_cpu, timed_gens = 0, 0.0, 0
    for run in spec.runs():
        for k in range(1, spec.rounds + 1):
            root = folder / "runs" / run.id / f"round{k}"
            found = results_folder(root)
            prov = root / "provenance.json"
            cpu = float(json.loads(prov.read_text()).get("cpu_seconds", 0.0)) if prov.is_file() else 0.0
            row = {"run": run.id, "round": k, "state": "pending", "generations": 0, "best_fitness": None,
                   "core_hours": cpu / 3600.0}
            if found is not None and (found / "history.txt").is_file():
                info = read_folder(found)
                row.update(state=info.status, generations=info.generations, best_fitness=info.best_fitness)
            rows.append(row)
            total_gens += row["generations"]
            total_cpu += cpu
            if cpu > 0:  # recorded when a session ends, and every PROGRESS_INTERVAL_S while it runs
                timed_gens += row["generations"]
    cap = max_generations(spec)
    out = {"folder": str(folder), "rounds": rows, "core_hours": total_cpu / 3600.0, "generations": total_gens,
           "cap": cap, "remaining_generations": None, "core_seconds_per_generation": None,
           "remaining_core_hours": None}
    if cap is not None:
        left = sum(max(cap - r["generations"], 0) for r in rows if r["state"] not in ("finished", "error"))
        out["remaining_generations"] = left
        if timed_gens:
            rate = total_cpu / timed_gens
            out["core_seconds_per_generation"] = rate
            out["remaining_core_hours"] = left * rate / 3600.0
    return out


def run_rounds(spec: SweepSpec, run: Run, run_dir: Path, log=None) -> dict:
    """Carry out (or continue) every round of one run, then evaluate its final best: the run's summary row. A task
    of one round (``run.round``, chain = best_of_seeds) carries out that round from ``run.start_par`` and returns
    {"round": k} until the last round."""
    from scone_py.optim.results import read_folder
    from scone_py.optim.run import optimize

    quiet = log or (lambda msg: None)
    previous = None
    keep_std = spec.chain in ("best_of_seeds", "along_values")
    rounds = [run.round] if run.round else range(1, spec.rounds + 1)
    for k in rounds:
        root = run_dir / f"round{k}"
        folder = results_folder(root)
        status = read_folder(folder).status if folder is not None and (folder / "history.txt").is_file() else None
        if status == "finished":
            previous = folder
            if not spec.keep_all_par:
                prune_pars(folder)
            continue
        if status == "error" and not (spec.retry_errors and (folder / "optimizer.state").is_file()):
            raise RuntimeError(f"round {k} stopped with an error: {read_folder(folder).reason} (after a fix, "
                               "scone-py sweep --retry-errors resumes it)")
        _close_cut_off_session(root)
        source, started, cpu0, wall0 = source_commit(), time.time(), time.process_time(), time.perf_counter()
        progress = _progress_recorder(root, source, started, cpu0, wall0)
        outcome = "interrupted"
        try:
            if folder is not None and (folder / "optimizer.state").is_file():
                result = optimize(None, resumable_overrides(run.overrides), output_root=root,
                                  jobs=spec.threads_per_run, resume=folder, log=quiet, on_generation=progress)
            else:
                if folder is not None:
                    shutil.rmtree(folder)  # killed before its first generation: start it again
                overrides = list(run.overrides)
                par = best_par(previous) if previous is not None else Path(run.start_par) if run.start_par else None
                if par is None and k > 1:
                    raise RuntimeError(f"round {k - 1} wrote no .par to start round {k} from")
                if par is not None:
                    overrides += _chain_overrides(spec.scenario, spec.optimizer_key, par.resolve(), keep_std)
                result = optimize(spec.scenario, overrides, output_root=root, jobs=spec.threads_per_run, log=quiet,
                                  on_generation=progress)
            outcome = result.stop_reason or ("error" if result.error else "finished")
        finally:
            _record_session(root, source, started, cpu0, wall0, outcome)
        if result.stop_reason == "interrupted":
            raise KeyboardInterrupt
        if result.error:
            raise RuntimeError(f"round {k}: {result.stop_reason}")
        previous = result.folder
        if not spec.keep_all_par:
            prune_pars(previous)
    if run.round and run.round < spec.rounds:
        return {"round": run.round}
    return summarize_run(spec, run, run_dir, previous)


def evaluate_row(config: Path, par: Path, overrides: list[str] | None = None) -> dict:
    """Fitness, the simulated time [s] and whether it ended early (``fell``), every measure's raw value
    (``measure.<name>...``), the gait parameters (with the cost of transport) and each side's seed features
    (``r.peak_ankle_dorsiflexion`` ...) of ``par`` simulated on ``config`` (with ``overrides``, key.path=value)."""
    from scone_py.analysis.inverse_dynamics import model_info
    from scone_py.analysis.report import analyze
    from scone_py.api import evaluate

    ev = evaluate(config, par=par, overrides=overrides)
    row: dict = {"fitness": ev.fitness, "sim_time": ev.sim_time, "fell": ev.fell}
    (top, tree), = ev.measures.items()
    row["measure." + top] = tree["raw"]
    row.update(_flat_measures(tree["children"]))
    result = analyze(ev.channels, None, model_info(config))
    row.update(result["gait"])
    for side, feats in result.get("features", {}).items():
        for key, value in feats.items():
            row[f"{side}.{key}"] = value
    return row


def summarize_run(spec: SweepSpec, run: Run, run_dir: Path, folder: Path) -> dict:
    """Evaluate the final best .par (with recording) and keep what the summary table needs in summary.json."""
    from scone_py.core.parfile import write_atomic
    from scone_py.optim.results import read_folder

    cached = run_dir / "summary.json"
    if cached.is_file():
        return json.loads(cached.read_text())
    par = best_par(folder)
    values = evaluate_row(folder / "config.scone", par)
    row = {"run": run.id, **run.values, "seed": run.seed, "status": "finished", "fitness": values.pop("fitness"),
           "generations": sum(read_folder(results_folder(run_dir / f"round{k}")).generations
                              for k in range(1, spec.rounds + 1)),
           "par": str(par), "error": "", **values}
    write_atomic(cached, json.dumps(row, indent=1))
    return row


def _flat_measures(tree: dict, prefix: str = "measure.") -> dict:
    out = {}
    for name, node in tree.items():
        key = prefix + name
        out[key] = node["raw"]
        out.update(_flat_measures(node["children"], key + "."))
    return out


# -- the whole sweep ----------------------------------------------------------------------------------------------
def sweep_folder(spec: SweepSpec, output: str | Path | None) -> Path:
    return Path(output) if output else spec.file.with_name(spec.file.stem + "_sweep")


def _write_manifest(folder: Path, spec: SweepSpec, runs: list[Run], status: dict) -> None:
    from scone_py.core.parfile import write_atomic

    doc = {"sweep": str(spec.file), "scenario": str(spec.scenario), "rounds": spec.rounds, "chain": spec.chain,
           "seeds": spec.seeds,
           "varied": [{"name": n, "property": p, "values": v} for n, p, v in spec.varied],
           "overrides": spec.overrides, "fits": spec.fits,
           "runs": [{**asdict(r), **status.get(r.id, {"status": "pending"})} for r in runs]}
    write_atomic(folder / "manifest.json", json.dumps(doc, indent=1))


def _default_fit_x(varied: list) -> str:
    """The x of a Fit that names none: the first Vary with more than one numeric value (a Vary with one value
    sets a condition, such as the weakness of the model, and cannot be fitted over), else the first Vary."""
    for name, _, values in varied:
        if len(values) > 1 and all(isinstance(x, float) for x in values):
            return name
    return varied[0][0] if varied else ""


def _vary(varied: list, name: str) -> tuple:
    return next(x for x in varied if x[0] == name)


def _summary_is_current(spec: SweepSpec, run_dir: Path) -> bool:
    """Whether a run's summary.json stands for the sweep as now written: it exists and the run's last round
    (``round{rounds}``) has a results folder. A summary written before ``rounds`` was raised is removed, so running
    the file again carries out the new rounds from the finished ones (round k + 1 from round k's best)."""
    summary = run_dir / "summary.json"
    if not summary.is_file():
        return False
    if results_folder(run_dir / f"round{spec.rounds}") is not None:
        return True
    summary.unlink()
    return False


def run_sweep(spec: SweepSpec, output: str | Path | None = None, backend: str = "local", cores: int = 0,
              address: str | None = None, log=print) -> dict:
    """Run (or continue) every run of the sweep on a backend, then write the summary, fits and plots. Returns
    {"folder", "runs", "finished", "failed": [(run, message)], "summary", "fits"}."""
    stop_on_signals()
    _loaded_code()  # the commit the runs' code comes from: read now, before any run starts
    folder = sweep_folder(spec, output)
    (folder / "runs").mkdir(parents=True, exist_ok=True)
    runs = spec.runs()
    status: dict = {}
    todo = []
    for r in runs:
        if _summary_is_current(spec, folder / "runs" / r.id):
            status[r.id] = {"status": "finished"}
        else:
            todo.append(r)
    _write_manifest(folder, spec, runs, status)
    skipped = len(runs) - len(todo)
    log(f"sweep {spec.file.name}: {len(runs)} runs ({skipped} finished before), {spec.rounds} round(s) each; "
        f"folder {folder}")
    be = make_backend(backend, cores=cores, threads_per_run=spec.threads_per_run, address=address, log=log)

    def done(run: Run, row: dict | None, error: str | None, attempts: int) -> None:
        status[run.id] = ({"status": "finished", "attempts": attempts} if error is None
                          else {"status": "failed", "error": error, "attempts": attempts})
        _write_manifest(folder, spec, runs, status)
        log(f"run {run.id}: " + ("finished" if error is None else f"FAILED after {attempts} attempt(s): {error}"))

    try:
        if spec.chain == "best_of_seeds" and spec.rounds > 1:
            _rounds_in_step(spec, be, folder, runs, todo, status, done, log)
        elif spec.chain == "along_values" and spec.varied:
            _along_values(spec, be, folder, runs, todo, done, log)
        else:
            be.run_all(execute_run, spec, todo, folder / "runs", spec.retries, done)
    finally:
        be.close()
    return write_results(spec, folder, runs, status, log)


def best_of_seeds(spec: SweepSpec, folder: Path, run: Run, k: int) -> tuple[float, Path] | None:
    """(fitness, .par) of the best finished round k among the runs with ``run``'s varied values (all seeds)."""
    from scone_py.optim.results import maximizes, read_folder

    best = None
    for other in spec.runs():
        if other.values != run.values:
            continue
        found = results_folder(folder / "runs" / other.id / f"round{k}")
        if found is None or not (found / "history.txt").is_file() or read_folder(found).status != "finished":
            continue
        par = best_par(found)
        f = best_fitness(found)
        if par is not None and (best is None or (f > best[0] if maximizes(found) else f < best[0])):
            best = (f, par)
    return best


def _fell(summary: Path) -> float | None:
    """The simulated time [s] at which a finished run's final best fell, from its summary.json; None if it walked
    the whole simulation (or the summary does not say)."""
    row = json.loads(summary.read_text())
    return float(row["sim_time"]) if row.get("fell") else None


def _along_values(spec: SweepSpec, be, folder: Path, runs: list[Run], todo: list[Run], done, log) -> None:
    """chain = along_values: the first Vary's values are levels; the runs of level i start once level i - 1 is
    done, each from the final best .par of the run with the previous level and the same other values: of the same
    seed (chain_from = same_seed) or of the seed with the lowest final fitness (best_seed; among those that walk with
    chain_stop_on_fall)."""
    name, _, levels = spec.varied[0]
    level_of = {r.id: v for r in runs for k, v in r.values.items() if k == name}
    others = {r.id: (r.seed, tuple((k, v) for k, v in r.values.items() if k != name)) for r in runs}
    waiting = {r.id for r in todo}
    best_seed = spec.chain_from == "best_seed"
    chain_of = (lambda r: others[r.id][1]) if best_seed else (lambda r: others[r.id])  # the runs that share a start
    stopped: dict = {}  # chain -> why it stopped (chain_stop_on_fall)
    for i, level in enumerate(levels):
        tasks = []
        for r in runs:
            if level_of[r.id] != level or r.id not in waiting:
                continue
            start = ""
            if chain_of(r) in stopped:
                done(r, None, f"not started: {stopped[chain_of(r)]}", 1)
                continue
            if i > 0:
                before = [p for p in runs if level_of[p.id] == levels[i - 1] and chain_of(p) == chain_of(r)]
                found = [(p, results_folder(folder / "runs" / p.id / f"round{spec.rounds}")) for p in before
                         if (folder / "runs" / p.id / "summary.json").is_file()]
                found = [(p, f) for p, f in found if f is not None and best_par(f) is not None]
                if not found or (not best_seed and len(found) < len(before)):
                    done(r, None, f"the previous level ({name} = {_fmt(levels[i - 1])}) has no finished result to "
                                  "start from", 1)
                    continue
                fell = {p.id: _fell(folder / "runs" / p.id / "summary.json") for p, _ in found}
                if spec.chain_stop_on_fall:
                    walking = [(p, f) for p, f in found if fell[p.id] is None]
                    if not walking:
                        when = ", ".join(f"{fell[p.id]:.3f} s" for p, _ in found)
                        stopped[chain_of(r)] = (f"the chain stopped at {name} = {_fmt(levels[i - 1])}, whose best "
                                                f"gait falls at {when} (chain_stop_on_fall)")
                        done(r, None, f"not started: {stopped[chain_of(r)]}", 1)
                        continue
                    found = walking
                from scone_py.optim.results import maximizes

                pick = max if maximizes(found[0][1]) else min
                _, last = pick(found, key=lambda pf: best_fitness(pf[1]))
                start = str(best_par(last).resolve())
            tasks.append(dataclasses.replace(r, start_par=start))
        if tasks:
            log(f"{name} = {_fmt(level)}: {len(tasks)} run(s)" + (f", each from {name} = {_fmt(levels[i - 1])}"
                                                                 if i else ""))
            be.run_all(execute_run, spec, tasks, folder / "runs", spec.retries, done)


def _rounds_in_step(spec: SweepSpec, be, folder: Path, runs: list[Run], todo: list[Run], status: dict, done,
                    log) -> None:
    """chain = best_of_seeds: round k of every unfinished run, then round k + 1 of each from the best round k of
    the runs that share its varied values (seeds 001 and 003: five seeds in parallel, the next round of all five
    from the best of them)."""
    active = list(todo)
    for k in range(1, spec.rounds + 1):
        tasks = []
        for r in active:
            start = ""
            if k > 1:
                best = best_of_seeds(spec, folder, r, k - 1)
                if best is None:
                    done(r, None, f"no finished round {k - 1} among its seeds to start round {k} from", 1)
                    continue
                start = str(best[1].resolve())
            tasks.append(dataclasses.replace(r, round=k, start_par=start))
        failed: set[str] = set()

        def done_round(task: Run, row: dict | None, error: str | None, attempts: int, k=k, failed=failed) -> None:
            if error is not None or k == spec.rounds:
                done(task, row, error, attempts)
                if error is not None:
                    failed.add(task.id)
                return
            status[task.id] = {"status": f"round {k} finished"}
            _write_manifest(folder, spec, runs, status)
            log(f"run {task.id}: round {k} finished")

        log(f"round {k}: {len(tasks)} run(s)" + (" (each from the best round "
                                                 f"{k - 1} of its seeds)" if k > 1 else ""))
        be.run_all(execute_run, spec, tasks, folder / "runs", spec.retries, done_round)
        active = [r for r in tasks if r.id not in failed]
        active = [dataclasses.replace(r, round=0, start_par="") for r in active]


def _columns(rows: list[dict], spec: SweepSpec) -> list[str]:
    first = ["run", *[n for n, _, _ in spec.varied], "seed", "status", "fitness", "generations"]
    rest = []
    for r in rows:
        for k in r:
            if k not in first and k not in rest and k not in ("par", "error"):
                rest.append(k)
    return first + rest + ["error", "par"]


def write_results(spec: SweepSpec, folder: Path, runs: list[Run], status: dict, log=print) -> dict:
    """summary.csv, fits.json and plots/ from the finished runs' summary.json files."""
    from scone_py.analysis.fits import fit_rows
    from scone_py.core.parfile import write_atomic

    rows = []
    for r in runs:
        f = folder / "runs" / r.id / "summary.json"
        if f.is_file():
            rows.append(json.loads(f.read_text()))
        else:
            st = status.get(r.id, {})
            rows.append({"run": r.id, **r.values, "seed": r.seed, "status": st.get("status", "pending"),
                         "error": st.get("error", "")})
    cols = _columns(rows, spec)
    buf = io.StringIO()
    w = csv.DictWriter(buf, cols, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow({k: ("" if row.get(k) is None else row.get(k, "")) for k in cols})
    write_atomic(folder / "summary.csv", buf.getvalue())
    finished = [r for r in rows if r.get("status") == "finished"]
    fits = [fit_rows(finished, f["x"], f["y"], int(f["degree"]), f["use"], f.get("x_min"), f.get("x_max"),
                     f.get("target")) for f in spec.fits]
    write_atomic(folder / "fits.json", json.dumps(fits, indent=1))
    plots = _plots(spec, folder, finished, fits, log)
    failed = [(r.id, status[r.id].get("error", "")) for r in runs if status.get(r.id, {}).get("status") == "failed"]
    return {"folder": folder, "runs": len(runs), "finished": len(finished), "failed": failed,
            "summary": folder / "summary.csv", "fits": fits, "plots": plots}


GAIT_UNITS = {"speed": "m/s", "stride_length": "m", "stride_time": "s", "cadence": "steps/min",
              "duty_factor": "fraction of the stride", "cost_of_transport": "J/(kg m)"}


def label(column: str, units: dict) -> str:
    """A summary column with its unit, for axes: ``cost_of_transport (J/(kg m))``, ``r.peak_ankle_moment (N m/kg)``."""
    from scone_py.analysis.features import UNITS

    unit = units.get(column) or GAIT_UNITS.get(column) or UNITS.get(column.split(".", 1)[-1], "")
    return f"{column} ({unit})" if unit else column


def _plots(spec: SweepSpec, folder: Path, finished: list[dict], fits: list[dict], log) -> list[str]:
    try:
        from scone_py.analysis import plots
        plots.pyplot()
    except SconeError as e:
        log(f"no plots: {e.message} ({e.hint})")
        return []
    out = []
    for _k, f in enumerate(fits):
        if not f["points"]:
            continue
        pts = np.array(f["points"])
        name = re.sub(r"[^A-Za-z0-9_.-]", "_", f"{f['y']}_vs_{f['x']}")
        seeds = None
        if f["use"] == "all":
            seeds = np.array(f["seeds"])
        out.append(str(plots.sweep_trends(pts[:, 0], pts[:, 1], folder / "plots" / f"{name}.png",
                                          label(f["x"], spec.units), label(f["y"], spec.units),
                                          f if f.get("coefficients") else None, seeds,
                                          f"{spec.file.stem}: {f['y']} ({f['use']} runs)")))
    last = [results_folder(folder / "runs" / r["run"] / f"round{spec.rounds}") for r in finished]
    last = [p for p in last if p is not None]
    if last:
        out.append(str(plots.optimization_history(last, folder / "plots" / "history.png", spec.file.stem)))
    return out


def stop_on_signals() -> None:
    """Ctrl-C (SIGINT) and SIGTERM end a run as an interruption: the optimiser saves its state and the round its
    session (provenance.json). Also where the shell started the sweep in the background, which ignores SIGINT for
    it, and where the signal arrives inside a finalizer (core.signals). Only in a process's main thread."""
    from scone_py.core.signals import interrupt_on_signals

    interrupt_on_signals(sigint=True)


def execute_run(spec, run, runs_dir: Path) -> dict:
    """One sweep run, in a worker: every round, then the summary row."""
    stop_on_signals()
    run_dir = Path(runs_dir) / run.id
    run_dir.mkdir(parents=True, exist_ok=True)
    try:
        return run_rounds(spec, run, run_dir)
    except SconeError as e:
        raise RuntimeError(str(e)) from None
    except KeyboardInterrupt:
        import multiprocessing
        import os

        if multiprocessing.parent_process() is not None:
            # a pool worker: its round is saved; end the process, or the pool hands it the next queued run
            os._exit(130)
        raise
    except Exception as e:  # a message the manifest can hold, with where it came from
        tb = traceback.extract_tb(e.__traceback__)[-1]
        raise RuntimeError(f"{type(e).__name__}: {e} ({Path(tb.filename).name}:{tb.lineno})") from None
    finally:
        idle_in_pool()
