#!/usr/bin/python3
"""The histogram PNG of `platehand latency --vs-cyclictest`: our RT loop's wake-up latency
beside cyclictest's at the same period, priority and CPU, on log axes.

usage: latency_plot.py HISTOGRAMS.json OUT.png   (Debian python3-matplotlib)
"""
import json
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    with open(sys.argv[1]) as f:
        d = json.load(f)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for key, label, color in (("platehand", "platehand latency (RT loop)", "tab:blue"),
                              ("cyclictest", "cyclictest", "tab:orange")):
        bins = sorted((max(b[0], 1.0), b[1]) for b in d[key]["histogram"] if b[1] > 0)
        if not bins:
            continue
        # Only bins that hold cycles are drawn: a line never bridges empty latencies.
        ax.plot([b[0] for b in bins], [b[1] for b in bins], ".", markersize=3, color=color,
                label="{} (p99 {:.3g} us, max {:.3g} us)".format(label, d[key]["p99_us"], d[key]["max_us"]))
        ax.axvline(d[key]["p99_us"], color=color, linestyle="--", linewidth=0.8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wake-up latency past the deadline (us, 1 us bins; dashed: p99)")
    ax.set_ylabel("cycles")
    ax.set_title("Wake-up latency at {} us, SCHED_FIFO {}, {} s each".format(d["period_us"], d["priority"], d["seconds"]))
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    fig.text(0.01, 0.01, "p99 ratio (platehand / cyclictest) {:.3g}, max ratio {:.3g}".format(
        d["ratio_p99"], d["ratio_max"]), fontsize=8)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    fig.savefig(sys.argv[2], dpi=110)


if __name__ == "__main__":
    main()
