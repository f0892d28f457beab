"""The registry: declarations, validation and the generated reference (docs/reference.md)."""
from __future__ import annotations

import pytest

from scone_py.core.errors import SconeError
from scone_py.docs import reference_markdown
from scone_py.scenario.load import load_scenario
from scone_py.scenario.registry import KINDS, REGISTRY
from tests.conftest import REPO, scenario_text


def test_every_declared_property_has_a_kind_and_a_doc():
    for cls in REGISTRY.classes():
        assert cls.doc(), f"{cls.type_name} has no docstring"
        for p in cls.props:
            assert p.kind in KINDS and p.doc, f"{cls.type_name}.{p.name}"


def test_scone_block_types_are_registered():
    for name in ("CmaOptimizer", "CmaOptimizerSpot", "CmaPoolOptimizer", "SimulationObjective", "ModelHyfydy",
                 "ModelOpenSim3", "OpenSimModel", "ModelOpenSim4", "GaitStateController", "ReflexController",
                 "MuscleReflex", "DofReflex", "ConditionalMuscleReflex", "FeedForwardController",
                 "CompositeController", "SequentialController", "PieceWiseConstant", "PieceWiseLinear",
                 "Polynomial", "SineWave", "GaitMeasure", "EffortMeasure", "DofMeasure", "CompositeMeasure",
                 "StepMeasure", "ReactionForceMeasure", "BodyMeasure", "MuscleMeasure", "JointLoadMeasure",
                 "BalanceMeasure", "JumpMeasure", "HeightMeasure"):
        assert REGISTRY.get(name) is not None, name


def test_reference_doc_is_up_to_date():
    assert (REPO / "docs" / "reference.md").read_text() == reference_markdown(), \
        "run: scone-py reference -o docs/reference.md"


def test_reference_lists_defaults_units_and_parameters():
    text = reference_markdown()
    assert "| `stance_load_threshold` | parameter | 0.1 | BW |" in text
    assert "| `lambda` | int | 0 |  | population size; 0 = 4 + floor(3 ln N) (allowed: >= 0) |" in text
    assert "| `max_duration` | number | 1e+12 | s | simulated time (allowed: > 0) |" in text
    assert "No effect: SCONE reads it, but spot always uses mu = lambda / 2" in text


def test_unknown_key_suggests_the_closest_names(tiny):
    with pytest.raises(SconeError) as e:
        load_scenario(tiny(scenario_text(measure="GaitMeasure { min_velocty = 1 }")))
    assert e.value.message == "unknown key 'min_velocty' in GaitMeasure" and "'min_velocity'" in e.value.hint


def test_ignored_keys_warn(tiny):
    sc = load_scenario(tiny(scenario_text(optimizer_extra="mu = 5 sigma = 2")))
    msgs = [w.message for w in sc.warnings]
    assert any(m.startswith("'mu' has no effect") for m in msgs)
    assert any(m.startswith("'sigma' has no effect") for m in msgs)


def test_duplicate_scalar_key_warns_and_first_wins(tiny):
    sc = load_scenario(tiny(scenario_text(optimizer_extra="lambda = 8 lambda = 12")))
    assert sc.optimizer.values["lambda"] == 8
    assert any("duplicate key 'lambda'" in w.message for w in sc.warnings)


def test_generic_type_key(tiny):
    text = scenario_text(controller="Controller { type = ReflexController MuscleReflex { target = soleus C0 = ~1 } }",
                         measure="Measure { type = GaitMeasure min_velocity = 1 }")
    sc = load_scenario(tiny(text))
    assert sc.params.names() == ["soleus.C0"]
    assert [c.type_name for c in sc.optimizer.children[0].children] == ["ModelHyfydy", "ReflexController",
                                                                        "GaitMeasure"]


def test_not_yet_runnable_blocks_are_listed_and_runnable_ones_are_not(tiny, monkeypatch):
    """Every declared block type runs now; a type declared as not runnable (here JointLoadMeasure, patched) is
    listed in the warning, the runnable ones (CmaOptimizer, ModelHyfydy, GaitMeasure...) are not."""
    from scone_py.scenario.blocks.measures import JointLoadMeasure

    text = scenario_text(measure="CompositeMeasure { GaitMeasure { min_velocity = 1 } "
                                 "JointLoadMeasure { joint = knee_r } }")
    assert not [w for w in load_scenario(tiny(text)).warnings if w.category == "not-runnable"]
    monkeypatch.setattr(JointLoadMeasure, "runnable", False)
    w = [w for w in load_scenario(tiny(text)).warnings if w.category == "not-runnable"]
    assert w and w[0].data["types"] == ["JointLoadMeasure"]


def test_scone_only_types_get_a_clear_error(tiny):
    with pytest.raises(SconeError, match="MirrorController is a SCONE block type that scone-py does not support"):
        load_scenario(tiny(scenario_text(controller="MirrorController { }")))
