#!/usr/bin/python3
"""The friction sweep's table and figure (scripts/friction_sweep): per friction coefficient,
from each run's summary.json and curves.csv, the peak load and contacts, the residual
compression, the work of the cycle and what friction dissipated, the energy balance and the
cost; the loops of load against volume fraction and the dissipation against mu in one figure.
Markdown on stdout, or with --into FILE between the lines "<!-- sweep -->" and
"<!-- /sweep -->" of FILE.

Usage: /usr/bin/python3 scripts/sweep_table.py SWEEP_FOLDER FIGURE.png [--into FILE]
(SWEEP_FOLDER holds mu-M/ folders). Needs Debian's python3-matplotlib and python3-numpy.
"""
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def load(folder):
    with open(os.path.join(folder, "curves.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    c = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]} if rows else None
    with open(os.path.join(folder, "summary.json")) as f:
        s = json.load(f)
    return c, s


def cpu(path):
    try:
        user, system, _ = open(path).read().split()
        return float(user) + float(system)
    except (FileNotFoundError, ValueError):
        return None


def main():
    args = sys.argv[1:]
    into = None
    if "--into" in args:
        i = args.index("--into")
        into = args[i + 1]
        args = args[:i] + args[i + 2:]
    if len(args) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    top, figure = args
    runs = []
    for d in os.listdir(top):
        if d.startswith("mu-") and os.path.isfile(os.path.join(top, d, "summary.json")):
            c, s = load(os.path.join(top, d))
            if c is not None:
                runs.append((float(d[3:]), c, s, cpu(os.path.join(top, d + ".time"))))
    if not runs:
        print(f"sweep_table: no finished mu-M run in {top}", file=sys.stderr)
        return 1
    runs.sort(key=lambda r: r[0])
    lines = ["| mu | reached | peak load | loaded elements (zones) at the peak | residual "
             "compression | work of the cycle | friction dissipation | penalty raises / peak "
             "work | balance left / peak work | loaded elements at the end | increments, Newton "
             "| CPU s |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for mu, c, s, sec in runs:
        cyc = (s.get("cycles") or [{}])[0]
        peak_work = float(np.max(c["external_work"]))
        res = cyc.get("residual_compression")
        reached = "cycle closed" if cyc.get("complete") else \
            f"stopped at {100 * s['final_compression']:.1f} %" + \
            (" (unloading)" if c["unloading"][-1] > 0 else "")
        lines.append(
            f"| {mu:g} | {reached} | {cyc.get('peak_load', float('nan')):.3e} at "
            f"{100 * cyc.get('peak_compression', 0):.1f} % | "
            f"{cyc.get('peak_contact_elements', 0)} ({cyc.get('peak_contact_zones', 0)}) | "
            f"{'%.3f' % res if res is not None else 'none (load > 0 at the return)'} | "
            f"{cyc.get('external_work', float('nan')):.3e} | "
            f"{cyc.get('friction_dissipation', float('nan')):.3e} | "
            f"{s.get('penalty_work', float('nan')) / peak_work:.1e} | "
            f"{abs(s['energy_balance']) / peak_work:.1e} | {cyc.get('end_contact_elements', 0)} | "
            f"{s['increments']}, {s['newton_iterations']} | "
            f"{'%.0f' % sec if sec is not None else ''} |")
    fig, (ax_loop, ax_mu) = plt.subplots(1, 2, figsize=(12, 4.6))
    for mu, c, s, _ in runs:
        ax_loop.plot(c["volume_fraction"], c["load"], lw=1.2, label=f"mu = {mu:g}")
    ax_loop.set_yscale("symlog", linthresh=1e-6)
    ax_loop.axhline(0.0, color="k", lw=0.6)
    ax_loop.set_xlabel("volume fraction phi")
    ax_loop.set_ylabel("load on the moving face / (E length^2)")
    ax_loop.set_title("one cycle to 90 % (seed 1): loading above, unloading below", fontsize=9)
    ax_loop.grid(True, which="both", alpha=0.3)
    ax_loop.legend(fontsize=8)
    mus = np.array([r[0] for r in runs])
    cyc = [(r[2].get("cycles") or [{}])[0] for r in runs]
    work = np.array([x.get("external_work", np.nan) for x in cyc])
    diss = np.array([x.get("friction_dissipation", np.nan) for x in cyc])
    peak = np.array([float(np.max(r[1]["external_work"])) for r in runs])
    ax_mu.plot(mus, diss / peak, "o-", label="friction dissipation / peak work")
    ax_mu.plot(mus, work / peak, "s--", label="work of the cycle / peak work")
    res = np.array([x.get("residual_compression") if x.get("residual_compression") is not None
                    else np.nan for x in cyc])
    ax_res = ax_mu.twinx()
    ax_res.plot(mus, res, "^:", color="tab:red", label="residual compression")
    ax_res.set_ylabel("residual compression", color="tab:red")
    ax_mu.set_xlabel("friction coefficient mu")
    ax_mu.set_ylabel("share of the work done down to the peak")
    ax_mu.grid(True, alpha=0.3)
    h1, l1 = ax_mu.get_legend_handles_labels()
    h2, l2 = ax_res.get_legend_handles_labels()
    ax_mu.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper left")
    fig.tight_layout()
    tmp = f"{figure}.{os.getpid()}.tmp.png"
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, figure)
    plt.close(fig)
    table = "\n".join(lines) + "\n"
    if into is None:
        sys.stdout.write(table)
        return 0
    text = open(into).read()
    begin, end = "<!-- sweep -->\n", "<!-- /sweep -->"
    if begin not in text or end not in text:
        print(f"sweep_table: {into} has no '<!-- sweep -->' ... '<!-- /sweep -->' lines",
              file=sys.stderr)
        return 1
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    with open(into + ".tmp", "w") as f:
        f.write(head + begin + table + end + tail)
    os.replace(into + ".tmp", into)
    return 0


if __name__ == "__main__":
    sys.exit(main())
