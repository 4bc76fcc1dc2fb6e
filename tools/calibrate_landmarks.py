#!/usr/bin/env python3
"""Where a 2D detector's landmarks sit on the model: residuals of neutral faces at alpha = 0.

Fits each neutral photo with the AUs held at 0 (`auface fit --w-alpha 100`, the detector
embedding) and reports the residual of every landmark group (detected by `auface landmarks`
minus fitted; rms and the mean offset over the photos, percent of the inter-ocular distance).
With --write it also proposes an embedding: each inner landmark (17-67) moved to the mean-face
vertex nearest its vertex plus its mean offset brought into the model's frame (weak
perspective: P = R (X - c), x = s P_x + tx, y = ty - s P_y, so a photo step (dx, dy) is
R^T (dx / s, -dy / s, 0)); 68 vertex indices as JSON. The fit does not read such a file: the
one experiment with it (docs/fit.md, "Where dlib's points sit on real faces") did not help.

    /usr/bin/python3 tools/calibrate_landmarks.py --model build/models/ict_narrow.h5 \\
        IMAGE... [--write proposal.json] [--work DIR]

Needs numpy and h5py (Debian python3-numpy, python3-h5py).
"""
import argparse
import json
import math
import os
import subprocess
import sys

import h5py
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GROUPS = {"jaw": range(0, 17), "brows": range(17, 27), "nose": range(27, 36), "eyes": range(36, 48),
          "outer lips": range(48, 60), "inner lips": range(60, 68)}


def read_pts(path):
    out = []
    for line in open(path):
        f = line.split()
        if len(f) == 2:
            try:
                out.append((float(f[0]), float(f[1])))
            except ValueError:
                pass
    return np.array(out)


def rotation(pose):
    p, y, r = (math.radians(pose[k]) for k in ("pitch", "yaw", "roll"))
    rx = np.array([[1, 0, 0], [0, math.cos(p), -math.sin(p)], [0, math.sin(p), math.cos(p)]])
    ry = np.array([[math.cos(y), 0, math.sin(y)], [0, 1, 0], [-math.sin(y), 0, math.cos(y)]])
    rz = np.array([[math.cos(r), -math.sin(r), 0], [math.sin(r), math.cos(r), 0], [0, 0, 1]])
    return rz @ rx @ ry


def fit_one(a, image, work, extra):
    stem = os.path.splitext(os.path.basename(image))[0]
    lm_dir, fit_dir = os.path.join(work, "lm_" + stem), os.path.join(work, "fit_" + stem)
    subprocess.run([a.auface, "landmarks", image, "-o", lm_dir, "--overwrite"], check=True, capture_output=True)
    subprocess.run([a.auface, "fit", "--model", a.model, image, "-o", fit_dir, "--overwrite", "--quiet",
                    "--w-alpha", "100", *extra], check=True, capture_output=True)
    det = read_pts(os.path.join(lm_dir, stem + ".pts"))
    fitted = read_pts(os.path.join(fit_dir, "landmarks_0.pts"))
    params = json.load(open(os.path.join(fit_dir, "params.json")))
    return det, fitted, params["pose"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("images", nargs="+")
    ap.add_argument("--model", required=True)
    ap.add_argument("--auface", default=os.path.join(ROOT, "build", "app", "auface"))
    ap.add_argument("--work", default=os.path.join(ROOT, "build", "calibrate-landmarks"))
    ap.add_argument("--write", help="the calibrated embedding, JSON")
    ap.add_argument("--fit-args", default="", help="more options for auface fit (one string)")
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    with h5py.File(a.model, "r") as f:
        mean = np.array(f["shape/mean"], dtype=np.float64)
        landmarks = [int(v) for v in f["landmarks/ibug68"]]
    offsets, rows = [], []
    for image in a.images:
        det, fitted, pose = fit_one(a, image, a.work, a.fit_args.split())
        if len(det) != 68 or len(fitted) != 68:
            print(f"calibrate: {image}: no 68 landmarks, left out", file=sys.stderr)
            continue
        iod = np.linalg.norm(det[36:42].mean(0) - det[42:48].mean(0))
        r = det - fitted
        rows.append(r / iod)
        rt = rotation(pose).T
        offsets.append(np.array([rt @ np.array([dx / pose["scale"], -dy / pose["scale"], 0.0]) for dx, dy in r]))
    if not rows:
        sys.exit("calibrate: no photo gave 68 landmarks")
    rows = np.array(rows)
    print(f"residual, detected - fitted with alpha = 0, % of the inter-ocular distance ({len(rows)} photos):")
    print("  group        rms   mean |offset|   mean dy (+ = detected lower)")
    for g, idx in GROUPS.items():
        sel = rows[:, list(idx), :]
        rms = 100 * math.sqrt((sel ** 2).sum(-1).mean())
        mean_off = 100 * np.linalg.norm(sel.mean(0), axis=-1).mean()
        print(f"  {g:11s} {rms:5.1f}   {mean_off:5.1f}           {100 * sel[..., 1].mean():+5.1f}")
    if not a.write:
        return
    d = np.array(offsets).mean(0)  # [68, 3] model units
    out = list(landmarks)
    moved = 0
    for l in range(17, 68):
        target = mean[landmarks[l]] + d[l]
        v = int(np.argmin(((mean - target) ** 2).sum(-1)))
        if v != landmarks[l]:
            moved += 1
        out[l] = v
    doc = {"about": "A proposal: iBUG-68 landmark vertices where a 2D detector (dlib) puts the inner points "
                    "(17-67) on these neutral faces; 0-16 are the model's (the contour follows the silhouette "
                    "per pose). Written by tools/calibrate_landmarks.py.",
           "model_landmarks": landmarks, "detector_landmarks": out,
           "photos": [os.path.basename(i) for i in a.images]}
    with open(a.write + ".tmp", "w") as f:
        json.dump(doc, f, indent=1)
    os.replace(a.write + ".tmp", a.write)
    print(f"calibrate: {moved} of 51 inner landmarks moved; written {a.write}")


if __name__ == "__main__":
    main()
