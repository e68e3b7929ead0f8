#!/usr/bin/python3
"""Training curves of `trajaug train lmm` (and later trainers): one panel per
loss log, the total loss and every weighted term against the iteration, on a
log scale.

Input: the NET_loss.csv files a training folder holds (columns step, lr, loss,
then one per loss term; each row averages the iterations since the previous).

usage: plot_training.py DIR_OR_CSV [...] --out FIGURE.png
"""
import argparse
import glob
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read_log(path):
    with open(path, encoding="utf-8") as f:
        header = f.readline().strip().split(",")
    if header[:3] != ["step", "lr", "loss"]:
        raise SystemExit(f"{path}: expected the columns step,lr,loss,... found {','.join(header[:3])}")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.size == 0:
        raise SystemExit(f"{path}: no rows")
    if data.shape[1] != len(header):
        raise SystemExit(f"{path}: {data.shape[1]} values per row, the header names {len(header)}")
    return header, data


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("inputs", nargs="+", help="training folders or NET_loss.csv files")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    logs = []
    order = ["decompressor", "stepper", "projector"]  # training order first, others after

    def rank(path):
        name = os.path.basename(path).replace("_loss.csv", "")
        return (order.index(name) if name in order else len(order), name)

    for item in a.inputs:
        logs += sorted(glob.glob(os.path.join(item, "*_loss.csv")), key=rank) if os.path.isdir(item) else [item]
    if not logs:
        raise SystemExit("no *_loss.csv found in " + ", ".join(a.inputs))
    fig, axes = plt.subplots(1, len(logs), figsize=(5.5 * len(logs), 4.2), squeeze=False)
    for ax, path in zip(axes[0], logs):
        header, data = read_log(path)
        step = data[:, 0]
        ax.plot(step, data[:, 2], color="black", linewidth=2.0, label="total")
        cmap = plt.get_cmap("tab20")
        for k, name in enumerate(header[3:]):
            ax.plot(step, data[:, 3 + k], linewidth=0.9, color=cmap(k % 20), label=name)
        ax.set_yscale("log")
        ax.set_xlabel("iteration")
        ax.set_title(os.path.basename(path).replace("_loss.csv", ""))
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6, ncol=2)
    axes[0][0].set_ylabel("weighted loss")
    fig.tight_layout()
    tmp = a.out + ".tmp.png"
    fig.savefig(tmp, dpi=120)
    os.replace(tmp, a.out)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
