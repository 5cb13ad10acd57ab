#!/usr/bin/env python3
"""Benchmark over randomised worlds (docs/synthetic-world.md, "Randomised worlds").

Renders N drives with `optikin synth --randomise SEED`, estimates each with both methods as a
user would (`optikin estimate LOG`: only the log's rover and camera files), and prints per seed
and over all: frames estimated, MAE per joint, share of frames within 2 sigma, the largest wheel
drift and whole wheel turns lost, against issue 25's targets (which hold for the worst seed).

  python3 tools/bench/worlds_bench.py [--optikin build/optikin] [--seeds 1-20] [--duration 40]
                                      [--preset short] [--work /tmp/optikin_worlds] [--json F]
                                      [--estimate-response]

Logs already rendered under --work are reused (delete the folder to re-render).
--estimate-response estimates each world with its camera file less the `response` key, as a user
who never wrote one would: optikin then reads the response from the frames.
"""
import argparse
import json
import math
import os
import subprocess
import sys

JOINT_KIND = {"roll": ("deg", 0.03), "steer": ("deg", 0.1), "height": ("mm", 0.1),
              "wheel": ("deg", 0.5)}


def kind_of(name):
    for k in JOINT_KIND:
        if k in name:
            return k
    return "wheel"


def scaled(kind, value):
    if value is None:  # NaN in the JSON: nothing to compare
        return None
    return value * 1000 if JOINT_KIND[kind][0] == "mm" else math.degrees(value)


def parse_seeds(text):
    out = []
    for part in text.split(","):
        if "-" in part:
            a, b = part.split("-")
            out.extend(range(int(a), int(b) + 1))
        else:
            out.append(int(part))
    return out


def run(cmd, log):
    with open(log, "w") as f:
        r = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT)
    if r.returncode != 0:
        sys.exit(f"worlds_bench: {' '.join(cmd)} failed ({r.returncode}); see {log}")


def world(args, seed):
    log = os.path.join(args.work, f"world_{seed}")
    est = log + "_estimate" + (f"_smooth_{args.smooth}" if args.smooth else "")
    if not os.path.exists(os.path.join(log, "truth", "world.txt")):
        subprocess.run(["rm", "-rf", log, est])
        run([args.optikin, "synth", "--preset", args.preset, "--duration", str(args.duration),
             "--randomise", str(seed), "--threads", str(args.threads), "--out", log],
            log + ".synth.txt")
    if args.estimate_response:
        # The camera file as a user might write it, without the response: optikin estimates it
        # from the frames (docs/camera-formats.md); its own estimates go beside the others.
        est = log + "_estimate_noresponse"
        cam = os.path.join(log, "camera_noresponse.yaml")
        with open(os.path.join(log, "camera.yaml")) as f:
            lines = [l for l in f if not l.startswith("response")]
        with open(cam, "w") as f:
            f.writelines(lines)
    if not os.path.exists(os.path.join(est, "truth_summary.json")):
        subprocess.run(["rm", "-rf", est])
        cmd = [args.optikin, "estimate", log, "--method", "both", "--out", est]
        if args.smooth:
            cmd += ["--smooth", args.smooth]
        if args.estimate_response:
            cmd += ["--camera", cam]
        run(cmd, log + (".est_noresponse.txt" if args.estimate_response else ".est.txt"))
    with open(os.path.join(est, "truth_summary.json")) as f:
        summary = json.load(f)
    info = {}
    with open(os.path.join(log, "truth", "world.txt")) as f:
        for line in f:
            k, _, v = line.strip().partition(" ")
            info[k] = v
    return summary, info


def method_row(m):
    row = {"estimated": m["frames_estimated"] / max(1, m["frames"]), "joints": {},
           "turns_lost": 0, "max_drift_rad": 0.0}
    for name, j in m["joints"].items():
        k = kind_of(name)
        row["joints"][name] = {"mae": scaled(k, j["mae"]), "cov": j["coverage_2sigma"], "kind": k}
    for name, w in m.get("wheels", {}).items():
        row["joints"][name]["mae_known"] = scaled("wheel", w.get("mae_known"))
        row["joints"][name]["known"] = w.get("known_fraction")
        row["max_drift_rad"] = max(row["max_drift_rad"], w["max_drift_rad"])
        row["turns_lost"] += int(round(w["max_drift_rad"] / (2 * math.pi)))
    return row


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--optikin", default="build/optikin")
    p.add_argument("--seeds", default="1-20")
    p.add_argument("--duration", type=float, default=40)
    p.add_argument("--preset", default="short")
    p.add_argument("--threads", type=int, default=os.cpu_count() or 2)
    p.add_argument("--work", default="/tmp/optikin_worlds")
    p.add_argument("--json", help="write every figure here")
    p.add_argument("--smooth", choices=["none", "wheels", "all"],
                   help="the joint method's offline smoothing (default: optikin estimate's)")
    p.add_argument("--estimate-response", action="store_true",
                   help="estimate with each world's camera file less its response key "
                        "(optikin estimates the response from the frames)")
    args = p.parse_args()
    os.makedirs(args.work, exist_ok=True)
    seeds = parse_seeds(args.seeds)
    results = {}
    for seed in seeds:
        summary, info = world(args, seed)
        results[seed] = {"world": info,
                         "methods": {k: method_row(v) for k, v in summary["methods"].items()}}
        print(f"seed {seed}: {info.get('layout', '')}; {info.get('camera', '')} "
              f"{info.get('response', '')}, {info.get('fps', '')} frames/s", flush=True)
    for method in ("joint", "sequential"):
        rows = [(s, r["methods"][method]) for s, r in results.items() if method in r["methods"]]
        if not rows:
            continue
        names = list(rows[0][1]["joints"].keys())
        print(f"\n{method}: MAE [deg, mm] / share within 2 sigma, per seed")
        print("seed  est%  " + " ".join(f"{n[:13]:>13}" for n in names) + "  drift_rad turns")
        for s, r in rows:
            cells = " ".join(f"{r['joints'][n]['mae']:6.3f}/{100 * r['joints'][n]['cov']:3.0f}%"
                             .rjust(13) for n in names)
            print(f"{s:4d} {100 * r['estimated']:5.1f}  {cells}  {r['max_drift_rad']:9.3f} "
                  f"{r['turns_lost']:5d}")
        print("worst seed per joint (MAE; lowest 2 sigma share), against issue 25's targets:")
        for n in names:
            k = rows[0][1]["joints"][n]["kind"]
            unit, target = JOINT_KIND[k]
            worst = max(rows, key=lambda sr: sr[1]["joints"][n]["mae"])
            low = min(rows, key=lambda sr: sr[1]["joints"][n]["cov"])
            mean = sum(r["joints"][n]["mae"] for _, r in rows) / len(rows)
            ok = worst[1]["joints"][n]["mae"] <= target
            print(f"  {n:18s} mean {mean:7.3f} {unit}, worst {worst[1]['joints'][n]['mae']:7.3f} "
                  f"(seed {worst[0]}; target {target} {unit}: {'met' if ok else 'NOT met'}), "
                  f"2 sigma lowest {100 * low[1]['joints'][n]['cov']:.0f}% (seed {low[0]})")
        # A wheel's absolute angle is unobservable before its first correction marker: the MAE
        # above counts those frames (at sd ~pi), this only the frames that claim to know it.
        wheels = [n for n in names if rows[0][1]["joints"][n]["kind"] == "wheel"]
        if wheels:
            print("wheels where their angle is known (sd < 0.1 rad): MAE deg, share of frames")
            for n in wheels:
                known = [(s, r["joints"][n]) for s, r in rows]
                never = [s for s, j in known if j.get("mae_known") is None]
                have = [(s, j) for s, j in known if j.get("mae_known") is not None]
                if not have:
                    print(f"  {n:18s} never known")
                    continue
                w = max(have, key=lambda sj: sj[1]["mae_known"])
                low = min(have, key=lambda sj: sj[1]["known"])
                print(f"  {n:18s} worst {w[1]['mae_known']:6.3f} (seed {w[0]}; target 0.5 deg: "
                      f"{'met' if w[1]['mae_known'] <= 0.5 else 'NOT met'}), known in "
                      f"{100 * low[1]['known']:.0f}% of frames or more (seed {low[0]})"
                      + (f", never known in seeds {', '.join(map(str, never))}" if never else ""))
        est = min(r["estimated"] for _, r in rows)
        turns = sum(r["turns_lost"] for _, r in rows)
        drift = max(r["max_drift_rad"] for _, r in rows)
        print(f"  frames estimated: lowest {100 * est:.1f}% (target 99%); wheel drift: largest "
              f"{drift:.3f} rad (target 0.03); whole turns lost: {turns} (target 0)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
