#!/usr/bin/python3
"""The PNG of `platehand latency --vs-cyclictest`: our RT loop's wake-up latency beside
cyclictest's at the same period, priority and CPU, as step CCDFs (the fraction of cycles
that woke at least this late), with p50, p99 and max marked, and the machine it ran on
written on the figure.

usage: latency_plot.py HISTOGRAMS.json OUT.png   (Debian python3-matplotlib)
"""
import json
import os
import platform
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

TEXT_PT = 10


def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    with open(sys.argv[1]) as f:
        d = json.load(f)
    plt.rcParams.update({"font.size": TEXT_PT, "legend.fontsize": TEXT_PT})
    fig, ax = plt.subplots(figsize=(10, 5.6))
    for key, label, color in (("platehand", "platehand RT loop", "tab:blue"), ("cyclictest", "cyclictest", "tab:orange")):
        bins = sorted((b[0], b[1]) for b in d[key]["histogram"] if b[1] > 0)
        total = sum(n for _, n in bins)
        if total == 0:
            continue
        # CCDF: at each bin's edge, the fraction of cycles at or above it.
        xs, ys, above = [], [], total
        for us, n in bins:
            xs.append(max(us, 0.5))
            ys.append(above / total)
            above -= n
        ax.step(xs, ys, where="post", color=color, linewidth=1.6,
                label="{}: p50 {:.3g}, p99 {:.3g}, max {:.3g} us ({} cycles)".format(
                    label, d[key]["p50_us"], d[key]["p99_us"], d[key]["max_us"], total))
        for q, style, name in (("p50_us", ":", "p50"), ("p99_us", "--", "p99"), ("max_us", "-", "max")):
            v = max(d[key][q], 0.5)
            ax.axvline(v, color=color, linestyle=style, linewidth=0.9)
            ax.annotate(name, (v, 1.0), xytext=(2, -12 if key == "platehand" else -26), textcoords="offset points",
                        color=color, fontsize=TEXT_PT)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wake-up latency past the deadline (µs)")
    ax.set_ylabel("fraction of cycles at least this late")
    ax.set_title("Wake-up latency at a {} µs period, {} s each".format(d["period_us"], d["seconds"]))
    ax.legend(loc="lower left")
    ax.grid(True, which="both", alpha=0.3)
    load = os.getloadavg()
    cpu = d["cpu"]
    fig.text(0.01, 0.01,
             "host {}, kernel {}, {}; SCHED_FIFO priority {}, {}; load average {:.2f} {:.2f} {:.2f} at the end. "
             "p99 ratio (platehand / cyclictest) {:.3g}, max ratio {:.3g}.".format(
                 platform.node(), platform.release(), cpu_model(), d["priority"],
                 "pinned to CPU {}".format(cpu) if cpu >= 0 else "not pinned", load[0], load[1], load[2],
                 d["ratio_p99"], d["ratio_max"]),
             fontsize=TEXT_PT, wrap=True)
    fig.tight_layout(rect=(0, 0.09, 1, 1))
    fig.savefig(sys.argv[2], dpi=110)


if __name__ == "__main__":
    main()
