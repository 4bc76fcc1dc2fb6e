#!/usr/bin/python3
"""An independent evaluation set for `auface fit`, step 1 of 3: sample faces and write their
ground truth. For each sample: ICT-FaceKit identity and AU intensities (auface's model file),
the exact mesh (`auface render --mesh-out`, model units), the head pose, a pinhole camera (a 35
mm-equivalent focal length from 24 to 200 mm, the distance that frames the face) and the
lights; `render_set.py` renders them with Blender Cycles (not auface's renderer) and
`score_set.py` fits and scores them.

  /usr/bin/python3 tools/blender_eval/make_set.py --model build/models/ict_narrow.h5 \
      --auface build/app/auface -o evalset/ --samples 12 --seed 1

Writes evalset/jobs.json and evalset/<name>/{params.json, gt.obj, gt_now7.txt} and the identity's
neutral face {params_neutral.json, gt_neutral.obj, gt_neutral_now7.txt}.
Needs python3-numpy and python3-h5py.
"""
import argparse
import json
import math
import os
import subprocess
import sys

import h5py
import numpy as np

# AU combinations as they co-occur (BP4D-style prototypes), by FACS number.
PROTOTYPES = [
    {},                                  # neutral
    {6: 0.8, 12: 0.9},                   # smile (Duchenne)
    {12: 0.7},                           # social smile
    {1: 0.7, 2: 0.6},                    # brows raised
    {4: 0.8, 7: 0.5},                    # frown
    {6: 0.6, 7: 0.6, 10: 0.5},           # squint, upper lip raised
    {15: 0.7, 17: 0.6},                  # sadness / chin raiser
    {14: 0.6, 24: 0.5},                  # dimpler, lip presser
    {23: 0.6, 24: 0.6, 4: 0.4},          # tension
    {1: 0.5, 4: 0.5, 15: 0.5},           # sorrow
]


def write_truth(a, d, params, stem, now7, preview=False):
    """<stem>.obj (the mesh of `params`, model units) and <stem>_now7.txt (its NoW landmarks)."""
    out = os.path.join(d, "auface_preview.png" if preview else stem + "_preview.png")
    subprocess.run([a.auface, "render", "--model", a.model, "--params", os.path.join(d, params), "--size", "64",
                    "-o", out, "--mesh-out", os.path.join(d, stem + ".obj")], check=True, stdout=subprocess.DEVNULL)
    if not preview:
        os.remove(out)
    verts = np.array([[float(x) for x in line.split()[1:4]] for line in open(os.path.join(d, stem + ".obj"))
                      if line.startswith("v ")])
    with open(os.path.join(d, stem + "_now7.txt"), "w") as fp:
        for v in now7:
            fp.write("%.6f %.6f %.6f\n" % tuple(verts[v]))  # model units (cm), as the mesh


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", required=True, help="auface face model (.h5), e.g. build/models/ict_narrow.h5")
    ap.add_argument("--auface", default="build/app/auface", help="the auface binary")
    ap.add_argument("-o", "--output", required=True, help="folder for the set")
    ap.add_argument("--samples", type=int, default=12)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--frames", type=int, default=1,
                    help="frames per subject (one identity, skin and camera; own expression, pose and light)")
    ap.add_argument("--size", type=int, default=320, help="rendered image side, pixels")
    a = ap.parse_args()
    if a.samples < 1 or a.frames < 1:
        sys.exit("make_set: --samples and --frames must be at least 1")
    if not os.path.isfile(a.model):
        sys.exit(f"make_set: no model file '{a.model}' (tools/setup.sh writes build/models/ict_narrow.h5)")
    rng = np.random.default_rng(a.seed)
    with h5py.File(a.model, "r") as f:
        n_id = f["shape/identity/basis"].shape[0]
        albedo = f["albedo/mean"][:]
        tris = f["topology/triangles"][:]
        now7 = f["landmarks/now7"][:].astype(int)
        ibug = f["landmarks/ibug68"][:].astype(int)
        au_ids = [int(x) for x in f["au/ids"][:]]
    os.makedirs(a.output, exist_ok=True)
    jobs = []
    subject = {}
    for i in range(a.samples):
        name = f"s{i:03d}" if a.frames == 1 else f"s{i // a.frames:03d}_f{i % a.frames}"
        d = os.path.join(a.output, name)
        os.makedirs(d, exist_ok=True)
        if i % a.frames == 0:  # a new subject: identity, skin, camera
            subject = {
                "beta": np.clip(rng.normal(size=n_id) * np.where(np.arange(n_id) < 30, 1.0, 0.3), -2.5, 2.5),
                "focal_mm": float(math.exp(rng.uniform(math.log(24), math.log(200)))),  # horizontal 36 mm sensor
                "face_fill": float(rng.uniform(0.3, 0.42)),
                "skin_rgb": [float(x) for x in (np.array([0.8, 0.55, 0.42]) * rng.uniform(0.45, 1.1))],
                "subsurface": float(rng.uniform(0.03, 0.15)),
                "background": [float(x) for x in rng.uniform(0.05, 0.6, size=3)],
            }
        beta = subject["beta"]
        proto = PROTOTYPES[i % len(PROTOTYPES)]
        alpha = {str(k): float(np.clip(v * rng.uniform(0.6, 1.3), 0, 1.2)) for k, v in proto.items()
                 if k in au_ids}
        params = {"beta": beta.tolist(), "alpha": alpha}
        with open(os.path.join(d, "params.json"), "w") as fp:
            json.dump(params, fp)
        write_truth(a, d, "params.json", "gt", now7, preview=True)
        # The identity alone (no AU): the truth of the fit's neutral mesh.
        with open(os.path.join(d, "params_neutral.json"), "w") as fp:
            json.dump({"beta": beta.tolist()}, fp)
        write_truth(a, d, "params_neutral.json", "gt_neutral", now7)
        jobs.append({
            "name": name,
            "subject": i // a.frames,
            "mesh": os.path.join(name, "gt.obj"),
            "alpha": alpha,
            "yaw_deg": float(rng.uniform(-35, 35)),
            "pitch_deg": float(rng.uniform(-12, 12)),
            "roll_deg": float(rng.uniform(-6, 6)),
            "focal_mm": subject["focal_mm"],
            "face_fill": subject["face_fill"],  # landmarks' height / image height
            "shift": [float(x) for x in rng.uniform(-0.12, 0.12, size=2)],  # face centre off the axis, image fractions
            "skin_rgb": subject["skin_rgb"],
            "subsurface": subject["subsurface"],
            "key_light": [float(rng.uniform(-1, 1)), float(rng.uniform(-0.2, 1)), float(rng.uniform(0.6, 1.5))],
            "key_power": float(rng.uniform(250, 500)),
            "fill_power": float(rng.uniform(30, 120)),
            "background": subject["background"],
        })
    np.save(os.path.join(a.output, "albedo.npy"), albedo.astype(np.float32))  # per-vertex skin texture
    meta = {"model": os.path.abspath(a.model), "size": a.size, "seed": a.seed, "ibug68": ibug.tolist(),
            "triangles": tris.astype(int).tolist(), "jobs": jobs}
    with open(os.path.join(a.output, "jobs.json"), "w") as fp:
        json.dump(meta, fp, indent=1)
    print(f"make_set: {len(jobs)} samples in {a.output}")


if __name__ == "__main__":
    main()
