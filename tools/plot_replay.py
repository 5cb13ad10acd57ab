#!/usr/bin/python3
"""Plots of an `optikin replay` folder (docs/replay.md).

    plot_replay.py DIR

reads DIR/metrics.json and DIR/<method>/{states,errors}.csv and writes into DIR/plots/:
  <joint>.png             the estimate of every method with its +-2 sigma band against the
                          reference (top) and the error with its +-2 sigma band (bottom)
  error_histograms.png    the error distribution of every joint, methods overlaid
  summary.png             MAE per joint and method, 2-sigma coverage, maximum wheel drift

Angles are shown in degrees (wheel errors too; wheel angles themselves in rad), lengths in mm.
Needs Debian's python3-matplotlib (tools/install-deps.sh installs it).
"""
import csv
import json
import math
import os
import sys
import traceback

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib import ticker  # noqa: E402

COLOURS = {"joint": "#1f77b4", "sequential": "#d62728"}
FALLBACK = ["#2ca02c", "#9467bd", "#8c564b"]


def read_csv(path):
    """Columns of a CSV with a `#timestamp [ns]` header as lists; empty cells are NaN."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header = [h.strip() for h in rows[0]]
    header[0] = "t"
    cols = {h: [] for h in header}
    for row in rows[1:]:
        for h, cell in zip(header, row):
            try:
                cols[h].append(float(cell) if cell != "" else math.nan)
            except ValueError:
                cols[h].append(math.nan)
    return cols


def colour(method, k):
    return COLOURS.get(method, FALLBACK[k % len(FALLBACK)])


def unit_of(info):
    return ("deg", 180 / math.pi) if info["unit"] == "rad" else ("mm", 1000.0)


def run_split(tasks):
    """Runs the tasks, half of them in a forked child when there is a second core."""
    if (os.cpu_count() or 1) < 2 or len(tasks) < 2 or not hasattr(os, "fork"):
        for t in tasks:
            t()
        return
    mine, theirs = tasks[0::2], tasks[1::2]
    pid = os.fork()
    if pid == 0:
        code = 0
        try:
            for t in theirs:
                t()
        except BaseException:  # noqa: B902 - report anything, then leave without cleanup
            traceback.print_exc()
            code = 1
        sys.stdout.flush()
        os._exit(code)
    for t in mine:
        t()
    _, status = os.waitpid(pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit("a plotting process failed (its error is above)")


def main(out_dir):
    with open(os.path.join(out_dir, "metrics.json")) as f:
        metrics = json.load(f)
    methods = list(metrics["methods"].keys())
    if not methods:
        raise SystemExit("metrics.json lists no method")
    data = {}
    for m in methods:
        states = read_csv(os.path.join(out_dir, m, "states.csv"))
        errors = read_csv(os.path.join(out_dir, m, "errors.csv"))
        data[m] = (states, errors)
    joints = list(metrics["methods"][methods[0]]["joints"].keys())
    wheels = set(metrics["methods"][methods[0]].get("wheels", {}).keys())
    t0 = data[methods[0]][0]["t"][0] if data[methods[0]][0]["t"] else 0.0
    plots = os.path.join(out_dir, "plots")
    os.makedirs(plots, exist_ok=True)
    title = os.path.basename(os.path.normpath(metrics.get("log", out_dir)))
    if metrics.get("interrupted"):
        title += " (interrupted: partial)"

    def plot_joint(name):
        info = metrics["methods"][methods[0]]["joints"][name]
        unit, scale = unit_of(info)
        wheel = name in wheels
        ref_sigma = metrics.get("reference_sigma", {}).get(name, 0.0)
        fig, (top, bottom) = plt.subplots(2, 1, figsize=(11, 6.5), sharex=True,
                                          gridspec_kw={"height_ratios": [3, 2]})
        value_scale = 1.0 if wheel else scale
        value_unit = "rad" if wheel else unit
        ref_drawn = False
        for k, m in enumerate(methods):
            states, errors = data[m]
            t = [(x - t0) * 1e-9 for x in states["t"]]
            v = states[name]
            s = states[name + "_sigma"]
            c = colour(m, k)
            if not ref_drawn:
                ref = errors[name + "_reference"]
                top.plot(t, [r * value_scale for r in ref], color="black", lw=1.0,
                         label="reference (" + metrics.get("reference", "reference") + ")")
                ref_drawn = True
            top.plot(t, [x * value_scale for x in v], color=c, lw=0.9, label=m)
            top.fill_between(t, [(x - 2 * y) * value_scale for x, y in zip(v, s)],
                             [(x + 2 * y) * value_scale for x, y in zip(v, s)], color=c,
                             alpha=0.2, lw=0, label=m + " ±2σ")
            e = errors[name + "_error"]
            bottom.plot(t, [x * scale for x in e], color=c, lw=0.8, label=m)
            # The error is against a noisy sensor: its band is the estimate's sigma and the
            # reference's (reference/sensors.yaml) together, as the 2-sigma coverage counts it.
            band = [2 * math.sqrt(y * y + ref_sigma * ref_sigma) * scale for y in s]
            bottom.fill_between(t, [-b for b in band], band, color=c, alpha=0.15, lw=0)
        jm = {m: metrics["methods"][m]["joints"][name] for m in methods}
        summary = ", ".join(
            "%s MAE %s" % (m, "-" if jm[m]["mae"] is None else "%.3g %s" % (jm[m]["mae"] * scale,
                                                                             unit))
            for m in methods)
        top.set_title("%s — %s   (%s)" % (title, name, summary), fontsize=10)
        top.set_ylabel("%s [%s]" % (name, value_unit))
        top.legend(loc="best", fontsize=8, ncol=2)
        top.grid(alpha=0.3)
        bottom.axhline(0, color="black", lw=0.6)
        bottom.set_ylabel("error [%s]" % unit)
        bottom.set_title("error against the reference; band: ±2σ of the estimate%s" % (
            " and the reference sensor (σ = %.3g %s)" % (ref_sigma * scale, unit)
            if ref_sigma > 0 else ""), fontsize=9)
        bottom.set_xlabel("time since the first frame [s]")
        bottom.grid(alpha=0.3)
        finite = [abs(x * scale) for m in methods for x in data[m][1][name + "_error"]
                  if math.isfinite(x)]
        if finite:
            finite.sort()
            lim = finite[min(len(finite) - 1, int(0.995 * len(finite)))] * 1.5
            if lim > 0:
                bottom.set_ylim(-lim, lim)
        fig.tight_layout()
        fig.savefig(os.path.join(plots, name + ".png"), dpi=100)
        plt.close(fig)

    def plot_histograms():
        # Error histograms, one panel per joint.
        cols = 2 if len(joints) <= 4 else (3 if len(joints) <= 9 else 4)
        rows = int(math.ceil(len(joints) / cols))
        fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 2.8 * rows), squeeze=False)
        for i, name in enumerate(joints):
            ax = axes[i // cols][i % cols]
            unit, scale = unit_of(metrics["methods"][methods[0]]["joints"][name])
            series = {m: [x * scale for x in data[m][1][name + "_error"] if math.isfinite(x)]
                      for m in methods}
            everything = sorted(abs(x) for v in series.values() for x in v)
            if everything:
                lim = everything[min(len(everything) - 1, int(0.99 * len(everything)))] or 1e-9
                bins = [-lim + 2 * lim * b / 40 for b in range(41)]
                for k, m in enumerate(methods):
                    ax.hist([min(max(x, -lim), lim) for x in series[m]], bins=bins, alpha=0.5,
                            color=colour(m, k), label=m)
            ax.set_title(name, fontsize=9)
            ax.set_xlabel("error [%s]" % unit, fontsize=8)
            ax.tick_params(labelsize=7)
            if i == 0:
                ax.legend(fontsize=7)
        for j in range(len(joints), rows * cols):
            axes[j // cols][j % cols].axis("off")
        fig.suptitle("%s — error histograms (clipped at the 99th percentile)" % title, fontsize=10)
        fig.tight_layout()
        fig.savefig(os.path.join(plots, "error_histograms.png"), dpi=100)
        plt.close(fig)

    def plot_summary():
        # Summary: MAE per joint (log scale), 2-sigma coverage, wheel drift.
        fig, (ax_mae, ax_cov, ax_drift) = plt.subplots(
            1, 3, figsize=(15, 5), gridspec_kw={"width_ratios": [3, 3, 2]})
        width = 0.8 / len(methods)
        labels = []
        for i, name in enumerate(joints):
            unit, _ = unit_of(metrics["methods"][methods[0]]["joints"][name])
            labels.append("%s [%s]" % (name, unit))
        for k, m in enumerate(methods):
            mae, cover = [], []
            for name in joints:
                jm = metrics["methods"][m]["joints"][name]
                _, scale = unit_of(jm)
                mae.append((jm["mae"] or 0) * scale)
                cover.append(100 * (jm["coverage_2sigma"] or 0))
            x = [i + (k - (len(methods) - 1) / 2) * width for i in range(len(joints))]
            ax_mae.barh(x, mae, height=width, color=colour(m, k), label=m)
            ax_cov.barh(x, cover, height=width, color=colour(m, k), label=m)
            drift = [metrics["methods"][m]["wheels"][w]["max_drift_rad"] or 0 for w in sorted(wheels)]
            xd = [i + (k - (len(methods) - 1) / 2) * width for i in range(len(wheels))]
            ax_drift.barh(xd, drift, height=width, color=colour(m, k), label=m)
        for ax in (ax_mae, ax_cov):
            ax.set_yticks(range(len(joints)))
            ax.set_yticklabels(labels, fontsize=8)
            ax.invert_yaxis()
            ax.grid(axis="x", alpha=0.3)
        ax_mae.set_xscale("log")
        ax_mae.xaxis.set_major_locator(ticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        ax_mae.xaxis.set_major_formatter(ticker.FuncFormatter(lambda v, _: "%g" % v))
        ax_mae.xaxis.set_minor_formatter(ticker.NullFormatter())
        ax_mae.set_xlabel("MAE (deg or mm, log scale)")
        ax_mae.legend(fontsize=8)
        ax_cov.axvline(95.4, color="black", lw=0.8, ls="--")
        ax_cov.set_xlim(0, 100)
        ax_cov.set_xlabel("frames with |error| ≤ 2σ [%]  (dashed: 95.4% if σ is honest)")
        ax_drift.set_yticks(range(len(wheels)))
        ax_drift.set_yticklabels(sorted(wheels), fontsize=8)
        ax_drift.invert_yaxis()
        ax_drift.set_xlabel("maximum wheel drift [rad]")
        ax_drift.grid(axis="x", alpha=0.3)
        fig.suptitle("%s — %d frames, %.0f s, against %s" % (
            title, metrics["frames"], metrics.get("duration_s", 0), metrics.get("reference", "")),
            fontsize=11)
        fig.tight_layout()
        fig.savefig(os.path.join(plots, "summary.png"), dpi=100)
        plt.close(fig)
    # The figures are independent: two processes draw them when there are two cores.
    tasks = [lambda n=name: plot_joint(n) for name in joints] + [plot_histograms, plot_summary]
    run_split(tasks)
    print("wrote %d plots to %s" % (len(joints) + 2, plots))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit("usage: plot_replay.py DIR   (an `optikin replay` output folder)")
    main(sys.argv[1])
