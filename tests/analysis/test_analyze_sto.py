"""scone-py analyze FILE.sto without the scenario: what the recording alone gives (the gait parameters, each
muscle's excitation and activation per cycle and its net excitation, the plots of them), and what it cannot give,
said with the reason."""
from __future__ import annotations

import pytest

from scone_py import api
from scone_py.cli import main
from tests.conftest import REPO

GAIT = REPO / "scenarios" / "gait"


@pytest.fixture(scope="module")
def plain_sto(tmp_path_factory):
    """A recording of the shipped RS2 gait (6 s) with no .par beside it: its scenario cannot be found."""
    ev = api.evaluate(GAIT / "H0918v3_RS2.scone", par=GAIT / "init" / "H0918v3_RS2.par",
                      overrides=["CmaOptimizer.SimulationObjective.max_duration=6"])
    return api.write_sto(tmp_path_factory.mktemp("sto") / "plain.sto", ev.channels), ev


def test_the_recording_alone_gives_net_excitations_equal_to_the_models_analysis(plain_sto):
    """The net excitation (seed 000: area under the excitation over a stride) from the .sto alone equals the one the
    model-based analysis of the same .sto gives, for every muscle."""
    sto, _ = plain_sto
    channels = api.read_sto(sto)
    alone = api.analyze(channels)
    with_model = api.analyze(channels, scenario=GAIT / "H0918v3_RS2.scone")
    assert len(alone["excitations"]) == 18 and set(alone["not_computed"]) >= {"cost_of_transport", "joints"}
    for m, v in with_model["muscles"].items():
        assert alone["excitations"][m]["net_excitation"] == pytest.approx(v["net_excitation"], rel=1e-12)
        assert len(alone["excitations"][m]["excitation"]) == 101


def test_analyze_says_what_it_could_not_compute_and_plots_what_it_could(plain_sto, tmp_path, capsys):
    sto, _ = plain_sto
    assert main(["analyze", str(sto), "--plots", str(tmp_path / "plots")]) == 0
    out = capsys.readouterr().out
    assert "not computed: cost of transport (needs the body mass" in out and "net excitation per stride" in out
    assert (tmp_path / "plots" / "plain.sto.muscles.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_recording_without_a_stride_says_so_per_side(tmp_path, capsys):
    """A simulation of 0.05 s (six samples, no complete stride) analysed with its scenario: no error; each side's
    features line says there are none and why."""
    ev = api.evaluate(GAIT / "H0918v3_RS2.scone", par=GAIT / "init" / "H0918v3_RS2.par",
                      overrides=["CmaOptimizer.SimulationObjective.max_duration=0.05"])
    sto = api.write_sto(tmp_path / "short.sto", ev.channels)
    assert main(["analyze", str(sto), "--scenario", str(GAIT / "H0918v3_RS2.scone")]) == 0
    out = capsys.readouterr().out
    assert "features l: none (no complete stride)" in out and "features r: none (no complete stride)" in out


def test_analyze_prints_each_muscles_share_of_the_cost_of_transport(capsys):
    """With the scenario, analyze prints the gross and net cost of transport and each muscle's share (seed 001's
    Figure 3.6): the 18 shares of the shipped RS2 gait, printed to 3 decimals, add up to the net cost to within
    their rounding."""
    import re

    args = ["analyze", str(GAIT / "init" / "H0918v3_RS2.par"), "--scenario", str(GAIT / "H0918v3_RS2.scone"),
            "CmaOptimizer.SimulationObjective.max_duration=6"]
    assert main(args) == 0
    out = capsys.readouterr().out
    net = float(re.search(r"J/\(kg m\) gross, ([\d.]+) net", out).group(1))
    line = next(x for x in out.splitlines() if x.strip().startswith("per muscle [J/(kg m)]:"))
    shares = [float(v) for v in re.findall(r" ([\d.]+)(?:,|$)", line)]
    assert len(shares) == 18 and all(v > 0 for v in shares)
    assert sum(shares) == pytest.approx(net, abs=18 * 0.0005 + 0.0005)
