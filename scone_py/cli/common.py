"""What the commands share: the console, number formatting, and finding the scenario and the recording of a
``.par`` or ``.sto`` the user names."""
from __future__ import annotations

from pathlib import Path

from scone_py import api
from scone_py.core.errors import SconeError


def console(stderr: bool = False):
    from rich.console import Console

    con = Console(stderr=stderr, highlight=False)
    if not con.is_terminal:
        con = Console(stderr=stderr, highlight=False, width=200)
    return con


def fmt(x: float) -> str:
    return "%.8g" % x


def find_scenario_for(par: Path) -> Path:
    """SCONE's FindScenario: the .scone of the same name, else config.scone in the .par's folder."""
    same = par.with_suffix(".scone")
    if same.is_file():
        return same
    config = par.parent / "config.scone"
    if config.is_file():
        return config
    raise SconeError(f"cannot find the scenario of {par.name}", None,
                     f"looked for {same.name} and config.scone in {par.parent}; pass --scenario FILE")


def scenario_of(src: Path, scenario_arg) -> Path:
    """The scenario of a .par, or of a .sto that evaluate wrote beside its .par (X.par.sto)."""
    if scenario_arg:
        return Path(scenario_arg)
    if src.name.endswith(".par.sto"):
        return find_scenario_for(src.with_suffix(""))
    return find_scenario_for(src)


def recording(src: Path, scenario_arg, overrides, use_mean: bool = False) -> dict:
    """The channels of a .sto, or of a .par simulated on its scenario."""
    if src.suffix == ".sto":
        if not src.is_file():
            raise SconeError(f"{src} not found")
        return api.read_sto(src)
    return api.evaluate(scenario_of(src, scenario_arg), par=src, overrides=overrides, use_mean=use_mean).channels
