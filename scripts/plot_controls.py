#!/usr/bin/python3
"""Draws the paper's Figure 2 and Figure 3 from generated control trajectories.

Reads the files written by trajaug::write_control_plot_files(PREFIX, ...):
  PREFIX.csv           per frame: frame, path_x, path_z, stick_x, stick_z, magnitude,
                       six gait one-hot columns, facing_x, facing_z
  PREFIX.segments.csv  the raw control segments (kind 0 = curve sample, 1..3 = x1..x3),
                       first line "# r1_m MIN MAX r2_m MIN MAX"
  PREFIX.path.csv      the stitched path: s, x, z, segment
and writes PREFIX.figure2.png (a: segments around the origin with the two radius
bands, b: the stitched control path, c: the stick signal over time) and
PREFIX.figure3.png (the trajectory's path coloured by gait: idle blue, walk
green, run red).

Usage: scripts/plot_controls.py PREFIX [--segments N] [--seconds S] [--frames F]
       scripts/plot_controls.py --test-set NAME.csv     (a test set and its NAME.turns.csv -> NAME.png)
"""

import argparse
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Wedge  # noqa: E402

GAIT_COLOURS = {"idle": "tab:blue", "walk": "tab:green", "run": "tab:red"}
CLASS_NAMES = ["idle_forward", "idle_strafe", "walk_forward", "walk_strafe", "run_forward", "run_strafe"]


def read_csv(path):
    try:
        with open(path, "r", encoding="utf-8") as f:
            lines = [line for line in f.read().splitlines() if line and not line.startswith("#")]
    except OSError as e:
        sys.exit(f"{path}: cannot read: {e.strerror}")
    if len(lines) < 2:
        sys.exit(f"{path}: expected a header and at least one row")
    header = lines[0].split(",")
    data = np.array([[float(v) for v in line.split(",")] for line in lines[1:]], dtype=np.float64)
    if data.shape[1] != len(header):
        sys.exit(f"{path}: {data.shape[1]} columns for a header of {len(header)}")
    return {name: data[:, i] for i, name in enumerate(header)}


def read_bands(path):
    with open(path, "r", encoding="utf-8") as f:
        first = f.readline().split()
    if len(first) != 7 or first[0] != "#" or first[1] != "r1_m" or first[4] != "r2_m":
        sys.exit(f"{path}: first line should be '# r1_m MIN MAX r2_m MIN MAX'")
    return (float(first[2]), float(first[3])), (float(first[5]), float(first[6]))


def gait_of(controls):
    onehot = np.stack([controls[name] for name in CLASS_NAMES], axis=1)
    return np.argmax(onehot, axis=1) // 2  # 0 idle, 1 walk, 2 run


def draw_segments(ax, segments, bands, count):
    (r1lo, r1hi), (r2lo, r2hi) = bands
    ax.add_patch(Wedge((0, 0), r1hi, 0, 360, width=r1hi - r1lo, color="tab:orange", alpha=0.15, lw=0,
                       label=f"x2 band r1 in [{r1lo:g}, {r1hi:g}] m"))
    ax.add_patch(Wedge((0, 0), r2hi, 0, 360, width=r2hi - r2lo, color="tab:purple", alpha=0.08, lw=0,
                       label=f"x3 band r2 in [{r2lo:g}, {r2hi:g}] m"))
    for r in (r1lo, r1hi):
        ax.add_patch(plt.Circle((0, 0), r, fill=False, ls="--", lw=0.6, color="tab:orange"))
    for r in (r2lo, r2hi):
        ax.add_patch(plt.Circle((0, 0), r, fill=False, ls=":", lw=0.6, color="tab:purple"))
    seg = segments["segment"].astype(int)
    kind = segments["kind"].astype(int)
    ids = np.unique(seg)[:count]
    cmap = plt.get_cmap("tab10")
    for j, k in enumerate(ids):
        curve = (seg == k) & (kind == 0)
        c = cmap(j % 10)
        ax.plot(segments["x"][curve], segments["z"][curve], lw=1.2, color=c)
        for p, marker in ((2, "o"), (3, "s")):
            m = (seg == k) & (kind == p)
            ax.plot(segments["x"][m], segments["z"][m], marker, ms=4, color=c)
    ax.plot([0], [0], "k+", ms=10, mew=1.5)
    lim = r2hi * 1.1
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_title(f"(a) {len(ids)} control segments (o = x2, s = x3)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.legend(loc="lower left", fontsize=7)


def draw_path(ax, path, max_s):
    keep = path["s"] <= max_s
    x, z, seg = path["x"][keep], path["z"][keep], path["segment"][keep].astype(int)
    pts = np.stack([x, z], axis=1)
    lines = np.stack([pts[:-1], pts[1:]], axis=1)
    lc = LineCollection(lines, cmap="viridis", lw=0.9)
    lc.set_array(seg[:-1].astype(float))
    ax.add_collection(lc)
    joints = np.nonzero(np.diff(seg) != 0)[0] + 1
    ax.plot(x[joints], z[joints], ".", ms=3, color="k", label="joints")
    ax.plot(x[:1], z[:1], "k*", ms=10, label="start")
    ax.autoscale()
    ax.set_aspect("equal")
    ax.set_title(f"(b) stitched control path, {seg.max() + 1} segments, {path['s'][keep][-1]:.0f} m")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.legend(loc="best", fontsize=7)


def gait_spans(ax, t, gait):
    change = np.nonzero(np.diff(gait) != 0)[0] + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [len(gait)]])
    for a, b in zip(starts, ends):
        ax.axvspan(t[a], t[min(b, len(t) - 1)], color=GAIT_COLOURS[("idle", "walk", "run")[gait[a]]], alpha=0.08, lw=0)


def draw_stick(ax, controls, fps, seconds):
    t = controls["frame"] / fps
    keep = t <= seconds
    gait_spans(ax, t[keep], gait_of(controls)[keep])
    ax.plot(t[keep], controls["stick_x"][keep], lw=0.8, label="stick x")
    ax.plot(t[keep], controls["stick_z"][keep], lw=0.8, label="stick z")
    ax.plot(t[keep], controls["magnitude"][keep], lw=1.2, color="k", label="magnitude")
    ax.set_ylim(-1.1, 1.1)
    ax.set_xlim(0, t[keep][-1])
    ax.set_xlabel("time (s); background: idle blue, walk green, run red")
    ax.set_ylabel("stick")
    ax.set_title(f"(c) joystick signal, first {t[keep][-1]:.0f} s")
    ax.legend(loc="upper right", fontsize=7, ncol=3)


def draw_gait_path(ax, controls, frames):
    n = min(frames, len(controls["frame"]))
    x, z = controls["path_x"][:n], controls["path_z"][:n]
    gait = gait_of(controls)[:n]
    pts = np.stack([x, z], axis=1)
    lines = np.stack([pts[:-1], pts[1:]], axis=1)
    colours = [GAIT_COLOURS[("idle", "walk", "run")[g]] for g in gait[:-1]]
    ax.add_collection(LineCollection(lines, colors=colours, lw=1.1))
    # Idle frames stand still on the path: mark where each idle stretch stands.
    # (The short blue lines before them are the speed spring running down.)
    idle = gait == 0
    ends = np.nonzero(idle & ~np.concatenate([idle[1:], [False]]))[0]
    ax.plot(x[ends], z[ends], "o", ms=6, color=GAIT_COLOURS["idle"], alpha=0.8)
    for name, c in GAIT_COLOURS.items():
        ax.plot([], [], color=c, lw=2, label=name)
    ax.plot(x[:1], z[:1], "k*", ms=10, label="start")
    ax.autoscale()
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_title(f"Control trajectory coloured by gait, first {n} frames")
    ax.legend(loc="best", fontsize=8)


def plot_test_set(path, fps):
    """A test set (`trajaug controls --test-set NAME --out NAME.csv`): its
    nominal path by gait and its stick signal, the marked turns (NAME.turns.csv)
    shaded; writes NAME.png."""
    controls = read_csv(path)
    # Seen from above with +Z up, the character's left (+X) is on the left.
    controls["path_x"] = -controls["path_x"]
    stem = path[:-4] if path.endswith(".csv") else path
    turns = []
    try:
        with open(stem + ".turns.csv", encoding="utf-8") as f:
            f.readline()
            for line in f:
                cells = line.rstrip("\n").split(",", 3)
                turns.append((int(cells[1]), int(cells[2]), cells[3]))
    except OSError:
        pass
    fig, axes = plt.subplots(1, 2, figsize=(17, 7), gridspec_kw={"width_ratios": [1, 1.6]})
    draw_gait_path(axes[0], controls, len(controls["frame"]))
    for a, b, _ in turns:
        i = (a + b) // 2
        axes[0].plot(controls["path_x"][i], controls["path_z"][i], "kx", ms=7)
    axes[0].set_title(f"{os.path.basename(stem)}: nominal path by gait (seen from above, left on the left); x = marked turns ({len(turns)})")
    draw_stick(axes[1], controls, fps, len(controls["frame"]) / fps)
    for a, b, _ in turns:
        axes[1].axvspan(a / fps, b / fps, color="k", alpha=0.25, lw=0)
    axes[1].set_title("stick signal; grey bands: marked turns")
    fig.tight_layout()
    fig.savefig(stem + ".png", dpi=110)
    plt.close(fig)
    print(f"wrote {stem}.png")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("prefix", help="PREFIX of --plot-data files, or a test set NAME.csv with --test-set")
    ap.add_argument("--test-set", action="store_true", help="PREFIX is a test set CSV (trajaug controls --test-set)")
    ap.add_argument("--segments", type=int, default=12, help="segments drawn in (a)")
    ap.add_argument("--seconds", type=float, default=120.0, help="time span of (c) and of the path in (b)")
    ap.add_argument("--frames", type=int, default=7200, help="frames drawn in Figure 3")
    ap.add_argument("--fps", type=float, default=60.0)
    args = ap.parse_args()
    if args.test_set:
        plot_test_set(args.prefix, args.fps)
        return

    controls = read_csv(args.prefix + ".csv")
    segments = read_csv(args.prefix + ".segments.csv")
    bands = read_bands(args.prefix + ".segments.csv")
    path = read_csv(args.prefix + ".path.csv")

    fig, axes = plt.subplots(1, 3, figsize=(19, 6), gridspec_kw={"width_ratios": [1, 1, 1.6]})
    draw_segments(axes[0], segments, bands, args.segments)
    draw_path(axes[1], path, max_s=float(path["s"][-1]))
    draw_stick(axes[2], controls, args.fps, args.seconds)
    fig.tight_layout()
    fig.savefig(args.prefix + ".figure2.png", dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(9, 9))
    draw_gait_path(ax, controls, args.frames)
    fig.tight_layout()
    fig.savefig(args.prefix + ".figure3.png", dpi=110)
    plt.close(fig)
    print(f"wrote {args.prefix}.figure2.png and {args.prefix}.figure3.png")


if __name__ == "__main__":
    main()
