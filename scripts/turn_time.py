#!/usr/bin/python3
"""Time to turn: a threshold-crossing companion to responsiveness (Eq. 6).

Eq. 6 (eval/responsiveness.h) is the delay between the apex of the stick's
angular rate and the apex of the character's: it depends on the *shape* of
the character's turn (an early peak scores well even when the turn as a whole
is slow). This script measures, from the files `reproduce` writes, the seconds
from the start of each marked turn (OUT/test_sets/SET.turns.csv) until the
character's direction of travel (its root's ground displacement over +-0.1 s,
OUT/eval/D.C.seedS.SET.path.csv) is more than ANGLE degrees away from its
direction just before the turn, averaged over the turns that get there within
3 s, then over seeds.

  /usr/bin/python3 scripts/turn_time.py OUT [SET ...] [--angle 60] [--fps 60]

Prints one line per controller x dataset: the mean over seeds, each seed's
mean, and the turns that never reach the angle. Standard library only.
"""
import argparse
import csv
import math
import os
import statistics
import sys


def read_path(path):
    with open(path, newline="") as f:
        return [(float(r["x"]), float(r["z"])) for r in csv.DictReader(f)]


def read_turns(path):
    with open(path, newline="") as f:
        return [int(r["start"]) for r in csv.DictReader(f)]


def time_to_turn(points, start, angle_rad, fps, half_window, max_s=3.0):
    def heading(f):
        a = points[max(0, f - half_window)]
        b = points[min(len(points) - 1, f + half_window)]
        return math.atan2(b[0] - a[0], b[1] - a[1])

    if start - half_window < 0 or start >= len(points):
        return None
    before = heading(start - half_window)
    for f in range(start, min(len(points) - half_window, start + int(max_s * fps))):
        turned = abs((heading(f) - before + math.pi) % (2 * math.pi) - math.pi)
        if turned > angle_rad:
            return (f - start) / fps
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out", help="a reproduce folder (OUT)")
    ap.add_argument("sets", nargs="*", default=["walk", "strafe", "run"])
    ap.add_argument("--angle", type=float, default=60.0, help="degrees of turn (default 60)")
    ap.add_argument("--fps", type=float, default=60.0, help="rate of the path files (default 60)")
    a = ap.parse_args()
    half = max(1, round(0.1 * a.fps))
    for tset in a.sets:
        turns_file = os.path.join(a.out, "test_sets", tset + ".turns.csv")
        if not os.path.exists(turns_file):
            sys.exit(f"turn_time: no {turns_file} (run `trajaug reproduce` first)")
        starts = read_turns(turns_file)
        print(f"{tset}: {len(starts)} turns, time until the direction of travel has turned {a.angle:g} deg")
        for controller in ("mann", "lmm", "mm"):
            for dataset in ("original", "manual", "trajaug"):
                per_seed, missed = [], 0
                for seed in range(1, 100):
                    p = os.path.join(a.out, "eval", f"{dataset}.{controller}.seed{seed}.{tset}.path.csv")
                    if not os.path.exists(p):
                        break
                    points = read_path(p)
                    times = [time_to_turn(points, s, math.radians(a.angle), a.fps, half) for s in starts]
                    reached = [t for t in times if t is not None]
                    missed += len(times) - len(reached)
                    if reached:
                        per_seed.append(statistics.mean(reached))
                if not per_seed:
                    continue
                seeds = ", ".join(f"{t:.3f}" for t in per_seed)
                print(f"  {controller:4s} {dataset:8s} {statistics.mean(per_seed):.3f} s  (seeds: {seeds}; "
                      f"turns never reaching it: {missed})")


if __name__ == "__main__":
    main()
