#!/usr/bin/python3
"""Statistics, plots and the Markdown report for `platehand experiment`.

usage: experiment_stats.py mockup|instruments RESULTS.json OUTDIR   (prints stats JSON on stdout)
One-way ANOVA and Tukey HSD from SciPy, plots from Matplotlib (Debian python3-scipy,
python3-matplotlib).
"""
import json
import os
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy import stats  # noqa: E402

STRATEGIES = ["VL", "CV", "CV+TF"]


def mockup(results, out):
    trials = results["trials"]
    orient = results["orientations_deg"]
    score = {s: [t["score"] for t in trials if t["group"] == s] for s in STRATEGIES}
    success = {s: float(np.mean(v)) if v else 0.0 for s, v in score.items()}
    by_orientation = {s: {str(int(o)): float(np.mean([t["score"] for t in trials if t["group"] == s and t["orientation_deg"] == o]))
                          for o in orient} for s in STRATEGIES}
    std_mm = {s: {"x": float(np.std([t["dx_mm"] for t in trials if t["group"] == s], ddof=1)),
                  "y": float(np.std([t["dy_mm"] for t in trials if t["group"] == s], ddof=1))} for s in STRATEGIES}
    std_deg = {s: float(np.std([t["dyaw_deg"] for t in trials if t["group"] == s], ddof=1)) for s in STRATEGIES}
    phases = sorted({p for t in trials for p in t["phases_s"]})
    time_s = {s: {"total": float(np.mean([t["duration_s"] for t in trials if t["group"] == s])),
                  "by_action": {p: float(np.mean([t["phases_s"].get(p, 0.0) for t in trials if t["group"] == s])) for p in phases}}
              for s in STRATEGIES}
    groups = [np.array(score[s]) for s in STRATEGIES]
    if all(np.var(g) == 0 for g in groups) and len({float(g[0]) for g in groups}) == 1:
        F, p = 0.0, 1.0
    else:
        F, p = stats.f_oneway(*groups)
    tukey_rows = []
    try:
        res = stats.tukey_hsd(*groups)
        for i in range(3):
            for j in range(i + 1, 3):
                diff = float(np.mean(groups[j]) - np.mean(groups[i]))
                p_adj = float(res.pvalue[i][j])
                tukey_rows.append({"group1": STRATEGIES[i], "group2": STRATEGIES[j], "meandiff": diff,
                                   "p_adj": p_adj, "reject": bool(p_adj < 0.05)})
    except Exception as e:  # noqa: BLE001 - identical groups make the test undefined
        tukey_rows.append({"error": str(e)})
    F = float(F) if np.isfinite(F) else None
    p = float(p) if np.isfinite(p) else None

    # Plots: success by orientation (Figure 8), standard deviations (Figure 10), time (Figure 9).
    x = np.arange(len(orient))
    fig, ax = plt.subplots(figsize=(8, 4))
    for k, s in enumerate(STRATEGIES):
        ax.bar(x + (k - 1) * 0.27, [by_orientation[s][str(int(o))] for o in orient], 0.27, label=s)
    ax.set_xticks(x, [f"{int(o)}" for o in orient])
    ax.set_xlabel("mockup orientation (deg)")
    ax.set_ylabel("success score")
    ax.set_ylim(0, 1.05)
    ax.legend()
    ax.set_title("Placement success by orientation and strategy")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "success_by_orientation.png"), dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 4))
    xs = np.arange(3)
    ax.bar(xs - 0.27, [std_mm[s]["x"] for s in STRATEGIES], 0.27, label="X (mm)")
    ax.bar(xs, [std_mm[s]["y"] for s in STRATEGIES], 0.27, label="Y (mm)")
    ax.bar(xs + 0.27, [std_deg[s] for s in STRATEGIES], 0.27, label="angle (deg)")
    ax.set_xticks(xs, STRATEGIES)
    ax.set_ylabel("standard deviation of the plate vs the instrument")
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(out, "std_by_strategy.png"), dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 4))
    bottom = np.zeros(3)
    for ph in phases:
        vals = np.array([time_s[s]["by_action"][ph] for s in STRATEGIES])
        ax.bar(STRATEGIES, vals, bottom=bottom, label=ph)
        bottom += vals
    ax.set_ylabel("mean execution time (s)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "time_by_strategy.png"), dpi=110)
    plt.close(fig)

    summary = "experiment mockup: {} reps x {} orientations\n".format(results["reps"], len(orient))
    for s in STRATEGIES:
        summary += "  {:6s} success {:.3f}  std X {:.2f} mm  Y {:.2f} mm  angle {:.2f} deg  time {:.1f} s\n".format(
            s, success[s], std_mm[s]["x"], std_mm[s]["y"], std_deg[s], time_s[s]["total"])
    summary += "  ANOVA F = {}  p = {}\n".format(F, p)
    for r in tukey_rows:
        if "error" not in r:
            summary += "  Tukey {} vs {}: diff {:+.3f}  p-adj {:.4g}  reject {}\n".format(r["group1"], r["group2"], r["meandiff"], r["p_adj"], r["reject"])
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write("# Mockup instrument experiment (study section 4.1)\n\n")
        f.write("Seed {}, {} repetitions per orientation and strategy.\n\n".format(results["seed"], results["reps"]))
        f.write("| strategy | success | std X (mm) | std Y (mm) | std angle (deg) | time (s) |\n|---|---|---|---|---|---|\n")
        for s in STRATEGIES:
            f.write("| {} | {:.3f} | {:.2f} | {:.2f} | {:.2f} | {:.1f} |\n".format(s, success[s], std_mm[s]["x"], std_mm[s]["y"], std_deg[s], time_s[s]["total"]))
        f.write("\nOne-way ANOVA: F = {}, p = {}\n\n| group 1 | group 2 | mean difference | p-adj | reject |\n|---|---|---|---|---|\n".format(F, p))
        for r in tukey_rows:
            if "error" not in r:
                f.write("| {} | {} | {:+.4f} | {:.4g} | {} |\n".format(r["group1"], r["group2"], r["meandiff"], r["p_adj"], r["reject"]))
        f.write("\n![success](success_by_orientation.png)\n\n![std](std_by_strategy.png)\n\n![time](time_by_strategy.png)\n")
    return {"success": success, "by_orientation": by_orientation, "std_mm": std_mm, "std_deg": std_deg, "time_s": time_s,
            "anova": {"F": F, "p": p}, "tukey": tukey_rows, "summary_text": summary}


def instruments(results, out):
    trials = results["trials"]
    names = sorted({t["group"] for t in trials}, key=lambda n: [t["group"] for t in trials].index(n))
    success = {n: float(np.mean([1.0 if t["score"] >= 1.0 else 0.0 for t in trials if t["group"] == n])) for n in names}
    mean_score = {n: float(np.mean([t["score"] for t in trials if t["group"] == n])) for n in names}
    offsets = {n: {"dx_mm_std": float(np.std([t["dx_mm"] for t in trials if t["group"] == n])),
                   "dy_mm_std": float(np.std([t["dy_mm"] for t in trials if t["group"] == n]))} for n in names}
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.bar(names, [success[n] for n in names])
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("success rate (CV+TF)")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "success_by_instrument.png"), dpi=110)
    plt.close(fig)
    summary = "experiment instruments: {} trials each\n".format(results["trials_per_instrument"])
    for n in names:
        summary += "  {:18s} success {:.3f}\n".format(n, success[n])
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write("# Real-instrument experiment (study section 4.2)\n\n| instrument | success | mean score | std dx (mm) | std dy (mm) |\n|---|---|---|---|---|\n")
        for n in names:
            f.write("| {} | {:.3f} | {:.3f} | {:.2f} | {:.2f} |\n".format(n, success[n], mean_score[n], offsets[n]["dx_mm_std"], offsets[n]["dy_mm_std"]))
        f.write("\n![success](success_by_instrument.png)\n")
    return {"success": success, "mean_score": mean_score, "offsets": offsets, "summary_text": summary}


def main():
    if len(sys.argv) != 4 or sys.argv[1] not in ("mockup", "instruments"):
        sys.exit(__doc__)
    with open(sys.argv[2]) as f:
        results = json.load(f)
    out = sys.argv[3]
    print(json.dumps(mockup(results, out) if sys.argv[1] == "mockup" else instruments(results, out)))


if __name__ == "__main__":
    main()
