#!/usr/bin/python3
"""Change detection on synthetic two-epoch flights: per-building F1 per label, height-change error,
recall against |dh| and false alarms on unchanged buildings.

For each seed: `skysweep synth flight --seed S --changes S ...` renders an edited town and writes
the original as the city model with the exact labels (city_model/changes_gt.json); `skysweep run
--city-model ... --city-transform ...` labels the buildings (changes.json). A building counts when
some key-frame of the run sees it (its ground-truth frames); an "unobserved" answer for it is a
miss. New buildings match when the predicted footprint's centre lies in the true footprint grown
by 3 m.

  eval/change_detection_eval.py build/bin/skysweep --seeds 301-306 --out build-eval/change
  (extra synth flags after --synth, extra run flags after --run)
"""
import argparse
import json
import os
import subprocess
import sys
from collections import defaultdict

LABELS = ["unchanged", "demolished", "height_changed", "new"]


def seeds_of(text):
    out = []
    for part in text.split(","):
        if "-" in part:
            a, b = part.split("-")
            out += list(range(int(a), int(b) + 1))
        else:
            out.append(int(part))
    return out


def run(cmd):
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if r.returncode != 0:
        sys.exit("failed: " + " ".join(cmd) + "\n" + r.stdout[-2000:])
    return r.stdout


def inside(p, poly, grow):
    xs = [q[0] for q in poly]
    ys = [q[1] for q in poly]
    return min(xs) - grow <= p[0] <= max(xs) + grow and min(ys) - grow <= p[1] <= max(ys) + grow


def evaluate(flight, result):
    gt = json.load(open(os.path.join(flight, "city_model", "changes_gt.json")))
    pred = json.load(open(os.path.join(result, "changes.json")))
    summary = json.load(open(os.path.join(result, "summary.json")))
    key_frames = {k["name"] for k in summary["key_frames"]}
    by_id = {b["id"]: b for b in pred["buildings"]}
    rows = []  # (true label, predicted label, true dh, predicted dh)
    for b in gt["buildings"]:
        if not key_frames.intersection(b["frames"]):
            continue
        p = by_id[b["id"]]
        rows.append((b["label"], p["label"], b.get("dh_m", 0.0), p["dh_m"]))
    seen_new = [n for n in gt["new"] if key_frames.intersection(n["frames"])]
    matched = set()
    new_fp = 0
    for n in pred["new"]:
        fx = [q[0] for q in n["footprint"]]
        fy = [q[1] for q in n["footprint"]]
        c = ((min(fx) + max(fx)) / 2, (min(fy) + max(fy)) / 2)
        hit = [i for i, g in enumerate(seen_new) if inside(c, g["footprint"], 3.0)]
        if hit:
            matched.add(hit[0])
        else:
            new_fp += 1
    times = [k["timings_ms"] for k in summary["key_frames"]]
    return rows, len(seen_new), len(matched), new_fp, times


def plot_recall(figures, path):
    """Bars of recall per 0.5 m bin of |dh| (count above each), the false-alarm rate as a line."""
    from PIL import Image, ImageDraw
    bins = figures["recall_by_abs_dh"]
    w, h, left, bottom = 640, 360, 60, 50
    im = Image.new("RGB", (w, h), "white")
    d = ImageDraw.Draw(im)
    plot_w, plot_h = w - left - 20, h - bottom - 40
    d.text((left, 10), "recall of height changes vs |dh| (%s, %d buildings)" %
           (figures["seeds"], figures["buildings"]), fill="black")
    for k in range(0, 11):
        y = h - bottom - plot_h * k / 10
        d.line([(left, y), (left + plot_w, y)], fill=(225, 225, 225))
        d.text((5, y - 6), "%.1f" % (k / 10), fill="black")
    n = max(1, len(bins))
    bw = plot_w / n
    for i, (label, (hit, total)) in enumerate(bins.items()):
        r = hit / max(1, total)
        x0 = left + i * bw + 4
        d.rectangle([x0, h - bottom - plot_h * r, x0 + bw - 8, h - bottom], fill=(40, 110, 255))
        d.text((x0, h - bottom + 5), label, fill="black")
        d.text((x0 + 2, h - bottom - plot_h * r - 14), "%d/%d" % (hit, total), fill="black")
    fa = figures["unchanged_flagged"]
    y = h - bottom - plot_h * fa
    d.line([(left, y), (left + plot_w, y)], fill=(230, 30, 30), width=2)
    d.text((left + plot_w - 230, y - 14), "unchanged flagged: %.3f" % fa, fill=(230, 30, 30))
    d.text((left + plot_w / 2 - 40, h - 18), "|dh| (m)", fill="black")
    im.save(path)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("skysweep")
    ap.add_argument("--seeds", default="301-306")
    ap.add_argument("--out", default="build-eval/change")
    ap.add_argument("--frames", type=int, default=13)
    ap.add_argument("--model", default="obj", choices=["obj", "gml"])
    ap.add_argument("--synth", nargs=argparse.REMAINDER, default=[])
    ap.add_argument("--run", dest="run_flags", default="", help="extra run flags, one string")
    ap.add_argument("--refine", action="store_true",
                    help="then `skysweep change --run ... --refine-registration` on each run")
    ap.add_argument("--json", help="write the figures here")
    ap.add_argument("--plot", help="draw recall against |dh| (PNG, needs PIL)")
    a = ap.parse_args()
    all_rows, n_new, n_new_hit, n_new_fp, times = [], 0, 0, 0, []
    for s in seeds_of(a.seeds):
        flight = os.path.join(a.out, "flight_%d" % s)
        result = os.path.join(a.out, "run_%d" % s)
        if not os.path.isdir(flight):
            run([a.skysweep, "synth", "flight", "--seed", str(s), "--changes", str(s),
                 "--frames", str(a.frames), "--out", flight] + a.synth)
        cm = os.path.join(flight, "city_model")
        run([a.skysweep, "run", "--sparse", flight + "/sparse", "--images", flight + "/images",
             "--out", result, "--city-model", os.path.join(cm, "city." + a.model),
             "--city-transform", os.path.join(cm, "transform.json"), "--outputs", "depth",
             "--no-report"] + a.run_flags.split())
        if a.refine:
            run([a.skysweep, "change", "--run", result, "--city-model",
                 os.path.join(cm, "city." + a.model), "--city-transform",
                 os.path.join(cm, "transform.json"), "--refine-registration"])
        rows, nn, nh, nfp, t = evaluate(flight, result)
        all_rows += rows
        n_new += nn
        n_new_hit += nh
        n_new_fp += nfp
        times += t
    figures = {"seeds": a.seeds, "buildings": len(all_rows), "f1": {}}
    for lab in LABELS[:3]:
        tp = sum(1 for t, p, _, _ in all_rows if t == lab and p == lab)
        fp = sum(1 for t, p, _, _ in all_rows if t != lab and p == lab)
        fn = sum(1 for t, p, _, _ in all_rows if t == lab and p != lab)
        f1 = 2 * tp / max(1, 2 * tp + fp + fn)
        figures["f1"][lab] = {"f1": round(f1, 3), "tp": tp, "fp": fp, "fn": fn}
    big = [(t, p) for t, p, dh, _ in all_rows if t == "height_changed" and abs(dh) >= 3]
    other = [(t, p) for t, p, dh, _ in all_rows if not (t == "height_changed" and abs(dh) < 3)]
    tp = sum(1 for t, p in big if p == "height_changed")
    fp = sum(1 for t, p in other if t != "height_changed" and p == "height_changed")
    figures["f1"]["height_changed_3m"] = {
        "f1": round(2 * tp / max(1, 2 * tp + fp + len(big) - tp), 3), "tp": tp, "fp": fp,
        "fn": len(big) - tp}
    f1n = 2 * n_new_hit / max(1, 2 * n_new_hit + n_new_fp + (n_new - n_new_hit))
    figures["f1"]["new"] = {"f1": round(f1n, 3), "tp": n_new_hit, "fp": n_new_fp,
                            "fn": n_new - n_new_hit}
    confusion = defaultdict(lambda: defaultdict(int))
    for t, p, _, _ in all_rows:
        confusion[t][p] += 1
    figures["confusion"] = {t: dict(v) for t, v in confusion.items()}
    unchanged = [p for t, p, _, _ in all_rows if t == "unchanged"]
    figures["unchanged_flagged"] = round(
        sum(1 for p in unchanged if p == "height_changed") / max(1, len(unchanged)), 3)
    # Recall of height changes against |dh| (bins of 0.5 m) and the dh error.
    bins = defaultdict(lambda: [0, 0])
    errors = []
    for t, p, dh, pdh in all_rows:
        if t != "height_changed":
            continue
        b = min(5.5, int(abs(dh) * 2) / 2.0)
        bins[b][1] += 1
        if p == "height_changed":
            bins[b][0] += 1
            errors.append(abs(pdh - dh))
    figures["recall_by_abs_dh"] = {"%.1f-%.1f" % (b, b + 0.5): [h, n] for b, (h, n) in
                                   sorted(bins.items())}
    errors.sort()
    figures["dh_error_median_m"] = round(errors[len(errors) // 2], 3) if errors else None
    per = defaultdict(list)
    for t in times:
        per["change"].append(t.get("change.render", 0) + t.get("change.compare", 0))
        per["depth"].append(t.get("depth", 0))
        per["detect"].append(t.get("detect", 0))
    figures["mean_ms"] = {k: round(sum(v) / max(1, len(v)), 1) for k, v in per.items()}
    print(json.dumps(figures, indent=1))
    if a.plot:
        plot_recall(figures, a.plot)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(figures, f, indent=1)


if __name__ == "__main__":
    main()
