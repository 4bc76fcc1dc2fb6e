#!/usr/bin/env python3
"""Scores `auface fit` on the real check set (assets/realset/README.md).

Fits every face of assets/realset/faces.tsv on its own and every clip of clips.tsv as one
sequence, with auface fit's default options (plus what follows `--`), then reports
  - per AU: recall on the faces labelled present, specificity on those labelled absent
    (the AU's aus.csv occurrence column, AUxx_c), over the AUs the model has;
  - per neutral clip: active AUs per scored frame; per AU clip: the share of scored frames
    where the AU is active.
Labels for AUs the model lacks are counted apart ("not in the model"). A face the fit
cannot take (no face found, ...) counts its present labels as misses.

    /usr/bin/python3 tools/realset_score.py --model build/models/ict_narrow.h5 \
        [--faces ID,ID] [--no-clips] [--json scores.json] [-o build/realset-fit] [-- FIT OPTIONS]

Standard library only. The set itself: `bash tools/realset.sh`.
"""
import argparse
import csv
import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def read_tsv(path):
    rows = []
    with open(path, newline="") as f:
        lines = [l for l in f if l.strip() and not l.startswith("#")]
    for row in csv.DictReader(lines, delimiter="\t"):
        rows.append(row)
    return rows


def au_list(text):
    return [] if text.strip() in ("", "-") else [int(a) for a in text.split(",")]


def run_fit(auface, model, inputs, out, extra):
    cmd = [auface, "fit", "--model", model, *inputs, "-o", out, "--quiet", "--overwrite", *extra]
    r = subprocess.run(cmd, capture_output=True, text=True)
    return r.returncode, (r.stderr or r.stdout).strip().splitlines()[-1:] or [""]


def read_aus(out):
    """aus.csv -> list of (name, success, {facs: occurrence}, {facs: intensity})."""
    path = os.path.join(out, "aus.csv")
    if not os.path.exists(path):
        return []
    rows = []
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            occ = {int(k[2:-2]): int(v) for k, v in r.items() if k.startswith("AU") and k.endswith("_c") and v != ""}
            inten = {int(k[2:-2]): float(v) for k, v in r.items() if k.startswith("AU") and k.endswith("_r") and v != ""}
            rows.append((r["name"], r.get("success", "1") == "1", occ, inten))
    return rows


def face_image(face, setdir, labels):
    """The gathered face (tools/realset.sh), or a committed photo used whole as it is."""
    img = os.path.join(setdir, "faces", face["id"] + ".png")
    if not os.path.exists(img) and face["source"].startswith("git:") and face["crop"] == "-":
        return os.path.join(labels, "images", face["source"][4:])
    return img


def score_faces(args, faces, setdir, extra):
    per_au = {}  # facs -> [tp, present, tn, absent]
    missing = {}  # facs -> labels the model cannot score
    records = []
    for face in faces:
        img = face_image(face, setdir, args.labels)
        out = os.path.join(args.output, "faces", face["id"])
        rc, msg = run_fit(args.auface, args.model, [img], out, extra)
        rows = read_aus(out) if rc in (0, 2) else []
        ok = bool(rows) and rows[0][1]
        occ = rows[0][2] if ok else {}
        inten = rows[0][3] if ok else {}
        rec = {"id": face["id"], "expression": face["expression"], "fitted": ok,
               "active": sorted(a for a, v in occ.items() if v), "intensity": inten}
        if not ok:
            rec["error"] = msg[0]
        for kind, aus in (("present", au_list(face["present"])), ("absent", au_list(face["absent"]))):
            for a in aus:
                if ok and a not in occ:
                    missing[a] = missing.get(a, 0) + 1
                    continue
                s = per_au.setdefault(a, [0, 0, 0, 0])
                if kind == "present":
                    s[1] += 1
                    s[0] += 1 if occ.get(a, 0) else 0
                elif ok:
                    s[3] += 1
                    s[2] += 0 if occ.get(a, 0) else 1
        records.append(rec)
        if not args.quiet:
            state = "active " + ",".join(map(str, rec["active"])) if ok else "FAILED: " + rec["error"]
            print(f"  {face['id']:14s} {face['expression']:24s} {state}", file=sys.stderr)
    return per_au, missing, records


def score_clips(args, clips, setdir, extra):
    results = []
    for clip in clips:
        folder = os.path.join(setdir, "clips", clip["id"])
        out = os.path.join(args.output, "clips", clip["id"])
        rc, msg = run_fit(args.auface, args.model, [folder], out, ["--max-frames", "0", *extra])
        rows = read_aus(out)
        start, fps = float(clip["start"]), float(clip["fps"])
        lo, hi = float(clip["score_from"]), float(clip["score_to"])
        scored = []
        for name, ok, occ, _ in rows:
            stem = os.path.splitext(os.path.basename(name))[0]
            t = start + int(stem.split("_")[-1]) / fps
            if lo <= t < hi:
                scored.append((ok, occ))
        res = {"id": clip["id"], "kind": clip["kind"], "frames": len(scored),
               "fitted": sum(1 for ok, _ in scored if ok)}
        if not rows:
            res["error"] = msg[0]
        if clip["kind"] == "neutral":
            counts = [sum(occ.values()) for ok, occ in scored if ok]
            res["active_per_frame"] = sum(counts) / len(counts) if counts else None
            rate = {}
            for ok, occ in scored:
                for a, v in occ.items():
                    rate[a] = rate.get(a, 0) + v
            res["active_share"] = {a: v / max(1, len(counts)) for a, v in sorted(rate.items()) if v}
        else:
            au = int(clip["label"])
            hits = [occ.get(au, 0) for ok, occ in scored if ok]
            res["au"] = au
            res["share"] = sum(hits) / len(scored) if scored else None
        results.append(res)
    return results


def report(per_au, missing, records, clips):
    lines = ["| AU | present | recall | absent | specificity |", "|---|---|---|---|---|"]
    tp = npres = tn = nabs = 0
    for a in sorted(per_au):
        s = per_au[a]
        rec = f"{s[0] / s[1]:.2f}" if s[1] else "-"
        spec = f"{s[2] / s[3]:.2f}" if s[3] else "-"
        lines.append(f"| AU{a} | {s[1]} | {rec} | {s[3]} | {spec} |")
        tp, npres, tn, nabs = tp + s[0], npres + s[1], tn + s[2], nabs + s[3]
    summary = {"recall": tp / npres if npres else None, "specificity": tn / nabs if nabs else None,
               "present": npres, "absent": nabs,
               "faces": len(records), "fitted": sum(1 for r in records if r["fitted"])}
    fmt = lambda v: "-" if v is None else f"{v:.2f}"
    lines.append(f"| all | {npres} | {fmt(summary['recall'])} | {nabs} | {fmt(summary['specificity'])} |")
    if missing:
        lines.append("")
        lines.append("Labels not scored (AU not in the model): " +
                     ", ".join(f"AU{a} x{n}" for a, n in sorted(missing.items())))
    lines.append("")
    lines.append(f"Faces fitted: {summary['fitted']} of {summary['faces']}")
    for c in clips:
        if c["kind"] == "neutral":
            v = c.get("active_per_frame")
            share = ", ".join(f"AU{a} {s:.2f}" for a, s in c.get("active_share", {}).items())
            lines.append(f"Clip {c['id']} (neutral, {c['fitted']}/{c['frames']} frames): "
                         f"{'-' if v is None else f'{v:.2f}'} active AUs per frame ({share or 'none'})")
        else:
            v = c.get("share")
            lines.append(f"Clip {c['id']} (AU{c['au']}, {c['fitted']}/{c['frames']} frames): "
                         f"active on {'-' if v is None else f'{100 * v:.0f}'} % of the frames")
    return "\n".join(lines), summary


def main():
    argv = sys.argv[1:]
    extra = []
    if "--" in argv:
        i = argv.index("--")
        argv, extra = argv[:i], argv[i + 1:]
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--model", required=True)
    p.add_argument("--auface", default=os.path.join(ROOT, "build", "app", "auface"))
    p.add_argument("--set", default=os.path.join(ROOT, "build", "data", "realset"))
    p.add_argument("--labels", default=os.path.join(ROOT, "assets", "realset"))
    p.add_argument("-o", "--output", default=os.path.join(ROOT, "build", "realset-fit"))
    p.add_argument("--faces", help="only these face ids (comma-separated)")
    p.add_argument("--no-clips", action="store_true")
    p.add_argument("--json")
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)
    faces = read_tsv(os.path.join(args.labels, "faces.tsv"))
    if args.faces:
        want = args.faces.split(",")
        unknown = [w for w in want if w not in {f["id"] for f in faces}]
        if unknown:
            sys.exit(f"realset_score: unknown face id(s) {', '.join(unknown)} (see assets/realset/faces.tsv)")
        faces = [f for f in faces if f["id"] in want]
    clips = [] if args.no_clips else read_tsv(os.path.join(args.labels, "clips.tsv"))
    missing = [f["id"] for f in faces if not os.path.exists(face_image(f, args.set, args.labels))]
    missing += [c["id"] for c in clips if not os.path.isdir(os.path.join(args.set, "clips", c["id"]))]
    if missing:
        sys.exit(f"realset_score: {', '.join(missing)} not in {args.set} (run: bash tools/realset.sh)")
    per_au, missing, records = score_faces(args, faces, args.set, extra)
    clip_results = score_clips(args, clips, args.set, extra)
    table, summary = report(per_au, missing, records, clip_results)
    print(table)
    if args.json:
        with open(args.json + ".tmp", "w") as f:
            json.dump({"summary": summary, "per_au": {f"AU{a}": s for a, s in per_au.items()},
                       "faces": records, "clips": clip_results, "fit_options": extra}, f, indent=1)
        os.replace(args.json + ".tmp", args.json)


if __name__ == "__main__":
    main()
