"""A walking scenario (scone-py's shipped RS2 gait on H0918v3) with orthoses added to its model."""
from __future__ import annotations

import pytest

from tests.conftest import REPO

GAIT = REPO / "scenarios" / "gait"
PAR = GAIT / "init" / "H0918v3_RS2.par"


def scenario_with(tmp_path, devices: str, duration: float = 1.0, name: str = "afo.scone",
                  controller: str | None = None):
    """Write the shipped RS2 scenario with ``devices`` inside its model block (and ``controller`` instead of the RS2
    controller include, if given); returns the file."""
    if controller is None:
        controller = f"<< {REPO / 'scenarios/controllers/H0918v3_RS2.scone'} >>"
    text = f"""CmaOptimizer {{
	SimulationObjective {{
		max_duration = {duration}
		ModelMuJoCo {{
			model_file = {REPO / 'scenarios/models/H0918v3.xml'}
			state_init_file = {GAIT / 'init/H0918v3_walk_state.zml'}
			initial_state_offset = 0~0.01<-0.5,0.5>
			initial_state_offset_exclude = "*_tx;*_ty;*_u"
			initial_load = 1
			fixed_control_step_size = 0.005
{devices}
		}}
		{controller}
		<< {REPO / 'scenarios/measures/gait_walk_1ms.scone'} >>
	}}
}}
"""
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.fixture
def write_scenario(tmp_path):
    return lambda devices, **kw: scenario_with(tmp_path, devices, **kw)


def scenario_with_measure(tmp_path, measure: str, duration: float = 0.3):
    """The shipped RS2 scenario with its objective replaced by ``measure`` (the text of a measure block)."""
    f = scenario_with(tmp_path, "", duration=duration)
    path = tmp_path / "measure.scone"
    path.write_text(measure + "\n")
    lines = [line if "gait_walk_1ms" not in line else f"\t\t<< {path} >>" for line in f.read_text().splitlines()]
    f.write_text("\n".join(lines) + "\n")
    return f
