"""The command line: check (text and JSON), examples, reference; and the acceptance inputs under ../shared."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from scone_py.cli import main
from scone_py.core.parfile import read_par
from scone_py.dsl.parser import load_file
from scone_py.scenario.init import par_point
from tests.conftest import REPO, SCENARIOS, SCONE


def test_check_json_lists_parameters_in_creation_order(scone_files, capsys):
    scenario = scone_files / "Tutorials3/Tutorial 4a - Gait - Hyfydy.scone"
    assert main(["check", str(scenario), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"parameters", "components", "warnings"}
    names = [p["name"] for p in out["parameters"]]
    assert names == [e.name for e in read_par(scone_files / "Tutorials3/init/H0918GaitRS2Hfd4.par")]
    first = out["parameters"][0]
    assert first == {"name": "pelvis_tilt.offset", "mean": 0.0, "std": 0.01, "min": -0.5, "max": 0.5}
    assert out["components"][0]["type"] == "CmaOptimizer"


def test_check_text_output(scone_files, capsys):
    assert main(["check", str(scone_files / "Examples3/Gait2D - GeyerHerr2010 - OpenSim3.scone")]) == 0
    out = capsys.readouterr().out
    assert "35 free parameters" in out and "S00011.vasti-knee_angle.pos_max" in out and "ok:" in out


def test_overrides_on_the_command_line(scone_files, capsys):
    scenario = scone_files / "Tutorials3/Tutorial 4a - Gait - Hyfydy.scone"
    args = ["check", str(scenario), "--json", "CmaOptimizer.SimulationObjective.ModelHyfydy.initial_load=~1<0.5,2>"]
    assert main(args) == 0
    names = [p["name"] for p in json.loads(capsys.readouterr().out)["parameters"]]
    assert names[0] == "initial_load"


def test_examples_copies_the_shipped_scenarios(tmp_path, capsys):
    dest = tmp_path / "ex"
    assert main(["examples", str(dest)]) == 0
    assert (dest / "measures" / "seed002_equinus_objective.scone").is_file()
    assert main(["examples", str(dest)]) == 2  # not empty: refuses without --force
    assert main(["check", str(dest / "measures" / "seed002_equinus_objective.scone")]) == 0


def test_no_command_prints_help(capsys):
    assert main([]) == 2


def test_console_script_runs_without_a_traceback(tmp_path):
    bad = tmp_path / "bad.scone"
    bad.write_text("CmaOptimizer {")
    r = subprocess.run([sys.executable, "-m", "scone_py.cli", "check", str(bad)], capture_output=True, text=True,
                       cwd=REPO)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "bad.scone:1:14" in r.stderr


def test_console_main_runs_the_command_standalone_and_freezes_the_heap(monkeypatch):
    """The console script: main's exit code, with ``standalone`` (GL only for rendering commands), and gc.freeze
    before the process ends (its final collections cost 0.2-0.4 s after numba has loaded kernels)."""
    cli = sys.modules["scone_py.cli.main"]
    calls = []
    monkeypatch.setattr(cli, "main", lambda argv=None, standalone=False: calls.append(standalone) or 7)
    monkeypatch.setattr(cli.gc, "freeze", lambda: calls.append("freeze"))
    assert cli.console_main() == 7
    assert calls == [True, "freeze"]


def test_only_rendering_commands_load_an_opengl_back_end(monkeypatch):
    """A standalone command that does not render sets MUJOCO_GL=disable before mujoco's import (no OpenGL library
    loaded); render, view and report choose a headless back end; a user's MUJOCO_GL, an in-process call (tests, the
    API) and an already imported mujoco are left alone."""
    cli = sys.modules["scone_py.cli.main"]
    chosen = []
    monkeypatch.setattr("scone_py.playback.choose_gl_backend", lambda: chosen.append(True))
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.delitem(sys.modules, "mujoco", raising=False)
    cli.choose_gl("evaluate", standalone=True)
    assert os.environ["MUJOCO_GL"] == "disable" and not chosen
    monkeypatch.delenv("MUJOCO_GL")
    for command in ("render", "view", "report"):
        cli.choose_gl(command, standalone=True)
    assert "MUJOCO_GL" not in os.environ and len(chosen) == 3
    cli.choose_gl("evaluate", standalone=False)
    assert "MUJOCO_GL" not in os.environ and len(chosen) == 4
    monkeypatch.setenv("MUJOCO_GL", "egl")
    cli.choose_gl("optimize", standalone=True)
    assert os.environ["MUJOCO_GL"] == "egl"
    monkeypatch.delenv("MUJOCO_GL")
    monkeypatch.setitem(sys.modules, "mujoco", object())
    cli.choose_gl("optimize", standalone=True)
    assert "MUJOCO_GL" not in os.environ


# -- acceptance: every SCONE file under ../shared/scone parses, every scenario builds ---------------------------------

ALL_FILES = sorted(p for p in SCONE.rglob("*") if p.suffix in (".scone", ".zml", ".hfd", ".par")) \
    if SCONE.is_dir() else []
ALL_SCENARIOS = sorted(p for p in SCENARIOS.glob("*/*.scone")) if SCENARIOS.is_dir() else []


@pytest.mark.parametrize("path", ALL_FILES, ids=[str(p.relative_to(SCONE)) for p in ALL_FILES])
def test_every_shared_file_parses(scone_files, path):
    if path.suffix == ".par":
        assert read_par(path)
    else:
        assert load_file(path).children


#: SCONE's shared scenarios that need what scone-py does not have yet (issues 28 and 32), with the error that says so.
#: When one of them builds, its entry goes (the test below then fails until it does).
NOT_YET: dict[str, str] = {}


@pytest.mark.parametrize("path", ALL_SCENARIOS, ids=[p.name for p in ALL_SCENARIOS])
def test_every_shared_scenario_builds(scone_files, path, capsys):
    """Each shared scenario builds, or (NOT_YET) is refused with a located error naming what is missing."""
    if "Script" in path.name:
        pytest.importorskip("lupa", reason="SCONE's Lua scripts need the script extra (pip install lupa)")
    if path.name in NOT_YET:
        assert main(["check", str(path)]) == 2
        err = capsys.readouterr().err
        assert f"error: {NOT_YET[path.name]}" in err and "  --> " in err and "Traceback" not in err
    else:
        assert main(["check", str(path)]) == 0


def test_shared_folder_has_the_acceptance_inputs(scone_files):
    assert len(ALL_SCENARIOS) >= 7 and len(ALL_FILES) >= 30


def test_seed_002_objective_is_verbatim_and_builds():
    text = (REPO / "scenarios/measures/seed002_equinus_objective.scone").read_text()
    # the thesis's additions (Appendix A, Figure 2, lines 22, 30-35, 36-41, 42-48)
    for line in ("velocity { min = -458 max = 401 squared_penalty = 1 } # deg/s",
                 "DofMeasure { # Restrict hip displacement to prevent too Long steps",
                 "stride_length { min = 0.8 max = 1.3 abs_penalty = 1 } # m",
                 "max = 1.5 # of body weight"):
        assert line in text
    assert main(["check", str(REPO / "scenarios/measures/seed002_equinus_objective.scone")]) == 0


def test_seed_002_objective_inside_a_scenario_on_h0914(scone_files, tmp_path):
    from scone_py.scenario.load import load_scenario

    model = scone_files / "Tutorials3/models/H0914v3.hfd"
    objective = REPO / "scenarios/measures/seed002_equinus_objective.scone"
    s = tmp_path / "s.scone"
    s.write_text(f'CmaOptimizer {{ SimulationObjective {{ max_duration = 10 ModelHyfydy {{ model_file = "{model}" }}'
                 f' << "{objective}" >> }} }}')
    sc = load_scenario(s)
    dofs = [c.dof_name for c in sc.optimizer.children[0].children[1].children[2].children]
    assert dofs == ["ankle_angle_l", "ankle_angle_r", "knee_angle_l", "knee_angle_r", "hip_flexion_l",
                    "hip_flexion_r"]


SHIPPED = sorted((REPO / "scenarios").rglob("*.scone"))


@pytest.mark.parametrize("path", SHIPPED, ids=[str(p.relative_to(REPO / "scenarios")) for p in SHIPPED])
def test_every_shipped_scenario_file_builds(path, capsys):
    assert main(["check", str(path)]) == 0


def test_scone_tutorial_par_fits_the_shipped_rs2_scenario(scone_files, capsys):
    # the shipped RS2 scenario on scone-py's own model has exactly SCONE's parameter names, so SCONE's .par applies
    par = scone_files / "Tutorials3/init/H0918GaitRS2Hfd4.par"
    assert main(["check", str(REPO / "scenarios/gait/H0918v3_RS2.scone"), "--par", str(par), "--strict"]) == 0


def test_evaluate_noise_trials_reports_how_many_perturbed_copies_last(capsys):
    """``scone-py evaluate PAR --noise-trials N``: the shipped RS2 gait over 2 s, 3 trials with 0.5 % noise from
    seeds 7-9 (end times as the same copies simulated by BatchSimulation give them), and a 90 % noise that fells it."""
    from scone_py.scenario.load import load_scenario
    from scone_py.simulation.batch import BatchSimulation, noise_trials

    scenario, par = REPO / "scenarios/gait/H0918v3_RS2.scone", REPO / "scenarios/gait/init/H0918v3_RS2.par"
    short = "CmaOptimizer.SimulationObjective.max_duration=2"
    args = ["evaluate", str(par), "--scenario", str(scenario), short, "--noise-trials", "3", "--first-seed", "7",
            "-j", "1", "--json"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["trials"], out["noise"], out["first_seed"], out["duration"]) == (3, 0.005, 7, 2.0)
    sc = load_scenario(scenario, overrides=[short])
    base = par_point(sc.params, par)
    sim = BatchSimulation(scenario, noise_trials(sc, base, 3, 0.005, 7), overrides=[short])
    sim.run()
    assert out["end_times"] == [float(t) for t in sim.end_time]
    assert out["full_duration"] == sum(t >= 2.0 - 1e-9 for t in out["end_times"])
    assert main(args[:-1] + ["--noise", "0.9"]) == 0
    assert capsys.readouterr().out.startswith("0 of 3 trials with 0.9 relative parameter noise (seeds 7-9)")
    assert main(["evaluate", str(par.parent), "--all", "--noise-trials", "3"]) == 2  # one .par, not a folder
    assert "--noise-trials checks one .par file" in capsys.readouterr().err


def test_evaluate_and_noise_trials_with_mean_simulate_the_search_mean(tmp_path, capsys):
    """--mean simulates a .par's column 3 (the search distribution's mean): the same as a .par with column 3 copied
    over column 2 (stage 2's generation 151 of the efficient gait, whose best and mean differ)."""
    gait = REPO / "scenarios" / "gait"
    par = gait / "init" / "H0918v3_RS2_efficient_stage2.par"
    scenario = gait / "H0918v3_RS2_efficient_robust.scone"
    rows = [line.split() for line in par.read_text().splitlines() if line.strip()]
    assert any(r[1] != r[2] for r in rows)
    copied = tmp_path / "mean.par"
    copied.write_text("".join(f"{n}\t{m}\t{m}\t{sd}\n" for n, b, m, sd in rows))
    short = "CmaOptimizer.SimulationObjective.max_duration=1"
    runs = {}
    for name, args in {"mean": [str(par), "--mean"], "copied": [str(copied)], "best": [str(par)]}.items():
        assert main(["evaluate", *args, "--scenario", str(scenario), short, "-r", str(tmp_path), "--json"]) == 0
        fitness = json.loads(capsys.readouterr().out)["fitness"]
        assert main(["evaluate", *args, "--scenario", str(scenario), short, "--noise-trials", "2", "--json"]) == 0
        runs[name] = (fitness, json.loads(capsys.readouterr().out)["end_times"])
    assert runs["mean"] == runs["copied"] and runs["mean"][0] != runs["best"][0]


def test_export_mean_par_writes_the_search_mean_into_the_best_and_mean_columns(tmp_path, capsys):
    from scone_py.core.parfile import ParEntry, write_par

    src = tmp_path / "0016_0.920_0.925.par"  # a periodic .par of a results folder: best, mean, std differ
    write_par(src, [ParEntry("pelvis_tilt.offset", 0.5, 0.25, 0.01), ParEntry("S11111.tib_ant.KL", -3.0, -2.0, 0.5)])
    out = tmp_path / "gait.par"
    assert main(["export", str(src), "--mean-par", str(out)]) == 0
    assert [(e.name, e.best, e.mean, e.std) for e in read_par(out)] == [
        ("pelvis_tilt.offset", 0.25, 0.25, 0.01), ("S11111.tib_ant.KL", -2.0, -2.0, 0.5)]
    assert read_par(src)[0].best == 0.5  # the input is left as it was
    assert "search mean of 2 parameters" in capsys.readouterr().out


def test_export_mean_par_refuses_what_would_lose_or_misplace_a_file(tmp_path, capsys):
    from scone_py.core.parfile import ParEntry, write_par

    src = tmp_path / "a.par"
    write_par(src, [ParEntry("x", 1.0, 2.0, 0.1)])
    assert main(["export", str(src)]) == 2  # neither --mot nor --mean-par
    assert "nothing to export" in capsys.readouterr().err
    assert main(["export", str(src), "--mean-par", str(src)]) == 2
    assert "overwrite its input" in capsys.readouterr().err and read_par(src)[0].best == 1.0
    assert main(["export", str(src), "--mean-par", str(tmp_path / "missing" / "b.par")]) == 2
    assert "there is no folder" in capsys.readouterr().err
    sto = tmp_path / "a.sto"
    sto.write_text("")
    assert main(["export", str(sto), "--mean-par", str(tmp_path / "b.par")]) == 2
    assert "reads a .par file" in capsys.readouterr().err


def test_check_builds_the_simulation_too(scone_files, tmp_path, capsys):
    """Issue 28: check said 'ok' for an .hfd that evaluate then rejected; it builds the model, controller and
    measures as evaluate does, so the model file's mistake is reported by check, with its line."""
    import shutil

    src = scone_files / "Tutorials3"
    for sub in ("models", "controllers", "measures", "init"):
        shutil.copytree(src / sub, tmp_path / sub)
    scenario = tmp_path / "t4a.scone"
    shutil.copy(src / "Tutorial 4a - Gait - Hyfydy.scone", scenario)
    assert main(["check", str(scenario), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["simulation_built"] is True
    hfd = tmp_path / "models" / "H0918v3.hfd"
    lines = hfd.read_text().splitlines()
    k = next(i for i, line in enumerate(lines) if "max_isometric_force" in line)
    lines[k] = lines[k].split("=")[0] + "= lots"
    hfd.write_text("\n".join(lines) + "\n")
    assert main(["check", str(scenario)]) == 2
    err = capsys.readouterr().err
    assert "'max_isometric_force' must be a number, not 'lots'" in err and f"H0918v3.hfd:{k + 1}:" in err


def test_the_first_simulating_command_of_a_version_says_it_compiles(tmp_path, monkeypatch, capsys):
    """With an empty kernel cache (a fresh install, or changed sources) evaluate says on stderr that it compiles the
    kernels once and where they are cached; once said, or with a filled cache, it says nothing of the kind."""
    import scone_py

    scenario = REPO / "scenarios/gait/H0918v3_RS2.scone"
    monkeypatch.setitem(scone_py.NUMBA_CACHE, "fresh", True)
    monkeypatch.setitem(scone_py.NUMBA_CACHE, "folder", "/some/cache")
    short = ["CmaOptimizer.SimulationObjective.max_duration=0.05", "-r", str(tmp_path)]
    assert main(["evaluate", str(scenario), *short]) == 0
    err = capsys.readouterr().err
    assert "compiling scone-py's kernels, once for this version" in err and "/some/cache" in err
    assert main(["evaluate", str(scenario), *short]) == 0
    assert "compiling" not in capsys.readouterr().err
