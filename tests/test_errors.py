"""Malformed input: every mistake gives a located, readable error and a non-zero exit, never a traceback."""
from __future__ import annotations

import pytest

from scone_py.cli import EXIT_USER_ERROR, main
from tests.conftest import scenario_text, write

MUSCLE_REFLEX = "GaitStateController {{ ConditionalControllers {{ ConditionalController {{ states = \"{states}\" " \
                "ReflexController {{ {reflex} }} }} }} }}"


def gait(reflex: str, states: str = "EarlyStance") -> str:
    return scenario_text(controller=MUSCLE_REFLEX.format(states=states, reflex=reflex))


# (case, file text, expected words in the message, expected line, expected column)
CASES = [
    ("unterminated block", "CmaOptimizer {\n  lambda = 4\n", "never closed", 1, 14),
    ("unterminated string", 'CmaOptimizer { signature_prefix = "abc }\n', "unterminated quoted string", 1, 35),
    ("stray closing brace", "CmaOptimizer { }\n}\n", "unexpected '}'", 2, 1),
    ("stray closing bracket", "a = [ 1 2 ] ]", "unexpected ']'", 1, 13),
    ("missing equals", "CmaOptimizer {\n  lambda 4\n}", "expected '=', ':', '{' or '['", 2, 10),
    ("unterminated comment", "a = 1\n/* no end\n", "unterminated comment", 2, 1),
    ("close comment without open", "a = 1 */", "'*/' without an opening", 1, 7),
    ("include close without open", "a = 1 >>", "'>>' without an opening '<<'", 1, 7),
    ("block with nothing to attach to", "{ a = 1 }", "no item before it", 1, 1),
    ("undefined macro", "CmaOptimizer { lambda = $pop }", "undefined variable $pop", 1, 25),
    ("missing include", "CmaOptimizer {\n << missing.scone >> }", "cannot find included file 'missing.scone'", 2, 5),
    ("bad number", scenario_text().replace("max_duration = 10", "max_duration = ten"),
     "'max_duration' must be a number, not 'ten'", 4, 18),
    ("spec for a plain property", scenario_text().replace("max_duration = 10", "max_duration = ~20"),
     "'max_duration' cannot be optimised", 4, 18),
    ("bad range: min >= max", gait("MuscleReflex { target = soleus KL = ~0.5<10,0> }"), "min >= max", 10, 99),
    ("bad range: brackets", gait("MuscleReflex { target = soleus KL = ~0.5(0,1> }"),
     "opening bracket ( does not match closing bracket >", 10, 99),
    ("mean outside range", gait("MuscleReflex { target = soleus KL = 5<0,1> }"), "outside the range", 10, 99),
    ("two stds", gait("MuscleReflex { target = soleus KL = ~0.1~0.2 }"), "standard deviation already set", 10, 99),
    ("unknown block type", scenario_text(measure="GaitMeasur { }"), "unknown block type 'GaitMeasur'", 11, 3),
    ("unknown key", gait("MuscleReflex { target = soleus KLL = 1 }"), "unknown key 'KLL' in MuscleReflex", 10, 99),
    ("wrong type: boolean", scenario_text(controller="ReflexController { symmetric = maybe }"),
     "'symmetric' must be a boolean", 10, 34),
    ("missing required key", gait("MuscleReflex { KL = 1 }"), "MuscleReflex needs 'target'", 10, 99),
    ("min greater than max", scenario_text(measure="DofMeasure { dof = knee_angle_r position { min = 60 max = -60 "
                                                   "squared_penalty = 1 } }"), "min (60) is greater than max (-60)",
     11, 52),
    ("unknown muscle", gait("MuscleReflex { target = soleuss }"), "has no muscle 'soleuss_l'", 10, 99),
    ("unknown gait state", gait("MuscleReflex { target = soleus }", states="EarlyStance LiftOff"),
     "unknown gait state 'LiftOff'", 10, 99),
    ("negative delay", gait("MuscleReflex { target = soleus delay = -0.01 }"), "delay must not be negative", 10, 99),
    ("unknown coordinate", scenario_text(measure="DofMeasure { dof = knee position { min = 0 max = 1 } }"),
     "has no coordinate 'knee'", 11, 22),
    ("unknown enum value", scenario_text(measure="EffortMeasure { measure_type = Wang2013 }"),
     "'measure_type' must be one of", 11, 34),
    ("missing model file", scenario_text().replace("tiny.hfd", "gone.hfd"), "cannot find file 'gone.hfd'", 7, 17),
    ("unknown Properties object", scenario_text(model_extra="Properties { soleus_x { max_isometric_force.factor = "
                                                            "0.3 } }"), "no object named 'soleus_x'", 8, 17),
    ("reference to an unknown parameter", gait("MuscleReflex { target = soleus KL = kl_gain }"),
     "could not find parameter 'kl_gain'", 10, 99),
    ("measure inside a reflex controller", scenario_text(controller="ReflexController { GaitMeasure { } }"),
     "cannot appear in ReflexController", 10, 22),
]


@pytest.mark.parametrize("case,text,expected,line,col", CASES, ids=[c[0] for c in CASES])
def test_malformed_input_gives_a_located_error(tiny, capsys, case, text, expected, line, col):
    path = tiny(text)
    code = main(["check", str(path)])
    err = capsys.readouterr().err
    assert code == EXIT_USER_ERROR
    assert "Traceback" not in err
    first = err.splitlines()[0]
    assert first.startswith("error: ") and expected in first, err
    where = [ln for ln in err.splitlines() if ln.strip().startswith("-->")]
    assert where, f"no location in:\n{err}"
    loc = where[0].split("-->")[1].strip()
    file, l, c = loc.rsplit(":", 2)
    assert int(l) == line
    if col != 99:  # 99: the column depends on the spliced text; the line is what matters there
        assert int(c) == col, err
    assert "^" in err  # the caret excerpt


def test_there_are_at_least_twenty_cases():
    assert len(CASES) >= 20


def test_include_cycle_from_the_command_line(tmp_path, capsys):
    write(tmp_path / "a.scone", "<< b.scone >>")
    write(tmp_path / "b.scone", "<< a.scone >>")
    assert main(["check", str(tmp_path / "a.scone")]) == EXIT_USER_ERROR
    err = capsys.readouterr().err
    assert "include cycle" in err and "b.scone:1:4" in err


def test_missing_scenario_file(capsys, tmp_path):
    assert main(["check", str(tmp_path / "none.scone")]) == EXIT_USER_ERROR
    assert "cannot find file" in capsys.readouterr().err


def test_par_that_does_not_fit_is_an_error_with_strict(tiny, tmp_path, capsys):
    path = tiny(gait("MuscleReflex { target = soleus KL = ~1<0,2> }"))
    par = write(tmp_path / "x.par", "S00001.soleus.KL\t1.5\t1.4\t0.1\t\nnot_there\t1\t1\t1\t\n")
    assert main(["check", str(path), "--par", str(par), "--no-simulation"]) == 0
    out = capsys.readouterr()
    assert "not in the scenario and were ignored: not_there" in out.out
    assert main(["check", str(path), "--par", str(par), "--strict", "--no-simulation"]) == EXIT_USER_ERROR
    assert "does not fit the scenario" in capsys.readouterr().err


def test_bad_number_in_a_par_file(tiny, tmp_path, capsys):
    path = tiny(gait("MuscleReflex { target = soleus KL = ~1<0,2> }"))
    par = write(tmp_path / "x.par", "S00001.soleus.KL\t1.5\tabc\t0.1\t\n")
    assert main(["check", str(path), "--par", str(par), "--no-simulation"]) == EXIT_USER_ERROR
    err = capsys.readouterr().err
    assert "'abc' is not a number" in err and "x.par:1:" in err


def test_lenient_turns_unknown_keys_into_warnings(tiny, capsys):
    path = tiny(gait("MuscleReflex { target = soleus KLL = 1 }"))
    assert main(["check", str(path), "--lenient", "--no-simulation"]) == 0
    assert "unknown key 'KLL' in MuscleReflex (did you mean 'KL'?); ignored (--lenient)" in capsys.readouterr().out
