"""The range penalties of the measures that sample one value of the input frame per simulation (DofMeasure,
MuscleMeasure, ReactionForceMeasure), updated for a whole measure tree by one kernel call per control step instead
of one Python call per penalty (issue 24: the closed loop's per-step Python).

A measure joins the bank when it is built into a tree (:func:`bank_measures`): each of its penalties becomes a row
of the bank's tables (what it samples, its activity window: its own and its ancestors' start and stop times), its
``RangePenalty`` keeps its state arrays as views of the bank's rows (so ``result()`` and the measure's ``raw`` are
unchanged), and its own ``update`` does nothing from then on. Each row samples and accumulates exactly as
``RangePenalty.add`` of that measure's value does (the same float operations in the same order per simulation).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from scone_py.measures.base import MeasureRT, RangePenalty
from scone_py.model import muscles as mus

#: what a row samples: a column of a (nsim, n) input (times its scale), a muscle output channel, a muscle's tendon
#: force over its maximal isometric force, or the legs' largest or summed load
COLUMN, MUSCLE_OUT, MUSCLE_FORCE, LOAD_MAX, LOAD_SUM = range(5)
#: the (nsim, n) inputs a COLUMN row reads, by number
SOURCES = ("dof_pos", "dof_vel", "dof_acc", "limit_torque", "excitation", "activation")


@njit(cache=True)
def bank_add(t, mask, kind, source, index, scale, window, consts, fmax, state, count, dof_pos, dof_vel, dof_acc,
             limit, excitation, activation, muscle_out, leg_load):
    """Every active row's sample at time t for the simulations in mask (RangePenalty.add's arithmetic).
    state[:, o, s]: integral, previous time, previous penalty, first time, extreme; count[o, s]."""
    nsim = mask.shape[0]
    for o in range(kind.shape[0]):
        if window[o, 2] != 0.0 or t < window[o, 0] or (window[o, 1] != 0.0 and t >= window[o, 1]):
            continue
        lo, hi, a, sq = consts[o, 0], consts[o, 1], consts[o, 2], consts[o, 3]
        mode = int(consts[o, 4])
        k, i = kind[o], index[o]
        for s in range(nsim):
            if not mask[s]:
                continue
            if k == COLUMN:
                src = source[o]
                if src == 0:
                    x = dof_pos[s, i] * scale[o]
                elif src == 1:
                    x = dof_vel[s, i] * scale[o]
                elif src == 2:
                    x = dof_acc[s, i] * scale[o]
                elif src == 3:
                    x = limit[s, i] * scale[o]
                elif src == 4:
                    x = excitation[s, i]
                else:
                    x = activation[s, i]
            elif k == MUSCLE_OUT:
                x = muscle_out[s, i, source[o]]
            elif k == MUSCLE_FORCE:
                x = muscle_out[s, i, mus.OUT_TENDON_FORCE] / fmax[o, s]
            elif k == LOAD_MAX:
                x = leg_load[s, 0]
                for j in range(1, leg_load.shape[1]):
                    x = max(x, leg_load[s, j])
            else:
                x = leg_load[s, 0]
                for j in range(1, leg_load.shape[1]):
                    x = x + leg_load[s, j]
            e = x - lo if x < lo else (x - hi if x > hi else 0.0)
            p = a * abs(e) + sq * e * e
            if count[o, s] == 0:
                state[3, o, s] = t
            else:
                state[0, o, s] += 0.5 * (p + state[2, o, s]) * (t - state[1, o, s])
            state[1, o, s] = t
            state[2, o, s] = p
            count[o, s] += 1
            if mode == 2:
                state[4, o, s] = max(state[4, o, s], p)
            elif mode == 3:
                state[4, o, s] = min(state[4, o, s], p)


class PenaltyBank:
    """The banked range penalties of one measure tree, for nsim simulations."""

    def __init__(self, nsim: int):
        self.nsim = nsim
        self._rows: list[tuple] = []  # (kind, source, index, scale, window, RangePenalty, fmax)

    def add(self, kind: int, source: int, index: int, scale: float, window: tuple, rp: RangePenalty,
            fmax: np.ndarray | None = None) -> None:
        self._rows.append((kind, source, index, float(scale), window, rp, fmax))

    def __len__(self) -> int:
        return len(self._rows)

    def freeze(self) -> None:
        """Make the tables; each penalty's state becomes a view of its row (its values so far carried over)."""
        n, nsim = len(self._rows), self.nsim
        self.kind = np.array([r[0] for r in self._rows], dtype=np.int64)
        self.source = np.array([r[1] for r in self._rows], dtype=np.int64)
        self.index = np.array([r[2] for r in self._rows], dtype=np.int64)
        self.scale = np.array([r[3] for r in self._rows], dtype=float)
        self.window = np.array([r[4] for r in self._rows], dtype=float).reshape(n, 3)
        self.fmax = np.ones((n, nsim))
        self.consts = np.zeros((n, 5))
        self.state = np.zeros((5, n, nsim))
        self.count = np.zeros((n, nsim), dtype=np.int64)
        for o, (_, _, _, _, _, rp, fmax) in enumerate(self._rows):
            if fmax is not None:
                self.fmax[o] = fmax
            self.consts[o] = rp._constants
            for c, name in enumerate(("integral", "prev_t", "prev_p", "first_t", "extreme")):
                self.state[c, o] = getattr(rp, name)
                setattr(rp, name, self.state[c, o])
            self.count[o] = rp.count
            rp.count = self.count[o]

    def update(self, x, running: np.ndarray) -> None:
        """Sample every active row at the frame x (the measures' Inputs) for the running simulations."""
        empty = np.zeros((self.nsim, 0))
        limit = x.limit_torque if x.limit_torque is not None else empty
        bank_add(float(x.time), running, self.kind, self.source, self.index, self.scale, self.window, self.consts,
                 self.fmax, self.state, self.count, x.dof_pos, x.dof_vel, x.dof_acc, limit, x.excitation,
                 x.activation, x.muscle_out, x.leg_load)


def chain_window(chain: list[MeasureRT]) -> tuple[float, float, float]:
    """The times at which every measure of the chain (a measure and its ancestors) is active: (latest start,
    earliest stop or 0 for none, 1 if any is disabled), as MeasureRT.active reads each."""
    start = max(m.start for m in chain)
    stops = [m.stop for m in chain if m.stop != 0.0]
    return start, (min(stops) if stops else 0.0), float(any(m.disabled for m in chain))


def bank_measures(top: MeasureRT, nsim: int) -> PenaltyBank | None:
    """Move the penalties of the tree's DofMeasure, MuscleMeasure and ReactionForceMeasure runtimes into one bank
    (their own ``update`` then does nothing); None if the tree has none."""
    from scone_py.measures.body import DofRT, MuscleRT, ReactionForceRT

    bank = PenaltyBank(nsim)
    sources = {name: i for i, name in enumerate(SOURCES)}
    muscle_keys = {"length": mus.OUT_NORM_LENGTH, "velocity": mus.OUT_NORM_VELOCITY}

    def visit(m: MeasureRT, chain: list[MeasureRT]) -> None:
        chain = chain + [m]
        if type(m) is DofRT:
            for attr, scale, rp in m.penalties:
                bank.add(COLUMN, sources[attr], m.d, scale, chain_window(chain), rp)
            m.banked = True
        elif type(m) is MuscleRT:
            for key, rp in m.penalties:
                if key in ("input", "activation"):
                    bank.add(COLUMN, sources["excitation" if key == "input" else "activation"], m.m, 1.0,
                             chain_window(chain), rp)
                elif key in muscle_keys:
                    bank.add(MUSCLE_OUT, muscle_keys[key], m.m, 1.0, chain_window(chain), rp)
                else:
                    bank.add(MUSCLE_FORCE, 0, m.m, 1.0, chain_window(chain), rp, m.fmax)
            m.banked = True
        elif type(m) is ReactionForceRT:
            bank.add(LOAD_MAX if m.per_leg else LOAD_SUM, 0, 0, 1.0, chain_window(chain), m.rp)
            m.banked = True
        for c in m.children:
            visit(c, chain)

    visit(top, [])
    if not len(bank):
        return None
    bank.freeze()
    return bank
