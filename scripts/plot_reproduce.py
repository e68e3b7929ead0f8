#!/usr/bin/python3
"""The figures of `trajaug reproduce OUT`, drawn from the files it wrote.

  OUT/figures/coverage.png        Figure 5: the 1 s future root paths and the
                                  direction density of Original, Manual, TrajAug
                                  (scripts/plot_coverage.py)
  OUT/figures/test_sets.png       the test control sets: nominal path coloured
                                  by gait, the marked turns as dots
  OUT/figures/eval_SET.png        per test set, the root path every controller
                                  took, per training dataset (first seed)
  OUT/figures/loss_DATASET_seedS.png
                                  the training curves of the MANN and LMM
                                  networks (scripts/plot_training.py)
  OUT/figures/budget.png          the learning curve: FS and R of each trained
                                  controller after each fraction of its budget,
                                  per dataset (mean over the test sets; bars:
                                  the std over seeds)

usage: plot_reproduce.py OUT
"""
import csv
import glob
import json
import os
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
DATASETS = [("original", "Original"), ("manual", "Manual"), ("trajaug", "TrajAug")]
CLASS_COLUMNS = ["idle_forward", "idle_strafe", "walk_forward", "walk_strafe", "run_forward", "run_strafe"]
GAIT_COLOURS = ["tab:blue", "tab:blue", "tab:green", "tab:green", "tab:red", "tab:red"]


def run(cmd):
    print("plot_reproduce:", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True)


def read_csv(path):
    with open(path, encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise SystemExit(f"{path}: no rows")
    return rows


def coverage(out, figs):
    args = [sys.executable, os.path.join(HERE, "plot_coverage.py")]
    for key, label in DATASETS:
        paths = os.path.join(out, "coverage", key + ".coverage_paths.csv")
        density = os.path.join(out, "coverage", key + ".coverage_density.csv")
        if not os.path.exists(paths):
            raise SystemExit(f"{paths}: missing (run trajaug reproduce first)")
        args += ["--dataset", label, paths, density]
    run(args + ["--max-paths", "2000", "--out", os.path.join(figs, "coverage.png")])


def test_sets(out, figs, table):
    files = [os.path.join(out, "test_sets", name + ".csv") for name in table["test_sets"]]
    for f in files:
        if not os.path.exists(f):
            raise SystemExit(f"{f}: missing (run trajaug reproduce first)")
    fig, axes = plt.subplots(1, len(files), figsize=(5 * len(files), 5), squeeze=False)
    for ax, path in zip(axes[0], files):
        rows = read_csv(path)
        x = np.array([float(r["path_x"]) for r in rows])
        z = np.array([float(r["path_z"]) for r in rows])
        cls = np.array([max(range(6), key=lambda k: float(r[CLASS_COLUMNS[k]])) for r in rows])
        for k in range(6):
            m = cls == k
            if m.any():
                ax.scatter(-x[m], z[m], s=1, c=GAIT_COLOURS[k], label=CLASS_COLUMNS[k])
        turns = path[:-4] + ".turns.csv"
        if os.path.exists(turns):
            with open(turns, encoding="utf-8") as f:
                for t in csv.DictReader(f):
                    i = (int(t["start"]) + int(t["end"])) // 2
                    ax.plot(-x[i], z[i], "ko", ms=4)
        ax.set_title(os.path.basename(path)[:-4] + f" ({len(rows)} frames)")
        ax.set_aspect("equal")
        ax.legend(markerscale=6, fontsize=7, loc="best")
    fig.suptitle("Test control sets: nominal path by gait (blue idle, green walk, red run); dots: marked turns")
    fig.tight_layout()
    fig.savefig(os.path.join(figs, "test_sets.png"), dpi=110)
    plt.close(fig)


def eval_paths(out, figs, table):
    # OUT/eval/DATASET.CONTROLLER.seedS.SET.path.csv of the runs in table1.json
    # (a run without a score has no path; files of earlier configs are ignored).
    runs = {}
    for r in table["runs"]:
        if not r["ok"] or r.get("budget", 1.0) != 1.0:
            continue
        test_set = r["score"]["test_set"]
        key = r["dataset"].lower()
        f = os.path.join(out, "eval", f"{key}.{r['controller']}.seed{r['seed']}.{test_set}.path.csv")
        if os.path.exists(f):
            runs.setdefault(test_set, {}).setdefault(r["controller"], {}).setdefault(key, {})[int(r["seed"])] = f
    if not runs:
        raise SystemExit(f"{out}/eval: no evaluated paths")
    for test_set, by_controller in sorted(runs.items()):
        nominal = os.path.join(out, "test_sets", test_set + ".csv")
        controllers = sorted(by_controller)
        fig, axes = plt.subplots(1, len(controllers), figsize=(6 * len(controllers), 6), squeeze=False)
        for ax, c in zip(axes[0], controllers):
            if os.path.exists(nominal):
                rows = read_csv(nominal)
                ax.plot([-float(r["path_x"]) for r in rows], [float(r["path_z"]) for r in rows], "k--", lw=0.8,
                        label="stick x speed (nominal)")
            for key, label in DATASETS:
                seeds = by_controller[c].get(key)
                if not seeds:
                    continue
                rows = read_csv(seeds[min(seeds)])
                ax.plot([-float(r["x"]) for r in rows], [float(r["z"]) for r in rows], lw=1.2, label=label)
            ax.set_title(f"{c} on '{test_set}'")
            ax.set_aspect("equal")
            ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(figs, f"eval_{test_set}.png"), dpi=110)
        plt.close(fig)


def losses(out, figs):
    for key, _ in DATASETS:
        for seed_dir in sorted(glob.glob(os.path.join(out, "models", key, "seed*"))):
            # The full budget's folders (lmm_p25 and mann/p25 are learning-curve snapshots).
            logs = sorted(f for f in glob.glob(os.path.join(seed_dir, "*", "*_loss.csv"))
                          if "_p" not in os.path.basename(os.path.dirname(f)))
            if logs:
                name = f"loss_{key}_{os.path.basename(seed_dir)}.png"
                run([sys.executable, os.path.join(HERE, "plot_training.py")] + logs + ["--out", os.path.join(figs, name)])


def budget_curves(out, figs, table):
    fractions = table.get("budget_fractions", [1.0])
    controllers = [c for c in table["controllers"] if c != "mm"]
    if len(fractions) < 2 or not controllers:
        return
    fig, axes = plt.subplots(2, len(controllers), figsize=(6 * len(controllers), 8), squeeze=False)
    for col, c in enumerate(controllers):
        for _, label in DATASETS:
            if label not in table["datasets"]:
                continue
            fs_mean, fs_std, r_mean, r_std = [], [], [], []
            for b in fractions:
                # Per seed: the mean over the test sets with a score.
                fs_seed, r_seed = {}, {}
                for r in table["runs"]:
                    if (r["ok"] and r["controller"] == c and r["dataset"] == label and r.get("budget", 1.0) == b):
                        fs_seed.setdefault(r["seed"], []).append(r["score"]["foot_skating_m_per_frame_30hz"])
                        rd = r["score"]["responsiveness_s"]
                        if rd is not None:
                            r_seed.setdefault(r["seed"], []).append(rd)
                fs = [np.mean(v) for v in fs_seed.values()]
                rs = [np.mean(v) for v in r_seed.values()]
                fs_mean.append(np.mean(fs) if fs else np.nan)
                fs_std.append(np.std(fs, ddof=1) if len(fs) > 1 else 0.0)
                r_mean.append(np.mean(rs) if rs else np.nan)
                r_std.append(np.std(rs, ddof=1) if len(rs) > 1 else 0.0)
            x = [100.0 * b for b in fractions]
            axes[0][col].errorbar(x, fs_mean, yerr=fs_std, marker="o", capsize=3, label=label)
            axes[1][col].errorbar(x, r_mean, yerr=r_std, marker="o", capsize=3, label=label)
        axes[0][col].set_title(f"{c}: foot skating (m/frame at 30 Hz)")
        axes[1][col].set_title(f"{c}: responsiveness (s)")
        for row in range(2):
            axes[row][col].set_xlabel("% of the training budget")
            axes[row][col].set_xticks([100.0 * b for b in fractions])
            axes[row][col].legend(fontsize=8)
    fig.suptitle(f"Learning curves, mean over the test sets; bars: std over seeds {table['seeds']}")
    fig.tight_layout()
    fig.savefig(os.path.join(figs, "budget.png"), dpi=110)
    plt.close(fig)


def main():
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    out = sys.argv[1]
    figs = os.path.join(out, "figures")
    os.makedirs(figs, exist_ok=True)
    table_path = os.path.join(out, "table1.json")
    if not os.path.exists(table_path):
        raise SystemExit(f"{table_path}: missing (run trajaug reproduce first)")
    with open(table_path, encoding="utf-8") as f:
        table = json.load(f)
    coverage(out, figs)
    test_sets(out, figs, table)
    eval_paths(out, figs, table)
    losses(out, figs)
    budget_curves(out, figs, table)
    print(f"plot_reproduce: figures in {figs}")


if __name__ == "__main__":
    main()
