#!/usr/bin/env python3
"""Per-iteration time of phase-based MANN training written as a PyTorch Python
loop (gating 130 -> 128 -> 8 experts, three expert layers 420 -> 512 -> 512 ->
320 with ELU and dropout 0.3, L1 + foot-skating + bone-length losses, AdamW,
batch 32), for a same-machine ratio against `trajaug train mann`. Random data
of the paper shapes; not part of the build or the tests.

  MALLOC_MMAP_THRESHOLD_=268435456 MALLOC_TRIM_THRESHOLD_=1073741824 \
  MALLOC_TOP_PAD_=268435456 python3 bench/python/mann_reference_timing.py
"""
import argparse
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

PARENTS = [-1, 0, 1, 2, 3, 4, 1, 6, 7, 8, 1, 10, 11, 12, 13, 12, 15, 16, 17, 12, 19, 20, 21]


class Mann(nn.Module):
    def __init__(self, nx, ng, ny, experts=8, width=512, gate=128, dropout=0.3):
        super().__init__()
        self.g0, self.g1 = nn.Linear(ng, gate), nn.Linear(gate, experts)
        sizes = [nx, width, width, ny]
        self.w = nn.ParameterList(
            nn.Parameter(torch.empty(experts, a, b).uniform_(-a ** -0.5, a ** -0.5)) for a, b in zip(sizes[:-1], sizes[1:]))
        self.b = nn.ParameterList(nn.Parameter(torch.zeros(experts, b)) for b in sizes[1:])
        self.dropout = dropout

    def forward(self, x, g):
        alpha = torch.softmax(self.g1(F.elu(self.g0(g))), 1)
        h = x
        for k, (w, b) in enumerate(zip(self.w, self.b)):
            h = F.dropout(h, self.dropout, self.training)
            h = ((h.unsqueeze(0) @ w + b.unsqueeze(1)) * alpha.t().unsqueeze(2)).sum(0)
            if k + 1 < len(self.w):
                h = F.elu(h)
        return h


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--iters", type=int, default=300)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--width", type=int, default=512)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    nb, nx, ng, ny, B, N = 22, 420, 130, 320, 32, 50000
    X, G, Y = torch.randn(N, nx), torch.randn(N, ng), torch.randn(N, ny)
    ym, ys = torch.zeros(ny), torch.ones(ny)
    lengths = torch.rand(nb)
    parent = torch.tensor(PARENTS[1:])
    net = Mann(nx, ng, ny, width=a.width)
    opt = torch.optim.AdamW(net.parameters(), lr=1e-3, weight_decay=1e-4)
    for i in range(a.iters + 20):
        if i == 20:
            t0 = time.perf_counter()
        idx = torch.randint(0, N, (B,))
        yt = Y[idx]
        yp = net(X[idx], G[idx])
        raw = yp * ys + ym
        pose = raw[:, :12 * nb].view(B, nb, 12)
        pos, vel = pose[..., :3], pose[..., 9:12]
        planted = (yt[:, -2:] > 0).float()
        fs = (vel[:, [4, 8]].pow(2).sum(-1).add(1e-12).sqrt() * planted).sum(1).mean()
        wr = torch.cat([torch.zeros(B, 1, 3), pos], 1)
        bl = ((pos - wr[:, parent]).pow(2).sum(-1).add(1e-12).sqrt() - lengths).abs().mean()
        loss = (yp - yt).abs().mean() + 0.1 * fs + 0.001 * bl
        opt.zero_grad()
        loss.backward()
        opt.step()
    ms = 1e3 * (time.perf_counter() - t0) / a.iters
    print(f"mann width {a.width}, {a.threads} thread(s), batch {B}, torch {torch.__version__}: {ms:.2f} ms/it")


if __name__ == "__main__":
    main()
