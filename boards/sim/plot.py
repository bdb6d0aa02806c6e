#!/usr/bin/env python3
"""Plots of one sidestep-sim run (matplotlib): time series as in the paper's
figures, and the TCP path in 3D and in its main plane with the human capsules
at the closest approach. Usage: plot.py OUT_DIR"""
import csv
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def column(values):
    """A numeric column as floats; a named one (mode, supervisor) as strings."""
    try:
        return np.array([float(v) for v in values])
    except ValueError:
        return np.array(values)


def read_csv(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: column([r[k] for r in rows]) for k in rows[0]} if rows else {}


def capsule_outline(a, b, r, ax, dims, n=24):
    """Draws a capsule's outline projected on two axes."""
    i, j = dims
    d = np.array([b[i] - a[i], b[j] - a[j]])
    length = np.linalg.norm(d)
    u = d / length if length > 1e-9 else np.array([1.0, 0.0])
    v = np.array([-u[1], u[0]])
    t = np.linspace(-np.pi / 2, np.pi / 2, n)
    pa, pb = np.array([a[i], a[j]]), np.array([b[i], b[j]])
    cap_b = [pb + r * (np.cos(x) * u + np.sin(x) * v) for x in t]
    cap_a = [pa + r * (-np.cos(x) * u - np.sin(x) * v) for x in t]
    pts = np.array(cap_b + cap_a + [cap_b[0]])
    ax.fill(pts[:, 0], pts[:, 1], color="tab:orange", alpha=0.35, lw=0)


def main(out):
    tr = read_csv(f"{out}/trace.csv")
    summary = json.load(open(f"{out}/summary.json"))
    caps = read_csv(f"{out}/human_at_closest.csv")
    nom = read_csv(f"{out}/nominal_path.csv")
    t = tr["t_s"]
    ee = np.stack([tr["ee_x_m"], tr["ee_y_m"], tr["ee_z_m"]], axis=1)
    span = ee.max(axis=0) - ee.min(axis=0)
    main_axis = int(np.argmax(span))
    names = "xyz"
    title = f"{summary['scenario']} ({summary['strategy']}, {summary['rate_hz']:.0f} Hz)"

    fig, axs = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    axs[0].plot(t, tr["d_min_m"], label="d_min")
    axs[0].axhline(summary["critical_distance_m"], color="r", ls="--", label="d_cr")
    axs[0].set_ylabel("minimum distance (m)")
    axs[0].set_ylim(min(0.0, tr["d_min_m"].min()) - 0.02, min(1.0, tr["d_min_m"].max()) + 0.05)
    axs[0].legend(loc="upper right")
    axs[1].plot(t, tr["ee_speed_mps"])
    axs[1].set_ylabel("TCP speed (m/s)")
    axs[2].plot(t, ee[:, main_axis], label=f"TCP {names[main_axis]}")
    axs[2].plot(t, [tr[f"goal_{names[main_axis]}_m"][k] for k in range(len(t))], "--", label="goal point")
    axs[2].set_ylabel(f"position {names[main_axis]} (m)")
    axs[2].set_xlabel("time (s)")
    axs[2].legend(loc="best")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(f"{out}/timeseries.png", dpi=110)
    plt.close(fig)

    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot(ee[:, 0], ee[:, 1], ee[:, 2], label="TCP")
    if nom:
        ax.plot(nom["x_m"], nom["y_m"], nom["z_m"], "k--", lw=1, label="nominal path")
    if caps:
        for k in range(len(caps["ax_m"])):
            a = (caps["ax_m"][k], caps["ay_m"][k], caps["az_m"][k])
            b = (caps["bx_m"][k], caps["by_m"][k], caps["bz_m"][k])
            ax.plot([a[0], b[0]], [a[1], b[1]], [a[2], b[2]], color="tab:orange",
                    lw=max(1.0, 60 * caps["radius_m"][k]), alpha=0.6)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(title + ": TCP path, human at closest approach")
    ax.legend(loc="upper left")
    fig.tight_layout()
    fig.savefig(f"{out}/path3d.png", dpi=110)
    plt.close(fig)

    # The plane of the two axes the TCP moves most along.
    dims = tuple(sorted(np.argsort(span)[-2:]))
    fig, ax = plt.subplots(figsize=(7, 6))
    if caps:
        for k in range(len(caps["ax_m"])):
            a = (caps["ax_m"][k], caps["ay_m"][k], caps["az_m"][k])
            b = (caps["bx_m"][k], caps["by_m"][k], caps["bz_m"][k])
            capsule_outline(a, b, caps["radius_m"][k], ax, dims)
    if nom:
        cols = [nom["x_m"], nom["y_m"], nom["z_m"]]
        ax.plot(cols[dims[0]], cols[dims[1]], "k--", lw=1, label="nominal path")
    ax.plot(ee[:, dims[0]], ee[:, dims[1]], label="TCP")
    ax.set_xlabel(f"{names[dims[0]]} (m)")
    ax.set_ylabel(f"{names[dims[1]]} (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title + f": {names[dims[0]]}{names[dims[1]]} plane (human capsules shaded)")
    ax.legend(loc="best")
    fig.tight_layout()
    fig.savefig(f"{out}/path_plane.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main(sys.argv[1])
