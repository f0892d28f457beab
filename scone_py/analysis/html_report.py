"""A results page a researcher opens in a browser: one self-contained HTML file (``scone-py report``).

The page embeds plotly's JavaScript once and each figure as a ``<div>`` of plotly JSON, so it works offline, opened
from disk or mailed. Needs the ``report`` extra (``pip install "scone-py[report]"``: plotly).

* :func:`gait_page`: a gait's measure report, gait parameters (speed, cadence, stride, duty factor, cost of transport
  gross and net), the seed features, and per gait cycle (0-100 %, both legs): joint angles against the norms where
  the norms have the channel, joint moments and powers, vertical GRF, each muscle's excitation and activation, and
  the devices' moment and power.
* :func:`history_section`: an optimisation's best and median fitness per generation and how the run ended.
* :func:`page`: the HTML around sections (title, a table of contents, the sections).

Plain data in: the recorded channels and the analysis (``scone_py.analysis.report.analyze``) as dicts.
"""
from __future__ import annotations

import html
import json
from pathlib import Path

import numpy as np

from scone_py.core.errors import SconeError

CYCLE = np.linspace(0.0, 100.0, 101)  # % of the gait cycle
SIDE_COLOURS = {"l": "#1f77b4", "r": "#d62728"}


def plotly():
    """plotly's graph_objects and offline modules, or a clear error naming the extra."""
    try:
        import plotly.graph_objects as go
        import plotly.offline as offline
    except ImportError:
        raise SconeError("the HTML report needs plotly", None, 'pip install "scone-py[report]"') from None
    return go, offline


def figure_html(fig, name: str) -> str:
    """One figure as a div of plotly JSON (the page holds plotly.js once)."""
    return fig.to_html(full_html=False, include_plotlyjs=False, div_id=name,
                       config={"displaylogo": False, "responsive": True})


def table(rows: list[list], header: list[str]) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{_cell(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _cell(value) -> str:
    if isinstance(value, float):
        return f"{value:.5g}"
    return html.escape(str(value))


def _measure_rows(tree: dict, depth: int = 0) -> list[list]:
    rows = []
    for name, node in tree.items():
        rows.append(["&nbsp;" * 4 * depth + html.escape(name), node.get("type", ""), node.get("raw", ""),
                     node.get("weighted", "")])
        rows += _measure_rows(node.get("children", {}), depth + 1)
    return rows


def measure_table(measures: dict) -> str:
    """The objective's terms: name, type, raw value, weighted value (nested as the measure tree)."""
    rows = _measure_rows(measures)
    head = "".join(f"<th>{h}</th>" for h in ("measure", "type", "raw", "weighted"))
    body = "".join("<tr>" + "".join(f"<td>{c if i == 0 else _cell(c)}</td>" for i, c in enumerate(r)) + "</tr>"
                   for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _side(leg: str) -> str:
    return leg.rsplit("_", 1)[-1]


def _cycle_mean(channels: dict, leg: str, channel: str, factor: float = 1.0) -> np.ndarray | None:
    from scone_py.analysis.gait import cycle_curves

    if channel not in channels:
        return None
    curves = cycle_curves(channels, leg, channel, factor)
    return curves.mean(axis=0) if len(curves) else None


def _grid(go, titles: list[str], cols: int, height_per_row: int = 230):
    from plotly.subplots import make_subplots

    rows = max(1, -(-len(titles) // cols))
    fig = make_subplots(rows=rows, cols=cols, subplot_titles=titles, horizontal_spacing=0.06, vertical_spacing=0.08)
    fig.update_layout(height=height_per_row * rows + 60, margin=dict(l=40, r=20, t=50, b=30), showlegend=False,
                      template="plotly_white")
    return fig, rows


def joint_figure(result: dict, go) -> tuple[object, int] | None:
    """Joint angle, moment and power per gait cycle, one row per joint (right and left; the norms are drawn in
    norm_figure). Returns the figure and its number of curves."""
    joints = result.get("joints") or {}
    names = sorted({j.rsplit("_", 1)[0] for j in joints}, key=lambda n: ("hip" not in n, "knee" not in n, n))
    if not names:
        return None
    titles = [f"{n} {q}" for n in names for q in ("angle [deg]", "moment [N m/kg]", "power [W/kg]")]
    fig, _ = _grid(go, titles, 3)
    mass = float(result.get("model", {}).get("mass", 1.0))
    count = 0
    for i, n in enumerate(names):
        for side in ("r", "l"):
            j = joints.get(f"{n}_{side}")
            if not j:
                continue
            for k, (key, scale) in enumerate((("angle", 1.0), ("moment", 1.0 / mass), ("power", 1.0 / mass))):
                fig.add_trace(go.Scatter(x=CYCLE, y=np.asarray(j[key]) * scale, name=f"{n}_{side}",
                                         line=dict(color=SIDE_COLOURS[side])), row=i + 1, col=k + 1)
                count += 1
    return fig, count


def norm_figure(result: dict, norms: list, go) -> tuple[object, int] | None:
    """Each norm curve (SCONE Studio's gait analysis): the model's mean cycle against the norm's mean and band."""
    curves = [(t, c) for t, c in result.get("curves", {}).items() if "model" in c]
    if not curves:
        return None
    by_title = {c.title: c for c in norms}
    fig, _ = _grid(go, [t for t, _ in curves], 3)
    count = 0
    for i, (title, c) in enumerate(curves):
        row, col = i // 3 + 1, i % 3 + 1
        norm = by_title.get(title)
        if norm is not None:
            x = np.linspace(0, 100, len(norm.mean))
            fig.add_trace(go.Scatter(x=np.concatenate([x, x[::-1]]), y=np.concatenate([norm.high, norm.low[::-1]]),
                                     fill="toself", line=dict(width=0), fillcolor="rgba(128,128,128,0.25)",
                                     name="norm"), row=row, col=col)
            fig.add_trace(go.Scatter(x=x, y=norm.mean, line=dict(color="grey", dash="dot"), name="norm mean"),
                          row=row, col=col)
            count += 2
        m = np.asarray(c["model"])
        fig.add_trace(go.Scatter(x=np.linspace(0, 100, len(m)), y=m, line=dict(color="#d62728"), name="model"),
                      row=row, col=col)
        count += 1
    return fig, count


def muscle_figure(result: dict, go, quantity: str) -> tuple[object, int] | None:
    """Each muscle's excitation or activation per gait cycle, right and left (0-1): the analysis's
    ``excitations`` (scone_py.analysis.report.excitation_summary)."""
    ex = result.get("excitations") or {}
    muscles = sorted({m.rsplit("_", 1)[0] for m in ex})
    if not muscles:
        return None
    fig, _ = _grid(go, muscles, 3, 190)
    count = 0
    for i, m in enumerate(muscles):
        for side in ("r", "l"):
            curve = ex.get(f"{m}_{side}")
            if curve is None:
                continue
            fig.add_trace(go.Scatter(x=CYCLE, y=curve[quantity], name=f"{m}_{side}",
                                     line=dict(color=SIDE_COLOURS[side])), row=i // 3 + 1, col=i % 3 + 1)
            count += 1
    return fig, count


def grf_device_figure(channels: dict, result: dict, go) -> tuple[object, int] | None:
    """The vertical GRF [BW] per gait cycle and each device's moment [N m] and power [W]."""
    from scone_py.analysis.gait import legs_of

    legs = legs_of(channels)
    devices = {n: d for n, d in (result.get("devices") or {}).items() if "missing" not in d}
    titles = ["vertical GRF [BW]"] + [f"{d} {q}" for d in devices for q in ("moment [N m]", "power [W]")]
    fig, _ = _grid(go, titles, 3)
    count = 0
    for leg in legs:
        y = _cycle_mean(channels, leg, f"{leg}.grf_norm_y")
        if y is not None:
            side = _side(leg)
            fig.add_trace(go.Scatter(x=CYCLE, y=y, name=leg, line=dict(color=SIDE_COLOURS[side])), row=1, col=1)
            count += 1
    for k, (name, d) in enumerate(devices.items()):
        for q, key in enumerate(("moment", "power")):
            i = 1 + 2 * k + q
            fig.add_trace(go.Scatter(x=CYCLE, y=d[key], name=f"{name} {key}", line=dict(color="#2ca02c")),
                          row=i // 3 + 1, col=i % 3 + 1)
            count += 1
    return (fig, count) if count else None


def gait_page(channels: dict, result: dict, norms: list | None = None, measures: dict | None = None,
              summary: dict | None = None) -> list[tuple[str, str, int]]:
    """The sections of a gait's page: (title, HTML, number of plotted curves). ``measures``: the evaluation's
    measure tree (name -> {type, raw, weighted, children}); ``summary``: extra key -> value rows (fitness,
    simulated time, ...)."""
    go, _ = plotly()
    norms = norms or []
    sections = []
    rows = [[k, v] for k, v in (summary or {}).items()]
    gait = result.get("gait", {})
    for key, unit in (("speed", "m/s"), ("cadence", "steps/min"), ("stride_length", "m"), ("stride_time", "s"),
                      ("duty_factor", ""), ("cost_of_transport", "J/(kg m)"), ("net_cost_of_transport", "J/(kg m)"),
                      ("strides", "")):
        if key in gait and gait[key] is not None:
            rows.append([f"{key.replace('_', ' ')}" + (f" [{unit}]" if unit else ""), gait[key]])
    text = table(rows, ["quantity", "value"])
    if measures:
        text += "<h3>Objective</h3>" + measure_table(measures)
    features = result.get("features") or {}
    if features:
        keys = sorted({k for f in features.values() for k in f})
        sides = sorted(features)
        text += "<h3>Seed features</h3>" + table([[k] + [features[s].get(k, "") for s in sides] for k in keys],
                                                 ["feature"] + sides)
    devices = {n: d for n, d in (result.get("devices") or {}).items() if "missing" not in d}
    if devices:
        text += ("<h3>Devices (per stride)</h3>"
                 + table([[n, d["strides"], d["peak_moment"], d["peak_power"], d["positive_work"], d["negative_work"]]
                          for n, d in devices.items()],
                         ["device", "strides", "peak moment [N m]", "peak power [W]", "positive work [J]",
                          "negative work [J]"]))
    phases = result.get("phases") or {}
    if phases:
        keys = [k for k in next(iter(phases.values())) if k != "strides"]
        text += ("<h3>Whittle phases (start, % of the stride)</h3>"
                 + table([[leg, v["strides"]] + [v.get(k, "") for k in keys] for leg, v in sorted(phases.items())],
                         ["leg", "strides"] + [k.replace("_start", "").replace("_", " ") for k in keys]))
    sections.append(("Summary", text, 0))
    for title, made in (("Gait curves against the norms", norm_figure(result, norms, go)),
                        ("Joint angles, moments and powers", joint_figure(result, go)),
                        ("Muscle excitations", muscle_figure(result, go, "excitation")),
                        ("Muscle activations", muscle_figure(result, go, "activation")),
                        ("Ground reaction force and devices", grf_device_figure(channels, result, go))):
        if made is not None:
            fig, count = made
            sections.append((title, figure_html(fig, _anchor(title)), count))
    return sections


def video_section(mp4: bytes, caption: str) -> tuple[str, str, int]:
    """The playback video, embedded (an H.264 .mp4 as a data URL; muted, it starts by itself and loops). When the
    browser has loaded its first frame the page's body gets ``data-video="loaded"``, and ``data-played="yes"`` once
    it has played 0.2 s (what a test reads)."""
    import base64

    data = base64.b64encode(mp4).decode("ascii")
    return ("Playback", f'<video controls muted loop autoplay width="640" preload="auto" '
                        f"onloadeddata=\"document.body.dataset.video='loaded'\" "
                        f"ontimeupdate=\"if(this.currentTime>0.2){{document.body.dataset.played='yes'}}\" "
                        f"onerror=\"document.body.dataset.video='error'\" "
                        f'src="data:video/mp4;base64,{data}"></video><p>{html.escape(caption)}</p>', 0)


def history_section(folder: Path) -> tuple[str, str, int]:
    """An optimisation's history.txt: best and median fitness per generation (log scale where positive), and the
    last line of its optimization.log (how it ended)."""
    go, _ = plotly()
    lines = (folder / "history.txt").read_text().splitlines()
    header = lines[0].split("\t") if lines else []
    data = np.array([[float(x) for x in line.split("\t")] for line in lines[1:] if line.strip()]).reshape(
        -1, max(1, len(header)))
    fig = go.Figure()
    count = 0
    for k, name in enumerate(header[1:], start=1):
        if name == "fitness_progress":  # relative improvement per generation, on its own axis
            fig.add_trace(go.Scatter(x=data[:, 0], y=data[:, k], name=name, mode="lines", yaxis="y2",
                                     line=dict(dash="dot")))
        elif name == "predicted_fitness" and not (data[:, k] > 0).any():
            continue  # not predicted yet (0 before the window fills)
        else:
            fig.add_trace(go.Scatter(x=data[:, 0], y=data[:, k], name=name, mode="lines"))
        count += 1
    positive = data.size and (data[:, 1:3] > 0).all()
    fig.update_layout(height=380, template="plotly_white", xaxis_title="generation", yaxis_title="fitness",
                      yaxis_type="log" if positive else "linear", margin=dict(l=50, r=60, t=30, b=40),
                      yaxis2=dict(title="progress per generation", overlaying="y", side="right"))
    log = folder / "optimization.log"
    ended = log.read_text().strip().splitlines()[-1] if log.is_file() and log.read_text().strip() else ""
    text = (f"<p>{len(data)} generations; best fitness {data[:, 1].min():.6g}. Last log line: "
            f"<code>{html.escape(ended)}</code></p>" if len(data) else "<p>no generation yet</p>")
    return "Optimisation", text + figure_html(fig, "history"), count


def _anchor(title: str) -> str:
    return "".join(c if c.isalnum() else "-" for c in title.lower())


STYLE = """body{font-family:system-ui,sans-serif;margin:24px auto;max-width:1200px;color:#222}
table{border-collapse:collapse;margin:8px 0 16px}td,th{border:1px solid #ccc;padding:3px 8px;text-align:left}
th{background:#f3f3f3}h1{font-size:1.5em}h2{border-bottom:1px solid #ddd;padding-bottom:4px}code{font-size:.9em}
nav a{margin-right:12px}"""


def page(title: str, sections: list[tuple[str, str, int]], subtitle: str = "") -> str:
    """The self-contained HTML page: plotly.js inline, a table of contents, the sections. The body carries the
    number of curves drawn (``data-curves``) for a test to compare with what the browser rendered."""
    _, offline = plotly()
    nav = " ".join(f'<a href="#s-{_anchor(t)}">{html.escape(t)}</a>' for t, _, _ in sections)
    body = "".join(f'<section id="s-{_anchor(t)}"><h2>{html.escape(t)}</h2>{h}</section>' for t, h, _ in sections)
    curves = sum(c for _, _, c in sections)
    meta = json.dumps({"curves": curves, "figures": sum(1 for _, h, _ in sections if "plotly-graph-div" in h)})
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{STYLE}</style><script type='text/javascript'>{offline.get_plotlyjs()}</script></head>"
            f"<body data-report='{html.escape(meta)}'><h1>{html.escape(title)}</h1>"
            f"<p>{html.escape(subtitle)}</p><nav>{nav}</nav>{body}</body></html>")


def sweep_sections(folder: Path, prefix: str = "") -> list[tuple[str, str, int]]:
    """A sweep folder's page: its fits (a figure per fit: the points and the polynomial, and a table of the fit
    parameters) and the summary table (summary.csv), as ``scone-py sweep`` wrote them."""
    import csv

    go, _ = plotly()
    sections = []
    fits = json.loads((folder / "fits.json").read_text()) if (folder / "fits.json").is_file() else []
    rows = []
    for k, f in enumerate(fits):
        pts = np.asarray(f.get("points") or [], dtype=float).reshape(-1, 2)
        fig = go.Figure()
        count = 0
        if len(pts):
            fig.add_trace(go.Scatter(x=pts[:, 0], y=pts[:, 1], mode="markers", name="runs"))
            count += 1
            if f.get("coefficients"):
                x = np.linspace(pts[:, 0].min(), pts[:, 0].max(), 200)
                fig.add_trace(go.Scatter(x=x, y=np.polyval(f["coefficients"], x), mode="lines",
                                         name=f"degree {f['degree']}"))
                count += 1
        fig.update_layout(height=320, template="plotly_white", xaxis_title=f["x"], yaxis_title=f["y"],
                          margin=dict(l=50, r=20, t=30, b=40))
        extra = f.get("optimum", f.get("slope", ""))
        rows.append([f["y"], f["x"], f.get("degree", ""), f.get("r2", ""), extra if extra is not None else "",
                     ", ".join(f"{x:.4g}" for x in f.get("reaches_target_at", [])), f.get("error", "")])
        sections.append((f"Fit {k + 1}: {f['y']} against {f['x']}", figure_html(fig, f"{prefix}fit{k}"), count))
    head = [("Fits", table(rows, ["y", "x", "degree", "R^2", "optimum / slope", "reaches target at", "error"]), 0)]
    head = head if fits else []
    summary = folder / "summary.csv"
    if summary.is_file():
        with open(summary, newline="") as fh:
            data = list(csv.reader(fh))
        if data:
            keep = [i for i, h in enumerate(data[0]) if not h.startswith("measure.") and h not in ("par", "error")]
            cards = []
            for r in data[1:]:
                cells = [_cell(_number(r[i])) for i in keep]
                page_file = folder / "runs" / r[0] / "report.html"
                if page_file.is_file():
                    cells[0] = f'<a href="runs/{html.escape(r[0])}/report.html">{cells[0]}</a>'
                cards.append(cells)
            head_cells = "".join(f"<th>{html.escape(data[0][i])}</th>" for i in keep)
            body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in cards)
            head.append(("Runs", f"<p>{len(cards)} run(s); a run's name links to its gait page where one was written "
                                 "(scone-py report SWEEP --pages).</p><table><thead><tr>" + head_cells
                         + f"</tr></thead><tbody>{body}</tbody></table>", 0))
    return head + sections


def _number(text: str):
    try:
        return float(text)
    except ValueError:
        return text


def study_sections(folder: Path) -> list[tuple[str, str, int]]:
    """A study folder's page: per sweep folder in it (``*/manifest.json``) its fits and its runs, under the sweep's
    name."""
    out = []
    for sweep in sorted(p.parent for p in folder.glob("*/manifest.json")):
        for title, text, count in sweep_sections(sweep, prefix=_anchor(sweep.name) + "-"):
            text = text.replace('href="runs/', f'href="{html.escape(sweep.name)}/runs/')
            out.append((f"{sweep.name}: {title}", text, count))
    return out
