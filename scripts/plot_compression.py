#!/usr/bin/python3
"""Plots of compression runs (tangle's examples/compress_sample): load on the moving face and
active contact elements against the volume fraction, natural and log-log, every sample on one
figure. Writes OUT/load.png and OUT/contacts.png, and for runs with loading cycles
OUT/cycles.png (the loops of load and contacts, each cycle in its colour, and the energy
balance along the path).

Usage: /usr/bin/python3 scripts/plot_compression.py --out OUT RUN_FOLDER [RUN_FOLDER ...]
(each RUN_FOLDER holds a curves.csv). Needs Debian's python3-matplotlib and python3-numpy.
"""
import argparse
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker as ticker  # noqa: E402
import numpy as np  # noqa: E402


def read_curve(folder):
    path = os.path.join(folder, "curves.csv")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return None
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def read_summary(folder):
    """summary.json of a run (fits, completed), or None while it has none."""
    try:
        with open(os.path.join(folder, "summary.json")) as f:
            return json.load(f)
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def interpolate_log(x, y, at):
    """y at x = at on the log-log curve (None outside the data)."""
    keep = (x > 0) & (y > 0)
    x, y = x[keep], y[keep]
    if x.size < 2 or at < x.min() or at > x.max():
        return None
    order = np.argsort(x)
    return float(np.exp(np.interp(np.log(at), np.log(x[order]), np.log(y[order]))))


def guide(ax, curves, key, x0, x1, exponent, label):
    """The line y ~ phi^exponent from x0 to x1 through the median of the curves at x0."""
    at = [interpolate_log(c["volume_fraction"], c[key], x0) for _, c, _ in curves]
    at = [v for v in at if v is not None]
    if not at:
        return
    y0 = float(np.median(at)) * 0.6  # below the data, so that it does not hide it
    xs = np.array([x0, x1])
    ax.plot(xs, y0 * (xs / x0) ** exponent, "k:", lw=1.0)
    ax.annotate(label, (x1, y0 * (x1 / x0) ** exponent), fontsize=8, va="top")


def figure(curves, key, fit_keys, ylabel, path, guides):
    fig, (lin, log) = plt.subplots(1, 2, figsize=(12, 4.6))
    for name, c, summary in curves:
        x = c["volume_fraction"]
        y = c[key]
        label = name
        stopped = summary is not None and not summary.get("completed", False)
        if stopped:
            label += f" (stopped at {100 * summary['final_compression']:.1f} %)"
        (line,) = lin.plot(x, y, lw=1.2, label=label)
        keep = y > 0
        fits = summary.get("fits", {}) if summary else {}
        exponents = [f"{fits[k]['exponent']:.2f}" for k in fit_keys
                     if k in fits and fits[k].get("points", 0) >= 2]
        log_label = name + (": " + ", ".join(exponents) if exponents else "")
        log.loglog(x[keep], y[keep], lw=1.2, color=line.get_color(), label=log_label)
        if stopped:
            for ax in (lin, log):
                ax.plot(x[-1:], y[-1:], "x", color=line.get_color(), ms=8, mew=2)
        # The fitted power laws over their windows (summary.json), where the data are.
        for k in fit_keys:
            f = fits.get(k)
            if not f or f.get("points", 0) < 2:
                continue
            inside = keep & (x >= f["volume_fraction_from"]) & (x <= f["volume_fraction_to"])
            if inside.sum() < 2:
                continue
            xs = np.array([x[inside].min(), x[inside].max()])
            log.loglog(xs, f["prefactor"] * xs ** f["exponent"], "--", lw=1.0,
                       color=line.get_color())
    for x0, x1, b in guides:
        guide(log, curves, key, x0, x1, b, f"phi^{b:g}")
    for ax in (lin, log):
        ax.set_xlabel("volume fraction phi")
        ax.set_ylabel(ylabel)
        ax.grid(True, which="both", alpha=0.3)
    ticks = [0.02, 0.03, 0.05, 0.07, 0.1, 0.15, 0.2, 0.3]
    lo = min(c["volume_fraction"].min() for _, c, _ in curves)
    hi = max(c["volume_fraction"].max() for _, c, _ in curves)
    log.set_xticks([t for t in ticks if lo * 0.9 <= t <= hi * 1.1])
    log.xaxis.set_major_formatter(ticker.FormatStrFormatter("%g"))
    log.xaxis.set_minor_formatter(ticker.NullFormatter())
    lin.legend(fontsize=8)
    log.legend(fontsize=7, title="fitted exponents: 0.05-0.15, above", title_fontsize=7)
    log.set_title("dashed: the fitted power laws over their windows; dotted: the paper's slopes",
                  fontsize=8)
    fig.suptitle(f"{ylabel} against volume fraction ({len(curves)} sample(s))")
    fig.tight_layout()
    # Written beside and renamed, so that a reader (or a refresh killed half-way) never sees
    # a partial image.
    tmp = f"{path}.{os.getpid()}.tmp.png"
    fig.savefig(tmp, dpi=120)
    os.replace(tmp, path)
    plt.close(fig)


def cycles_figure(curves, path):
    """Per run with cycles: load and loaded contact elements against the volume fraction, each
    cycle in its colour (loading solid, unloading dashed), and the energies along the path."""
    runs = [(n, c, s) for n, c, s in curves if "unloading" in c and c["unloading"].max() > 0]
    if not runs:
        return False
    fig, axes = plt.subplots(len(runs), 3, figsize=(15, 4.2 * len(runs)), squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for (name, c, summary), (ax_load, ax_contacts, ax_energy) in zip(runs, axes):
        x = c["volume_fraction"]
        cycle = c["cycle"].astype(int)
        down = c["unloading"] > 0
        for k in np.unique(cycle):
            colour = colours[(k - 1) % len(colours)]
            for branch, style in ((~down, "-"), (down, "--")):
                sel = (cycle == k) & branch
                # Each branch from the row before it, so that the loop is closed.
                idx = np.flatnonzero(sel)
                if idx.size == 0:
                    continue
                if idx[0] > 0:
                    idx = np.concatenate(([idx[0] - 1], idx))
                label = f"cycle {k}" if style == "-" else None
                ax_load.plot(x[idx], c["load"][idx], style, color=colour, lw=1.2, label=label)
                ax_contacts.plot(x[idx], c["active_contact_elements"][idx], style,
                                 color=colour, lw=1.2, label=label)
        for cyc in (summary or {}).get("cycles", []):
            res = cyc.get("residual_compression")
            if res is not None:
                phi = c["volume_fraction"][0] * (1 - c["compression"][0]) / (1 - res)
                ax_load.plot([phi], [0.0], "o", color=colours[(cyc["cycle"] - 1) % len(colours)],
                             ms=5)
        ax_load.axhline(0.0, color="k", lw=0.6)
        ax_load.set_ylabel("load on the moving face / (E length^2)")
        ax_contacts.set_ylabel("loaded contact elements")
        for ax in (ax_load, ax_contacts):
            ax.set_xlabel("volume fraction phi")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
        ax_load.set_title(f"{name}: solid loading, dashed unloading; dots: residual compression",
                          fontsize=9)
        inc = c["increment"]
        ax_energy.plot(inc, c["external_work"], label="external work", lw=1.4)
        ax_energy.plot(inc, c["elastic_energy"] + c["contact_energy"],
                       label="stored (fibres + penalty)", lw=1.2)
        ax_energy.plot(inc, c["friction_dissipation"], label="friction dissipation", lw=1.2)
        if "penalty_work" in c:
            ax_energy.plot(inc, c["penalty_work"], label="penalty raises", lw=1.0)
        ax_energy.plot(inc, c["energy_balance"], label="balance (what is left)", lw=1.0)
        ax_energy.set_xlabel("increment")
        ax_energy.set_ylabel("energy / (E length^3)")
        ax_energy.grid(True, alpha=0.3)
        ax_energy.legend(fontsize=8)
        ax_energy.set_title("energy balance", fontsize=9)
    fig.tight_layout()
    tmp = f"{path}.{os.getpid()}.tmp.png"
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, path)
    plt.close(fig)
    return True


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", required=True, help="folder for load.png and contacts.png")
    p.add_argument("runs", nargs="+", help="folders holding curves.csv")
    a = p.parse_args()
    curves = []
    for folder in a.runs:
        try:
            c = read_curve(folder)
        except FileNotFoundError:
            print(f"plot_compression: no curves.csv in {folder}", file=sys.stderr)
            continue
        if c is None:
            print(f"plot_compression: {folder}/curves.csv has no increment yet", file=sys.stderr)
            continue
        curves.append((os.path.basename(os.path.normpath(folder)), c, read_summary(folder)))
    if not curves:
        print("plot_compression: nothing to plot", file=sys.stderr)
        return 1
    os.makedirs(a.out, exist_ok=True)
    hi = max(c["volume_fraction"].max() for _, c, _ in curves)
    figure(curves, "load", ["load_5_15", "load_above_15"],
           "load on the moving face / (E length^2)", os.path.join(a.out, "load.png"),
           [(0.05, 0.15, 2.0), (0.15, max(hi, 0.16), 4.0)])
    figure(curves, "active_contact_elements", ["contacts_5_15", "contacts_above_15"],
           "loaded contact elements", os.path.join(a.out, "contacts.png"), [(0.05, 0.15, 0.5)])
    written = [os.path.join(a.out, "load.png"), os.path.join(a.out, "contacts.png")]
    if cycles_figure(curves, os.path.join(a.out, "cycles.png")):
        written.append(os.path.join(a.out, "cycles.png"))
    print("plots: " + ", ".join(written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
