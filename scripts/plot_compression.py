#!/usr/bin/python3
"""Plots of compression runs (tangle's examples/compress_sample): load on the moving face and
active contact elements against the volume fraction, natural and log-log, every sample on one
figure. Writes OUT/load.png and OUT/contacts.png.

Usage: /usr/bin/python3 scripts/plot_compression.py --out OUT RUN_FOLDER [RUN_FOLDER ...]
(each RUN_FOLDER holds a curves.csv). Needs Debian's python3-matplotlib and python3-numpy.
"""
import argparse
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read_curve(folder):
    path = os.path.join(folder, "curves.csv")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return None
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def slope_guide(ax, x0, x1, y0, exponent, label):
    xs = np.array([x0, x1])
    ax.plot(xs, y0 * (xs / x0) ** exponent, "k--", lw=0.8)
    ax.annotate(label, (x1, y0 * (x1 / x0) ** exponent), fontsize=8)


def figure(curves, key, ylabel, path, guides):
    fig, (lin, log) = plt.subplots(1, 2, figsize=(11, 4.2))
    for name, c in curves:
        x = c["volume_fraction"]
        y = c[key]
        lin.plot(x, y, lw=1.2, label=name)
        keep = y > 0
        log.loglog(x[keep], y[keep], lw=1.2, label=name)
    for ax in (lin, log):
        ax.set_xlabel("volume fraction")
        ax.set_ylabel(ylabel)
        ax.grid(True, which="both", alpha=0.3)
    positive = [c[key][c[key] > 0] for _, c in curves]
    positive = [p for p in positive if p.size]
    if positive:
        y_ref = float(np.median(np.concatenate(positive)))
        for x0, x1, b in guides:
            slope_guide(log, x0, x1, y_ref, b, f"slope {b:g}")
    lin.legend(fontsize=8)
    fig.suptitle(f"{ylabel} against volume fraction ({len(curves)} sample(s))")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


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
        curves.append((os.path.basename(os.path.normpath(folder)), c))
    if not curves:
        print("plot_compression: nothing to plot", file=sys.stderr)
        return 1
    os.makedirs(a.out, exist_ok=True)
    figure(curves, "load", "load on the moving face", os.path.join(a.out, "load.png"),
           [(0.05, 0.15, 2.0), (0.15, 0.3, 4.0)])
    figure(curves, "active_contact_elements", "active contact elements",
           os.path.join(a.out, "contacts.png"), [(0.05, 0.15, 0.5)])
    print(f"plots: {os.path.join(a.out, 'load.png')}, {os.path.join(a.out, 'contacts.png')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
