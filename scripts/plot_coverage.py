#!/usr/bin/python3
"""Figure 5 of the paper: the sampled 1 s future root paths of several datasets,
side by side, each in the character's frame (the character at the origin, facing
up), with the direction density below and the coverage std in the title.

Input per dataset: the two CSV files written by eval/coverage.h
(write_coverage_paths_csv: sample,step,x,z; write_coverage_density_csv:
bin,angle_deg,count,density). Local x is the character's left, z its forward;
seen from above with forward up, the left is drawn on the left (screen x = -x).

usage: plot_coverage.py --dataset LABEL PATHS.csv DENSITY.csv [--dataset ...]
                        --out FIGURE.png [--max-paths N] [--extent METRES]
"""
import argparse
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402


def read_paths(path):
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.shape[1] != 4:
        raise SystemExit(f"{path}: expected 4 columns (sample,step,x,z), found {data.shape[1]}")
    samples = int(data[:, 0].max()) + 1
    steps = int(data[:, 1].max()) + 1
    if samples * steps != data.shape[0]:
        raise SystemExit(f"{path}: {data.shape[0]} rows are not {samples} samples x {steps} steps")
    return data[:, 2:4].reshape(samples, steps, 2)


def read_density(path):
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.shape[1] != 4:
        raise SystemExit(f"{path}: expected 4 columns (bin,angle_deg,count,density), found {data.shape[1]}")
    return data[:, 1], data[:, 2].astype(int), data[:, 3]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", nargs=3, action="append", metavar=("LABEL", "PATHS", "DENSITY"), required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--max-paths", type=int, default=0, help="draw at most N paths per dataset (0: all)")
    ap.add_argument("--extent", type=float, default=0.0, help="half-width of the path plots in metres (0: fit)")
    args = ap.parse_args()

    loaded = []
    for label, paths_csv, density_csv in args.dataset:
        paths = read_paths(paths_csv)
        angles, counts, density = read_density(density_csv)
        std = float(np.sqrt(np.mean((density - 1.0) ** 2)))  # population std of the mean-1 density
        loaded.append((label, paths, angles, counts, density, std))

    extent = args.extent
    if extent <= 0.0:
        extent = max(float(np.abs(p).max()) for _, p, *_ in loaded) * 1.05
        extent = max(extent, 0.5)

    n = len(loaded)
    fig = plt.figure(figsize=(4.2 * n, 8.4))
    for i, (label, paths, angles, counts, density, std) in enumerate(loaded):
        ax = fig.add_subplot(2, n, i + 1)
        shown = paths
        if args.max_paths > 0 and len(paths) > args.max_paths:
            shown = paths[: args.max_paths]
        segments = np.stack([-shown[:, :, 0], shown[:, :, 1]], axis=-1)  # screen x = -local x (left on the left)
        ax.add_collection(LineCollection(segments, colors="tab:blue", linewidths=0.4, alpha=0.08))
        ends = segments[:, -1, :]
        ax.scatter(ends[:, 0], ends[:, 1], s=0.5, color="tab:blue", alpha=0.25, linewidths=0)
        ax.add_patch(plt.Circle((0.0, 0.0), 0.06 * extent, color="gold", ec="black", lw=0.8, zorder=3))
        ax.annotate("", xy=(0.0, 0.16 * extent), xytext=(0.0, 0.0),
                    arrowprops=dict(arrowstyle="->", color="black", lw=1.0), zorder=4)
        ax.set_xlim(-extent, extent)
        ax.set_ylim(-extent, extent)
        ax.set_aspect("equal")
        ax.set_xlabel("left / right (m)")
        ax.set_ylabel("back / forward (m)")
        skipped = len(paths) - int(counts.sum())
        ax.set_title(f"{label}\nstd = {std:.3f}  ({counts.sum()} used, {skipped} standing)", fontsize=10)
        ax.grid(True, lw=0.3, alpha=0.5)

        pax = fig.add_subplot(2, n, n + i + 1, projection="polar")
        pax.set_theta_zero_location("N")  # ahead is up
        pax.set_theta_direction(1)        # counter-clockwise: +angle (left) drawn on the left
        width = 2.0 * math.pi / len(density)
        pax.bar(np.radians(angles), density, width=width, color="tab:orange", alpha=0.8, edgecolor="black", lw=0.3)
        pax.plot(np.linspace(0, 2 * math.pi, 200), np.ones(200), color="black", lw=0.6, ls="--")  # uniform = 1
        pax.set_title("direction density (mean 1; dashed = uniform)", fontsize=9)

    fig.suptitle("Trajectory coverage: root positions over the next 1 s, character frame (Figure 5)")
    fig.tight_layout()
    fig.savefig(args.out, dpi=130)
    print(f"plot_coverage: wrote {args.out}")


if __name__ == "__main__":
    main()
