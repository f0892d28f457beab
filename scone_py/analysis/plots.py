"""The figures of the seed studies as PNG files (matplotlib, the ``plot`` extra).

One function per figure type; each takes plain data (an ``analyze`` result, channels, a results folder, a sweep
summary), writes one PNG atomically and returns its path:

* :func:`gait_curves`: each normative curve's band (mean +- SD) with the model's curve;
* :func:`joint_curves`: joint angles [deg], internal moments [N m/kg] and powers [W/kg] over the cycle, right and
  left, with the norm band where a norm names that channel;
* :func:`muscle_energy`: per muscle, the metabolic energy per stride [J] split into Whittle phases;
* :func:`device_loops`: each device's moment against its coordinate's angle over the analysed strides, with the
  static curves of ``scone-py device-curve`` when given;
* :func:`optimization_history`: best and median fitness per generation of results folders;
* :func:`sweep_trends`: a quantity against the swept property, every run and the fit;
* :func:`curves_by_value`: the right leg's joint curves and vertical GRF of several results (one per swept value)
  in one figure, against the norms where they have the channel (seed 001's Figure 3.2);
* :func:`seed_spread_plot`: per round the mean, SD band and minimum over the seeds against the swept value (seed
  001's Figure 3.12);
* :func:`fit_panels`: several quantities against one swept value, each with its fit, a target line and the
  fit's optimum (seed 004's Figure 2);
* :func:`paired_bars`: a reference's and scone-py's value per group, side by side (seed 004's Figures 3 and 4).
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from scone_py.core.errors import SconeError

DEG = 180.0 / np.pi


def pyplot():
    """matplotlib.pyplot with the Agg backend, or a SconeError saying how to install it."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise SconeError("plots need matplotlib", None, 'install it with: pip install "scone-py[plot]"') from None
    return plt


def save(fig, path: str | Path) -> Path:
    plt = pyplot()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.png")
    fig.tight_layout()
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)
    return path


def _style(ax, xlabel: str, ylabel: str, title: str = "") -> None:
    ax.set_xlabel(xlabel, fontsize=8)
    ax.set_ylabel(ylabel, fontsize=8)
    if title:
        ax.set_title(title, fontsize=9)
    ax.tick_params(labelsize=7)


def _with_unit(norm) -> str:
    """The norm's y label with a unit: SCONE Studio's labels name the directions (``<- ext / flex ->``); a factor
    of about 57.3 means the curve is in degrees."""
    label = norm.y_label or norm.title
    if "(" in label and label.endswith(")"):
        return label
    unit = "deg" if abs(abs(norm.multiply) - 57.3) < 0.1 else "model units"
    return f"{label} ({unit})"


def gait_curves(result: dict, norms: list, path: str | Path, title: str = "") -> Path:
    """One panel per norm curve: the band (mean +- SD), its mean, and the model's curve with r and RMSE in SD."""
    plt = pyplot()
    x = np.arange(101)
    n = max(len(norms), 1)
    fig, axes = plt.subplots(1, n, figsize=(3.2 * n, 3.0), squeeze=False)
    for ax, norm in zip(axes[0], norms):
        ax.fill_between(x, norm.low, norm.high, color="0.85", label="norm (mean ± SD)")
        ax.plot(x, norm.mean, color="0.4", ls="--", lw=1)
        c = result["curves"].get(norm.title, {})
        head = norm.title
        if "model" in c:
            ax.plot(x, c["model"], color="C0", lw=1.8, label="scone-py")
            head = f"{norm.title}\nr = {c['correlation']:.2f}, RMSE = {c['rmse_sd']:.1f} SD"
        _style(ax, "gait cycle (%)", _with_unit(norm), head)
        if norm.y_range:
            ax.set_ylim(*norm.y_range)
    axes[0][0].legend(fontsize=7, loc="best")
    if title:
        fig.suptitle(title, fontsize=10)
    return save(fig, path)


def _norm_for(norms: list, channel: str):
    return next((n for n in norms or [] if channel in (n.left_channel, n.right_channel)), None)


def joint_curves(result: dict, path: str | Path, mass: float, norms: list | None = None, title: str = "") -> Path:
    """Rows: angle, moment per kg, power per kg; columns: hip, knee, ankle (or whatever joints the model has, by name
    without the side); right and left legs; the norm band where a norm curve names ``<dof>``,
    ``<dof>.id_moment`` or ``<dof>.id_power`` (the model curve is then drawn in the norm's convention)."""
    plt = pyplot()
    joints = result.get("joints", {})
    if not joints:
        raise SconeError("no joint curves to plot", None, "analyze a .par, or a .sto with --scenario")
    bases = list(dict.fromkeys(d[:-2] if d[-2:] in ("_r", "_l") else d for d in joints))
    x = np.arange(101)
    fig, axes = plt.subplots(3, len(bases), figsize=(3.0 * len(bases), 7.2), squeeze=False)
    rows = (("angle", "", "angle ({unit})", 1.0), ("moment", ".id_moment", "internal moment (N m/kg)", 1 / mass),
            ("power", ".id_power", "power (W/kg)", 1 / mass))
    for col, base in enumerate(bases):
        for row, (key, suffix, label, scale) in enumerate(rows):
            ax = axes[row][col]
            drew_band = False
            for side, color in (("_r", "C0"), ("_l", "C1")):
                dof = base + side if base + side in joints else base
                if dof not in joints:
                    continue
                j = joints[dof]
                y = np.asarray(j[key]) * scale
                norm = _norm_for(norms, dof + suffix)
                if norm is not None and not drew_band:
                    ax.fill_between(x, norm.low, norm.high, color="0.85", label="norm (mean ± SD)")
                    drew_band = True
                curves = result.get("curves", {})
                if norm is not None and norm.title in curves and "model" in curves[norm.title]:
                    y = np.asarray(result["curves"][norm.title]["model"])
                ax.plot(x, y, color=color, lw=1.5, label={"_r": "right", "_l": "left"}.get(side, dof))
                unit = j["unit"]
                if dof == base:
                    break
            _style(ax, "gait cycle (%)", label.format(unit=unit), base if row == 0 else "")
            ax.axhline(0, color="0.6", lw=0.5)
    axes[0][0].legend(fontsize=7, loc="best")
    if title:
        fig.suptitle(title, fontsize=10)
    return save(fig, path)


def muscle_cycles(result: dict, path: str | Path, title: str = "") -> Path:
    """Each muscle's mean excitation (solid) and activation (dashed) over the gait cycle, right and left
    (``analyze``'s ``excitations``: from the recording alone)."""
    plt = pyplot()
    ex = result["excitations"]
    names = sorted({m.rsplit("_", 1)[0] for m in ex})
    cols = 3
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(12, 2.4 * rows), squeeze=False)
    x = np.linspace(0, 100, 101)
    for ax, name in zip(axes.flat, names):
        for side, colour in (("r", "tab:red"), ("l", "tab:blue")):
            m = ex.get(f"{name}_{side}")
            if m:
                ax.plot(x, m["excitation"], color=colour, label=f"{side} excitation")
                ax.plot(x, m["activation"], color=colour, ls="--", label=f"{side} activation")
        _style(ax, "gait cycle (%)", "excitation, activation (0-1)", name)
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=7)
    if title:
        fig.suptitle(title)
    return save(fig, path)


def muscle_energy(result: dict, path: str | Path, title: str = "") -> Path:
    """Stacked bars: per muscle, the metabolic energy per stride [J] in each Whittle phase."""
    from scone_py.analysis.phases import PHASES

    plt = pyplot()
    muscles = result.get("muscles", {})
    if not muscles:
        raise SconeError("no muscle energy to plot (no .metabolic_power channels)", None,
                         "analyze a .par, or a .sto written by this version of scone-py")
    names = list(muscles)
    fig, ax = plt.subplots(figsize=(max(6.0, 0.45 * len(names)), 3.6))
    bottom = np.zeros(len(names))
    for k, phase in enumerate(PHASES):
        v = np.array([muscles[m]["energy_per_phase"][phase] for m in names])
        v = np.nan_to_num(v)
        ax.bar(names, v, bottom=bottom, color=f"C{k}", label=phase.replace("_", " "))
        bottom += v
    ax.tick_params(axis="x", rotation=70)
    _style(ax, "muscle", "metabolic energy per stride (J)", title)
    ax.legend(fontsize=7)
    return save(fig, path)


def read_device_curve(path: str | Path) -> dict:
    """A ``scone-py device-curve`` CSV as {device: {velocity: (angles [deg], moments [N m])}}."""
    out: dict = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            d = out.setdefault(row["device"], {}).setdefault(float(row["velocity_deg_s"]), ([], []))
            d[0].append(float(row["angle_deg"]))
            d[1].append(float(row["moment_Nm"]))
    return out


def device_loops(channels: dict, path: str | Path, curve_csv: str | Path | None = None, title: str = "") -> Path:
    """Per device (``<device>.moment`` and its coordinate's ``.device_moment``): moment [N m] against the
    coordinate's angle [deg] over the analysed strides of its side, and the static device-curve lines."""
    from scone_py.analysis.gait import legs_of, strides

    plt = pyplot()
    devices = [k[:-len(".moment")] for k in channels if k.endswith(".moment") and f"{k[:-7]}.power" in channels]
    if not devices:
        raise SconeError("the recording has no device channels", None, "add a device to the model (docs/devices.md)")
    static = read_device_curve(curve_csv) if curve_csv else {}
    fig, axes = plt.subplots(1, len(devices), figsize=(3.6 * len(devices), 3.4), squeeze=False)
    for ax, dev in zip(axes[0], devices):
        side = dev.rsplit("_", 1)[-1]
        dof = next((k[:-len(".device_moment")] for k in channels if k.endswith(".device_moment")
                    and k[:-len(".device_moment")].endswith("_" + side)), None)
        if dof is None:
            continue
        angle = np.asarray(channels[dof]) * DEG
        moment = np.asarray(channels[f"{dev}.moment"])
        legs = [g for g in legs_of(channels) if g.endswith("_" + side)]
        cycles = [s for g in legs for s in strides(channels, g)] or [(0, len(angle) - 1)]
        for k, (a, b) in enumerate(cycles):
            ax.plot(angle[a:b + 1], moment[a:b + 1], color="C0", lw=1, alpha=0.7,
                    label="simulated strides" if k == 0 else None)
        for k, (vel, (ang, mom)) in enumerate(sorted(static.get(dev, {}).items())):
            ax.plot(ang, mom, color=f"C{k + 1}", ls="--", lw=1, label=f"static, {vel:g} deg/s")
        _style(ax, f"{dof} (deg)", "device moment (N m)", dev)
        ax.axhline(0, color="0.6", lw=0.5)
        ax.legend(fontsize=6)
    if title:
        fig.suptitle(title, fontsize=10)
    return save(fig, path)


def read_history(folder: str | Path) -> np.ndarray:
    """(generations, 3): generation, best and median fitness from a results folder's history.txt."""
    rows = []
    for line in (Path(folder) / "history.txt").read_text().splitlines()[1:]:
        parts = line.split("\t")
        try:
            rows.append((float(parts[0]), float(parts[1]), float(parts[2])))
        except (ValueError, IndexError):
            continue
    return np.array(rows).reshape(-1, 3)


def optimization_history(folders: list, path: str | Path, title: str = "") -> Path:
    """Best (solid) and median (dotted) fitness per generation of each results folder, log scale when positive."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 3.6))
    positive = True
    for k, folder in enumerate(folders):
        h = read_history(folder)
        if not len(h):
            continue
        positive &= bool((h[:, 1:] > 0).all())
        ax.plot(h[:, 0], h[:, 1], color=f"C{k % 10}", lw=1.5, label=f"{Path(folder).name} best")
        ax.plot(h[:, 0], h[:, 2], color=f"C{k % 10}", lw=0.8, ls=":")
    if positive:
        ax.set_yscale("log")
    _style(ax, "generation", "fitness (best; dotted: median)", title)
    ax.legend(fontsize=6)
    return save(fig, path)


def sweep_trends(x: np.ndarray, y: np.ndarray, path: str | Path, xlabel: str, ylabel: str, fit: dict | None = None,
                 groups: np.ndarray | None = None, title: str = "") -> Path:
    """The quantity ``y`` of every run against the swept value ``x`` (colour by ``groups``, e.g. the random
    seed), the fitted polynomial, its optimum and R^2."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(4.8, 3.6))
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if groups is None:
        ax.plot(x, y, "o", color="C0", label="runs")
    else:
        for k, g in enumerate(dict.fromkeys(groups.tolist())):
            sel = groups == g
            ax.plot(x[sel], y[sel], "o", color=f"C{k % 10}", label=f"seed {g}")
    if fit and fit.get("coefficients") is not None:
        xs = np.linspace(x.min(), x.max(), 200)
        ax.plot(xs, np.polyval(fit["coefficients"], xs), color="k", lw=1.2,
                label=f"degree {fit['degree']} fit, R² = {fit['r2']:.2f}")
        if fit.get("optimum") is not None:
            ax.axvline(fit["optimum"], color="k", ls=":", lw=1, label=f"optimum {fit['optimum']:.3g}")
    _style(ax, xlabel, ylabel, title)
    ax.legend(fontsize=7)
    return save(fig, path)


def curves_by_value(results: list, path: str | Path, mass: float, norms: list | None = None, title: str = "",
                    legend_title: str = "") -> Path:
    """``results``: [(label, analyze result)], e.g. one per AFO stiffness. Rows: angle [deg], internal moment
    [N m/kg], power [W/kg]; columns: the right leg's joints (hip, knee, ankle, by ``analyze``'s joint names), and a
    fourth column with the vertical GRF [BW]. Where a norm names a channel its band is drawn and the curves are the
    model's curves in the norm's convention (both legs' strides, as ``analyze`` compares them)."""
    plt = pyplot()
    x = np.arange(101)
    dofs = [d for d in (results[0][1].get("joints", {}) if results else {}) if d.endswith("_r")]
    if not dofs:
        raise SconeError("no joint curves to plot", None, "analyze the results with their scenario")
    fig, axes = plt.subplots(3, len(dofs) + 1, figsize=(3.0 * (len(dofs) + 1), 7.2), squeeze=False)
    cmap = plt.get_cmap("viridis")
    rows = (("angle", "", "angle (deg)", 1.0), ("moment", ".id_moment", "internal moment (N m/kg)", 1 / mass),
            ("power", ".id_power", "power (W/kg)", 1 / mass))
    grf = _norm_for(norms, "leg1_r.grf_norm_y")
    for col, dof in enumerate(dofs):
        for row, (key, suffix, ylabel, scale) in enumerate(rows):
            ax = axes[row][col]
            norm = _norm_for(norms, dof + suffix)
            if norm is not None:
                ax.fill_between(x, norm.low, norm.high, color="0.85", label="norm (mean ± SD)")
            for k, (label, result) in enumerate(results):
                color = cmap(k / max(len(results) - 1, 1))
                curve = result.get("curves", {}).get(norm.title, {}) if norm is not None else {}
                y = curve["model"] if "model" in curve else np.asarray(result["joints"][dof][key]) * scale
                ax.plot(x, y, color=color, lw=1.2, label=str(label))
            _style(ax, "gait cycle (%)", _with_unit(norm) if norm is not None and row == 0 else ylabel,
                   dof[:-2] if row == 0 else "")
            ax.axhline(0, color="0.6", lw=0.5)
    ax = axes[0][len(dofs)]
    if grf is not None:
        ax.fill_between(x, grf.low, grf.high, color="0.85", label="norm (mean ± SD)")
    for k, (label, result) in enumerate(results):
        curve = result.get("curves", {}).get(grf.title, {}) if grf is not None else {}
        if "model" in curve:
            ax.plot(x, curve["model"], color=cmap(k / max(len(results) - 1, 1)), lw=1.2, label=str(label))
    _style(ax, "gait cycle (%)", "vertical GRF (BW)", "GRF")
    axes[0][len(dofs)].legend(fontsize=6, loc="upper right", title=legend_title or None, title_fontsize=6)
    for row in (1, 2):
        axes[row][len(dofs)].axis("off")
    if title:
        fig.suptitle(title, fontsize=10)
    return save(fig, path)


def seed_spread_plot(spread: dict, x: str, path: str | Path, xlabel: str, ylabel: str, title: str = "") -> Path:
    """``spread``: ``studies.report.seed_spread``'s {round: {"values": [{x, mean, sd, min, n}]}}; per round the mean
    (thin), mean +- SD (shaded) and the minimum (thick) over the seeds."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(4.8, 3.6))
    for k, (rnd, data) in enumerate(sorted(spread.items())):
        v = data["values"]
        xs = np.array([p[x] for p in v])
        mean = np.array([p["mean"] for p in v])
        sd = np.array([p["sd"] if p["sd"] is not None else 0.0 for p in v])
        color = f"C{k}"
        ax.fill_between(xs, mean - sd, mean + sd, color=color, alpha=0.25)
        ax.plot(xs, mean, color=color, lw=0.8, label=f"round {rnd}: mean ± SD"
                + (f" (mean SD {data['mean_sd']:.3f})" if data.get("mean_sd") is not None else ""))
        ax.plot(xs, [p["min"] for p in v], color=color, lw=2.0, label=f"round {rnd}: minimum")
    _style(ax, xlabel, ylabel, title)
    ax.legend(fontsize=7)
    return save(fig, path)


def fit_panels(panels: list[dict], path: str | Path, xlabel: str, title: str = "") -> Path:
    """One panel per quantity, at most five to a row. Each panel: ``x``, ``y`` (the points), ``ylabel``, and optionally
    ``coefficients`` (a polynomial, highest power first, drawn over the points' range), ``target`` (a horizontal
    line, e.g. a normative value), ``at`` (a vertical line: the fit's optimum or where it reaches the target) and
    ``r2``."""
    plt = pyplot()
    ncols = min(len(panels), 5)
    nrows = -(-len(panels) // ncols)
    fig, grid = plt.subplots(nrows, ncols, figsize=(3.0 * ncols, 3.0 * nrows), squeeze=False)
    axes = grid.ravel()
    for ax in axes[len(panels):]:
        fig.delaxes(ax)
    for ax, p in zip(axes, panels):
        x, y = np.asarray(p["x"], dtype=float), np.asarray(p["y"], dtype=float)
        ax.plot(x, y, "o", color="C0", ms=4, label="best run per value")
        if p.get("coefficients") is not None and len(x):
            xs = np.linspace(x.min(), x.max(), 200)
            label = "fit" + (f", R² = {p['r2']:.2f}" if p.get("r2") is not None else "")
            ax.plot(xs, np.polyval(p["coefficients"], xs), color="k", lw=1.2, label=label)
        if p.get("target") is not None:
            ax.axhline(p["target"], color="C2", ls="--", lw=1, label=f"target {p['target']:g}")
        if p.get("at") is not None:
            ax.axvline(p["at"], color="k", ls=":", lw=1, label=f"at {p['at']:.2f}")
        _style(ax, xlabel, p["ylabel"])
        ax.legend(fontsize=6)
    if title:
        fig.suptitle(title, fontsize=9)
    return save(fig, path)


def paired_bars(groups: list[str], series: dict[str, list], path: str | Path, ylabel: str, title: str = "",
                xlabel: str = "model") -> Path:
    """Grouped bars: for each group (e.g. a model), one bar per series (e.g. "paper", "scone-py"); a value of None
    is left out (no bar)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(max(4.8, 0.9 * len(groups) * max(1, len(series))), 3.4))
    width = 0.8 / max(1, len(series))
    idx = np.arange(len(groups))
    for k, (name, values) in enumerate(series.items()):
        xs = [i + (k - (len(series) - 1) / 2) * width for i, v in zip(idx, values) if v is not None]
        ys = [v for v in values if v is not None]
        ax.bar(xs, ys, width=width, color=f"C{k}", label=name)
    ax.set_xticks(idx)
    ax.set_xticklabels(groups, fontsize=7, rotation=20)
    _style(ax, xlabel, ylabel, title)
    ax.legend(fontsize=7)
    return save(fig, path)
