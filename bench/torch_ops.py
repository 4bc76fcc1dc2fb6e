#!/usr/bin/env python3
"""The PyTorch peer of auface-bench's face ops: the same math (shape assembly Eq. 3/5/6,
rigid transform + weak perspective Eq. 11, landmark loss Eq. 14, area-weighted vertex
normals, albedo (Eq. 2) + 9-coefficient SH shading with a fixed upstream colour gradient,
forward + backward through autograd) on the CPU, timed the same way (warm-up, then the
median of --reps runs).

Run by `auface-bench --torch` (or by hand): /usr/bin/python3 bench/torch_ops.py --model M.h5
--batch 8 --json out.json. Needs Debian's python3-torch, python3-h5py, python3-numpy.
"""
import argparse, json, statistics, sys, time

try:
    import h5py
    import numpy as np
    import torch
except ImportError as e:  # the message names the package to install
    print(f"torch_ops.py: {e}: apt-get install python3-torch python3-h5py python3-numpy", file=sys.stderr)
    sys.exit(3)


def rotation(pose):
    p, y, r = pose[:, 0], pose[:, 1], pose[:, 2]
    one, zero = torch.ones_like(p), torch.zeros_like(p)
    rx = torch.stack([one, zero, zero, zero, p.cos(), -p.sin(), zero, p.sin(), p.cos()], 1).view(-1, 3, 3)
    ry = torch.stack([y.cos(), zero, y.sin(), zero, one, zero, -y.sin(), zero, y.cos()], 1).view(-1, 3, 3)
    rz = torch.stack([r.cos(), -r.sin(), zero, r.sin(), r.cos(), zero, zero, zero, one], 1).view(-1, 3, 3)
    return rz @ rx @ ry


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", required=True)
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--reps", type=int, default=10)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    f = h5py.File(a.model, "r")
    mean = torch.tensor(f["shape/mean"][:])                       # [V,3]
    bid = torch.tensor(f["shape/identity/basis"][:])              # [N,V,3]
    bexp = torch.tensor(f["shape/expression/basis"][:])           # [M,V,3]
    masks = torch.tensor(f["au/masks"][:])                        # [K,V]
    lm = torch.tensor(f["landmarks/ibug68"][:].astype(np.int64))  # [68]
    B, (N, V, _), M, K = a.batch, bid.shape, bexp.shape[0], masks.shape[0]
    g = torch.Generator().manual_seed(1)
    beta = torch.randn(B, N, generator=g, requires_grad=True)
    eta = (0.3 * torch.randn(B, K, M, generator=g)).requires_grad_()
    alpha = (0.5 * torch.randn(B, K, generator=g)).requires_grad_()
    pose = torch.tensor([[0.1, -0.2, 0.05, 9.0, 112.0, 112.0]] * B, requires_grad=True)
    target = 112 + 20 * torch.randn(B, 68, 2, generator=g)
    center = mean[lm].mean(0)
    tris = torch.tensor(f["topology/triangles"][:].astype(np.int64)).view(-1, 3)
    tmean = torch.tensor(f["albedo/mean"][:])                     # [V,3]
    tbasis = torch.tensor(f["albedo/basis"][:])                   # [A,V,3]
    A = tbasis.shape[0]
    delta = (0.5 * torch.randn(B, A, generator=g)).requires_grad_()
    gamma = torch.full((B, 3, 9), 0.05)
    gamma[:, :, 0] = 1.0
    gamma.requires_grad_()
    gC = 1e-3 * torch.randn(B, V, 3, generator=g)
    flip = torch.tensor([-1.0, 1.0, -1.0])  # image-space cross products -> camera frame (normals.comp)
    # shaders/sh.glsl: H_k = A_l Y_k
    c0, c1 = 3.14159265358979 * 0.28209479177387814, 2.09439510239319 * 0.4886025119029199
    c2a, c20, c22 = 0.785398163397448 * 1.0925484305920792, 0.785398163397448 * 0.31539156525252005, 0.785398163397448 * 0.5462742152960396

    def shade(X):
        a, b, c = X[:, tris[:, 0]], X[:, tris[:, 1]], X[:, tris[:, 2]]
        n = torch.cross(b - a, c - a, dim=-1)
        m = torch.zeros_like(X).index_add(1, tris[:, 0], n).index_add(1, tris[:, 1], n).index_add(1, tris[:, 2], n)
        m = m * flip
        n = m / m.norm(dim=-1, keepdim=True).clamp_min(1e-20)
        x, y, z = n[..., 0], n[..., 1], n[..., 2]
        H = torch.stack([torch.full_like(x, c0), c1 * y, c1 * z, c1 * x, c2a * x * y, c2a * y * z,
                         c20 * (3 * z * z - 1), c2a * x * z, c22 * (x * x - y * y)], -1)  # [B,V,9]
        albedo = tmean + torch.einsum("ba,avc->bvc", delta, tbasis)
        return albedo * torch.einsum("bvk,bck->bvc", H, gamma)

    def step():
        for t in (beta, eta, alpha, pose, delta, gamma):
            t.grad = None
        # Eq. 5-6 factored per vertex like auface: c[b,m,v] = sum_k alpha eta W_k(v)
        c = torch.einsum("bk,bkm,kv->bmv", alpha, eta, masks)
        S = mean + torch.einsum("bn,nvc->bvc", beta, bid) + torch.einsum("bmv,mvc->bvc", c, bexp)
        P = (S - center) @ rotation(pose).transpose(1, 2)
        s, tx, ty = pose[:, 3:4], pose[:, 4:5], pose[:, 5:6]
        X = torch.stack([s * P[..., 0] + tx, ty - s * P[..., 1], s * P[..., 2]], -1)
        loss = ((X[:, lm, :2] - target) ** 2).sum(-1).mean() + (shade(X) * gC).sum()
        loss.backward()

    for _ in range(3):
        step()
    times = []
    for _ in range(a.reps):
        t0 = time.perf_counter()
        step()
        times.append((time.perf_counter() - t0) * 1e9)
    res = {"kernel": "torch/assemble+project+landmark+normals+shading fwd+bwd", "B": B, "V": V, "N": N, "M": M, "K": K, "A": A,
           "wall_ns": {"median": statistics.median(times), "min": min(times), "max": max(times)},
           "config": {"torch": torch.__version__, "threads": a.threads, "device": "cpu"}}
    print(json.dumps(res))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(res, fh, indent=2)


if __name__ == "__main__":
    main()
