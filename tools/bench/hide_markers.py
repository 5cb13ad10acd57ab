#!/usr/bin/env python3
"""Shadows, simulated on a measurements file: in a random share of frames one marker of each
pair is removed -- the left colour marker of every pair and the tags beside it (ids 0 and 2).

    tools/bench/hide_markers.py IN.jsonl OUT.jsonl [--share 0.3] [--seed 1]

Then `optikin estimate LOG --measurements OUT.jsonl` shows what the estimator makes of it
(docs/estimation.md). Standard library only."""
import argparse
import json
import random


def hidden(m):
    if m["type"] == "colour_marker":
        return m["id"].endswith("_left")
    if m["type"] == "tag_corner":
        return m["id"].split(":")[0] in ("0", "2")
    return False


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("inp")
    ap.add_argument("out")
    ap.add_argument("--share", type=float, default=0.3)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    rng = random.Random(a.seed)
    frames = hit = 0
    with open(a.inp) as fin, open(a.out, "w") as fout:
        for line in fin:
            if not line.strip():
                continue
            f = json.loads(line)
            frames += 1
            if rng.random() < a.share:
                hit += 1
                f["measurements"] = [m for m in f["measurements"] if not hidden(m)]
            fout.write(json.dumps(f) + "\n")
    print(f"{hit} of {frames} frames with one marker of each pair hidden")


if __name__ == "__main__":
    main()
