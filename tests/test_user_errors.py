"""A user's mistake is a located message and exit code 2, never an internal error, and it changes no file (issue 30).

Each case is one of the bad inputs a new user tried; the expected message is what the user needs to read.
"""
from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

from scone_py.cli import EXIT_USER_ERROR, main
from scone_py.optim import cmaes
from scone_py.optim.lock import LOCK_NAME, FolderLock
from scone_py.optim.run import optimize
from tests.conftest import REPO

RS2 = REPO / "scenarios" / "gait" / "H0918v3_RS2.scone"
RS2_PAR = REPO / "scenarios" / "gait" / "init" / "H0918v3_RS2.par"
SHORT = ["CmaOptimizer.SimulationObjective.max_duration=0.2", "CmaOptimizer.max_generations=2",
         "CmaOptimizer.lambda=4"]


def snapshot(folder):
    """{path: (size, mtime)} of every file under folder: what a refused command must leave as it was."""
    return {p: (p.stat().st_size, p.stat().st_mtime_ns) for p in folder.rglob("*") if p.is_file()}


def run_cli(args, capsys) -> tuple[int, str]:
    code = main([str(a) for a in args])
    captured = capsys.readouterr()
    return code, captured.out + captured.err


@pytest.fixture
def scenario_copy(tmp_path):
    """The shipped scenarios copied into tmp_path (a user edits copies)."""
    import shutil

    shutil.copytree(REPO / "scenarios", tmp_path / "sc")
    return tmp_path / "sc" / "gait"


def edited(folder, name, old, new):
    text = (folder / "H0918v3_RS2.scone").read_text()
    assert old in text
    (folder / name).write_text(text.replace(old, new))
    return folder / name


@pytest.mark.parametrize("name, old, new, message, line, hint", [
    ("number.scone", "<< ../controllers/H0918v3_RS2.scone >>", "GaitStateController = 3",
     "GaitStateController is a block: write GaitStateController { ... }, not GaitStateController = 3", 22, ""),
    ("objective.scone", "SimulationObjective {", "SimulationObjectiv {",
     "unknown block type 'SimulationObjectiv' in CmaOptimizer", 9, "did you mean 'SimulationObjective'?"),
    ("model.scone", "ModelMuJoCo {", "ModelMujoco {", "unknown block type 'ModelMujoco' in SimulationObjective", 12,
     "did you mean 'ModelMuJoCo'?"),
    ("duration.scone", "max_duration = 20", "max_duration = -5", "'max_duration' must be > 0, not -5", 10, ""),
])
def test_scenario_mistakes_are_located(scenario_copy, capsys, name, old, new, message, line, hint):
    path = edited(scenario_copy, name, old, new)
    before = snapshot(scenario_copy.parent)
    for command in (["check", path], ["evaluate", RS2_PAR, "--scenario", path]):
        code, out = run_cli(command, capsys)
        assert code == EXIT_USER_ERROR, out
        assert f"error: {message}" in out and f"{name}:{line}:" in out and "Traceback" not in out
        assert "internal error" not in out and hint in out
    assert snapshot(scenario_copy.parent) == before


def test_a_binary_par_is_a_user_error(tmp_path, capsys):
    par = tmp_path / "x.par"
    par.write_bytes(b"\0\1\2" * 100)
    code, out = run_cli(["evaluate", par, "--scenario", RS2], capsys)
    assert code == EXIT_USER_ERROR and "holds binary data" in out and "internal error" not in out


def test_a_binary_sto_is_a_user_error(tmp_path, capsys):
    sto = tmp_path / "x.sto"
    sto.write_bytes(b"\0\1\2" * 100)
    code, out = run_cli(["analyze", sto], capsys)
    assert code == EXIT_USER_ERROR and "holds binary data" in out


def test_results_root_that_is_a_file(tmp_path, capsys):
    f = tmp_path / "results.txt"
    f.write_text("mine")
    code, out = run_cli(["optimize", RS2, "-r", f, "-q"] + SHORT, capsys)
    assert code == EXIT_USER_ERROR and "is a file" in out and f.read_text() == "mine"


def test_results_root_that_cannot_be_created(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("")
    code, out = run_cli(["optimize", RS2, "-r", f / "sub", "-q"] + SHORT, capsys)
    assert code == EXIT_USER_ERROR and "cannot create the results folder" in out


def test_render_into_a_missing_folder_fails_before_simulating(tmp_path, capsys):
    start = time.perf_counter()
    code, out = run_cli(["render", RS2_PAR, "--scenario", RS2, "-o", tmp_path / "missing" / "out.gif"], capsys)
    assert code == EXIT_USER_ERROR and "there is no folder" in out
    assert time.perf_counter() - start < 5  # refused before the simulation (which takes about 14 s)


def test_render_without_the_video_extra_says_how_to_install_it(tmp_path, capsys, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "PIL" else real(name, *a))
    code, out = run_cli(["render", RS2_PAR, "--scenario", RS2, "-o", tmp_path / "out.gif"], capsys)
    assert code == EXIT_USER_ERROR and "writing .gif needs Pillow" in out and "scone-py[video]" in out


def test_analyze_plots_into_a_file(tmp_path, capsys):
    f = tmp_path / "plots.png"
    f.write_text("mine")
    code, out = run_cli(["analyze", RS2_PAR, "--scenario", RS2, "--plots", f], capsys)
    assert code == EXIT_USER_ERROR and "is a file" in out and f.read_text() == "mine"


def test_debug_after_the_command(capsys):
    code, out = run_cli(["check", RS2, "--debug"], capsys)
    assert code == 0 and "builds" in out


# -- results folders: one writer, nothing left half-done ---------------------------------------------------------


def test_a_second_writer_is_refused_while_the_first_holds_the_folder(tmp_path, capsys):
    res = optimize(RS2, overrides=SHORT[:1] + ["CmaOptimizer.max_generations=1", "CmaOptimizer.lambda=4"],
                   output_root=tmp_path, jobs=1, log=lambda m: 0)
    folder = res.folder
    assert not (folder / LOCK_NAME).exists()  # released at the end
    before = snapshot(folder)
    with FolderLock(folder):  # this process writes the folder; a resume must wait
        code, out = run_cli(["optimize", "--resume", folder, "CmaOptimizer.max_generations=2", "-q"], capsys)
    assert code == EXIT_USER_ERROR and "is being written by another scone-py optimize" in out
    assert snapshot(folder) == before


def test_a_lock_of_a_process_that_has_gone_is_replaced(tmp_path):
    res = optimize(RS2, overrides=SHORT[:1] + ["CmaOptimizer.max_generations=1", "CmaOptimizer.lambda=4"],
                   output_root=tmp_path, jobs=1, log=lambda m: 0)
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    import socket

    (res.folder / LOCK_NAME).write_text(f"{gone.pid} {socket.gethostname()}\n")
    again = optimize(None, overrides=["CmaOptimizer.max_generations=2"], resume=res.folder, jobs=1, log=lambda m: 0)
    assert again.generations == 2 and not (res.folder / LOCK_NAME).exists()


def test_a_live_lock_of_another_process_is_respected(tmp_path):
    from scone_py.core.errors import SconeError

    res = optimize(RS2, overrides=SHORT[:1] + ["CmaOptimizer.max_generations=1", "CmaOptimizer.lambda=4"],
                   output_root=tmp_path, jobs=1, log=lambda m: 0)
    import socket

    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (res.folder / LOCK_NAME).write_text(f"{sleeper.pid} {socket.gethostname()}\n")
        with pytest.raises(SconeError, match=f"process {sleeper.pid}"):
            optimize(None, overrides=["CmaOptimizer.max_generations=2"], resume=res.folder, jobs=1,
                     log=lambda m: 0)
        from scone_py.optim.results import read_folder

        assert read_folder(res.folder).status == "running"
    finally:
        sleeper.kill()
        sleeper.wait()


def test_ctrl_c_in_generation_0_leaves_a_folder_that_resumes(tmp_path, monkeypatch):
    real = cmaes.evaluate_population
    calls = []

    def interrupted_once(*args, **kw):
        calls.append(1)
        if len(calls) == 1:
            raise KeyboardInterrupt
        return real(*args, **kw)

    messages = []
    monkeypatch.setattr(cmaes, "evaluate_population", interrupted_once)
    res = optimize(RS2, overrides=SHORT, output_root=tmp_path / "a", jobs=1, log=messages.append)
    assert res.stop_reason == "interrupted" and any("interrupted during generation 0" in m for m in messages)
    resumed = optimize(None, resume=res.folder, jobs=1, log=lambda m: 0)
    monkeypatch.setattr(cmaes, "evaluate_population", real)
    whole = optimize(RS2, overrides=SHORT, output_root=tmp_path / "b", jobs=1, log=lambda m: 0)
    history = lambda f: (f / "history.txt").read_text()
    assert resumed.generations == 2 and history(resumed.folder) == history(whole.folder)


def test_a_run_that_fails_before_its_first_generation_leaves_no_folder(tmp_path, monkeypatch):
    from scone_py.core.errors import SconeError

    def failing(*args, **kw):
        raise SconeError("the model cannot be built")

    monkeypatch.setattr(cmaes, "evaluate_population", failing)
    with pytest.raises(SconeError):
        optimize(RS2, overrides=SHORT, output_root=tmp_path, jobs=1, log=lambda m: 0)
    assert list(tmp_path.iterdir()) == []


def test_results_folders_are_written_with_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        res = optimize(RS2, overrides=SHORT[:1] + ["CmaOptimizer.max_generations=1", "CmaOptimizer.lambda=4"],
                       output_root=tmp_path, jobs=1, log=lambda m: 0)
    finally:
        os.umask(old)
    for name in ("config.scone", "history.txt"):
        assert (res.folder / name).stat().st_mode & 0o777 == 0o644
    assert all(p.stat().st_mode & 0o777 == 0o644 for p in res.folder.glob("*.par"))


def test_the_same_seed_gives_the_same_fitnesses_for_any_threads_and_batch_size():
    """evaluate_population of one population: 1 thread in one batch, 2 threads in batches of 3 and of 2: the same
    fitness for every parameter set, to the bit."""
    import scone_py
    from scone_py.simulation.batch import noise_trials

    sc = scone_py.load(RS2, SHORT)
    base = {p["name"]: p["mean"] for p in scone_py.parameters(sc)}
    values = noise_trials(sc, base, 5, noise=0.05, first_seed=3)
    f1, _ = cmaes.evaluate_population(RS2, values, threads=1)
    f2, _ = cmaes.evaluate_population(RS2, values, threads=2, max_batch=3)
    f3, _ = cmaes.evaluate_population(RS2, values, threads=2, max_batch=2)
    assert len(set(f1.tolist())) == 5  # the sets differ, and so do their fitnesses
    assert f1.tolist() == f2.tolist() == f3.tolist()


def _optimize_process(args):
    return subprocess.Popen([sys.executable, "-m", "scone_py.cli", "optimize", *map(str, args), "-q", "-j", "1"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _rows(folder) -> int:
    try:
        return len((folder / "history.txt").read_text().splitlines()) - 1
    except OSError:
        return -1


def test_kill_9_at_random_points_then_resume_gives_the_uninterrupted_run(tmp_path):
    """optimize is killed (SIGKILL: no clean-up) at random moments inside generations 1, 3 and 5 (mid-simulation or
    mid-write) and resumed each time until it finishes; its history and best .par equal those of a run that was
    never interrupted."""
    import random
    import signal as sig

    settings = ["CmaOptimizer.SimulationObjective.max_duration=0.2", "CmaOptimizer.max_generations=7",
                "CmaOptimizer.lambda=4"]
    whole = optimize(RS2, overrides=settings, output_root=tmp_path / "whole", jobs=1, log=lambda m: 0).folder
    rng = random.Random(11)
    root = tmp_path / "killed"
    p = _optimize_process([RS2, *settings, "-r", root])
    kills = 0
    for kill_after in (1, 3, 5):  # generations written before the kill
        deadline = time.time() + 120
        while True:
            folders = list(root.glob("*")) if root.is_dir() else []
            if folders and _rows(folders[0]) >= kill_after:
                break
            assert p.poll() is None, p.stdout.read()
            assert time.time() < deadline, "no progress"
            time.sleep(0.02)
        time.sleep(rng.uniform(0.0, 0.4))  # somewhere inside the next generation (about 0.5 s each)
        p.send_signal(sig.SIGKILL)
        p.wait()
        kills += 1
        p = _optimize_process(["--resume", folders[0]])
    assert p.wait(timeout=300) == 0, p.stdout.read()
    assert kills == 3
    folder = folders[0]
    assert (folder / "history.txt").read_text() == (whole / "history.txt").read_text()
    best = lambda f: sorted(f.glob("*.par"))[-1].read_text()
    assert best(folder) == best(whole)


@pytest.mark.parametrize("edit, message, line", [
    (lambda lines: lines.__setitem__(3, lines[3].replace(lines[3].split()[3], "nan")), "is not a finite number", 4),
    (lambda lines: lines.__setitem__(3, " ".join(lines[3].split()[:3])), "has 3 columns, not 4", 4),
])
def test_a_damaged_par_is_a_located_user_error(tmp_path, capsys, edit, message, line):
    lines = RS2_PAR.read_text().splitlines()
    edit(lines)
    par = tmp_path / "damaged.par"
    par.write_text("\n".join(lines) + "\n")
    before = snapshot(tmp_path)
    log = REPO / "MUJOCO_LOG.TXT"  # MuJoCo's warnings file, in the working folder (here: where pytest runs)
    log_before = log.stat().st_mtime_ns if log.exists() else None
    code, out = run_cli(["evaluate", par, "--scenario", RS2], capsys)
    assert code == EXIT_USER_ERROR and message in out and f"damaged.par:{line}:" in out
    assert "internal error" not in out and snapshot(tmp_path) == before
    assert (log.stat().st_mtime_ns if log.exists() else None) == log_before  # refused before MuJoCo saw it
