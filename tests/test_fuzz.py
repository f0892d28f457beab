"""Fuzzing the readers with seeded mutations of real files (issue 30): every input gives a located SconeError or a
successful read; never another exception, never a hang.

Each reader gets the shipped (or SCONE's shared) files with bytes deleted, duplicated, swapped, replaced by the
language's own punctuation or by binary, and cut short. The seeds are fixed, so a failure names the input that
reproduces it (its seed and mutation are in the assertion message). Budget: about 3900 inputs in about 30 s.
"""
from __future__ import annotations

import random
import signal
from pathlib import Path

import pytest

from scone_py.analysis.storage import read_sto, write_sto
from scone_py.core.errors import SconeError
from scone_py.core.parfile import read_par
from scone_py.dsl.parser import load_file
from scone_py.model.hfd import hfd_to_mjcf
from scone_py.model.osim import osim_to_mjcf
from scone_py.scenario.load import load_scenario
from tests.conftest import REPO, SCENARIOS

#: what a mutation may insert: the language's punctuation and keywords, odd characters, binary
PIECES = ["{", "}", "[", "]", "=", "\"", "'", "<<", ">>", "$x", "~", "<", ">", ",", "..", "#", "//", "/*", "*/",
          "\n", "\t", " ", "-", "1e999", "nan", "inf", "0", "-1", "é", "\u202e", "\0", "\xff", "<tag>", "</tag>",
          "&amp;", "<<<", "CmaOptimizer", "SimulationObjective {", "type = ", "model_file = x.hfd"]
#: the longest one input may take [s] before it counts as a hang
HANG = 10


def mutate(text: str, rng: random.Random) -> tuple[str, str]:
    """One random edit of text, and what it was."""
    n = len(text)
    kind = rng.choice(("delete", "duplicate", "insert", "replace", "truncate", "swap"))
    i = rng.randrange(n + 1)
    j = min(n, i + rng.choice((1, 2, 5, 20, 200)))
    if kind == "delete":
        return text[:i] + text[j:], f"delete {i}:{j}"
    if kind == "duplicate":
        return text[:j] + text[i:j] + text[j:], f"duplicate {i}:{j}"
    if kind == "insert":
        piece = rng.choice(PIECES)
        return text[:i] + piece + text[i:], f"insert {piece!r} at {i}"
    if kind == "replace":
        piece = rng.choice(PIECES)
        return text[:i] + piece + text[j:], f"replace {i}:{j} by {piece!r}"
    if kind == "truncate":
        return text[:i], f"truncate at {i}"
    k = rng.randrange(n + 1)
    a, b = sorted((i, k))
    return text[:a] + text[b:b + (j - i)] + text[a + (j - i):b] + text[a:a + (j - i)] + text[b + (j - i):], \
        f"swap {a} {b} {j - i}"


class _Hang(Exception):
    pass


def _alarm(signum, frame):
    raise _Hang


def fuzz(tmp_path: Path, source: Path, read, count: int, seed: int, edits: int = 3) -> int:
    """Read ``count`` mutations of ``source`` with ``read(path)``; returns how many read without error."""
    text = source.read_text(encoding="utf-8", errors="replace")
    rng = random.Random(seed)
    ok = 0
    old = signal.signal(signal.SIGALRM, _alarm)
    try:
        for k in range(count):
            mutated, what = text, []
            for _ in range(rng.randint(1, edits)):
                mutated, w = mutate(mutated, rng)
                what.append(w)
            path = tmp_path / source.name
            path.write_bytes(mutated.encode("utf-8", errors="surrogateescape"))
            signal.alarm(HANG)
            try:
                read(path)
                ok += 1
            except SconeError as e:
                assert e.message, f"{source.name} seed {seed} input {k} ({'; '.join(what)}): empty message"
            except _Hang:
                pytest.fail(f"{source.name} seed {seed} input {k} ({'; '.join(what)}): no answer in {HANG} s")
            except Exception as e:  # the defect this test exists for
                pytest.fail(f"{source.name} seed {seed} input {k} ({'; '.join(what)}): "
                            f"{type(e).__name__}: {e}")
            finally:
                signal.alarm(0)
    finally:
        signal.signal(signal.SIGALRM, old)
    return ok


def test_fuzz_the_scenario_language(tmp_path):
    """The parser alone (includes resolved) on the shipped controller, measure and scenario files."""
    files = [REPO / "scenarios" / "controllers" / "H0918v3_RS2.scone",
             REPO / "scenarios" / "measures" / "gait_walk_1ms.scone",
             REPO / "scenarios" / "gait" / "init" / "H0918v3_walk_state.zml"]
    for k, f in enumerate(files):
        fuzz(tmp_path, f, load_file, 400, seed=100 + k)


def test_fuzz_building_a_scenario(tmp_path):
    """The whole build (registry, parameters, model names) of the shipped RS2 scenario, its includes beside it."""
    import shutil

    shutil.copytree(REPO / "scenarios", tmp_path / "sc")
    folder = tmp_path / "sc" / "gait"
    source = folder / "H0918v3_RS2.scone"
    text = source.read_text()
    rng = random.Random(7)
    for k in range(300):
        mutated, what = mutate(text, rng)
        target = folder / "fuzzed.scone"
        target.write_text(mutated, encoding="utf-8", errors="surrogateescape")
        try:
            load_scenario(target)
        except SconeError:
            pass
        except Exception as e:
            pytest.fail(f"input {k} ({what}): {type(e).__name__}: {e}")


def test_fuzz_par_and_sto(tmp_path):
    import numpy as np

    fuzz(tmp_path, REPO / "scenarios" / "gait" / "init" / "H0918v3_RS2.par", read_par, 600, seed=1)
    (tmp_path / "src").mkdir()
    sto = write_sto(tmp_path / "src" / "x.sto", {"time": np.arange(5) * 0.01, "a": np.linspace(0, 1, 5),
                                                 "b": np.ones(5)}, "fuzz")
    fuzz(tmp_path, sto, read_sto, 600, seed=2)


def test_fuzz_model_files(tmp_path, scone_files):
    hfd = SCENARIOS / "Tutorials3" / "models" / "H0918v3.hfd"
    osim = SCENARIOS / "Tutorials3" / "models" / "H0918v3.osim"
    if not hfd.is_file() or not osim.is_file():
        pytest.skip("SCONE's H0918v3 model files are not in ../shared/scone (needed as the fuzzing seeds)")
    fuzz(tmp_path, hfd, hfd_to_mjcf, 400, seed=3)
    fuzz(tmp_path, osim, lambda p: osim_to_mjcf(p), 200, seed=4)
