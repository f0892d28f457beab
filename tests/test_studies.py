"""The seed studies as ready scenarios (scenarios/studies): every scenario builds, and every baseline walks the
10 s of the studies from the init .par it ships."""
from __future__ import annotations

import re

import pytest

import scone_py
from scone_py.cli import main
from tests.conftest import REPO

STUDIES = REPO / "scenarios" / "studies"
SCENARIOS = sorted(STUDIES.rglob("*.scone"))
#: include files holding the content of a block (.zml, as SCONE's own such files): each is included by a scenario
FRAGMENTS = sorted(str(p.relative_to(STUDIES)) for p in STUDIES.glob("*/*.zml"))
#: baseline scenario -> the .par it starts from (the init block's file)
BASELINES = {
    "equinus_negative_stiffness_afo/unimpaired.scone": "equinus_negative_stiffness_afo/init/unimpaired.par",
    # seed 002 on the thesis's own model, from SCONE 1.x's Tutorial 4a gait (make_f0914_init.py)
    "equinus_negative_stiffness_afo/unimpaired_f0914.scone": "equinus_negative_stiffness_afo/init/f0914_gait10.par",
    "afo_stiffness_pf_weakness/previous/pf_weakness_afo_v1.scone":
        "afo_stiffness_pf_weakness/previous/pf_weakness_afo_v1.par",
    "pathophysiology_afo/baseline.scone": "pathophysiology_afo/init/baseline.par",
    "viscoelastic_afo/healthy.scone": "../gait/init/H0918v3_RS2.par",
}


def _study_script(path, name: str):
    """A study folder's script (scenarios/studies/<study>/<file>.py) as a module."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_study_has_a_readme_and_scenarios():
    folders = sorted(p for p in STUDIES.iterdir() if p.is_dir())
    assert [f.name for f in folders] == ["afo_stiffness_pf_weakness", "equinus_negative_stiffness_afo",
                                         "pathophysiology_afo", "viscoelastic_afo"]
    for f in folders:
        readme = (f / "README.md").read_text()
        assert "seed" in readme.lower() and list(f.glob("*.scone"))


@pytest.mark.parametrize("scenario", SCENARIOS, ids=lambda p: str(p.relative_to(STUDIES)))
def test_every_study_scenario_passes_check_without_warnings(scenario, capsys):
    assert main(["check", str(scenario)]) == 0
    out = capsys.readouterr()
    assert "warning" not in out.err and "(0 warning(s))" in out.out


@pytest.mark.parametrize("sweep", sorted(STUDIES.rglob("*.sweep")), ids=lambda p: str(p.relative_to(STUDIES)))
def test_the_study_sweeps_load_and_every_run_builds(sweep):
    """The sweeps of seeds 001/003 (8 stiffnesses x 3 seeds x 2 rounds chained through the best seed, and the one
    run that makes the ORG initial guess) and 004's headline (per weakness level and the fixed 1.2 m/s at 40 and
    90 %: 11 stiffnesses x 2 seeds): load_spec builds the scenario with every run's overrides before anything
    runs."""
    from scone_py.studies.sweep import load_spec

    spec = load_spec(sweep)
    sizes = {"stiffness_sweep.sweep": (24, 2, "best_of_seeds", "cost_of_transport", 2),
             "org.sweep": (1, 1, "per_seed", None, None),
             "org_spline_knee.sweep": (1, 1, "per_seed", None, None),  # the controlled run of the knee
             "org_spline_knee_from_org.sweep": (1, 1, "per_seed", None, None),  # the same from the hinge's ORG
             "stiffness_spline_knee.sweep": (8, 1, "per_seed", "cost_of_transport", 2),  # round 1 on the spline knee
             "patient.sweep": (3, 2, "best_of_seeds", None, None),
             "viscoelastic_afo/healthy_1.5ms.sweep": (1, 5, "per_seed", None, None),  # continued round by round
             "viscoelastic_afo/afo_sizes.sweep": (16, 1, "per_seed", None, None),
             "equinus_negative_stiffness_afo/case1_gas_shortening.sweep": (5, 1, "along_values", "cost_of_transport",
                                                                           2),
             "equinus_negative_stiffness_afo/case2_ta_weakness_overactivity.sweep": (4, 1, "along_values", None,
                                                                                     None),
             "equinus_negative_stiffness_afo/case1_fine.sweep": (9, 1, "along_values", "cost_of_transport", 2),
             "equinus_negative_stiffness_afo/case2_fine.sweep": (9, 1, "along_values", None, None),
             "equinus_negative_stiffness_afo/case1_fine_seeds.sweep": (2, 1, "per_seed", None, None),
             "equinus_negative_stiffness_afo/case2_fine_best.sweep": (14, 1, "along_values", None, None),
             "equinus_negative_stiffness_afo/case2_fine_seeds.sweep": (2, 1, "per_seed", None, None),
             "equinus_negative_stiffness_afo/unimpaired_asymmetric.sweep": (1, 1, "per_seed", None, None),
             "equinus_negative_stiffness_afo/case2_step2_long.sweep": (1, 1, "per_seed", None, None),
             "equinus_negative_stiffness_afo/case1_step3_long.sweep": (1, 1, "per_seed", None, None),
             "equinus_negative_stiffness_afo/case2_single.sweep": (6, 1, "per_seed", None, None),
             "equinus_negative_stiffness_afo/case1_more_seeds.sweep": (2, 1, "per_seed", None, None),
             "equinus_negative_stiffness_afo/case2_constraints.sweep": (4, 1, "per_seed", None, None),
             "equinus_negative_stiffness_afo/case1_constraints.sweep": (4, 1, "per_seed", None, None),
             "equinus_negative_stiffness_afo/case2_gas_force.sweep": (2, 1, "per_seed", None, None),
             "equinus_negative_stiffness_afo/unimpaired_f0914.sweep": (3, 1, "along_values", "cost_of_transport",
                                                                        2),
             # Case 1 and Case 2 on the thesis's model in the thesis's steps, from step 1's best made per side
             "equinus_negative_stiffness_afo/case1_f0914.sweep": (5, 1, "along_values", "cost_of_transport", 2),
             "equinus_negative_stiffness_afo/case2_f0914.sweep": (4, 1, "along_values", None, None),
             # the same with the scenario's own stds around each level's start (init use_std = 0)
             "equinus_negative_stiffness_afo/case1_f0914_wide.sweep": (5, 1, "along_values", "cost_of_transport", 2),
             "equinus_negative_stiffness_afo/case2_f0914_wide.sweep": (4, 1, "along_values", None, None),
             "equinus_negative_stiffness_afo/case1_f0914_wide_seeds.sweep": (2, 1, "per_seed", None, None),
             # and at 17 x each level's start stds (the H0914v3 chains' start width at the first level)
             "equinus_negative_stiffness_afo/case1_f0914_mid.sweep": (5, 1, "along_values", "cost_of_transport", 2),
             "equinus_negative_stiffness_afo/case2_f0914_mid.sweep": (4, 1, "along_values", None, None),
             # Case 1 there in thirds of the thesis's step (as case1_fine.sweep on H0914v3)
             "equinus_negative_stiffness_afo/case1_f0914_fine.sweep": (15, 1, "along_values", "cost_of_transport",
                                                                        2),
             # Case 2's steps 3 and 4 from the _mid chain's step 2, each level at std 0.025 x |start value|
             "equinus_negative_stiffness_afo/case2_f0914_steps34.sweep": (2, 1, "along_values", None, None),
             # the AFO runs on each case's deepest walking level: moment and force laws each on and off (from the
             # level's gait, and from the AFO's masses reached in thirds), and the controlled runs of its parts
             **{f"equinus_negative_stiffness_afo/afo_{kind}_case{c}.sweep": (4, 1, "per_seed", "cost_of_transport", 2)
                for c in (1, 2) for kind in ("mild", "mild_parts", "springs")},
             **{f"equinus_negative_stiffness_afo/afo_mass_chain_case{c}.sweep": (3, 1, "along_values", None, None)
                for c in ("1", "2", "2_hinge_first")},
             **{f"pathophysiology_afo/weakness_{w}.sweep": (22, 1, "per_seed", "cost_of_transport", 3)
                for w in ("40", "60", "80", "90", "40_1.2ms", "90_1.2ms", "80_0.75ms", "80_1.0ms", "80_1.2ms")},
             # 004's other factors, set up: passive stiffness, body mass, and some of them at the fixed 1.2 m/s
             **{f"pathophysiology_afo/{f}.sweep": (22, 1, "per_seed", "cost_of_transport", 3)
                for f in ("passive_20", "passive_50", "passive_150", "passive_200", "passive_20_1.2ms",
                          "passive_200_1.2ms", "mass_110", "mass_130", "mass_130_1.2ms")}}
    key = sweep.name if sweep.parent.name == "afo_stiffness_pf_weakness" else f"{sweep.parent.name}/{sweep.name}"
    fit = spec.fits[0] if spec.fits else {"y": None, "degree": None}
    assert (len(spec.runs()), spec.rounds, spec.chain, fit["y"], fit["degree"]) == sizes[key]
    if sweep.parent.name == "pathophysiology_afo":  # the weakness is a one-value Vary: every fit is over stiffness
        assert {f["x"] for f in spec.fits} == {"stiffness"}


@pytest.mark.parametrize("name,strain,mass,speed", [
    ("passive_20", 3.5, None, None), ("passive_50", 1.4, None, None), ("passive_150", 0.7 / 1.5, None, None),
    ("passive_200", 0.35, None, None), ("passive_20_1.2ms", 3.5, None, 1.2), ("passive_200_1.2ms", 0.35, None, 1.2),
    ("mass_110", None, 1.1, None), ("mass_130", None, 1.3, None), ("mass_130_1.2ms", None, 1.3, 1.2),
    ("weakness_80_0.75ms", None, None, 0.75), ("weakness_80_1.0ms", None, None, 1.0),
    ("weakness_80_1.2ms", None, None, 1.2)])
def test_seed_004s_factor_sweeps_set_their_factor_on_every_run(name, strain, mass, speed):
    """004's factors on the 80 % model (its Methods): passive plantar-flexor stiffness s % of normal as the four
    plantar flexors' fibre strain at one normalised force 0.7 / s (the study README), body mass via mass_scale, the
    speed set by the GaitMeasure's min = max velocity; each on all 22 runs, with the weakness at 0.2."""
    from scone_py.studies.sweep import load_spec

    runs = load_spec(STUDIES / "pathophysiology_afo" / f"{name}.sweep").runs()
    assert len(runs) == 22
    for run in runs:
        ov = dict(o.split("=", 1) for o in run.overrides)
        strains = [float(v) for k, v in ov.items() if k.endswith("fiber_strain_at_one_norm_force")]
        assert strains == ([pytest.approx(strain, rel=1e-5)] * 4 if strain is not None else [])
        factors = [float(v) for k, v in ov.items() if k.endswith("max_isometric_force.factor")]
        assert factors == [0.2] * 4
        assert (float(ov["CmaOptimizer.SimulationObjective.ModelMuJoCo.mass_scale"]) if mass else None) == mass
        gait = "CmaOptimizer.SimulationObjective.CompositeMeasure.GaitMeasure."
        velocities = [float(ov[gait + k]) for k in ("min_velocity", "max_velocity") if gait + k in ov]
        assert velocities == ([speed, speed] if speed else [])


def test_seed_002s_thesis_model_has_table_2_2s_defaults():
    """Seed 002 (section 2.2, Table 2.2): the unimpaired model's TA max force 3000 N, GAS optimal fibre length
    0.09 m and max force 2500 N, SOL 0.05 m and 5137 N, minimum activations 0.01. scenarios/models/Human0914.xml
    (SCONE 1.x's f0914m, the thesis's OpenSim 3.3 model) holds exactly these, on both sides; H0914v3 does not."""
    from scone_py.model import muscles as mus
    from scone_py.model.mjcf import load_mjcf

    table = {"tib_ant": (3000.0, None), "gastroc": (2500.0, 0.09), "soleus": (5137.0, 0.05)}
    for name, model in (("Human0914", True), ("H0914v3", False)):
        pm = load_mjcf(REPO / "scenarios" / "models" / f"{name}.xml")
        for muscle, (force, fibre) in table.items():
            for side in "rl":
                row = pm.muscle_params[pm.muscles.index(f"{muscle}_{side}")]
                matches = row[mus.FMAX] == force and (fibre is None or row[mus.LOPT] == fibre)
                assert matches == model, (name, muscle)
                if model:
                    assert row[mus.AMIN] == 0.01
        assert (pm.mj.neq == 4) == model  # the coupled knee translations


@pytest.mark.parametrize("scenario", sorted(BASELINES))
def test_each_baseline_walks_10_s_from_its_init_par(scenario):
    path = STUDIES / scenario
    sc = scone_py.load(path)
    par = (STUDIES / BASELINES[scenario]).resolve()
    # the scenario's own init block starts the optimisation from this .par
    init = re.search(r"init \{ file = (\S+)", path.read_text()).group(1)
    assert (path.parent / init).resolve() == par and par.is_file()
    ev = scone_py.evaluate(sc, par=par, strict=True)
    assert ev.error is None and not ev.fell and ev.sim_time == pytest.approx(10.0)
    # its own objective's speed criterion: no step-speed shortfall beyond the GaitMeasure's threshold (measured
    # 2026-12-21: 1.208 m/s against seed 001's floor 1.22 x 0.99, 0.639 against 0.5, 0.614 against 0.3, 1.118
    # against 1.0 x 0.95)
    (gait,) = [m for m in ev.measures[next(iter(ev.measures))]["children"].values() if m["type"] == "GaitMeasure"]
    assert gait["weighted"] == 0.0, gait


def test_the_equinus_alterations_are_reachable_as_overrides():
    """Table 2.2's levels are command-line overrides of altered.scone: a Properties value and a spasticity gain."""
    f = STUDIES / "equinus_negative_stiffness_afo" / "altered.scone"
    par = STUDIES / "equinus_negative_stiffness_afo" / "init" / "unimpaired.par"
    short = "CmaOptimizer.SimulationObjective.max_duration=0.5"
    base = scone_py.evaluate(scone_py.load(f, [short]), par=par)
    weak = scone_py.evaluate(scone_py.load(f, [short, "CmaOptimizer.SimulationObjective.ModelMuJoCo.Properties."
                                                      "tib_ant_r.max_isometric_force=553"]), par=par)
    spastic = scone_py.evaluate(scone_py.load(f, [short, "CmaOptimizer.SimulationObjective.CompositeController."
                                                         "ReflexController.#3.KV=0.3"]), par=par)
    # at their unimpaired values the alterations change nothing: the baseline's own scenario gives the same
    same = scone_py.evaluate(scone_py.load(STUDIES / "equinus_negative_stiffness_afo" / "unimpaired.scone", [short]),
                             par=par)
    assert base.fitness == same.fitness
    assert weak.fitness != base.fitness and spastic.fitness != base.fitness
    assert not (weak.channels["tib_ant_r.force"] == base.channels["tib_ant_r.force"]).all()
    sp, b = spastic.channels["soleus_r.excitation"], base.channels["soleus_r.excitation"]
    assert not (sp == b).all() and (sp[:2] == b[:2]).all()  # the 20 ms delay: no change in the first frames


def test_the_figure_2_6_controller_with_the_mapped_healthy_gait_walks_that_gait(tmp_path):
    """Seed 001's Figure 2.6 controller (each gait state's reflexes its own, 89 parameters against the grouped
    controller's 46) with the shipped healthy GH2010 gait mapped onto it (make_org_init.py, the study's ORG init)
    gives that gait's fitness to the last bit on the shipped scenario (5 s of it)."""
    study = STUDIES / "afo_stiffness_pf_weakness"
    module = _study_script(study / "make_org_init.py", "make_org_init")
    gait = REPO / "scenarios" / "gait"
    mapped = tmp_path / "org.par"
    module.main(gait / "init" / "H0918v3_GH2010.par", mapped)
    assert mapped.read_text() == (study / "init" / "org_fig2_6.par").read_text()  # the committed ORG init
    grouped = gait / "H0918v3_GH2010.scone"
    per_state = tmp_path / "per_state.scone"
    text = grouped.read_text().replace("../controllers/H0918v3_GH2010.scone", "../controllers/"
                                       "H0918v3_seed001_fig2_6.scone")
    for folder in ("init/", "../models/", "../measures/", "../controllers/"):
        text = text.replace(folder, str((gait / folder).resolve()) + "/")
    per_state.write_text(text)
    short = ["CmaOptimizer.SimulationObjective.max_duration=5"]
    a = scone_py.evaluate(scone_py.load(grouped, overrides=short), par=gait / "init" / "H0918v3_GH2010.par")
    sc = scone_py.load(per_state, overrides=short)
    assert len(sc.params) == 89 and len(scone_py.load(grouped).params) == 46
    b = scone_py.evaluate(sc, par=mapped, strict=True)
    assert not a.fell and b.fitness == a.fitness


def test_the_f0914_chains_start_from_step_1s_gait_written_per_side(tmp_path):
    """Seed 002 on the thesis's model: init/f0914_unimpaired_asymmetric.par, the start of case1_f0914.sweep and
    case2_f0914.sweep, is step 1's best gait (unimpaired_f0914.sweep's last level, the thesis's objective) written
    per side by make_asymmetric_init.py, and on altered_f0914.scone with the asymmetric controller it walks that gait
    to the last bit (5 s)."""
    from scone_py.studies.sweep import best_par, load_spec, results_folder, sweep_folder

    study = STUDIES / "equinus_negative_stiffness_afo"
    module = _study_script(study / "make_asymmetric_init.py", "make_asymmetric_init")
    spec = load_spec(study / "unimpaired_f0914.sweep")
    last = spec.runs()[-1]
    best = best_par(results_folder(sweep_folder(spec, None) / "runs" / last.id / "round1"))
    per_side = tmp_path / "asym.par"
    module.main(best, per_side, "altered_f0914.scone")
    assert per_side.read_text() == (study / "init" / "f0914_unimpaired_asymmetric.par").read_text()
    short = "CmaOptimizer.SimulationObjective.max_duration=5"
    a = scone_py.evaluate(scone_py.load(study / "altered_f0914.scone", overrides=[short]), par=best)
    sc = scone_py.load(study / "altered_f0914.scone", overrides=[short, module.ASYMMETRIC])
    b = scone_py.evaluate(sc, par=per_side, strict=True)
    assert not a.fell and b.fitness == a.fitness


def test_the_asymmetric_init_walks_the_unimpaired_gait_on_both_sides(tmp_path):
    """Seed 002's asymmetric controller (symmetric = 0: 63 parameters, right and left apart) from the unimpaired
    gait written per side (make_asymmetric_init.py) walks that gait to the last bit (5 s of altered.scone)."""
    study = STUDIES / "equinus_negative_stiffness_afo"
    module = _study_script(study / "make_asymmetric_init.py", "make_asymmetric_init")
    per_side = tmp_path / "asym.par"
    module.main(study / "init" / "unimpaired.par", per_side)
    assert per_side.read_text() == (study / "init" / "unimpaired_asymmetric.par").read_text()
    short = "CmaOptimizer.SimulationObjective.max_duration=5"
    a = scone_py.evaluate(scone_py.load(study / "altered.scone", overrides=[short]), par=study / "init" /
                          "unimpaired.par")
    sc = scone_py.load(study / "altered.scone", overrides=[short, module.ASYMMETRIC])
    assert len(sc.params) == 63
    b = scone_py.evaluate(sc, par=per_side, strict=True)
    assert not a.fell and b.fitness == a.fitness


def _seed001_compare():
    """scenarios/studies/afo_stiffness_pf_weakness/compare.py as a module."""
    return _study_script(STUDIES / "afo_stiffness_pf_weakness" / "compare.py", "seed001_compare")


def test_the_seed001_table_in_the_docs_is_derived_from_the_committed_rounds():
    """docs/studies/afo_stiffness_pf_weakness.md's table is compare.py's table of the committed comparison/rounds.csv
    (no number typed in by hand), and every row of that CSV stands for a committed round: its generations and, for a
    run's last round, its summary.json fitness."""
    import json

    from scone_py.studies.sweep import load_spec, results_folder, sweep_folder

    compare = _seed001_compare()
    rows = compare.load_rows(evaluate=False)
    assert rows, "comparison/rounds.csv is empty"
    doc = compare.DOC.read_text()
    block = doc[doc.index(compare.BEGIN) + len(compare.BEGIN):doc.index(compare.END)]
    assert block == "\n" + compare.table(compare.analysis(rows))
    spec = load_spec(compare.SWEEP)
    folder = sweep_folder(spec, None)
    for r in rows:
        found = results_folder(folder / "runs" / r["run"] / f"round{int(r['round'])}")
        assert (found / r["par"]).is_file()
        assert len((found / "history.txt").read_text().splitlines()) - 1 == r["generations"]
        summary = folder / "runs" / r["run"] / "summary.json"
        if int(r["round"]) == spec.rounds and summary.is_file():
            assert json.loads(summary.read_text())["fitness"] == r["fitness"]


def test_the_seed001_fixed_controller_table_is_derived_from_its_committed_csv():
    """docs/studies/afo_stiffness_pf_weakness.md's fixed-controller table is fixed_controller.py's table of the
    committed comparison/fixed_controller.csv: every best round-2 gait at each of the sweep's 8 stiffnesses, and
    each gait at its own stiffness gives the fitness comparison/rounds.csv records for it (within the refit
    tolerance: the CSV was simulated on one machine)."""
    from scone_py.core.environment import REFIT_TOLERANCE

    fixed = _study_script(STUDIES / "afo_stiffness_pf_weakness" / "fixed_controller.py", "seed001_fixed_controller")
    rows = fixed.load()
    best = fixed.best_round2(fixed.compare.load_rows(evaluate=False))
    assert len(rows) == len(best) ** 2 == 64
    for r in rows:
        assert r["gait"] == best[r["gait_stiffness"]]["run"]
        if r["stiffness"] == r["gait_stiffness"]:
            recorded = best[r["gait_stiffness"]]["fitness"]
            assert abs(r["fitness"] - recorded) <= REFIT_TOLERANCE * abs(recorded) and not r["fell"]
    doc = fixed.compare.DOC.read_text()
    block = doc[doc.index(fixed.BEGIN) + len(fixed.BEGIN):doc.index(fixed.END)]
    assert block == "\n" + fixed.table(rows)
    # the finding the docs state: the gaits that walk at several stiffnesses lose dorsiflexion with stiffness
    for g in fixed.lines(rows):
        if len(g["walks"]) >= 3:
            assert g["dorsiflexion"]["slope"] < 0
            assert g["ankle_power"]["slope"] < 0  # and lose peak ankle power (fitted over 1-7 N m/deg)


def test_the_studies_ledger_is_what_the_committed_sweep_folders_give():
    """scenarios/studies/README.md's ledger (core-hours, runs finished, sessions and commits per sweep) is
    ledger.py's table of the sweep folders as committed: no core-hour figure typed in by hand. (With a sweep running
    or a sweep folder not yet committed, run ledger.py again after committing its state.)"""
    ledger = _study_script(STUDIES / "ledger.py", "studies_ledger")
    records = ledger.rows()
    text = ledger.README.read_text()
    assert text[text.index(ledger.BEGIN) + len(ledger.BEGIN):text.index(ledger.END)] == "\n" + ledger.table(records), \
        "run: python scenarios/studies/ledger.py"
    seed001 = next(r for r in records if r["sweep"] == "stiffness_sweep.sweep")
    assert (seed001["finished"], seed001["runs"]) == (24, 24) and seed001["core_hours"] > 29


def test_the_seed001_muscle_cost_table_is_derived_from_its_committed_csv():
    """docs/studies/afo_stiffness_pf_weakness.md's muscle table is muscle_costs.py's table of the committed
    comparison/muscle_costs.csv: the best round-2 gait of each of the 8 stiffnesses with its recorded fitness (001
    Figure 3.6's series), and each gait that walks at 4 or more stiffnesses held fixed at exactly those; each
    row's groups add up to its net cost of transport."""
    from scone_py.core.environment import REFIT_TOLERANCE

    costs = _study_script(STUDIES / "afo_stiffness_pf_weakness" / "muscle_costs.py", "seed001_muscle_costs")
    rows = costs.load()
    best = costs.fixed_controller.best_round2(costs.compare.load_rows(evaluate=False))
    sweep = [r for r in rows if r["series"] == "sweep"]
    assert [(r["stiffness"], r["gait"]) for r in sweep] == [(k, g["run"]) for k, g in sorted(best.items())]
    for r in sweep:
        recorded = best[r["stiffness"]]["fitness"]
        assert abs(r["fitness"] - recorded) <= REFIT_TOLERANCE * abs(recorded)
    fixed = costs.fixed_controller.load()
    for k in best:
        walks = sorted(r["stiffness"] for r in fixed if r["gait_stiffness"] == k and not r["fell"])
        held = sorted(r["stiffness"] for r in rows if r["series"] == "fixed" and r["gait_stiffness"] == k)
        assert held == (walks if len(walks) >= costs.MIN_STIFFNESSES else [])
    for r in rows:
        assert sum(r[g] for g in costs.GROUPS) == pytest.approx(r["net_cost_of_transport"], rel=1e-9)
    doc = costs.compare.DOC.read_text()
    assert doc[doc.index(costs.BEGIN) + len(costs.BEGIN):doc.index(costs.END)] == "\n" + costs.table(rows)


def test_the_seed002_steps34_chain_searches_every_level_at_one_width(tmp_path):
    """case2_f0914_steps34.sweep (docs/studies/equinus_negative_stiffness_afo.md): each level's initial std is
    0.025 x |its start value| (SCONE's init rule with use_std = 0, scone-semantics 2.4), whatever the stds of the
    .par it starts from, so the width does not compound along the chain (case2_f0914_mid's flaw). On step 2's gait,
    the first level's start, the median std is 0.0075."""
    import dataclasses
    import statistics

    from scone_py.api import load, parameters
    from scone_py.core.parfile import read_par, write_par
    from scone_py.studies.sweep import _chain_overrides, load_spec

    spec = load_spec(STUDIES / "equinus_negative_stiffness_afo" / "case2_f0914_steps34.sweep")
    first, second = spec.runs()
    start = [p for p in parameters(load(spec.scenario, first.overrides))]
    assert statistics.median(p["std"] for p in start) == pytest.approx(0.0075, abs=2e-4)
    # the second level starts from the first level's best: here a .par whose stds are 100 times the first's
    entries = read_par(spec.scenario.parent / "case2_f0914_mid_sweep" / "runs" / "case2_step=2100-0.1-0.05_seed1"
                       / "round1" / "261225.095833.Human0914.D10.R1" / "0269_1.629_0.970.par")
    wide = [dataclasses.replace(e, best=1.1 * e.best, std=100 * e.std) for e in entries]
    write_par(tmp_path / "level1_best.par", wide)
    level2 = parameters(load(spec.scenario, second.overrides + _chain_overrides(
        spec.scenario, spec.optimizer_key, tmp_path / "level1_best.par", keep_std=True)))
    by_name = {e.name: e for e in wide}
    assert len(level2) == len(wide) == 65
    for p in level2:
        assert p["mean"] == pytest.approx(by_name[p["name"]].best, rel=1e-6)
        assert p["std"] == pytest.approx(0.025 * abs(by_name[p["name"]].best), rel=1e-6)


def test_the_seed001_controlled_knee_table_is_derived_from_its_committed_csvs():
    """docs/studies/afo_stiffness_pf_weakness.md's table of the controlled run of the knee is controlled_knee.py's
    table of comparison/rounds.csv's round 1 of seed 1 (the hinge knee) and comparison/spline_knee_rounds.csv (the
    spline knee, stiffness_spline_knee.sweep's finished runs), with the muscle costs of exactly the walking runs of
    both series, each at the fitness its run recorded."""
    from scone_py.core.environment import REFIT_TOLERANCE

    knee = _study_script(STUDIES / "afo_stiffness_pf_weakness" / "controlled_knee.py", "seed001_controlled_knee")
    rows = {"hinge": knee.hinge_rows(), "spline_knee": knee.spline_rows(evaluate=False)}
    assert [r["stiffness"] for r in rows["hinge"]] == [float(k) for k in range(8)]
    muscles = knee.load_muscles()
    for name in knee.SERIES:
        walking = sorted((r["run"], r["fitness"]) for r in rows[name] if r.get("fell") is not True)
        mine = sorted((m["run"], m["fitness"]) for m in muscles if m["series"] == name)
        assert [run for run, _ in mine] == [run for run, _ in walking]
        for (_, refit), (_, recorded) in zip(mine, walking):
            assert abs(refit - recorded) <= REFIT_TOLERANCE * abs(recorded)
    for r in rows["spline_knee"]:
        assert (int(r["seed"]), int(r["round"])) == (knee.SEED, knee.ROUND)
    doc = knee.compare.DOC.read_text()
    block = doc[doc.index(knee.BEGIN) + len(knee.BEGIN):doc.index(knee.END)]
    assert block == "\n" + knee.table(knee.analysis(rows, muscles))


def test_a_committed_seed001_round_reevaluates_to_its_recorded_fitness():
    """The best .par of a committed round of the seed-001 sweep (the first row of comparison/rounds.csv), simulated
    again on its results folder's config.scone, gives the fitness the optimiser recorded in history.txt: to the last
    bit in the numeric environment the round was made in, within REFIT_TOLERANCE in another."""
    from scone_py.api import evaluate
    from scone_py.core.environment import refit_agrees
    from scone_py.studies.sweep import best_fitness, load_spec, results_folder, run_environments, sweep_folder

    compare = _seed001_compare()
    r = compare.load_rows(evaluate=False)[0]
    found = results_folder(sweep_folder(load_spec(compare.SWEEP), None) / "runs" / r["run"]
                           / f"round{int(r['round'])}")
    ev = evaluate(found / "config.scone", par=found / r["par"])
    assert best_fitness(found) == r["fitness"]
    # to the last bit where every session of the round ran in this numeric environment, else within
    # REFIT_TOLERANCE (scone_py.core.environment: numpy's SIMD math differs between CPUs)
    ok, diff = refit_agrees(r["fitness"], ev.fitness, run_environments(found.parent.parent))
    assert ok, f"relative difference {diff:.1e}"


@pytest.mark.parametrize("fragment", FRAGMENTS)
def test_every_include_fragment_is_included_by_a_scenario_of_its_folder(fragment):
    path = STUDIES / fragment
    users = [p.name for p in path.parent.glob("*.scone") if f"<< {path.name} >>" in p.read_text()]
    assert users, f"{fragment} is included by no scenario"


def test_the_patient_without_afo_is_the_study_model_without_the_afo_and_its_masses():
    """patient_no_afo.scone (001's patient model without AFO, the second chain's start) builds the model of
    pf_weakness_afo.scone less the AFO: the same parameters and muscles, no device, 2 x (0.2 + 0.5) kg less."""
    from scone_py.scenario.load import load_scenario
    from scone_py.simulation.batch import BatchSimulation

    folder = STUDIES / "afo_stiffness_pf_weakness"
    with_afo, without = (load_scenario(folder / n) for n in ("pf_weakness_afo.scone", "patient_no_afo.scone"))
    assert [p.name for p in with_afo.params] == [p.name for p in without.params]
    a, b = (BatchSimulation(folder / n, [{}]) for n in ("pf_weakness_afo.scone", "patient_no_afo.scone"))
    assert a.plant.model.muscles == b.plant.model.muscles
    assert (len(a.plant.devices), len(b.plant.devices)) == (2, 0)
    assert a.plant.model.mass - b.plant.model.mass == pytest.approx(1.4, abs=1e-9)


def test_the_seed000_tables_in_the_docs_are_derived_from_the_committed_csv():
    """docs/studies/viscoelastic_afo.md's tables are compare_sizes.py's tables of the committed compare_sizes.csv;
    the CSV has the healthy gait and every finished run of afo_sizes.sweep, each with its summary's fitness."""
    import json

    compare = _study_script(STUDIES / "viscoelastic_afo" / "compare_sizes.py", "seed000_compare")
    rows = compare.read_csv()
    doc = compare.DOC.read_text()
    assert doc[doc.index(compare.BEGIN) + len(compare.BEGIN):doc.index(compare.END)] == "\n" + compare.table(rows)
    runs = sorted((STUDIES / "viscoelastic_afo" / "afo_sizes_sweep" / "runs").glob("*/summary.json"))
    assert sorted(r["run"] for r in rows if r["run"]) == sorted(p.parent.name for p in runs)
    for r in rows:
        if r["run"]:
            summary = STUDIES / "viscoelastic_afo" / "afo_sizes_sweep" / "runs" / r["run"] / "summary.json"
            assert json.loads(summary.read_text())["fitness"] == r["fitness"]


def _seed004_compare():
    """scenarios/studies/pathophysiology_afo/compare_weakness.py as a module."""
    return _study_script(STUDIES / "pathophysiology_afo" / "compare_weakness.py", "seed004_compare")


def test_the_seed004_table_in_the_docs_is_derived_from_the_committed_csvs():
    """docs/studies/pathophysiology_afo.md's table is compare_weakness.py's table of the committed
    comparison/<sweep>.csv files, and each CSV lists every finished run of its sweep with its summary's fitness."""
    import json

    from scone_py.core.environment import REFIT_TOLERANCE

    compare = _seed004_compare()
    doc = compare.DOC.read_text()
    assert doc[doc.index(compare.BEGIN) + len(compare.BEGIN):doc.index(compare.END)] == \
        "\n" + compare.table(compare.analysis(evaluate=False))
    for _label, sweep, _paper in compare.ALL_MODELS:
        rows = compare.load_rows(sweep, evaluate=False)
        folder = STUDIES / "pathophysiology_afo" / (sweep.rsplit(".", 1)[0] + "_sweep")
        finished = sorted(p.parent.name for p in folder.glob("runs/*/summary.json"))
        assert sorted(r["run"] for r in rows) == finished
        for r in rows:
            # the summary holds the sweep's own evaluation of the run's best .par: the same as the row's, which is
            # within REFIT_TOLERANCE of the recorded fitness (the first run's sessions ran on two machines)
            summary = json.loads((folder / "runs" / r["run"] / "summary.json").read_text())["fitness"]
            assert summary == pytest.approx(r["fitness"], rel=REFIT_TOLERANCE)


def test_the_seed004_fits_find_the_optimum_and_the_normalising_stiffnesses():
    """Synthetic rows (two seeds per stiffness, the second worse): energy cost 5 + 0.02 (K - 4)^2 has its minimum
    at 4 N m/deg, 0.32 J/(kg m) below the fit at 0; the features cross 004's normative values at K = 3.9 (ankle angle
    25 - 2K, 17.2 deg), 3.7 (ankle moment 0.8 + 0.1K, 1.17 N m/kg), 2.9 (knee angle 10 - 2K, 4.2 deg) and 2.6 (knee
    moment 0.6 - 0.1K, 0.34 N m/kg); an ankle angle already below its target without AFO normalises at 0."""
    compare = _seed004_compare()
    goal = compare.targets("weakness_80.sweep")
    assert goal == {"r.peak_ankle_dorsiflexion": 17.2, "r.peak_knee_extension_stance": 4.2,
                    "r.peak_knee_flexion_moment_35_50": 0.34, "r.peak_ankle_moment": 1.17}
    stiffnesses = [0, 0.87, 1.74, 2.61, 3.48, 4.35, 5.22, 6.09, 6.96, 7.83, 8.7]

    def rows(dorsiflexion_at_0=25.0):
        out = []
        for k in stiffnesses:
            for seed, worse in ((1, 0.0), (2, 1.0)):
                out.append({"run": f"k{k}_seed{seed}", "stiffness": k, "seed": seed, "fitness": 1.0 + worse,
                            "fell": False, "speed": 0.9 + 0.01 * k,
                            "cost_of_transport": 5 + 0.02 * (k - 4) ** 2 + worse,
                            "r.peak_ankle_dorsiflexion": dorsiflexion_at_0 - 2 * k + worse,
                            "r.peak_ankle_moment": 0.8 + 0.1 * k, "r.peak_knee_extension_stance": 10 - 2 * k,
                            "r.peak_knee_flexion_moment_35_50": 0.6 - 0.1 * k})
        return out

    r = compare.model_result(rows(), goal)
    assert r["optimum"] == pytest.approx(4.0, abs=1e-6) and r["reduction"] == pytest.approx(0.32, abs=1e-6)
    assert r["fits"]["cost_of_transport"]["r2"] == pytest.approx(1.0)  # the best runs lie on the parabola
    assert r["speed"] == pytest.approx(0.9 + 0.01 * 4.35)  # the best run at 4.35, the nearest simulated stiffness
    assert (r["runs"], r["walking"], len(r["stiffnesses"])) == (22, 22, 11)
    expected = {"r.peak_ankle_dorsiflexion": 3.9, "r.peak_ankle_moment": 3.7, "r.peak_knee_extension_stance": 2.9,
                "r.peak_knee_flexion_moment_35_50": 2.6}
    for feature, k in expected.items():
        assert r[feature] == pytest.approx(k, abs=1e-6)
    assert compare.model_result(rows(dorsiflexion_at_0=15.0), goal)["r.peak_ankle_dorsiflexion"] == 0.0
    assert r["span"] == (0.0, 8.7) and r["at_edge"] is False
    # no optimum by 8.7 (energy cost falling over the whole range): the minimum is the range's edge, which the table
    # marks for 004's extension to 12.2; with the 12.2 runs the fits' range is 0-12.2
    falling = [dict(x, cost_of_transport=6 - 0.1 * x["stiffness"]) for x in rows()]
    edge = compare.model_result(falling, goal)
    assert edge["optimum"] == pytest.approx(8.7) and edge["at_edge"] is True
    assert "extend to 12.2" in compare.table({**{s: {"runs": 0} for _, s, _ in compare.ALL_MODELS},
                                              "weakness_80.sweep": edge})
    extended = falling + [dict(falling[-1], run="k12.2", stiffness=12.2, cost_of_transport=6 - 0.1 * 12.2)]
    assert compare.model_result(extended, goal)["span"] == (0.0, 12.2)
    # fewer than four stiffnesses: no fit
    few = [x for x in rows() if x["stiffness"] in (0, 0.87, 1.74)]
    assert "optimum" not in compare.model_result(few, goal)


def test_the_seed004_means_over_the_models_and_the_figures(tmp_path, monkeypatch):
    """004 compares its models' mean optimal stiffness (4.3 +- 0.8 N m/deg over 16 models) with the stiffnesses
    that normalise the features: two models with optima 4 and 5 give 4.5 +- 0.707; with the ankle angle normalised
    at 3.9 and 2.9, the optimum exceeds it by 0.1 and 2.1, 1.1 +- 1.414; a model without an optimum is left out.
    The figures: 004's Figure 2 for each model with an optimum, Figures 3 and 4 across the models."""
    pytest.importorskip("matplotlib")
    compare = _seed004_compare()
    feats = dict.fromkeys(compare.FEATURES, 1.0)
    results = {"weakness_40.sweep": {"optimum": 4.0, **feats, "r.peak_ankle_dorsiflexion": 3.9},
               "weakness_60.sweep": {"optimum": 5.0, **feats, "r.peak_ankle_dorsiflexion": 2.9},
               "weakness_80.sweep": {"runs": 1}}
    both = compare.overall(results)
    assert both["optimum"][0] == pytest.approx(4.5) and both["optimum"][1] == pytest.approx(0.5 ** 0.5)
    assert both["optimum"][2] == 2
    assert both["differences"][0][:2] == pytest.approx((1.1, 2 ** 0.5))
    assert both["differences"][1][:2] == pytest.approx((3.5, 0.5 ** 0.5))  # 4 - 1 and 5 - 1
    assert compare.overall({"weakness_80.sweep": {"runs": 1}})["optimum"] == (None, None, 0)
    # the figures of a synthetic model: energy cost 5 + 0.02 (K - 4)^2, features linear in K
    stiffnesses = [0, 0.87, 1.74, 2.61, 3.48, 4.35, 5.22, 6.09, 6.96, 7.83, 8.7]
    rows = [{"run": f"k{k}", "stiffness": k, "seed": 1, "fitness": 1.0, "fell": False, "speed": 0.9,
             "cost_of_transport": 5 + 0.02 * (k - 4) ** 2, "r.peak_ankle_dorsiflexion": 25 - 2 * k,
             "r.peak_ankle_moment": 0.8 + 0.1 * k, "r.peak_knee_extension_stance": 10 - 2 * k,
             "r.peak_knee_flexion_moment_35_50": 0.6 - 0.1 * k} for k in stiffnesses]
    one = compare.model_result(rows, compare.targets("weakness_80.sweep"))
    monkeypatch.setattr(compare, "RESULTS", tmp_path)
    full = {sweep: {"runs": 0} for _, sweep, _ in compare.ALL_MODELS}
    full["weakness_80.sweep"] = one
    written = sorted(p.name for p in compare.figures(full))
    assert written == sorted(["weakness_80_fits.png", "optimal_stiffness.png", "energy_cost_reduction.png",
                              "normalising_ankle_angle.png", "normalising_ankle_moment.png",
                              "normalising_knee_angle.png", "normalising_knee_moment.png"])
    assert all((tmp_path / name).read_bytes()[:4] == b"\x89PNG" for name in written)
    # without any model with an optimum, no figure
    assert compare.figures({sweep: {"runs": 0} for _, sweep, _ in compare.ALL_MODELS}) == []


def test_the_seed002_table_in_the_docs_is_derived_from_the_committed_csv():
    """docs/studies/equinus_negative_stiffness_afo.md's table is compare_cases.py's table of the committed
    compare_cases.csv: the unimpaired gait first, then every finished level of the two alteration chains, each with
    its summary's fitness."""
    import json

    compare = _study_script(STUDIES / "equinus_negative_stiffness_afo" / "compare_cases.py", "seed002_compare")
    rows = compare.read_csv()
    assert rows[0]["chain"] == "unimpaired" and rows[0]["walks"] is True
    doc = compare.DOC.read_text()
    assert doc[doc.index(compare.BEGIN) + len(compare.BEGIN):doc.index(compare.END)] == "\n" + compare.table(rows)
    folder = STUDIES / "equinus_negative_stiffness_afo"
    afo = _study_script(folder / "compare_afo.py", "seed002_compare_afo")  # the AFO runs: its own table (below)
    afo_folders = {f"{stem}_sweep" for _, stems, _, _ in afo.CASES for stem in stems}
    # the runs on the thesis's own model (Human0914, *_f0914 sweeps) have their own table (compare_f0914.py)
    thesis_model = {p.name for p in folder.glob("*_f0914*_sweep")}
    finished = sorted(str(p.parent.relative_to(folder)) for p in folder.glob("*_sweep/runs/*/summary.json")
                      if p.parts[-4] not in afo_folders and p.parts[-4] not in thesis_model)
    listed = sorted(f"{stem}_sweep/runs/{r['run']}" for r in rows[1:]
                    for chain, stem, _ in compare.CHAINS + compare.REFERENCE if chain == r["chain"])
    assert listed == finished
    for r in rows[1:]:
        stem = next(s for c, s, _ in compare.CHAINS + compare.REFERENCE if c == r["chain"])
        summary = folder / f"{stem}_sweep" / "runs" / r["run"] / "summary.json"
        assert json.loads(summary.read_text())["fitness"] == r["fitness"]


def test_the_seed002_thesis_model_table_in_the_docs_is_derived_from_the_committed_csv():
    """The table of seed 002 on the thesis's own model (docs/studies/equinus_negative_stiffness_afo.md, "The thesis's
    own model") is compare_f0914.py's table of the committed compare_f0914.csv: SCONE 1.x's gait the runs start
    from, then every finished level of the *_f0914 sweeps, each with its summary's fitness."""
    import json

    folder = STUDIES / "equinus_negative_stiffness_afo"
    compare = _study_script(folder / "compare_f0914.py", "seed002_compare_f0914")
    rows = compare.read_csv()
    assert rows[0]["chain"] == "SCONE 1.x gait" and rows[0]["walks"] is True
    doc = compare.DOC.read_text()
    assert doc[doc.index(compare.BEGIN) + len(compare.BEGIN):doc.index(compare.END)] == "\n" + compare.table(rows)
    stems = {chain: stem for chain, stem, _ in compare.CHAINS}
    finished = sorted(str(p.parent.relative_to(folder)) for p in folder.glob("*_f0914*_sweep/runs/*/summary.json"))
    assert finished and sorted(f"{stems[r['chain']]}_sweep/runs/{r['run']}" for r in rows[1:]) == finished
    for r in rows[1:]:
        summary = folder / f"{stems[r['chain']]}_sweep" / "runs" / r["run"] / "summary.json"
        assert json.loads(summary.read_text())["fitness"] == r["fitness"]
    # the brackets are against step 1's last level when it walks
    base = compare.unimpaired(rows)
    assert base is not None and base is [r for r in rows if r["chain"] == "step 1"][-1]


def test_the_seed002_afo_tables_in_the_docs_are_derived_from_the_committed_csv():
    """docs/studies/equinus_negative_stiffness_afo.md's AFO tables are compare_afo.py's tables of the committed
    compare_afo.csv: per case the level's gait without an AFO (the run the AFO runs start from), then every finished
    AFO run of afo_mild_case1/2.sweep and controlled run of afo_mild_parts_case1/2.sweep, each with its summary's
    fitness."""
    import json

    compare = _study_script(STUDIES / "equinus_negative_stiffness_afo" / "compare_afo.py", "seed002_compare_afo")
    rows = compare.read_csv()
    doc = compare.DOC.read_text()
    assert doc[doc.index(compare.BEGIN) + len(compare.BEGIN):doc.index(compare.END)] == "\n" + compare.table(rows)
    folder = STUDIES / "equinus_negative_stiffness_afo"
    folders = {f"{stem}_sweep" for _, stems, _, _ in compare.CASES for stem in stems}
    finished = sorted(str(p.parent.relative_to(folder)) for p in folder.glob("*_sweep/runs/*/summary.json")
                      if p.parts[-4] in folders)
    assert sorted(r["run"] for r in rows if r["condition"] != "no AFO") == finished
    assert [r["condition"] for r in rows if r["condition"] == "no AFO"] == ["no AFO", "no AFO"]
    from scone_py.studies.sweep import load_spec

    for r in rows:
        assert json.loads((folder / r["run"] / "summary.json").read_text())["fitness"] == r["fitness"]
        if r["condition"] != "no AFO":  # the label its sweep's varied values give
            run = next(x for x in load_spec(folder / f"{r['sweep']}.sweep").runs() if r["run"].endswith(f"/{x.id}"))
            assert r["condition"] == compare.label(r["sweep"], run.values)


def test_the_thesis_models_joint_analysis_has_its_coordinates_only():
    """Seed 002 on Human0914 (unimpaired_f0914.scone, SCONE 1.x's gait, its 10 s): analyze's joint summary lists the
    nine coordinates' joints, not the knees' coupled translations, whose share is in the knee's moment."""
    from scone_py.analysis.inverse_dynamics import model_info
    from scone_py.analysis.report import analyze

    path = STUDIES / "equinus_negative_stiffness_afo" / "unimpaired_f0914.scone"
    ev = scone_py.evaluate(path, path.parent / "init" / "f0914_gait10.par")
    joints = analyze(ev.channels, info=model_info(path))["joints"]
    assert sorted(joints) == sorted(f"{j}_{s}" for j in ("hip_flexion", "knee_angle", "ankle_angle") for s in "rl")


def test_the_spline_knee_model_is_what_its_script_writes(scone_files):
    """scenarios/models/H0918v3_spline_knee.xml (seed 001's controlled model of the knee) is what
    make_spline_knee_model.py writes from SCONE's H0918v3.osim: the committed file is the script's output."""
    study = STUDIES / "afo_stiffness_pf_weakness"
    module = _study_script(study / "make_spline_knee_model.py", "make_spline_knee_model")
    import tempfile
    from pathlib import Path

    from scone_py.model.osim import osim_to_mjcf

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "H0918v3_spline_knee.osim"
        path.write_text(module.with_spline_knees((scone_files / "Tutorials3/models/H0918v3.osim").read_text()))
        xml, _ = osim_to_mjcf(path)
    assert module.OUT.read_text() == module.HEADER + xml


def test_the_spline_knee_models_tibia_follows_gait10dof18musc_splines():
    """H0918v3_spline_knee.xml: at knee angles from -100 to 5 deg (both knees; the coupled slides started on their
    quartic, couple_joints) the tibia's origin in the femur's frame is gait10dof18musc's spline point within 0.3 mm
    (the importer's quartic fit); its muscles, their parameters and its bodies' masses are H0918v3.xml's."""
    import mujoco
    import numpy as np

    from scone_py.model.mjcf import couple_joints, load_mjcf
    from scone_py.model.osim_functions import SimmSpline

    module = _study_script(STUDIES / "afo_stiffness_pf_weakness" / "make_spline_knee_model.py",
                           "make_spline_knee_model")
    pm, own = load_mjcf(module.OUT), load_mjcf(REPO / "scenarios" / "models" / "H0918v3.xml")
    m = pm.mj
    assert pm.muscles == own.muscles and np.allclose(pm.muscle_params, own.muscle_params, rtol=1e-9)
    assert sorted(m.body_mass) == pytest.approx(sorted(own.mj.body_mass), rel=1e-9)
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "default")
    x, y = SimmSpline.through(*module.KNEE_X), SimmSpline.through(*module.KNEE_Y)
    d = mujoco.MjData(m)
    for side in "rl":
        for angle in np.radians([-100.0, -60.0, -20.0, 0.0, 5.0]):
            q = m.key_qpos[key].copy()
            q[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"knee_angle_{side}")]] = angle
            couple_joints(m, q)
            d.qpos[:] = q
            mujoco.mj_kinematics(m, d)
            femur, tibia = (mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{b}_{side}") for b in ("femur", "tibia"))
            local = d.xmat[femur].reshape(3, 3).T @ (d.xpos[tibia] - d.xpos[femur])
            assert local[:2] == pytest.approx([float(x.value(angle)), float(y.value(angle))], abs=3e-4), (side, angle)
