#!/usr/bin/python3
"""An independent evaluation set for `auface fit`, step 3 of 3: fit every render of the set
(with its exact 68 landmarks) under several camera settings and score the meshes by the NoW
protocol (`auface eval geometry`: 7-landmark similarity, then scan-to-mesh refinement, mm),
and the AUs against the sampled intensities.

  /usr/bin/python3 tools/blender_eval/score_set.py evalset/ --auface build/app/auface \
      --model build/models/ict_narrow.h5 [--json scores.json]

Settings: weak (Eq. 11), pinhole-true (the render's focal length, --focal-mm),
pinhole-distance (focal length unknown: the face on the axis 1.5 m away), pinhole-refined (the
same, refined with --focal-sigma 1). Landmarks: exact (the render's), or detected (dlib's,
through auface's own front end), or noisy (exact + Gaussian noise, --noise px).
"""
import argparse
import json
import math
import os
import random
import statistics
import subprocess
import sys

SETTINGS = {
    "weak": lambda cam: ["--camera", "weak"],
    "pinhole-true": lambda cam: ["--focal-mm", "%.6f" % cam["focal_35mm_diagonal"]],
    "pinhole-distance": lambda cam: ["--camera", "pinhole"],
    "pinhole-refined": lambda cam: ["--camera", "pinhole", "--focal-sigma", "1"],
}


AUS = [1, 2, 4, 6, 7, 10, 12, 14, 15, 17, 23, 24]
TAUS = [round(0.05 * i, 2) for i in range(1, 13)]  # the grids a calibration searches
EPSILONS = [0.01, 0.02, 0.03, 0.05, 0.075, 0.1, 0.15, 0.2, 0.3]


def now_error(a, prediction, d, truth, eval_dir, face=0, neutral=False):
    """NoW mean error (mm) of a prediction (fit folder or mesh) against the sample's <truth>.obj."""
    subprocess.run([a.auface, "eval", "geometry", "--prediction", prediction, "--face", str(face), "--scan",
                    os.path.join(d, truth + ".obj"), "--scan-landmarks", os.path.join(d, truth + "_now7.txt"),
                    "--scan-unit", "cm", "--model", a.model, "-o", eval_dir, "--overwrite"] +
                   (["--neutral"] if neutral else []), check=True, stdout=subprocess.DEVNULL)
    return json.load(open(os.path.join(eval_dir, "geometry.json")))["overall"]["mean_mm"]


def score(a, job, d, fit_dir, eval_dir, face):
    """NoW error of face `face` of a fit folder against the sample's mesh, its identity (the
    neutral mesh) against the identity's neutral face, and its AU intensities."""
    f = json.load(open(os.path.join(fit_dir, "report.json")))["faces"][face]
    truth = {int(k): v for k, v in job["alpha"].items()}
    au_err = [abs(v["intensity"] - truth.get(int(k[2:]), 0.0)) for k, v in f["aus"].items()]
    out = {"mean_mm": now_error(a, fit_dir, d, "gt", eval_dir, face), "landmark_rmse_px": f["landmark_rmse_px"],
           "au_mae": statistics.mean(au_err), "focal_35mm": f["camera"].get("focal_35mm"),
           "aus": {k[2:]: v["intensity"] for k, v in f["aus"].items()}}
    if os.path.isfile(os.path.join(d, "gt_neutral.obj")):
        out["identity_mm"] = now_error(a, fit_dir, d, "gt_neutral", eval_dir + "_neutral", face, neutral=True)
    return out


def au_nll(rows, setting, tau, eps):
    """Mean negative log-likelihood of the occurrences under Eq. 7, p = sigmoid((alpha - tau) / eps)."""
    total, n = 0.0, 0
    for r in rows:
        for au in AUS:
            z = (r[setting]["aus"].get(str(au), 0.0) - tau) / eps
            p = 1.0 / (1.0 + math.exp(-max(-50.0, min(50.0, z))))
            p = min(max(p, 1e-6), 1 - 1e-6)
            total -= math.log(p) if str(au) in r["alpha"] else math.log(1 - p)
            n += 1
    return total / max(n, 1)


def au_f1(rows, setting, tau):
    """Mean F1 over the AUs of occurrence read as intensity > tau (truth: the AU was sampled)."""
    f1 = []
    for au in AUS:
        tp = fp = fn = 0
        for r in rows:
            pred = r[setting]["aus"].get(str(au), 0.0) > tau
            true = str(au) in r["alpha"]
            tp, fp, fn = tp + (pred and true), fp + (pred and not true), fn + (true and not pred)
        if tp + fp + fn:
            f1.append(2 * tp / (2 * tp + fp + fn))
    return statistics.mean(f1) if f1 else 0.0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("set_dir")
    ap.add_argument("--auface", default="build/app/auface")
    ap.add_argument("--model", required=True)
    ap.add_argument("--json", help="write the scores here")
    ap.add_argument("--settings", default=",".join(SETTINGS), help="comma-separated subset of " + ", ".join(SETTINGS))
    ap.add_argument("--landmarks", default="exact", choices=["exact", "detected", "noisy"])
    ap.add_argument("--noise", type=float, default=1.5, help="noisy landmarks: sigma per coordinate, pixels")
    ap.add_argument("--fit-args", default="", help="more options for every auface fit (one string)")
    ap.add_argument("--tag", default="", help="suffix of the fit / eval folders (to keep runs apart)")
    ap.add_argument("--tau", type=float, default=0.15, help="AU occurrence threshold for the F1 (auface fit's --tau)")
    ap.add_argument("--calibration", help="scores JSON of another set (a calibration split): its best tau per "
                                          "setting is used for this set's F1 too")
    ap.add_argument("--rescore", help="a scores JSON of this set: recompute its summary (e.g. with --calibration) "
                                      "without fitting again")
    ap.add_argument("--baselines", action="store_true",
                    help="also score the mean face and the true identity's neutral face against each sample")
    ap.add_argument("--joint", action="store_true",
                    help="also fit each subject's frames together (shared identity): settings '<name>-joint'")
    a = ap.parse_args()
    meta = json.load(open(os.path.join(a.set_dir, "jobs.json")))
    settings = a.settings.split(",")
    for s in settings:
        if s not in SETTINGS:
            sys.exit(f"score_set: unknown setting '{s}' (known: {', '.join(SETTINGS)})")
    rows = []
    if a.rescore:  # the summary again from saved rows (e.g. another calibration), no fitting
        saved = json.load(open(a.rescore))
        rows = saved["rows"]
        settings = [k for k in saved["summary"] if isinstance(saved["summary"][k], dict) and k in SETTINGS]
    for job in ([] if a.rescore else meta["jobs"]):
        d = os.path.join(a.set_dir, job["name"])
        if not os.path.isfile(os.path.join(d, "image.png")):
            sys.exit(f"score_set: {d}/image.png is missing: run render_set.py first")
        cam = json.load(open(os.path.join(d, "camera.json")))
        row = {"name": job["name"], "focal_35mm": cam["focal_35mm_diagonal"], "distance_cm": cam["distance_cm"],
               "yaw_deg": job["yaw_deg"], "alpha": job["alpha"]}
        if a.baselines:
            mean_obj = os.path.join(a.set_dir, "mean_face.obj")
            if not os.path.isfile(mean_obj):
                subprocess.run([a.auface, "render", "--model", a.model, "--size", "64", "-o",
                                os.path.join(a.set_dir, "mean_face.png"), "--mesh-out", mean_obj], check=True,
                               stdout=subprocess.DEVNULL)
            row["mean-face_mm"] = now_error(a, mean_obj, d, "gt", os.path.join(d, "eval_mean_face"))
            row["true-identity_mm"] = now_error(a, os.path.join(d, "gt_neutral.obj"), d, "gt",
                                                os.path.join(d, "eval_true_identity"))
        # The exact (and noisy) landmarks are projections of the model's own landmark vertices,
        # so they are the model's embedding. A detector's contour is on the outline.
        lm_args = ["--landmarks", os.path.join(d, "image.pts"), "--landmark-sigma", "0.5", "--landmark-embedding", "model"]
        if a.landmarks == "detected":
            lm_args = []
        elif a.landmarks == "noisy":
            rng = random.Random(job["name"])
            pts = os.path.join(d, "noisy.pts")
            with open(os.path.join(d, "image.pts")) as fp:
                body = fp.read().split("{")[1].split("}")[0].split()
            with open(pts, "w") as fp:
                fp.write("version: 1\nn_points: 68\n{\n")
                for i in range(0, len(body), 2):
                    fp.write("%.4f %.4f\n" % (float(body[i]) + rng.gauss(0, a.noise), float(body[i + 1]) + rng.gauss(0, a.noise)))
                fp.write("}\n")
            lm_args = ["--landmarks", pts, "--landmark-embedding", "model"]
        for s in settings:
            out = os.path.join(d, "fit_%s_%s%s" % (a.landmarks, s, a.tag))
            r = subprocess.run([a.auface, "fit", "--model", a.model, os.path.join(d, "image.png"), "-o", out,
                                "--overwrite", "--quiet"] + lm_args + SETTINGS[s](cam) + a.fit_args.split(),
                               stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True)
            if r.returncode != 0:
                print(f"score_set: {job['name']} {s}: fit failed: {r.stderr.strip()}", flush=True)
                row[s] = None
                continue
            row[s] = score(a, job, d, out, os.path.join(d, "eval_%s_%s%s" % (a.landmarks, s, a.tag)), 0)
        rows.append(row)
        print(json.dumps(row), flush=True)
    if a.joint and a.rescore:
        settings = settings + [k for k in json.load(open(a.rescore))["summary"] if k.endswith("-joint")]
    elif a.joint:
        subjects = {}
        for job, row in zip(meta["jobs"], rows):
            subjects.setdefault(job.get("subject", job["name"]), []).append((job, row))
        for frames in subjects.values():
            for s in list(settings):
                out = os.path.join(a.set_dir, "joint_%s_%s_%s%s" % (frames[0][0]["name"], a.landmarks, s, a.tag))
                images = [os.path.join(a.set_dir, j["name"], "image.png") for j, _ in frames]
                cam = json.load(open(os.path.join(a.set_dir, frames[0][0]["name"], "camera.json")))
                lm_args = []
                if a.landmarks != "detected":
                    name = "image.pts" if a.landmarks == "exact" else "noisy.pts"
                    lm_args = ["--landmarks"] + [os.path.join(a.set_dir, j["name"], name) for j, _ in frames]
                    lm_args += ["--landmark-embedding", "model"]
                    if a.landmarks == "exact":
                        lm_args += ["--landmark-sigma", "0.5"]
                r = subprocess.run([a.auface, "fit", "--model", a.model] + images + ["-o", out, "--overwrite", "--quiet"] +
                                   lm_args + SETTINGS[s](cam) + a.fit_args.split(), stdout=subprocess.DEVNULL,
                                   stderr=subprocess.PIPE, text=True)
                # A frame the detector missed fails alone (exit 2): the others are in the report.
                report = os.path.join(out, "report.json")
                faces = json.load(open(report))["faces"] if r.returncode in (0, 2) and os.path.isfile(report) else []
                index = {f["image"]: f["index"] for f in faces}
                for job, row in frames:
                    k = index.get(os.path.join(a.set_dir, job["name"], "image.png"))
                    row[s + "-joint"] = None if k is None else score(
                        a, job, os.path.join(a.set_dir, job["name"]), out,
                        os.path.join(a.set_dir, job["name"], "eval_joint_%s_%s%s" % (a.landmarks, s, a.tag)), k)
                print("score_set: joint", frames[0][0]["name"], s,
                      [None if row[s + "-joint"] is None else round(row[s + "-joint"]["mean_mm"], 3) for _, row in frames],
                      flush=True)
        settings = settings + [s + "-joint" for s in settings]
    # Over the samples every setting fitted (a detector can miss a face).
    ok = [r for r in rows if all(r[s] is not None for s in settings)]
    if not ok:
        sys.exit("score_set: no sample was fitted under every setting")
    summary = {"landmarks": a.landmarks, "samples": len(ok), "of": len(rows)}
    for b in ("mean-face_mm", "true-identity_mm"):
        if a.baselines:
            summary[b] = statistics.mean(r[b] for r in ok)
    cal = json.load(open(a.calibration))["rows"] if a.calibration else None
    for s in settings:
        summary[s] = {"mean_mm": statistics.mean(r[s]["mean_mm"] for r in ok),
                      "median_mm": statistics.median(r[s]["mean_mm"] for r in ok),
                      "au_mae": statistics.mean(r[s]["au_mae"] for r in ok),
                      "au_f1": au_f1(ok, s, a.tau), "tau": a.tau}
        if all("identity_mm" in r[s] for r in ok):
            summary[s]["identity_mm"] = statistics.mean(r[s]["identity_mm"] for r in ok)
        if cal is not None:
            cal_ok = [r for r in cal if r.get(s) is not None]
            if cal_ok:
                # tau: the best mean F1 on the calibration rows (ties: nearest the given tau); then
                # epsilon: the best likelihood of their occurrences under Eq. 7 with that tau.
                best = max(TAUS, key=lambda t: (au_f1(cal_ok, s, t), -abs(t - a.tau)))
                eps = min(EPSILONS, key=lambda e: au_nll(cal_ok, s, best, e))
                summary[s].update({"calibrated_tau": best, "calibrated_epsilon": eps,
                                   "calibration_f1": au_f1(cal_ok, s, best), "au_f1_calibrated": au_f1(ok, s, best),
                                   "au_nll_calibrated": au_nll(ok, s, best, eps),
                                   "au_nll_paper": au_nll(ok, s, 0.15, 0.05)})
        for label, sel in (("under_80cm", lambda r: r["distance_cm"] < 80), ("over_80cm", lambda r: r["distance_cm"] >= 80)):
            part = [r for r in ok if sel(r)]
            if part:
                summary[s]["mean_mm_" + label] = statistics.mean(r[s]["mean_mm"] for r in part)
    print(json.dumps(summary, indent=1))
    if a.json:
        json.dump({"rows": rows, "summary": summary}, open(a.json, "w"), indent=1)


if __name__ == "__main__":
    main()
