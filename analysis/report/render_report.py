#!/usr/bin/python3
"""Renders the report of `wingswarm report` from its data folder (metrics.json and CSV series):
PNG figures by matplotlib (Agg backend), report.md, and a standalone report.html (figures
embedded). numpy and matplotlib only (Debian's python3-numpy and python3-matplotlib).

Usage: render_report.py --data DIR --out DIR
"""

import argparse
import base64
import html
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after the backend is chosen)
import numpy as np  # noqa: E402

DPI = 110


def read_csv(path):
    """A numeric CSV with a header as {column: array}; non-numeric columns stay strings."""
    with open(path, encoding="utf-8") as f:
        header = f.readline().strip().split(",")
        rows = [line.rstrip("\n").split(",") for line in f if line.strip()]
    cols = {}
    for i, name in enumerate(header):
        values = [r[i] if i < len(r) else "" for r in rows]
        try:
            cols[name] = np.array([float(v) if v != "" else math.nan for v in values])
        except ValueError:
            cols[name] = values
    return header, cols


def fmt(v, digits=3):
    """A number for a table: '-' when missing or not finite."""
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if not math.isfinite(v):
        return "-"
    if v == 0:
        return "0"
    if abs(v) >= 1e4 or abs(v) < 1e-3:
        return f"{v:.{digits}g}"
    return f"{v:.{digits}g}" if abs(v) < 1 else f"{v:.{max(digits - 1, 1)}f}".rstrip("0").rstrip(".")


def paper_value(d, key, digits=4):
    return fmt(d.get(key), digits) if d else "-"


class Report:
    """Collects sections (headings, paragraphs, tables, figures) and writes Markdown and HTML."""

    def __init__(self, out):
        self.out = out
        self.items = []

    def heading(self, level, text):
        self.items.append(("h", level, text))

    def text(self, text):
        self.items.append(("p", text))

    def table(self, title, header, rows, note=None):
        self.items.append(("h", 3, title))
        if note:
            self.items.append(("p", note))
        self.items.append(("t", header, rows))

    def figure(self, file, caption):
        self.items.append(("f", file, caption))

    def markdown(self):
        lines = []
        for it in self.items:
            if it[0] == "h":
                lines += ["#" * it[1] + " " + it[2], ""]
            elif it[0] == "p":
                lines += [it[1], ""]
            elif it[0] == "t":
                header, rows = it[1], it[2]
                lines.append("| " + " | ".join(header) + " |")
                lines.append("|" + "---|" * len(header))
                for r in rows:
                    lines.append("| " + " | ".join(str(c) for c in r) + " |")
                lines.append("")
            elif it[0] == "f":
                lines += [f"![{it[2]}]({it[1]})", "", f"*{it[2]}*", ""]
        return "\n".join(lines)

    def html(self, title):
        body = []
        for it in self.items:
            if it[0] == "h":
                body.append(f"<h{it[1]}>{html.escape(it[2])}</h{it[1]}>")
            elif it[0] == "p":
                body.append(f"<p>{html.escape(it[1])}</p>")
            elif it[0] == "t":
                head = "".join(f"<th>{html.escape(h)}</th>" for h in it[1])
                rows = "".join(
                    "<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>"
                    for r in it[2])
                body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
            elif it[0] == "f":
                with open(os.path.join(self.out, it[1]), "rb") as f:
                    data = base64.b64encode(f.read()).decode("ascii")
                body.append(f'<figure><img alt="{html.escape(it[2])}" '
                            f'src="data:image/png;base64,{data}"/>'
                            f"<figcaption>{html.escape(it[2])}</figcaption></figure>")
        style = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;"
                 "color:#222}table{border-collapse:collapse;margin:0.5em 0 1.5em}"
                 "th,td{border:1px solid #bbb;padding:3px 8px;text-align:right}"
                 "th{background:#eee}td:first-child,th:first-child{text-align:left}"
                 "figure{margin:1em 0}img{max-width:100%}figcaption{font-style:italic}")
        return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
                f"<title>{html.escape(title)}</title><style>{style}</style></head><body>\n"
                + "\n".join(body) + "\n</body></html>\n")


def save(fig, out, name):
    fig.tight_layout()
    fig.savefig(os.path.join(out, name), dpi=DPI)
    plt.close(fig)
    return name


def figure_trajectories(data, out, s):
    header, c = read_csv(os.path.join(data, f"traj_{s['key']}.csv"))
    fig = plt.figure(figsize=(7, 5.5))
    ax = fig.add_subplot(projection="3d")
    for plane in np.unique(c["plane"]):
        m = c["plane"] == plane
        ax.plot(c["x"][m], c["y"][m], c["z"][m], lw=1.2, label=f"plane {int(plane)}")
        ax.scatter(c["x"][m][:1], c["y"][m][:1], c["z"][m][:1], s=18)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    lo = min(np.nanmin(c["x"]), np.nanmin(c["y"]))
    hi = max(np.nanmax(c["x"]), np.nanmax(c["y"]))
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_title(f"{s['planes']} plane(s), {s['scenario']} (run {s['first_run']})")
    ax.legend(loc="upper left", fontsize=8)
    return save(fig, out, f"trajectories_{s['key']}.png")


def figure_distances(data, out, s, span):
    fig, ax = plt.subplots(figsize=(8, 3.8))
    path = os.path.join(data, f"dist_{s['key']}.csv")
    if os.path.exists(path):
        header, c = read_csv(path)
        for name in header[1:]:
            ax.plot(c["t"], c[name], lw=1.0, label=f"planes {name}")
    else:
        ax.text(0.5, 0.5, "one plane: no pairs", ha="center", transform=ax.transAxes)
    ax.axhline(span, color="k", ls="--", lw=1.2,
               label=f"crash distance {span:.2f} m (airframe span)")
    ax.set_xlabel("t since the flight's start [s]")
    ax.set_ylabel("centre distance [m]")
    ax.set_ylim(bottom=0)
    ax.set_title(f"Pairwise distance, {s['key']} (run {s['first_run']})")
    ax.legend(fontsize=8, loc="upper right")
    return save(fig, out, f"distances_{s['key']}.png")


def figure_ecdf(data, out, scenarios, rho):
    fig, ax = plt.subplots(figsize=(7, 4))
    for s in scenarios:
        path = os.path.join(data, f"ecdf_{s['key']}.csv")
        _, c = read_csv(path)
        if len(c["error"]):
            ax.step(c["error"], c["F"], where="post",
                    label=f"{s['key']}: {100 * s['tracking_under_rho']:.1f} % under rho")
    ax.axvline(rho, color="red", lw=1.5, label=f"rho = {rho:.2f} m")
    ax.set_xlabel("tracking error ||p - p_des|| [m]")
    ax.set_ylabel("fraction of samples")
    ax.set_ylim(0, 1.02)
    ax.set_xlim(left=0)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title("eCDF of the tracking error")
    return save(fig, out, "tracking_ecdf.png")


def figure_cross_validation(data, out, scenarios):
    fig, axes = plt.subplots(1, max(1, len(scenarios)), figsize=(5 * max(1, len(scenarios)), 3.8),
                             squeeze=False)
    for ax, s in zip(axes[0], scenarios):
        path = os.path.join(data, f"crossval_{s['key']}.csv")
        drawn = False
        if os.path.exists(path):
            _, c = read_csv(path)
            if len(c["fold"]):
                k = c["fold"]
                ax.hlines(c["bound"], k - 0.35, k + 0.35, color="red", lw=2, zorder=2,
                          label="Hoeffding bound (the other units)")
                ax.scatter(k, c["held_out_mean"], color="tab:blue", zorder=3,
                           label="held-out sample mean")
                ax.set_xlim(0.4, k.max() + 0.6)
                ax.set_ylim(0, 1.3 * max(np.nanmax(c["bound"]), np.nanmax(c["held_out_mean"])))
                if len(k) <= 20:
                    ax.set_xticks(k)
                drawn = True
        if not drawn:
            ax.text(0.5, 0.5, "needs two or more flights (or planes)", ha="center",
                    transform=ax.transAxes)
        unit = s.get("bound", {}).get("units", "")
        ax.set_xlabel(f"fold (one of the {unit} held out)")
        ax.set_ylabel("P(leaving the tube)")
        if not drawn:
            ax.set_ylim(0, 1)
        ax.set_title(s["key"])
        ax.legend(fontsize=8, loc="upper right")
    return save(fig, out, "cross_validation.png")


def figure_sed(data, out, s):
    _, c = read_csv(os.path.join(data, f"sed_{s['key']}.csv"))
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    a1.plot(c["t"], c["energy_density"], lw=1.0, color="tab:blue", label="SED")
    a1.axhline(s["sed_mean"], color="tab:blue", ls=":", label=f"time average {fmt(s['sed_mean'])}")
    if s.get("paper"):
        a1.axhline(s["paper"]["sed_time_average"], color="k", ls="--",
                   label=f"paper TA {s['paper']['sed_time_average']}")
    a1.set_ylabel("SED [J/m^3]")
    a1.legend(fontsize=8, loc="upper right")
    a1.set_title(f"Swarm energy density, {s['key']} (run {s['first_run']})")
    a2.plot(c["t"], c["mass_density"], lw=1.0, color="tab:green")
    a2.set_ylabel("mass density [kg/m^3]")
    a2.set_xlabel("t since the flight's start [s]")
    return save(fig, out, f"sed_{s['key']}.png")


def build(data, out):
    with open(os.path.join(data, "metrics.json"), encoding="utf-8") as f:
        m = json.load(f)
    scenarios = m["scenarios"]
    runs = m["runs"]
    span = m["aircraft"]["span"]
    rho = m["rho"]
    aircraft = os.path.basename(m["aircraft"]["file"]) or m["aircraft"]["name"]
    r = Report(out)
    r.heading(1, m["title"])
    r.text(f"Generated {m['generated']} from {len(runs)} run folder(s) in "
           f"{len(scenarios)} scenario(s): " + ", ".join(s["key"] for s in scenarios) + ". "
           f"Aircraft {m['aircraft']['name']} ({aircraft}): span {span:g} m, mass "
           f"{m['aircraft']['mass']:g} kg. Tube rho = {rho:g} m, epsilon = {m['epsilon']:g} m, "
           f"T = {m['interval']:g} s. Paper numbers are the hardware flights' (distances, AoA, "
           "SED, densities) and the simulation table's (bound). Definitions: docs/analysis.md.")

    r.heading(2, "Figures")
    for s in scenarios:
        r.figure(figure_trajectories(data, out, s),
                 f"3-D trajectories of all planes, {s['key']} (run {s['first_run']}).")
        r.figure(figure_distances(data, out, s, span),
                 f"Distance between each pair of planes, {s['key']}. The dashed line is the "
                 f"crash distance: the airframe span, {span:.2f} m m from the aircraft file "
                 f"{aircraft}.".replace(" m m ", " m "))
    r.figure(figure_ecdf(data, out, scenarios, rho),
             f"eCDF of the tracking error of every plan tracked; the red line is rho = {rho:g} m "
             "(paper: 93 % of errors under rho).")
    r.figure(figure_cross_validation(data, out, scenarios),
             "Cross-validation: sample mean of leaving the tube on each held-out unit (blue) "
             "against the Hoeffding bound from the others (red).")
    for s in scenarios:
        r.figure(figure_sed(data, out, s), f"Swarm energy density over time, {s['key']}.")

    r.heading(2, "Tables")
    r.table("Distances and angle of attack",
            ["Scenario", "Runs", "Flown [s]", "Min. distance [m]", "Paper", "Avg. min. distance [m]",
             "Paper", "Avg. AoA [rad]", "Paper"],
            [[s["key"], s["runs"], fmt(s["flown"], 4), fmt(s["min_distance"]),
              paper_value(s.get("paper"), "min_distance"), fmt(s["mean_closest_pair"]),
              paper_value(s.get("paper"), "mean_closest_pair"), fmt(s["mean_aoa"]),
              paper_value(s.get("paper"), "mean_aoa")] for s in scenarios],
            "Min. distance: smallest centre-to-centre distance of any pair (truth at 50 Hz). "
            "Avg. min. distance: time mean of the closest pair's distance. AoA = atan2(-v_z, v_x) "
            "of the air-relative body velocity (body z up); the paper's sign convention is not "
            "stated and its values are negative.")
    sed_rows = [[a["name"], fmt(a["ours"]), "-", fmt(a["paper"], 4)] for a in m["approx_sed"]]
    sed_rows += [[f"Ours TA ({s['key']})", fmt(s["sed_mean"]), fmt(s["sed_max"]),
                  paper_value(s.get("paper"), "sed_time_average")] for s in scenarios]
    r.table("Swarm energy density",
            ["Swarm", "Avg energy density [J/m^3]", "Max [J/m^3]", "Paper"], sed_rows,
            "SED = sum(m v^2) / (2 V). Approximate rows: the paper's scenario parameters in a box. "
            "TA rows: time average of the instantaneous SED, V the convex hull of every plane's "
            "airframe-box corners, v the ground speed.")
    r.table("Mass density",
            ["Scenario", "Avg density [kg/m^3]", "Max density [kg/m^3]", "Paper avg", "Paper max"],
            [[s["key"], fmt(s["mass_mean"]), fmt(s["mass_max"]),
              paper_value(s.get("paper"), "mass_density_mean"),
              paper_value(s.get("paper"), "mass_density_max")] for s in scenarios])
    bound_rows = []
    for s in scenarios:
        b = s.get("bound")
        pb = s.get("paper_bound")
        paper_b = f"{pb['bound']:g} ({pb['bound_trials']} trials)" if pb else "-"
        paper_m = f"{pb['sample_mean']:g} ({pb['check_trials']} trials)" if pb else "-"
        if not b:
            bound_rows.append([s["key"], "-", "no trials", "-", "-", "-", paper_b, paper_m])
            continue
        a = b["all"]
        if b["has_split"]:
            sb = b["split_bound"]
            split = f"{fmt(sb['bound'])} ({sb['trials']} trials, {sb['violations']} left)"
            held = (f"{fmt(b['held_out_mean'])} ({b['held_out_trials']} trials, "
                    f"{b['held_out_violations']} left)")
            holds = "yes" if b["holds"] else "no"
        else:
            split, held, holds = "-", "-", "-"
        bound_rows.append([s["key"], f"{b['unit_count']} {b['units']}", split, held, holds,
                           f"{fmt(a['bound'])} ({a['trials']} trials, {a['violations']} left)",
                           paper_b, paper_m])
    r.table("Hoeffding bound",
            ["Scenario", "Units", "Bound (trials)", "Held-out sample mean (trials)", "Holds",
             "Bound from all trials", "Paper bound", "Paper sample mean"], bound_rows,
            f"Trial: a plan with a complete window [t0, t0 + 2T]; it leaves the tube if the flown "
            f"path is farther than rho from the plan in [t0, t0 + T] or than rho + epsilon in "
            f"(t0 + T, t0 + 2T]. Bound E[X] <= mean + sqrt(-ln(delta/2) / (2N)), delta = "
            f"{m['delta']:g}, from a random {100 * m['bound_fraction']:.0f} % of the units; "
            "sample mean of the rest. Units are flights when a scenario has several, else the "
            "planes of its one flight.")
    r.table("Tracking error",
            ["Scenario", "Samples", "Under rho", "Paper", "Median [m]", "95 % [m]", "Max [m]"],
            [[s["key"], s["tracking_samples"], f"{100 * s['tracking_under_rho']:.1f} %",
              f"{100 * m['paper_hardware']['tracking_under_rho']:.0f} %", fmt(s["tracking_median"]),
              fmt(s["tracking_p95"]), fmt(s["tracking_max"])] for s in scenarios])
    hw = m["paper_hardware"]
    event_rows = [[s["key"], fmt(s["flown"], 4), f"{s['collisions']} (sim {s['sim_collisions']})",
                   f"{s['hull_contacts']} (sim {s['sim_hull_contacts']})",
                   s["crossings"], s["altitude_violations"], s["geofence_violations"], s["solves"],
                   s["overruns"]] for s in scenarios]
    event_rows.append(["paper (hardware, 3+ planes)", fmt(hw["seconds"]), hw["collisions"], "-",
                       hw["crossings"], hw["altitude_violations"], "-", "-", "-"])
    r.table("Events",
            ["Scenario", "Flown [s]", "Collisions", "Hull contacts", "Crossings",
             "Altitude violations", "Geofence violations", "Solves", "Solver overruns"], event_rows,
            f"Collisions: parts of two airframes intersecting (the aircraft file's airframe_parts: "
            f"wing, fuselage, propeller disk, tail; truth at 50 Hz; in brackets the simulator's "
            f"5 ms check). Hull contacts: the airframes' bounding boxes intersecting, a near miss "
            f"unless parts touch too. Crossings: a pair coming within {m['crossing_enter']:g} m "
            f"(re-armed beyond {m['crossing_rearm']:g} m). Violations: one per excursion below / "
            "above the altitude band or outside the capture area. Overruns: solves whose wall "
            "time exceeded T (the simulation does not act on them).")
    run_header = ["Run", "Scenario", "Seed", "Flown [s]", "Min. dist. [m]", "Avg. min. dist. [m]",
                  "Avg. AoA [rad]", "SED TA [J/m^3]", "Trials", "Left tube", "Collisions",
                  "Hull contacts", "Crossings", "Alt. viol.", "Fence viol.", "Overruns", "Wall [s]"]
    run_rows = []
    for s in scenarios:
        mine = [x for x in runs if x["key"] == s["key"]]
        for x in mine:
            run_rows.append([x["name"], x["key"], x["seed"], fmt(x["flown"], 4),
                             fmt(x["min_distance"]), fmt(x["mean_closest_pair"]),
                             fmt(x["mean_aoa"]), fmt(x["sed_mean"]), x["trials"], x["violations"],
                             x["collisions"], x["hull_contacts"], x["crossings"],
                             x["altitude_violations"],
                             x["geofence_violations"], x["overruns"], fmt(x["wall_time"], 4)])
        run_rows.append([f"total {s['key']}", s["key"], f"{len(mine)} runs", fmt(s["flown"], 4),
                         fmt(s["min_distance"]), fmt(s["mean_closest_pair"]), fmt(s["mean_aoa"]),
                         fmt(s["sed_mean"]), sum(x["trials"] for x in mine),
                         sum(x["violations"] for x in mine), s["collisions"],
                         s["hull_contacts"], s["crossings"],
                         s["altitude_violations"], s["geofence_violations"], s["overruns"],
                         fmt(s["wall_time"], 4)])
    r.table("Runs", run_header, run_rows, "One row per run folder, then the totals per scenario.")
    lab = [x for x in runs if x.get("chain_latency_samples", 0) > 0]
    if lab:
        r.table("Chain latency (lab flights)",
                ["Run", "Median [ms]", "p99 [ms]", "Max [ms]", "Commands traced"],
                [[x["name"], fmt(1e3 * x["chain_latency_median"]), fmt(1e3 * x["chain_latency_p99"]),
                  fmt(1e3 * x["chain_latency_max"]),
                  f"{x['chain_latency_samples']} of {x['chain_latency_candidates']}"] for x in lab],
                "From the time a pose was true (the NatNet frame the mocap gateway's state came "
                "from) to the time the relay decoded the MSP frame carrying the command computed "
                "from that state (docs/lab-sim.md). Traced: the armed commands that changed the "
                "pulses, of which the state and the relay frame were found.")

    with open(os.path.join(out, "report.md"), "w", encoding="utf-8") as f:
        f.write(r.markdown())
    with open(os.path.join(out, "report.html"), "w", encoding="utf-8") as f:
        f.write(r.html(m["title"]))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", required=True, help="folder with metrics.json and the CSV series")
    p.add_argument("--out", required=True, help="report folder")
    a = p.parse_args()
    os.makedirs(a.out, exist_ok=True)
    try:
        build(a.data, a.out)
    except (OSError, KeyError, ValueError) as e:
        sys.stderr.write(f"render_report.py: {type(e).__name__}: {e}\n")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
