"""``gearsym reproduce``: every figure and table of the paper, recomputed, with an index page.

Writes PNG and SVG figures, a CSV per trajectory, JSON per table, ``index.html`` (every figure
and table with a caption after the paper's) and ``report.md`` into one folder.
"""

from __future__ import annotations

import csv
import html
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .. import outputs
from ..jsonable import jsonable
from ..numeric import forward, trajectory
from . import limits, motor_selection, plots
from .scenarios import paper_setup

CAPTIONS = {
    "T01": "Example trajectory for the gearshift scenario 1 with a dual-clutch transmission, "
           "where the first clutch is a one-way clutch (dct-owc). Shaded: the motor limit is "
           "crossed, so the trajectory is infeasible there.",
    "T02": "Example trajectory for the gearshift scenario 1 with a dual-clutch transmission, "
           "where the first clutch is a friction clutch (dct): speed phase, torque transfer, "
           "inertia phase, no jerk.",
    "T07": "Example trajectory for the gearshift scenario 2 with a dual-clutch transmission "
           "(dct; valid for dct-owc too): inertia phase at the torque limit, then the torque "
           "phase.",
    "T03": "Example trajectory for the gearshift scenario 3 with a dual-clutch transmission "
           "(dct). Only possible if clutch 1 is of friction type.",
    "T05": "Example trajectories for the gearshift scenario 1 with the dual-brake transmission "
           "(dbt). Dotted: the model with I_r = I_s = 0 (Eq:DBT_simp1-2); solid: with the ring "
           "and sun inertias (Eq:DBTcom1-2), the same Delta_M target.",
    "MAP1": "Vehicle capacity with a single speed transmission, ratio 7.5 (gross mass "
            "8500 kg). Motor requirements: 200 kW power, 700 N m peak torque, 8000 rpm maximum "
            "speed; the three design specifications of Table 2 as points.",
    "MAP2": "Vehicle capacity with a two-speed transmission, ratios 12 and 6. Motor "
            "requirements: 200 kW power, 450 N m peak torque, 8000 rpm maximum speed.",
    "SIM": "Forward simulation of each trajectory's actuator commands on the hybrid "
           "stick/slip driveline with the compliant shaft (k, d of Table 1): vehicle "
           "acceleration against the no-jerk target. Where the theorems say feasible it "
           "follows; where the motor saturates (clipped, shaded) the torque hole and the jerk "
           "appear. Metrics per shift in simulation.json.",
    "LIM1": "Even when using the maximum available motor power, not all Delta_M can be reached "
            "(dct, 65 km/h, 1.0 m/s^2).",
    "LIM2": "The resulting Delta_S after the torque transfer is a function of the starting "
            "Delta_M and the transfer time t_tr (dct, 65 km/h, 1.0 m/s^2).",
    # the figure's own trend per architecture (limits.lim_downshift_caption) follows this
    "LIMdownshift": "Power-on downshift at 18 km/h with the acceleration varied: the "
                    "synchronisation time t_s; beyond a limit the motor never synchronises.",
}


class Progress:
    """One line per step on stderr, with the elapsed time."""

    def __init__(self, total: int, stream=None):
        self.total, self.done, self.t0 = total, 0, time.perf_counter()
        self.stream = sys.stderr if stream is None else stream  # this run's, not import's

    def __call__(self, what: str) -> None:
        self.done += 1
        print(f"[{self.done}/{self.total}] {what} ({time.perf_counter() - self.t0:.1f} s)",
              file=self.stream, flush=True)


def write_csv(path: Path, columns: dict[str, np.ndarray]) -> Path:
    """Write ``columns`` as CSV to ``path``, as a new file (gearsym.outputs)."""
    def rows(f) -> None:
        w = csv.writer(f)
        w.writerow(columns)
        for row in zip(*columns.values()):
            w.writerow([f"{x:.9g}" if isinstance(x, (float, np.floating)) else
                        (int(x) if isinstance(x, (bool, np.bool_)) else x) for x in row])

    return outputs.write_with(path, rows)


def write_json(path: Path, data) -> Path:
    """Write ``data`` as JSON to ``path``, as a new file (gearsym.outputs)."""
    return outputs.write_text(path, json.dumps(jsonable(data), indent=2) + "\n")


#: The scenario setup of each trajectory.
SETUPS = {
    "T01": lambda: paper_setup(1, "dct-owc"), "T02": lambda: paper_setup(1, "dct"),
    "T07": lambda: paper_setup(2, "dct"), "T03": lambda: paper_setup(3, "dct"),
    "T05": lambda: paper_setup(1, "dbt"),
}


def paper_trajectories() -> dict[str, tuple]:
    """The paper's five example trajectories (T05 with its I_r = I_s = 0 companion)."""
    out = {}
    s = paper_setup(1, "dct-owc")
    out["T01"] = (trajectory.one_way_upshift(s.shift, s.scenario, s.motor, name="T01",
                                             caption=CAPTIONS["T01"]), None)
    s = paper_setup(1, "dct")
    out["T02"] = (trajectory.friction_upshift(s.shift, s.scenario, s.motor,
                                              dTdt_max=s.vehicle.dTdt_max, name="T02",
                                              caption=CAPTIONS["T02"]), None)
    s = paper_setup(2, "dct")
    out["T07"] = (trajectory.power_on_downshift(s.shift, s.scenario, s.motor,
                                                dTdt_max=s.vehicle.dTdt_max, name="T07",
                                                caption=CAPTIONS["T07"]), None)
    s = paper_setup(3, "dct")
    out["T03"] = (trajectory.braking_downshift(s.shift, s.scenario, s.motor, name="T03",
                                               caption=CAPTIONS["T03"]), None)
    ideal = paper_setup(1, "dbt", params={"I_r": 0.0, "I_s": 0.0})
    dotted = trajectory.friction_upshift(ideal.shift, ideal.scenario, ideal.motor,
                                         dTdt_max=ideal.vehicle.dTdt_max, name="T05 ideal")
    s = paper_setup(1, "dbt")
    solid = trajectory.friction_upshift(s.shift, s.scenario, s.motor,
                                        dTdt_max=s.vehicle.dTdt_max,
                                        delta_m=dotted.info["delta_m_rad_s"], name="T05",
                                        caption=CAPTIONS["T05"])
    out["T05"] = (solid, dotted)
    return out


def reproduce(out: Path, progress: Callable[[str], None] | None = None) -> list[Path]:
    """Recompute every figure and table; returns the files written."""
    out.mkdir(parents=True, exist_ok=True)
    progress = progress or Progress(9)
    written: list[Path] = []
    entries: list[dict] = []

    trajs = paper_trajectories()
    progress("trajectories T01, T02, T07, T03, T05")
    summaries = {}
    for name, (tr, other) in trajs.items():
        fig = plots.trajectory_figure(tr, other, (" (full)", " (I_r = I_s = 0)")
                                      if other is not None else ("", ""))
        written += plots.save(fig, out, name)
        written.append(write_csv(out / f"{name}.csv", tr.columns()))
        if other is not None:
            written.append(write_csv(out / f"{name}_ideal.csv", other.columns()))
        summaries[name] = tr.summary()
        if other is not None:
            summaries[f"{name} ideal"] = other.summary()
        entries.append({"name": name, "caption": CAPTIONS[name],
                        "csv": [f"{name}.csv"] + ([f"{name}_ideal.csv"] if other else [])})
    written.append(write_json(out / "trajectories.json", summaries))
    progress("trajectory figures and CSV")

    runs, metrics = {}, {}
    for name, (tr, _) in trajs.items():
        s = SETUPS[name]()
        res, m = forward.run(s, tr)
        runs[name], metrics[name] = (res, m, s.scenario.a), m
    written += plots.save(plots.simulation_figure(runs), out, "SIM")
    written.append(write_json(out / "simulation.json", metrics))
    entries.append({"name": "SIM", "caption": CAPTIONS["SIM"], "json": "simulation.json"})
    progress("forward simulation of every trajectory")

    for name, compute, draw in (("LIM1", limits.lim1, plots.lim1_figure),
                                ("LIM2", limits.lim2, plots.lim2_figure),
                                ("LIMdownshift", limits.lim_downshift,
                                 plots.lim_downshift_figure)):
        data = compute()
        written += plots.save(draw(data), out, name)
        written.append(write_json(out / f"{name}.json", data))
        caption = (limits.lim_downshift_caption(data) if name == "LIMdownshift"
                   else CAPTIONS[name])
        entries.append({"name": name, "caption": caption, "json": f"{name}.json"})
        progress(name)
    motor_selection.figures(out)
    for name in ("MAP1", "MAP2"):  # the paper's names on the files
        for ext in ("png", "svg"):
            outputs.target(out, f"{name}.{ext}")  # renamed over the name, never through it
            (out / f"{name.lower()}.{ext}").replace(out / f"{name}.{ext}")
            written.append(out / f"{name}.{ext}")
    written.append(write_json(out / "table2.json", motor_selection.table2()))
    entries[0:0] = [{"name": n, "caption": CAPTIONS[n], "json": "table2.json"}
                    for n in ("MAP1", "MAP2")]
    progress("motor selection: Table 2, MAP1, MAP2")
    t4 = limits.table4()
    written.append(write_json(out / "table4.json", t4))
    progress("Table 4")

    t2 = json.loads((out / "table2.json").read_text())
    written.append(_index(out, entries, t4, summaries, t2))
    written.append(_markdown(out, entries, t4, summaries))
    progress("index.html and report.md")
    return written


def _table4_rows(t4: list[dict]) -> list[tuple[str, str, str]]:
    by = {(r["scenario"], r["architecture"]): r for r in t4}

    def cell(n, arch):
        r = by[(n, arch)]
        verdict = {True: "feasible", False: "not feasible", None: "no verdict"}[r["feasible"]]
        who = "scenario 3" if r["theorem"] == "regen" else f"Theorem {r['theorem']}"
        return f"{who}: {verdict}"

    names = {1: "1: Upshift, driving motor", 2: "2: Downshift, driving motor",
             3: "3: Downshift, braking motor"}
    return [(names[n], *(cell(n, a) for a in limits.TABLE4_COLUMNS)) for n in (1, 2, 3)]


def _table2_rows(t2: dict) -> list[tuple[str, ...]]:
    rows = []
    for key, label in (("single_speed", "single speed"), ("two_speed", "two-speed")):
        d = t2[key]
        req, mot = d["required"], d["motor"]
        rows.append((f"{label}, ratios {', '.join(f'{r:g}' for r in d['ratios'])}",
                     f"{req['T_max_Nm']:.0f} -> {mot['T_max_Nm']:.0f}",
                     f"{req['P_max_kW']:.1f} -> {mot['P_max_kW']:.0f}",
                     f"{req['n_max_rpm']:.0f} -> {mot['n_max_rpm']:.0f}"))
    return rows


def _index(out: Path, entries, t4, summaries, t2: dict) -> Path:
    parts = ["<!DOCTYPE html>", "<html lang='en'><head><meta charset='utf-8'>",
             "<title>gearsym: the paper, recomputed</title>",
             "<style>body{font-family:sans-serif;max-width:60em;margin:auto;padding:1em}"
             "figure{margin:2em 0}img{max-width:100%;border:1px solid #ddd}"
             "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:.3em .6em}"
             "</style></head><body>",
             "<h1>Fundamental limitations to no-jerk gearshifts: the paper, recomputed</h1>",
             "<p>Every figure and table below was computed by gearsym from the topology files "
             "and the paper's example vehicle (Table 1, 6500 kg; 200 kW, 450 N m, 8000 rpm). "
             "Data: CSV per trajectory, JSON per table.</p>"]
    for i, e in enumerate(entries, 1):
        links = " ".join(f"<a href='{html.escape(c)}'>{html.escape(c)}</a>"
                         for c in e.get("csv", []) + ([e["json"]] if "json" in e else []))
        parts.append(f"<figure id='{e['name']}'><img src='{e['name']}.png' "
                     f"alt='{e['name']}'><figcaption><b>Figure {i} ({e['name']}).</b> "
                     f"{html.escape(e['caption'])} {links} "
                     f"<a href='{e['name']}.svg'>SVG</a></figcaption></figure>")
    parts.append("<h2>Table 2: motor selection (gross mass 8500 kg)</h2><p>Requirement from "
                 "the design specifications -> selected motor (table2.json).</p><table><tr>"
                 "<th>transmission</th><th>peak torque [N m]</th><th>power [kW]</th>"
                 "<th>speed [rpm]</th></tr>")
    for row in _table2_rows(t2):
        parts.append("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>")
    parts.append("</table>")
    parts.append("<h2>Table 4: summary of fundamental no-jerk gearshift limitations</h2>")
    parts.append("<p>Each scenario of Table 3 checked on each built-in (table4.json).</p>")
    parts.append("<table><tr><th>Scenario</th>" + "".join(
        f"<th>{a}</th>" for a in limits.TABLE4_COLUMNS) + "</tr>")
    for row in _table4_rows(t4):
        parts.append("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>")
    parts.append("</table>")
    parts.append("<h2>Trajectory summaries</h2><table><tr><th>trajectory</th><th>arch</th>"
                 "<th>peak motor power [kW]</th><th>peak |T_B| [N m]</th>"
                 "<th>time over the motor limit [s]</th></tr>")
    for name, s in summaries.items():
        parts.append(f"<tr><td>{html.escape(name)}</td><td>{s['architecture']}</td>"
                     f"<td>{s['peak_motor_power_W'] / 1e3:.1f}</td>"
                     f"<td>{s['peak_T_B_Nm']:.1f}</td><td>{s['saturated_s']:.3f}</td></tr>")
    parts.append("</table></body></html>")
    return outputs.write_text(out / "index.html", "\n".join(parts) + "\n")


def _markdown(out: Path, entries, t4, summaries) -> Path:
    lines = ["# The paper, recomputed by gearsym", ""]
    for i, e in enumerate(entries, 1):
        lines += [f"![{e['name']}]({e['name']}.png)", "",
                  f"**Figure {i} ({e['name']}).** {e['caption']}", ""]
    lines += ["## Table 4: summary of limitations", "",
              "| Scenario | " + " | ".join(limits.TABLE4_COLUMNS) + " |",
              "|---" * (len(limits.TABLE4_COLUMNS) + 1) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in _table4_rows(t4)]
    lines += ["", "## Trajectories", "", "| trajectory | peak motor power [kW] | "
              "time over the motor limit [s] |", "|---|---|---|"]
    lines += [f"| {n} | {s['peak_motor_power_W'] / 1e3:.1f} | {s['saturated_s']:.3f} |"
              for n, s in summaries.items()]
    return outputs.write_text(out / "report.md", "\n".join(lines) + "\n")
