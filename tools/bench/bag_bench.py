#!/usr/bin/env python3
"""Issue 30's targets on a rendered log: the log written to each bag format with its image files
as they are (a PNG log stays lossless), then

  1. `optikin estimate` on the folder and on each bag (the folder's camera file given to the bags
     too, as a user with a calibration would): states.csv must be byte-identical;
  2. `optikin bench` on the folder and on each bag, back to back, --repeat times: frames/s from
     the files on one and two threads.

    python3 tools/bench/bag_bench.py [--optikin build/optikin] [--log LOG] [--work DIR]
                                     [--frames 300] [--repeat 2]

LOG defaults to a `dataset1` rendered into WORK/dataset1 (~3.5 min). The writers are the
fixtures' (data/bags/make/: @mcap/core for MCAP, Debian's rosbag for ROS 1, Python's sqlite3 for
rosbag2); they need npm, python3-rosbag, python3-sensor-msgs.
"""
import argparse, filecmp, json, os, shutil, subprocess, sys, time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MAKE = os.path.join(ROOT, "data", "bags", "make")


def run(cmd, **kw):
    return subprocess.run(cmd, check=True, **kw)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--optikin", default=os.path.join(ROOT, "build", "optikin"))
    p.add_argument("--log")
    p.add_argument("--work", default=os.path.join(ROOT, "out", "bag_bench"))
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--repeat", type=int, default=2)
    a = p.parse_args()
    os.makedirs(a.work, exist_ok=True)
    log = a.log
    if not log:
        log = os.path.join(a.work, "dataset1")
        if not os.path.exists(os.path.join(log, "cam0", "data.csv")):
            run([a.optikin, "synth", "--preset", "dataset1", "--out", log], stdout=subprocess.DEVNULL)
    if not os.path.isdir(os.path.join(MAKE, "node_modules")):
        run(["npm", "ci", "--no-audit", "--no-fund"], cwd=MAKE, stdout=subprocess.DEVNULL)
    info = os.path.join(a.work, "camera_info.yaml")
    run([a.optikin, "camera", "convert", os.path.join(log, "camera.yaml"), info, "--to", "ros"],
        stdout=subprocess.DEVNULL)
    bags = {"mcap": os.path.join(a.work, "log.mcap"), "ros1": os.path.join(a.work, "log.bag"),
            "db3": os.path.join(a.work, "log_db3")}
    write_s = {}
    for kind, out in bags.items():
        t0 = time.time()
        if kind == "mcap":
            run(["node", os.path.join(MAKE, "log_to_mcap.mjs"), log, info, out])
        else:
            run(["/usr/bin/python3", os.path.join(MAKE, "log_to_bags.py"), kind, log, info, out])
        write_s[kind] = time.time() - t0
    rover = os.path.join(log, "rover.yaml")
    camera = os.path.join(log, "camera.yaml")

    def estimate(src, name):
        out = os.path.join(a.work, "est_" + name)
        shutil.rmtree(out, ignore_errors=True)
        t0 = time.time()
        run([a.optikin, "estimate", src, "--rover", rover, "--camera", camera, "--out", out],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return os.path.join(out, "states.csv"), time.time() - t0

    folder_states, folder_s = estimate(log, "folder")
    identical = {}
    est_s = {"folder": folder_s}
    for kind, src in bags.items():
        states, est_s[kind] = estimate(src, kind)
        identical[kind] = filecmp.cmp(folder_states, states, shallow=False)

    fps = {k: [] for k in ["folder"] + list(bags)}
    for _ in range(a.repeat):
        for name, src in [("folder", log)] + list(bags.items()):
            r = run([a.optikin, "bench", src, "--rover", rover, "--camera", camera, "--frames",
                     str(a.frames), "--json"], capture_output=True, text=True)
            j = json.loads(r.stdout)
            fps[name].append((j["fps_from_files_1thread"], j["fps_from_files_2threads"],
                              j["stages_ms"]["decode"]))

    size = lambda path: (sum(os.path.getsize(os.path.join(path, f)) for f in os.listdir(path))
                         if os.path.isdir(path) else os.path.getsize(path))
    frames = sum(1 for _ in open(os.path.join(log, "cam0", "data.csv"))) - 1
    print("log %s: %d frames; bench over its first %d, %d run(s) each, back to back" %
          (log, frames, a.frames, a.repeat))
    print("| source | size | written in | estimate | states.csv vs the folder | frames/s from files, 1 thread | 2 threads | decode ms |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for name in ["folder"] + list(bags):
        src = log if name == "folder" else bags[name]
        sz = size(os.path.join(src, "cam0", "data")) if name == "folder" else size(src)
        one = "–".join("%.0f" % f[0] for f in fps[name])
        two = "–".join("%.0f" % f[1] for f in fps[name])
        dec = "–".join("%.1f" % f[2] for f in fps[name])
        same = "—" if name == "folder" else ("identical" if identical[name] else "DIFFERENT")
        written = "—" if name == "folder" else "%.0f s" % write_s[name]
        print("| %s | %.2f GB | %s | %.0f s | %s | %s | %s | %s |" %
              (name, sz / 1e9, written, est_s[name], same, one, two, dec))
    return 0 if all(identical.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
