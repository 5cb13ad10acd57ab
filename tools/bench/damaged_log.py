#!/usr/bin/env python3
"""The damaged-log benchmark (docs/errors.md, "A damaged log, measured").

Renders `dataset1` once (kept in DIR/dataset1), replays it, then replays a copy of it in which
5 % of the frames' images are deleted, 1 % are corrupted (half of them cut short, half with 64
bytes in the middle overwritten) and reference/data.csv is cut in the middle of a line at 90 %
of its length, as a dead battery would leave it. Checks that the damaged replay finishes, that
metrics.json lists exactly the damaged frames (and the cut line among its warnings), and prints
each joint's figures on the clean and the damaged log with their difference in standard errors
(the metrics on the remaining frames must match the clean run's within noise). Exit 1 when a
check fails. The frames to damage are drawn with a seeded generator.

    python3 tools/bench/damaged_log.py [--dir out/damaged_bench] [--optikin build/optikin]
"""
import argparse
import csv
import json
import math
import os
import random
import shutil
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def run(cmd, log_path):
    start = time.time()
    with open(log_path, "w") as log:
        code = subprocess.call(cmd, stdout=log, stderr=subprocess.STDOUT)
    return code, time.time() - start


def read_errors(path):
    """errors.csv: {timestamp: {joint: error}} (empty cells left out)."""
    out = {}
    with open(path) as f:
        rows = csv.reader(f)
        header = next(rows)
        joints = [h[: -len("_error")] for h in header[1:] if h.endswith("_error")]
        for row in rows:
            t = int(row[0])
            e = {}
            for k, j in enumerate(joints):
                cell = row[2 + 2 * k]
                if cell:
                    e[j] = float(cell)
            out[t] = e
    return joints, out


def mae_and_se(values):
    """The mean absolute error and its standard error. Errors of successive frames are
    correlated (a wheel's drift most of all), so the standard error counts the effective number
    of independent frames, n (1 - r) / (1 + r) with r the lag-1 autocorrelation of |error|."""
    a = [abs(v) for v in values]
    n = len(a)
    if n < 3:
        return float("nan"), float("nan")
    m = sum(a) / n
    d = [x - m for x in a]
    var = sum(x * x for x in d) / (n - 1)
    r = sum(d[i] * d[i + 1] for i in range(n - 1)) / ((n - 1) * var) if var > 0 else 0.0
    r = min(max(r, 0.0), 0.999)
    n_eff = max(2.0, n * (1 - r) / (1 + r))
    return m, math.sqrt(var / n_eff)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dir", default="out/damaged_bench")
    ap.add_argument("--optikin", default=os.path.join(ROOT, "build", "optikin"))
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    if not os.access(a.optikin, os.X_OK):
        sys.exit(f"no {a.optikin}: build first (bash tools/build.sh)")
    os.makedirs(a.dir, exist_ok=True)
    clean = os.path.join(a.dir, "dataset1")
    if not os.path.exists(os.path.join(clean, "done")):
        shutil.rmtree(clean, ignore_errors=True)
        code, secs = run([a.optikin, "synth", "--preset", "dataset1", "--out", clean],
                         os.path.join(a.dir, "synth.log"))
        if code:
            sys.exit(f"synth failed: see {a.dir}/synth.log")
        open(os.path.join(clean, "done"), "w").write("rendered\n")
        print(f"rendered dataset1 in {secs:.0f} s")

    # The damaged copy: the images hard-linked (never written through), the damaged ones new.
    damaged = os.path.join(a.dir, "dataset1_damaged")
    shutil.rmtree(damaged, ignore_errors=True)
    shutil.copytree(clean, damaged, copy_function=os.link)
    with open(os.path.join(clean, "cam0", "data.csv")) as f:
        rows = [line.strip().split(",") for line in f.readlines()[1:] if line.strip()]
    n = len(rows)
    rng = random.Random(a.seed)
    order = list(range(n))
    rng.shuffle(order)
    n_deleted, n_corrupt = round(0.05 * n), round(0.01 * n)
    deleted = sorted(order[:n_deleted])
    corrupt = sorted(order[n_deleted:n_deleted + n_corrupt])
    data = os.path.join(damaged, "cam0", "data")
    for i in deleted:
        os.remove(os.path.join(data, rows[i][1]))
    for k, i in enumerate(corrupt):
        path = os.path.join(data, rows[i][1])
        with open(path, "rb") as f:
            png = f.read()
        os.remove(path)  # the hard link, not the clean log's file
        if k % 2 == 0:
            png = png[: len(png) // 2]
        else:
            mid = len(png) // 2
            png = png[:mid] + bytes(rng.randrange(256) for _ in range(64)) + png[mid + 64:]
        with open(path, "wb") as f:
            f.write(png)
    ref = os.path.join(damaged, "reference", "data.csv")
    with open(ref, "rb") as f:
        text = f.read()
    os.remove(ref)
    cut = int(0.9 * len(text))
    while text[cut - 1:cut] in (b"\n", b","):  # in the middle of a number
        cut += 1
    with open(ref, "wb") as f:
        f.write(text[:cut])
    print(f"{n} frames: {len(deleted)} images deleted, {len(corrupt)} corrupted; "
          f"reference/data.csv cut at byte {cut} of {len(text)}")

    results = {}
    for name, log in (("clean", clean), ("damaged", damaged)):
        out = os.path.join(a.dir, "replay_" + name)
        code, secs = run([a.optikin, "replay", log, "--out", out, "--no-plots"],
                         os.path.join(a.dir, f"replay_{name}.log"))
        if code:
            sys.exit(f"replay of the {name} log failed (exit {code}): see {a.dir}/replay_{name}.log")
        with open(os.path.join(out, "metrics.json")) as f:
            results[name] = (out, json.load(f), secs)
        print(f"replay {name}: {secs:.1f} s")

    ok = True
    m = results["damaged"][1]
    stamps = [int(r[0]) for r in rows]
    want = {stamps[i]: "missing" for i in deleted}
    want.update({stamps[i]: "cannot read the image" for i in corrupt})
    got = {s["timestamp_ns"]: s["reason"] for s in m["skipped_frames"]}
    if set(got) != set(want):
        ok = False
        print(f"FAIL: skipped frames differ: {len(set(got) - set(want))} extra, "
              f"{len(set(want) - set(got))} not reported")
    wrong = [t for t in want if t in got and want[t] not in got[t]]
    if wrong:
        ok = False
        print(f"FAIL: {len(wrong)} skipped frames with another reason, e.g. {got[wrong[0]]}")
    if m["frames_skipped"] != len(want) or m["frames_processed"] != n:
        ok = False
        print(f"FAIL: frames_skipped {m['frames_skipped']}, frames_processed {m['frames_processed']}")
    if not any("no line end" in w and "reference/data.csv" in w for w in m["warnings"]):
        ok = False
        print("FAIL: no warning for the cut reference line")
    print(f"reported: {m['frames_skipped']} frames skipped "
          f"({sum('missing' in r for r in got.values())} missing, "
          f"{sum('cannot read' in r for r in got.values())} unreadable), "
          f"{'exactly the damaged ones' if set(got) == set(want) else 'NOT the damaged ones'}; "
          f"warnings: {len(m['warnings'])}")

    # Each joint: MAE on the clean log (all frames, and the frames the damaged run compared),
    # on the damaged log, and the difference in standard errors of the damaged run's MAE.
    print(f"\n{'method':<11}{'joint':<18}{'unit':<5}{'clean MAE':>11}{'same frames':>13}"
          f"{'damaged':>11}{'diff %':>8}{'diff/SE':>9}{'frames':>8}")
    worst = 0.0
    for method in ("joint", "sequential"):
        joints, e_clean = read_errors(os.path.join(results["clean"][0], method, "errors.csv"))
        _, e_dam = read_errors(os.path.join(results["damaged"][0], method, "errors.csv"))
        for j in joints:
            unit = "mm" if j.endswith("height") else "deg"
            scale = 1e3 if unit == "mm" else 180 / math.pi
            all_clean = [e[j] for e in e_clean.values() if j in e]
            common = [t for t, e in e_dam.items() if j in e and j in e_clean.get(t, {})]
            same = [e_clean[t][j] for t in common]
            dam = [e_dam[t][j] for t in common]
            m_all, _ = mae_and_se(all_clean)
            m_same, se_same = mae_and_se(same)
            m_dam, se_dam = mae_and_se(dam)
            z = (m_dam - m_same) / math.hypot(se_same, se_dam) if se_dam > 0 else 0.0
            worst = max(worst, abs(z))
            rel = 100 * (m_dam - m_same) / m_same if m_same > 0 else 0.0
            print(f"{method:<11}{j:<18}{unit:<5}{m_all * scale:>11.4f}{m_same * scale:>13.4f}"
                  f"{m_dam * scale:>11.4f}{rel:>8.1f}{z:>9.2f}{len(common):>8}")
        for label, res in (("clean", results["clean"][1]), ("damaged", m)):
            drift = max(w["max_drift_rad"] or 0 for w in res["methods"][method]["wheels"].values())
            print(f"{method:<11}{'max wheel drift':<18}{'rad':<5}{'':>11}{'':>13}"
                  f"{drift:>11.4f}  ({label})")
    print(f"\nlargest |difference| / standard error: {worst:.2f} (within noise: < 3)")
    if worst >= 3:
        ok = False
        print("FAIL: the damaged run's metrics are not within noise of the clean run's")
    print("damaged log: " + ("all checks passed" if ok else "CHECKS FAILED"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
