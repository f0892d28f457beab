"""scone-py's Python API, in the spirit of SCONE's ``sconepy``: load a scenario, list its parameters, evaluate a
``.par`` file or a parameter vector, run an optimisation.

>>> import scone_py
>>> sc = scone_py.load("gait/H0918v3_RS2.scone", ["CmaOptimizer.SimulationObjective.max_duration=2"])  # doctest: +SKIP
>>> [p["name"] for p in scone_py.parameters(sc)][:2]                                              # doctest: +SKIP
['S00011.vasti.C0', 'S00011.vasti.KF']
>>> ev = scone_py.evaluate(sc, par="0123_1.234_1.100.par")                                       # doctest: +SKIP
>>> ev.fitness, ev.channels["soleus_r.activation"][:3]                                          # doctest: +SKIP

Everything here is plain data: dicts, floats and NumPy arrays.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from scone_py.core.errors import SconeError
from scone_py.scenario.load import Scenario, load_scenario

#: SCONE's data.frequency: samples per second in the recorded time series and the .sto
STORAGE_FREQUENCY = 100.0


def load(file: str | Path, overrides: list[str] | None = None, lenient: bool = False) -> Scenario:
    """Load and validate a scenario (``key.path=value`` overrides as on the command line; ``lenient``: unknown keys
    are warnings, as in SCONE, instead of errors)."""
    return load_scenario(file, overrides=overrides, lenient=lenient)


def parameters(scenario: Scenario) -> list[dict]:
    """The free parameters in SCONE's order: dicts with ``name``, ``mean``, ``std``, ``min``, ``max``."""
    return scenario.parameter_table()


@dataclass
class Evaluation:
    """The result of simulating one parameter set."""

    fitness: float  #: SCONE's fitness (the top measure's weighted result); NaN when the simulation failed
    measures: dict  #: {name: {"raw", "weighted", "children": {...}}} of the measure tree
    sim_time: float  #: simulated time [s] until the end or termination
    fell: bool  #: a measure ended the simulation before max_duration (for gait: the body fell)
    distance: float  #: forward displacement of the centre of mass [m]
    speed: float  #: distance / sim_time [m/s]
    wall_time: float  #: seconds the evaluation took in all: start-up and simulation
    channels: dict = field(repr=False, default_factory=dict)  #: name -> samples at 100 Hz, "time" first
    error: str | None = None  #: why the simulation failed, or None
    warnings: list = field(default_factory=list)  #: the scenario's warnings (located), then the .par's misfits
    startup_time: float = 0.0  #: seconds spent before the first step: loading, compiling, equilibrating muscles
    simulation_time: float = 0.0  #: seconds the simulation itself took (stepping, controller, measures, recording)

    def as_json(self) -> dict:
        """The summary ``scone-py evaluate --json`` prints (without the channels)."""
        return {"fitness": self.fitness, "measures": self.measures, "sim_time": self.sim_time, "fell": self.fell,
                "distance": self.distance, "speed": self.speed, "wall_time": self.wall_time,
                "startup_time": self.startup_time, "simulation_time": self.simulation_time, "error": self.error}


def _measure_tree(node: dict) -> dict:
    """{name: {raw, weighted, type, children}}; siblings with the same name get ``#1``, ``#2``, ... appended."""
    children: dict = {}
    for c in node["children"]:
        (name, sub), = _measure_tree(c).items()
        key, k = name, 0
        while key in children:
            k += 1
            key = f"{name}#{k}"
        children[key] = sub
    return {node["name"]: {"raw": node["raw"][0], "weighted": node["weighted"][0], "type": node["type"],
                           "children": children}}


def evaluate(scenario: str | Path | Scenario, par: str | Path | None = None,
             values: dict[str, float] | list[float] | np.ndarray | None = None, overrides: list[str] | None = None,
             strict: bool = False, record: bool = True, use_mean: bool = False) -> Evaluation:
    """Simulate the scenario with the parameters of a ``.par`` file (its best column, or with ``use_mean`` its mean
    column; missing names take the scenario's mean), a dict of name -> value, or a vector in parameter order;
    neither gives the means.

    ``record`` keeps SCONE's channels (see ``scone_py.simulation.recording``) in ``Evaluation.channels``.
    """
    from scone_py.core.parfile import read_par, rounded
    from scone_py.scenario.init import values_from_par
    from scone_py.simulation.batch import BatchSimulation

    started = time.perf_counter()
    if isinstance(scenario, Scenario):
        sc, file = scenario, scenario.file
        if overrides:
            sc = load_scenario(file, overrides=overrides)
        overrides = sc.overrides
    else:
        file = Path(scenario)
        sc = load_scenario(file, overrides=overrides)
    names = sc.params.names()
    warnings: list = list(sc.warnings)  # the scenario's own: keys without effect, unused keys, ...
    if par is not None:
        vals = values_from_par(sc.params, read_par(Path(par)), str(par), strict=strict, use_mean=use_mean)
        warnings += vals.warnings(str(par))
        point = dict(zip(names, vals.values))
    elif values is None:
        point = {p.name: rounded(p.mean) for p in sc.params}
    elif isinstance(values, dict):
        unknown = sorted(set(values) - set(names))
        if unknown:
            raise SconeError(f"unknown parameter(s): {', '.join(unknown)}", None,
                             "scone_py.parameters(scenario) lists the names")
        point = {p.name: rounded(p.mean) for p in sc.params}
        point.update({k: float(v) for k, v in values.items()})
    else:
        vec = np.asarray(values, dtype=float).ravel()
        if vec.size != len(names):
            raise SconeError(f"the vector has {vec.size} values; the scenario has {len(names)} parameters")
        point = dict(zip(names, vec.tolist()))
    sim = BatchSimulation(file, [point], nthread=1, overrides=overrides,
                          record=STORAGE_FREQUENCY if record else None)
    warnings += sim.warnings
    sim.prepare()  # the compiled control step's kernel: loaded (or compiled) now, so that it counts as start-up
    if sim.plant.callback:
        from scone_py.plant.callback import plant_callback

        plant_callback()  # the same (after the kernel: a helper may be compiling it meanwhile)
    stepping = time.perf_counter()
    sim.run()
    fitness = float(sim.fitness()[0])
    if not np.isfinite(fitness):  # diverged at the plant's fixed step: again at a finer one, as the optimiser does
        from scone_py.simulation.refine import resimulate

        def make(chunk, step):
            return BatchSimulation(file, chunk, nthread=1, overrides=overrides, integration_step=step,
                                   record=STORAGE_FREQUENCY if record else None)

        fitness, _, sim, _, note = resimulate(make, point, float(sim.plant.dt), sim.errors()[0])
        warnings.append(note)
    done = time.perf_counter()
    if sim.measure is None:
        raise SconeError(f"{file.name}: the objective has no measure to evaluate", None,
                         "add a measure block (a CompositeMeasure, a GaitMeasure, ...) to the objective")
    report = sim.measure.report(sim.end_time, sim.max_duration)[0]
    channels = sim.recorder.arrays(0) if sim.recorder is not None else {}
    com_x = np.array([c[0, 0] for c in sim.trajectory.com]) if sim.trajectory.com else None
    sim_time = float(sim.end_time[0])
    distance = float(com_x[-1] - com_x[0]) if com_x is not None and com_x.size else 0.0
    error = sim.errors()[0]
    return Evaluation(fitness, _measure_tree(report), sim_time, bool(sim_time < sim.max_duration - 1e-9 and not error),
                      distance, distance / sim_time if sim_time > 0 else 0.0, done - started, channels, error,
                      [str(w) for w in warnings], startup_time=stepping - started, simulation_time=done - stepping)


def optimize(scenario: str | Path, overrides: list[str] | None = None, results: str | Path | None = None,
             jobs: int = 0, resume: str | Path | None = None, log=print, on_generation=None):
    """Run CMA-ES (see ``scone_py.optim.run.optimize``); returns an ``OptimizationResult`` with the folder."""
    from scone_py.optim.run import optimize as _optimize

    return _optimize(scenario, overrides=overrides, output_root=results, jobs=jobs, resume=resume, log=log,
                     on_generation=on_generation)


def build_simulation(scenario: Scenario) -> bool:
    """Build what ``evaluate`` would simulate (the plant from the model file, the controller, the measures) at the
    parameters' means, without stepping it: a SconeError with the location for what only that reveals (a model file
    the importer cannot read, a muscle the controller names but the plant lacks, ...). Returns False, building
    nothing, for a file without an objective or with blocks scone-py cannot run yet (``check`` lists them)."""
    from scone_py.core.parfile import rounded
    from scone_py.simulation.batch import BatchSimulation

    opt = scenario.optimizer
    if opt is None or not opt.children or scenario.not_runnable():
        return False
    point = {p.name: rounded(p.mean) for p in scenario.params}
    BatchSimulation(scenario.file, [point], nthread=1, overrides=scenario.overrides)
    return True


def fit_par(scenario: Scenario, par: str | Path, strict: bool = False) -> dict:
    """How a ``.par`` file fits a scenario: ``{"file", "unknown", "missing", "warnings"}`` (names in the file but not
    the scenario, names of the scenario missing from the file, and the located warnings about them); with
    ``strict`` a misfit is a SconeError."""
    from scone_py.core.parfile import read_par
    from scone_py.scenario.init import values_from_par

    vals = values_from_par(scenario.params, read_par(par), str(par), strict=strict)
    return {"file": str(par), "unknown": vals.unknown, "missing": vals.missing, "warnings": vals.warnings(str(par))}


def noise_trials(scenario: str | Path, par: str | Path, trials: int, noise: float = 0.005, first_seed: int = 0,
                 jobs: int = 0, overrides: list[str] | None = None, strict: bool = False,
                 use_mean: bool = False) -> dict:
    """The robustness check: ``trials`` simulations of the ``.par``'s values with every parameter but the
    initial-state offsets times (1 + ``noise`` N(0, 1)), trial k seeded ``first_seed + k``, without the objective's
    own robustness copies, on ``jobs`` threads (0: all cores). Returns ``{"par", "trials", "noise", "first_seed",
    "duration", "full_duration", "end_times", "resimulated"}`` (times in s; ``full_duration``: how many simulated
    it all; ``resimulated``: a note per trial that diverged at the plant's step and was simulated again finer)."""
    import os

    from scone_py.scenario.init import par_point
    from scone_py.simulation.batch import BatchSimulation
    from scone_py.simulation.batch import noise_trials as perturbed
    from scone_py.simulation.refine import run_refining

    sc = load_scenario(scenario, overrides=overrides)
    base = par_point(sc.params, par, strict, use_mean)

    def make(values, step):
        return BatchSimulation(scenario, values, nthread=jobs or os.cpu_count() or 1, overrides=overrides,
                               copies=False, integration_step=step)

    r = run_refining(make, perturbed(sc, base, trials, noise, first_seed))  # a diverged trial: again, finer
    end = [float(s.end_time[0 if i in r.notes else i]) for i, s in enumerate(r.sims)]
    duration = r.sims[0].max_duration
    return {"par": str(par), "trials": len(end), "noise": noise, "first_seed": first_seed,
            "duration": duration, "full_duration": int(sum(t >= duration - 1e-9 for t in end)),
            "end_times": end, "resimulated": [f"{i}: {r.notes[i]}" for i in sorted(r.notes)]}


def plant_model(scenario: str | Path, overrides: list[str] | None = None):
    """The MuJoCo model (``mujoco.MjModel``) that the scenario's simulations step."""
    from scone_py.plant.compile import compile_model

    return compile_model(load_scenario(scenario, overrides=overrides).model)[0].mj


def rotational_coordinates(scenario: str | Path, overrides: list[str] | None = None) -> dict[str, bool]:
    """{coordinate: whether it is a rotation} of the scenario's model (for motion files in degrees)."""
    import mujoco

    mj = plant_model(scenario, overrides)
    return {mj.joint(i).name: mj.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE for i in range(mj.njnt)}


# -- files and analysis: what the command line reads, writes and reports -------------------------------------------


def read_sto(path: str | Path) -> dict[str, np.ndarray]:
    """The channels of a SCONE ``.sto`` file (name -> samples, ``time`` first)."""
    from scone_py.analysis.storage import read_sto as read

    return read(path)


def write_sto(path: str | Path, channels: dict[str, np.ndarray], title: str | None = None) -> Path:
    """Write channels as a SCONE ``.sto`` file (atomically); returns the path."""
    from scone_py.analysis.storage import write_sto as write

    return write(path, channels, title)


def write_mot(path: str | Path, channels: dict[str, np.ndarray], rotational: dict[str, bool] | None = None,
              title: str = "") -> Path:
    """Write the coordinates of a recording as an OpenSim ``.mot`` file (rotations in degrees)."""
    from scone_py.analysis.motion import write_mot as write

    return write(path, channels, rotational, title=title)


def analyze(channels: dict, norms: str | Path | None = None, scenario: str | Path | None = None,
            overrides: list[str] | None = None, induced: list[str] | tuple = ()) -> dict:
    """The gait analysis of a recording (``docs/analysis.md``): gait events and parameters, curves against the
    ``norms`` file's (SCONE Studio's gaitanalysis ``.zml`` or a CSV), and with the ``scenario`` the joint kinetics,
    energetics, seed features and the induced accelerations of ``induced`` muscles or devices."""
    from scone_py.analysis.inverse_dynamics import model_info
    from scone_py.analysis.norms import load_norms
    from scone_py.analysis.report import analyze as run

    info = model_info(scenario, overrides) if scenario is not None else None
    result = run(channels, load_norms(norms) if norms else [], info, induced)
    if info is not None:
        result["model"] = {"mass": float(info.mass)}  # [kg]
    return result


def report(target: str | Path, scenario: str | Path | None = None, norms: str | Path | None = None,
           overrides: list[str] | None = None, video: tuple[bytes, str] | None = None) -> str:
    """The HTML page of ``target`` (``docs/report.md``): a ``.par`` (simulated with its scenario), a ``.sto``, a
    results folder (its history and its best generation's gait), a sweep folder (its fits and runs) or a study
    folder (the sweep folders in it); ``video``
    (mp4 bytes, caption) is embedded as the gait's playback. Needs the ``report`` extra (plotly)."""
    import time

    from scone_py.analysis import html_report as hr
    from scone_py.analysis.norms import load_norms
    from scone_py.core.version import __version__
    from scone_py.optim.results import read_folder

    target = Path(target)
    curves = load_norms(norms) if norms else []
    stamp = f"scone-py {__version__}, {time.strftime('%Y-%m-%d %H:%M')}"
    if target.is_dir() and (target / "manifest.json").is_file():
        return hr.page(f"Sweep {target.name}", hr.sweep_sections(target), f"{target} ({stamp})")
    if target.is_dir() and not (target / "history.txt").is_file() and any(target.glob("*/manifest.json")):
        return hr.page(f"Study {target.name}", hr.study_sections(target), f"{target}: its sweep folders ({stamp})")
    if target.is_dir():
        if not (target / "history.txt").is_file():
            raise SconeError(f"{target} is neither a results folder (history.txt), a sweep folder (manifest.json) "
                             "nor a study folder (sweep folders in it)", None,
                             "give a .par, a .sto, a results folder, a sweep folder or a study folder")
        info = read_folder(target)
        sections = [hr.history_section(target)]
        par = next(iter(sorted(target.glob(f"{info.best_generation:04d}_*.par"))), None) \
            if info.best_generation is not None else None
        if par is not None:
            sections += _gait_sections(par, target / "config.scone", curves, norms, overrides)
        return hr.page(f"Optimisation {target.name}", sections, f"{target} ({stamp}); best: "
                       f"{par.name if par else 'none yet'}")
    extra = [hr.video_section(*video)] if video else []
    if target.suffix == ".sto":
        channels = read_sto(target)
        result = analyze(channels, norms, scenario, overrides)
        return hr.page(target.name, hr.gait_page(channels, result, curves) + extra, f"{target} ({stamp})")
    return hr.page(target.name, _gait_sections(target, scenario, curves, norms, overrides) + extra,
                   f"{target} ({stamp})")


def _gait_sections(par: Path, scenario, curves, norms, overrides) -> list:
    from scone_py.analysis import html_report as hr

    if scenario is None:
        raise SconeError(f"the report of {par.name} needs its scenario", None, "give --scenario FILE.scone")
    sc = load(scenario, overrides=overrides)
    ev = evaluate(sc, par=par)
    result = analyze(ev.channels, norms, scenario, overrides)
    summary = {"fitness": ev.fitness, "simulated [s]": ev.sim_time, "fell": ev.fell}
    return hr.gait_page(ev.channels, result, curves, ev.measures, summary)


def analysis_plots(result: dict, channels: dict, folder: str | Path, name: str, norms: str | Path | None = None,
                   device_curve: str | Path | None = None) -> list[str]:
    """Every figure an analysis (``analyze``'s result) can draw into ``folder``: norm curves, joint curves, muscle
    energy, device loops; the paths written. Needs the ``plot`` extra."""
    from scone_py.analysis import plots
    from scone_py.analysis.norms import load_norms

    folder = Path(folder)
    curves = load_norms(norms) if norms else []
    out = []
    if curves:
        out.append(plots.gait_curves(result, curves, folder / f"{name}.gait.png", name))
    if result.get("joints"):
        out.append(plots.joint_curves(result, folder / f"{name}.joints.png", result["model"]["mass"], curves, name))
    if result.get("muscles"):
        out.append(plots.muscle_energy(result, folder / f"{name}.muscle_energy.png", name))
    if result.get("excitations"):
        out.append(plots.muscle_cycles(result, folder / f"{name}.muscles.png", name))
    if result.get("devices"):
        out.append(plots.device_loops(channels, folder / f"{name}.devices.png", device_curve, name))
    return [str(p) for p in out]


def results_folders(root: str | Path) -> list:
    """The results folders under ``root`` (``scone_py.optim.results.ResultsFolder``: scenario, generations, best
    fitness, status)."""
    from scone_py.optim.results import scan

    return scan(Path(root))


def plot_history(folders: list[Path], path: str | Path, title: str) -> Path:
    """The best and median fitness per generation of results folders, as a figure (the ``plot`` extra)."""
    from scone_py.analysis.plots import optimization_history

    return optimization_history(folders, path, title)


def convert_model(path: str | Path, transition_velocity: float = 0.1,
                  joint_compliance: bool = False) -> tuple[str, list[str]]:
    """A Hyfydy ``.hfd`` or OpenSim ``.osim`` model as scone-py MJCF text, and the importer's notes
    (``joint_compliance``: a .hfd model's joints as Hyfydy's compliant joint constraints)."""
    p = Path(path)
    if not p.is_file():
        raise SconeError(f"cannot find model file '{p}'")
    ext = p.suffix.lower()
    if ext == ".hfd":
        from scone_py.model.hfd import hfd_import

        return hfd_import(p, transition_velocity, joint_compliance=joint_compliance)
    if ext == ".osim":
        from scone_py.model.osim import osim_to_mjcf

        return osim_to_mjcf(p)
    raise SconeError(f"scone-py converts Hyfydy .hfd and OpenSim .osim models, not '{p.suffix}'")


def device_curve_csv(scenario: str | Path, angles: str, velocities: str, device: str | None = None,
                     overrides: list[str] | None = None) -> tuple[str, int]:
    """A device's moment over a grid of angles [deg] and velocities [deg/s] (``start:stop:step`` or lists) as CSV
    text, and the number of points."""
    from scone_py.analysis.device_curve import device_curve, format_csv, parse_grid

    points = device_curve(scenario, parse_grid(angles, "angle"), parse_grid(velocities, "velocity"), device=device,
                          overrides=overrides)
    return format_csv(points), len(points)
