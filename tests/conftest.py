"""Shared fixtures: where SCONE's reference files are (../shared/scone next to the checkout)."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("SCONE_PY_SHARED", REPO.parent / "shared")).resolve()
SCONE = SHARED / "scone"
SCENARIOS = SCONE / "scenarios"
#: the stability-first RS2 gait (the shipped RS2 gait until 2026-12-17, now the start of H0918v3_RS2_efficient.scone:
#: generation 5 of a run from the controller's own guess, docs/performance.md, "Shipped gaits"), optimised on the
#: Hunt-Crossley contact at 0.5 ms. It also walks 20 s on MuJoCo's contact and at a 1 ms step, where the
#: energy-efficient gaits shipped now fall after about 3 s (docs/models.md).
STABILITY_FIRST_RS2_PAR = REPO / "scenarios" / "gait" / "init" / "H0918v3_RS2_stability_first.par"


@pytest.fixture
def scone_files() -> Path:
    """SCONE's shared scenario folder; tests using it are skipped (with the reason) when it is absent."""
    if not SCENARIOS.is_dir():
        pytest.skip(f"SCONE reference files not found at {SCENARIOS} (set SCONE_PY_SHARED to the shared folder)")
    return SCENARIOS


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


#: A minimal Hyfydy-format model: just enough names (bodies, joints, muscles, dofs) for building scenarios.
TINY_HFD = """model {
	body { name = ground mass = 0 }
	body { name = pelvis mass = 10 }
	body { name = femur_r mass = 5 joint { name = hip_r parent = pelvis } }
	body { name = tibia_r mass = 3 joint { name = knee_r parent = femur_r } }
	body { name = calcn_r mass = 1 joint { name = ankle_r parent = tibia_r } }
	body { name = femur_l mass = 5 joint { name = hip_l parent = pelvis } }
	body { name = tibia_l mass = 3 joint { name = knee_l parent = femur_l } }
	body { name = calcn_l mass = 1 joint { name = ankle_l parent = tibia_l } }
	point_path_muscle { name = soleus_r max_isometric_force = 3549 }
	point_path_muscle { name = tib_ant_r max_isometric_force = 1579 }
	point_path_muscle { name = soleus_l max_isometric_force = 3549 }
	point_path_muscle { name = tib_ant_l max_isometric_force = 1579 }
	geometry { name = heel_r type = sphere body = calcn_r }
	dof { name = pelvis_tilt source = pelvis_rz }
	dof { name = pelvis_tx source = pelvis_tx }
	dof { name = pelvis_ty source = pelvis_ty }
	dof { name = knee_angle_r source = knee_rz_r }
	dof { name = ankle_angle_r source = ankle_rz_r }
	dof { name = knee_angle_l source = knee_rz_l }
	dof { name = ankle_angle_l source = ankle_rz_l }
}
"""


def scenario_text(controller: str = "", measure: str = "GaitMeasure { min_velocity = 1 }", model_extra: str = "",
                  optimizer_extra: str = "", objective_extra: str = "") -> str:
    """A scenario on the tiny model, with the given blocks spliced in."""
    return f"""CmaOptimizer {{
	{optimizer_extra}
	SimulationObjective {{
		max_duration = 10
		{objective_extra}
		ModelHyfydy {{
			model_file = tiny.hfd
			{model_extra}
		}}
		{controller}
		{measure}
	}}
}}
"""


@pytest.fixture
def tiny(tmp_path):
    """Write the tiny model into tmp_path and return a function that writes a scenario beside it."""
    write(tmp_path / "tiny.hfd", TINY_HFD)

    def make(text: str, name: str = "scenario.scone") -> Path:
        return write(tmp_path / name, text)

    return make


def opensim_or_skip():
    """The opensim module, with its log file off (OpenSim changes into a model's folder while loading it and would
    write opensim.log beside SCONE's read-only files); skips the test when OpenSim is not installed."""
    osim = pytest.importorskip("opensim", reason="OpenSim 4.6 is not installed (pip install opensim==4.6)")
    osim.Logger.removeFileSink()
    osim.Logger.setLevelString("error")
    return osim


def perturbed_values(scenario, par, trials: int = 5, noise: float = 0.005) -> list[dict[str, float]]:
    """The robustness check's parameter sets: the .par's best values with every controller parameter times
    (1 + noise * N(0, 1)), one generator per trial seeded 0, 1, ...; the initial-state offsets stay
    (``scone_py.simulation.batch.noise_trials``, as ``scone-py evaluate --noise-trials`` uses it)."""
    import scone_py
    from scone_py.scenario.init import par_point
    from scone_py.simulation.batch import noise_trials

    sc = scone_py.load(scenario)
    base = par_point(sc.params, par)
    return noise_trials(sc, base, trials, noise)
