"""Map a gait of H0918v3_GH2010.scone (reflexes shared by groups of gait states) onto seed 001's Figure 2.6
controller (H0918v3_seed001_fig2_6.scone: each state's reflexes its own): every per-state parameter takes the
value of the grouped parameter whose states include that state; thresholds and initial-state offsets carry over.
Mapped onto the shipped scenario H0918v3_GH2010.scone, this gives the same gait to the last digit (fitness
0.92486659, tests/test_studies.py).

    python make_org_init.py ../../gait/init/H0918v3_GH2010.par init/org_fig2_6.par

The result is the study's "ORG" initial guess (seed 001 section 2.2.3: a controller whose parameters give a healthy
gait): the same reflexes, gains and thresholds as the shipped healthy gait, written per state. Its std column is
the grouped parameter's.
"""
from __future__ import annotations

import sys
from pathlib import Path

from scone_py.core.parfile import ParEntry, read_par, write_par

STATES = ("EarlyStance", "LateStance", "Liftoff", "Swing", "Landing")


def state_mask(states: list[str]) -> str:
    """SCONE's prefix of a ConditionalController's parameters: S, then one digit per state, Landing first."""
    return "S" + "".join("1" if s in states else "0" for s in reversed(STATES))


def per_state(grouped: dict[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
    """name -> (value, std): grouped S-prefixed names expanded to one name per state they hold; others kept."""
    out = {}
    for name, v in grouped.items():
        prefix, _, rest = name.partition(".")
        if len(prefix) == 6 and prefix[0] == "S" and set(prefix[1:]) <= {"0", "1"} and rest:
            for i, state in enumerate(STATES):
                if prefix[5 - i] == "1":
                    out[f"{state_mask([state])}.{rest}"] = v
        else:
            out[name] = v
    return out


def main(source: Path, target: Path) -> None:
    """Write the per-state .par, keeping only the parameters the study's controller has (the ES vasti reflex of
    Figure 2.6 is not conditional, so the grouped vasti pos_max is dropped for that state)."""
    from scone_py.scenario.load import load_scenario

    known = set(load_scenario(Path(__file__).with_name("healthy.scone")).params.names())
    grouped = {e.name: (e.best, e.std) for e in read_par(source)}
    write_par(target, [ParEntry(name, v, v, s) for name, (v, s) in per_state(grouped).items() if name in known])


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
