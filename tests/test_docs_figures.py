"""The figures the README quotes are what the commands give (issue 33): each quoted number is read from the README
itself and compared with a fresh run, rounded as the README rounds it, so the README cannot drift from the code."""
from __future__ import annotations

import re

import pytest

import scone_py
from tests.conftest import REPO

README = " ".join((REPO / "README.md").read_text().split())  # one line: quotes may wrap anywhere
GAIT = REPO / "scenarios" / "gait"


def quoted(pattern: str) -> tuple[str, ...]:
    m = re.search(pattern, README)
    assert m, f"the README no longer says: {pattern}"
    return m.groups()


def decimals(text: str) -> int:
    return len(text.split(".")[1]) if "." in text else 0


def same(value: float, text: str) -> bool:
    """value, rounded to the digits the README gives, is the README's number."""
    return f"{value:.{decimals(text)}f}" == text


@pytest.fixture(scope="module", params=["H0918v3_RS2", "H0918v3_GH2010"])
def shipped(request):
    name = request.param
    scenario, par = GAIT / f"{name}.scone", GAIT / "init" / f"{name}.par"
    ev = scone_py.evaluate(scenario, par=par)
    result = scone_py.api.analyze(ev.channels, scenario=scenario)
    return name, ev, result["gait"]


def test_the_readme_quotes_the_shipped_gaits_speed_cost_of_transport_and_fitness(shipped):
    name, ev, gait = shipped
    if name == "H0918v3_RS2":
        speed, gross, net = quoted(r"shipped RS2 gait \(`scenarios/gait/init/H0918v3_RS2\.par`\) walks 20 s at "
                                   r"([\d.]+) m/s for a metabolic cost of transport of ([\d.]+) J/\(kg m\) gross, "
                                   r"([\d.]+) net")
    else:
        speed, gross, net = quoted(r"GH2010 gait \(`scenarios/gait/init/H0918v3_GH2010\.par`, Geyer & Herr's "
                                   r"reflexes\) is made the same way and walks at ([\d.]+) m/s for ([\d.]+) / "
                                   r"([\d.]+) J/\(kg m\)")
    assert ev.sim_time == pytest.approx(20.0) and not ev.fell
    assert same(ev.speed, speed), (ev.speed, speed)
    assert same(gait["cost_of_transport"], gross), (gait["cost_of_transport"], gross)
    assert same(gait["net_cost_of_transport"], net), (gait["net_cost_of_transport"], net)
    if name == "H0918v3_RS2":  # and what the main job's paragraph compares its run with
        (fitness,) = quoted(r"\(the shipped gait, optimised much longer: ([\d.]+)\)")
        assert same(ev.fitness, fitness), (ev.fitness, fitness)
