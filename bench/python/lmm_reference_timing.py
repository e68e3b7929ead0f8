#!/usr/bin/env python3
"""Per-iteration time of LMM training written the way the public Python
reference trains (PyTorch ops from Python, batch 32), for a same-machine ratio
against `trajaug train lmm`. Not part of the build or the tests.

The networks have the `paper` preset's shapes (compressor 5 hidden ELU,
decompressor 3 hidden, stepper 4 hidden, projector 6 hidden, all 512 wide) or,
with --preset holden, the shipped reference nets' (1, 2, 4 hidden) and the
compressor of the script that trained them (3 hidden). Data are
random with the reference database's shape (23 bones, 27 features, 32 latent);
timing does not depend on the values.

  MALLOC_MMAP_THRESHOLD_=268435456 MALLOC_TRIM_THRESHOLD_=1073741824 \
  MALLOC_TOP_PAD_=268435456 python3 bench/python/lmm_reference_timing.py --preset paper
"""
import argparse
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

PARENTS = [-1, 0, 1, 2, 3, 4, 1, 6, 7, 8, 1, 10, 11, 12, 13, 12, 15, 16, 17, 12, 19, 20, 21]


def mlp(sizes, act):
    layers = nn.ModuleList(nn.Linear(a, b) for a, b in zip(sizes[:-1], sizes[1:]))

    class Net(nn.Module):
        def __init__(self):
            super().__init__()
            self.layers = layers

        def forward(self, x):
            for i, l in enumerate(self.layers):
                x = l(x)
                if i + 1 < len(self.layers):
                    x = act(x)
            return x

    return Net()


def unit(v):
    return v / torch.sqrt((v * v).sum(-1, keepdim=True) + 1e-12)


def xfm_from_txy(txy):
    a, b = txy[..., 0], txy[..., 1]
    c2 = unit(torch.cross(a, b, dim=-1))
    c1 = unit(torch.cross(c2, a, dim=-1))
    return torch.stack([unit(a), c1, c2], dim=-1)


def fk(xfm, pos, vel, ang, rvel, rang):
    X, P, V, A = [None], [None], [None], [None]
    for j in range(1, len(PARENTS)):
        p = PARENTS[j]
        lx, lp, lv, la = xfm[:, j - 1], pos[:, j - 1], vel[:, j - 1], ang[:, j - 1]
        if p == 0:
            X.append(lx); P.append(lp); V.append(rvel + lv + torch.cross(rang, lp, dim=-1)); A.append(la + rang)
        else:
            rp = (X[p] @ lp[..., None])[..., 0]
            X.append(X[p] @ lx); P.append(rp + P[p])
            V.append(V[p] + (X[p] @ lv[..., None])[..., 0] + torch.cross(A[p], rp, dim=-1))
            A.append((X[p] @ la[..., None])[..., 0] + A[p])
    return [torch.stack(t[1:], 1) for t in (X, P, V, A)]


def timed(step, params, iters):
    opt = torch.optim.AdamW(params, lr=1e-3, amsgrad=True, weight_decay=0.001)
    for i in range(iters + 20):
        if i == 20:
            t0 = time.perf_counter()
        opt.zero_grad()
        step().backward()
        opt.step()
    return 1e3 * (time.perf_counter() - t0) / iters


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--preset", default="paper", choices=["paper", "holden"])
    ap.add_argument("--iters", type=int, default=200)
    ap.add_argument("--frames", type=int, default=50000)
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    hidden = {"paper": (5, 3, 4, 6), "holden": (3, 1, 2, 4)}[a.preset]
    nb, nf, nl, B, dt = 22, 27, 32, 32, 1 / 60
    din, dout = nb * 30 + 8, nb * 15 + 8
    rng = np.random.default_rng(0)
    Y = torch.as_tensor(rng.standard_normal((a.frames, din + 9 * nb), dtype=np.float32))
    X = torch.as_tensor(rng.standard_normal((a.frames, nf), dtype=np.float32))
    Z = torch.as_tensor(rng.standard_normal((a.frames, nl), dtype=np.float32))
    comp = mlp([din] + [512] * hidden[0] + [nl], F.elu)
    deco = mlp([nf + nl] + [512] * hidden[1] + [dout], F.relu)

    def deco_step():
        idx = torch.randint(0, a.frames - 1, (B,))
        idx = torch.stack([idx, idx + 1], 1).reshape(-1)
        Yb, Xb = Y[idx], X[idx]
        z = comp(Yb[:, :din])
        out = deco(torch.cat([Xb, z], -1))
        N = 2 * B
        lpos = out[:, :3 * nb].reshape(N, nb, 3); ltxy = out[:, 3 * nb:9 * nb].reshape(N, nb, 3, 2)
        lvel = out[:, 9 * nb:12 * nb].reshape(N, nb, 3); lang = out[:, 12 * nb:15 * nb].reshape(N, nb, 3)
        rvel, rang, con = out[:, 15 * nb:15 * nb + 3], out[:, 15 * nb + 3:15 * nb + 6], out[:, 15 * nb + 6:]
        g = Yb[:, :din]
        gx = Yb[:, din:].reshape(N, nb, 3, 3)
        cx, cp, cv, ca = fk(xfm_from_txy(ltxy), lpos, lvel, lang, g[:, -8:-5], g[:, -5:-2])
        fd = lambda t: (t.reshape(B, 2, -1)[:, 1] - t.reshape(B, 2, -1)[:, 0]) / dt
        l1 = lambda u, v: (u - v).abs().mean()
        gl = lambda o, n, s: g[:, o:o + n].reshape(N, *s)
        terms = [75 * l1(gl(0, 3 * nb, (nb, 3)), lpos), 10 * l1(gl(3 * nb, 6 * nb, (nb, 3, 2)), ltxy),
                 10 * l1(gl(9 * nb, 3 * nb, (nb, 3)), lvel), 1.25 * l1(gl(12 * nb, 3 * nb, (nb, 3)), lang),
                 2 * l1(g[:, -8:-5], rvel), 2 * l1(g[:, -5:-2], rang), 2 * l1(g[:, -2:], con),
                 15 * l1(gl(15 * nb, 3 * nb, (nb, 3)), cp), 5 * l1(gx, cx),
                 2 * l1(gl(24 * nb, 3 * nb, (nb, 3)), cv), 0.75 * l1(gl(27 * nb, 3 * nb, (nb, 3)), ca),
                 10 * l1(fd(gl(0, 3 * nb, (nb, 3))), fd(lpos)), 1.75 * l1(fd(gl(3 * nb, 6 * nb, (nb, 3, 2))), fd(ltxy)),
                 2 * l1(fd(gl(15 * nb, 3 * nb, (nb, 3))), fd(cp)), 0.75 * l1(fd(gx), fd(cx)),
                 0.1 * z.abs().mean(), 0.1 * (z * z).mean(), 0.01 * fd(z).abs().mean()]
        return sum(terms)

    step = mlp([nf + nl] + [512] * hidden[2] + [nf + nl], F.relu)

    def stepper_step():
        idx = torch.randint(0, a.frames - 20, (B,))[:, None] + torch.arange(20)[None]
        xg, zg = X[idx], Z[idx]
        s = [torch.cat([xg[:, 0], zg[:, 0]], -1)]
        for _ in range(19):
            s.append(s[-1] + dt * step(s[-1]))
        t = torch.stack(s, 1)
        fd = lambda u: (u[:, 1:] - u[:, :-1]) / dt
        l1 = lambda u, v: (u - v).abs().mean()
        xt, zt = t[..., :nf], t[..., nf:]
        return 2 * l1(xg, xt) + 15 * l1(zg, zt) + 0.2 * l1(fd(xg), fd(xt)) + 1.5 * l1(fd(zg), fd(zt))

    proj = mlp([nf] + [512] * hidden[3] + [nf + nl], F.relu)

    def projector_step():
        # The reference queries a BallTree per batch; here the neighbour search
        # is left out and only the network's part is timed.
        s = torch.randint(0, a.frames, (B,))
        xh = X[s] + torch.rand(B, 1) * torch.randn(B, nf)
        out = proj(xh)
        xt, zt = out[:, :nf], out[:, nf:]
        dg = torch.sqrt(((xh - X[s]) ** 2).sum(-1))
        dtil = torch.sqrt(((xh - xt) ** 2).sum(-1) + 1e-12)
        return (X[s] - xt).abs().mean() + 9 * (Z[s] - zt).abs().mean() + 0.2 * (dg - dtil).abs().mean()

    print(f"preset {a.preset}, {a.threads} thread(s), batch {B}, torch {torch.__version__}")
    print(f"decompressor+compressor {timed(deco_step, list(comp.parameters()) + list(deco.parameters()), a.iters):.2f} ms/it")
    print(f"stepper                 {timed(stepper_step, list(step.parameters()), a.iters // 2):.2f} ms/it")
    print(f"projector (no search)   {timed(projector_step, list(proj.parameters()), a.iters):.2f} ms/it")


if __name__ == "__main__":
    main()
