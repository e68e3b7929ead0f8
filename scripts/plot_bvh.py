#!/usr/bin/python3
"""Draws stick figures of a BVH take (side and top views) to a PNG, for looking at motion.

usage: plot_bvh.py FILE.bvh --start S --count N --step K --out OUT.png
"""
import argparse
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read_bvh(path):
    with open(path, encoding="utf-8-sig") as f:
        tokens = f.read().split()
    i = 0
    names, parents, offsets, channels = [], [], [], []
    stack = []
    while tokens[i] != "MOTION":
        t = tokens[i]
        if t in ("ROOT", "JOINT"):
            names.append(tokens[i + 1])
            parents.append(stack[-1] if stack else -1)
            i += 2
        elif t == "End":
            names.append(None)
            parents.append(stack[-1])
            channels.append([])
            i += 2
        elif t == "{":
            stack.append(len(names) - 1)
            i += 1
        elif t == "}":
            stack.pop()
            i += 1
        elif t == "OFFSET":
            offsets.append([float(x) for x in tokens[i + 1:i + 4]])
            i += 4
        elif t == "CHANNELS":
            n = int(tokens[i + 1])
            channels.append(tokens[i + 2:i + 2 + n])
            i += 2 + n
        else:
            i += 1
    frames = int(tokens[i + 2])
    values = np.array([float(x) for x in tokens[i + 6:]]).reshape(frames, -1)
    return names, parents, np.array(offsets), channels, values


def rot(axis, deg):
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    if axis == "X":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "Y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def fk(names, parents, offsets, channels, row):
    n = len(names)
    pos = np.zeros((n, 3))
    R = [None] * n
    col = 0
    for j in range(n):
        local_p = offsets[j].copy()
        local_r = np.eye(3)
        for ch in channels[j]:
            v = row[col]
            col += 1
            if ch.endswith("position"):
                local_p["XYZ".index(ch[0])] = v
            else:
                local_r = local_r @ rot(ch[0], v)
        if parents[j] < 0:
            pos[j], R[j] = local_p, local_r
        else:
            p = parents[j]
            pos[j] = pos[p] + R[p] @ local_p
            R[j] = R[p] @ local_r
    return pos


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("bvh")
    ap.add_argument("--start", type=int, default=0)
    ap.add_argument("--count", type=int, default=8)
    ap.add_argument("--step", type=int, default=4)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    names, parents, offsets, channels, values = read_bvh(a.bvh)
    fig, (side, top) = plt.subplots(1, 2, figsize=(14, 5))
    # The side view looks across the direction the root travels over the frames.
    last = min(len(values) - 1, a.start + a.step * (a.count - 1))
    travel = fk(names, parents, offsets, channels, values[last])[0] - fk(names, parents, offsets, channels, values[a.start])[0]
    travel[1] = 0.0
    along = travel / np.linalg.norm(travel) if np.linalg.norm(travel) > 1e-6 else np.array([0.0, 0.0, 1.0])
    for k in range(a.count):
        f = a.start + k * a.step
        if f >= len(values):
            break
        p = fk(names, parents, offsets, channels, values[f]) * 0.01
        colour = plt.cm.viridis(k / max(1, a.count - 1))
        for j, par in enumerate(parents):
            if par >= 0:
                side.plot([p[par] @ along, p[j] @ along], [p[par, 1], p[j, 1]], color=colour, lw=1.5)
                top.plot([p[par, 0], p[j, 0]], [p[par, 2], p[j, 2]], color=colour, lw=1.5)
    side.axhline(0, color="k", lw=0.5)
    side.set_title(f"side (along travel, y) frames {a.start}..{a.start + a.step * (a.count - 1)}")
    top.set_title("top (x, z)")
    for ax in (side, top):
        ax.set_aspect("equal")
    fig.tight_layout()
    fig.savefig(a.out, dpi=90)


if __name__ == "__main__":
    main()
