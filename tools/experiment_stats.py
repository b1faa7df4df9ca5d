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

# The study's Table 1 (section 4.1: 63 trials, 21 per strategy); mean differences are
# group 2 minus group 1 of the mean score, as statsmodels' pairwise_tukeyhsd reports them.
STUDY_TABLE_1 = {"F": 16.5372, "p": 1.9038e-06, "n": 63,
                 "tukey": [("CV", "CV+TF", 0.2619, 0.0477, True), ("CV", "VL", -0.3571, 0.0045, True),
                           ("CV+TF", "VL", -0.6190, 0.0, True)]}


def wilson(k, n, z=1.959964):
    """Wilson score 95% interval of a binomial rate k/n; None when n is 0."""
    if n == 0:
        return None
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return [float(max(0.0, c - h)), float(min(1.0, c + h))]


def rates(scores):
    """success_rate (score 1), its Wilson interval, mean_score (the study's 1/0.5/0 mean) and n."""
    n = len(scores)
    k = sum(1 for v in scores if v >= 1.0)
    return {"n": n, "success_rate": k / n if n else None, "success_rate_ci95": wilson(k, n),
            "mean_score": float(np.mean(scores)) if n else None}


def mockup(results, out):
    trials = results["trials"]
    orient = results["orientations_deg"]
    score = {s: [t["score"] for t in trials if t["group"] == s] for s in STRATEGIES}
    per_strategy = {s: rates(v) for s, v in score.items()}
    per_orientation = {s: {str(int(o)): rates([t["score"] for t in trials if t["group"] == s and t["orientation_deg"] == o])
                           for o in orient} for s in STRATEGIES}
    mean_score = {s: per_strategy[s]["mean_score"] for s in STRATEGIES}
    success_rate = {s: per_strategy[s]["success_rate"] for s in STRATEGIES}
    success = mean_score  # the study calls the mean score its success rate (Figure 8)
    by_orientation = {s: {o: r["mean_score"] for o, r in per_orientation[s].items()} for s in STRATEGIES}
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
        ci = per_strategy[s]["success_rate_ci95"]
        summary += "  {:6s} success_rate {:.3f} [{:.3f}, {:.3f}]  mean_score {:.3f}  std X {:.2f} mm  Y {:.2f} mm  angle {:.2f} deg  time {:.1f} s\n".format(
            s, success_rate[s], ci[0], ci[1], mean_score[s], std_mm[s]["x"], std_mm[s]["y"], std_deg[s], time_s[s]["total"])
    summary += "  ANOVA F = {}  p = {}\n".format(F, p)
    for r in tukey_rows:
        if "error" not in r:
            summary += "  Tukey {} vs {}: diff {:+.3f}  p-adj {:.4g}  reject {}\n".format(r["group1"], r["group2"], r["meandiff"], r["p_adj"], r["reject"])
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write("# Mockup instrument experiment (study section 4.1)\n\n")
        f.write("Seed {}, {} repetitions per orientation and strategy.\n\n".format(results["seed"], results["reps"]))
        f.write("`success_rate` is the fraction of placements scored 1 (seated), with its Wilson 95% interval. "
                "`mean_score` is the study's mean of 1 / 0.5 / 0 (seated / minor misalignment / failure), which the "
                "study plots as its success rate in Figure 8; `success` in results.json is an alias of it.\n\n")
        f.write("| strategy | n | success_rate [95% CI] | mean_score | std X (mm) | std Y (mm) | std angle (deg) | time (s) |\n"
                "|---|---|---|---|---|---|---|---|\n")
        for s in STRATEGIES:
            r = per_strategy[s]
            f.write("| {} | {} | {:.3f} [{:.3f}, {:.3f}] | {:.3f} | {:.2f} | {:.2f} | {:.2f} | {:.1f} |\n".format(
                s, r["n"], r["success_rate"], r["success_rate_ci95"][0], r["success_rate_ci95"][1], r["mean_score"],
                std_mm[s]["x"], std_mm[s]["y"], std_deg[s], time_s[s]["total"]))
        f.write("\nBy orientation (success_rate [95% CI] / mean_score, n = {} each):\n\n| strategy | ".format(results["reps"])
                + " | ".join("{} deg".format(int(o)) for o in orient) + " |\n|---|" + "---|" * len(orient) + "\n")
        for s in STRATEGIES:
            cells = []
            for o in orient:
                r = per_orientation[s][str(int(o))]
                cells.append("{:.2f} [{:.2f}, {:.2f}] / {:.2f}".format(r["success_rate"], r["success_rate_ci95"][0],
                                                                    r["success_rate_ci95"][1], r["mean_score"]))
            f.write("| {} | {} |\n".format(s, " | ".join(cells)))
        n_total = sum(per_strategy[s]["n"] for s in STRATEGIES)
        f.write("\nOne-way ANOVA on the score: F = {} (n = {}), p = {}; the study (Table 1): F = {} (n = {}), p = {}.\n\n"
                .format(F, n_total, p, STUDY_TABLE_1["F"], STUDY_TABLE_1["n"], STUDY_TABLE_1["p"]))
        f.write("| group 1 | group 2 | mean difference (ours) | p-adj (ours) | reject (ours) | mean difference (study) | p-adj (study) | reject (study) |\n"
                "|---|---|---|---|---|---|---|---|\n")
        for g1, g2, d_study, p_study, r_study in STUDY_TABLE_1["tukey"]:
            ours = next((r for r in tukey_rows if "error" not in r and {r["group1"], r["group2"]} == {g1, g2}), None)
            if ours is None:
                f.write("| {} | {} | n/a | n/a | n/a | {:+.4f} | {:.4g} | {} |\n".format(g1, g2, d_study, p_study, r_study))
                continue
            d = ours["meandiff"] if ours["group1"] == g1 else -ours["meandiff"]  # group 2 minus group 1
            f.write("| {} | {} | {:+.4f} | {:.4g} | {} | {:+.4f} | {:.4g} | {} |\n".format(
                g1, g2, d, ours["p_adj"], ours["reject"], d_study, p_study, r_study))
        f.write("\n![success](success_by_orientation.png)\n\n![std](std_by_strategy.png)\n\n![time](time_by_strategy.png)\n")
    return {"success_rate": success_rate, "mean_score": mean_score, "success": success, "per_strategy": per_strategy,
            "per_orientation": per_orientation, "by_orientation": by_orientation, "std_mm": std_mm, "std_deg": std_deg,
            "time_s": time_s, "anova": {"F": F, "p": p, "n": sum(len(v) for v in score.values())}, "tukey": tukey_rows,
            "study_table_1": {"F": STUDY_TABLE_1["F"], "p": STUDY_TABLE_1["p"], "n": STUDY_TABLE_1["n"],
                              "tukey": [{"group1": a, "group2": b, "meandiff": d, "p_adj": q, "reject": r}
                                        for a, b, d, q, r in STUDY_TABLE_1["tukey"]]},
            "summary_text": summary}


def instruments(results, out):
    trials = results["trials"]
    names = sorted({t["group"] for t in trials}, key=lambda n: [t["group"] for t in trials].index(n))
    per_instrument = {n: rates([t["score"] for t in trials if t["group"] == n]) for n in names}
    success_rate = {n: per_instrument[n]["success_rate"] for n in names}
    mean_score = {n: per_instrument[n]["mean_score"] for n in names}
    success = mean_score  # as in the mockup report: an alias of the mean score
    offsets = {n: {"dx_mm_std": float(np.std([t["dx_mm"] for t in trials if t["group"] == n])),
                   "dy_mm_std": float(np.std([t["dy_mm"] for t in trials if t["group"] == n]))} for n in names}
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.bar(names, [success_rate[n] for n in names])
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("success rate (fraction seated, CV+TF)")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "success_by_instrument.png"), dpi=110)
    plt.close(fig)
    summary = "experiment instruments: {} trials each\n".format(results["trials_per_instrument"])
    for n in names:
        ci = per_instrument[n]["success_rate_ci95"]
        summary += "  {:18s} success_rate {:.3f} [{:.3f}, {:.3f}]  mean_score {:.3f}\n".format(n, success_rate[n], ci[0], ci[1], mean_score[n])
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write("# Real-instrument experiment (study section 4.2)\n\n`success_rate`: placements scored 1 (seated), with "
                "its Wilson 95% interval; `mean_score`: the mean of 1 / 0.5 / 0.\n\n"
                "| instrument | n | success_rate [95% CI] | mean_score | std dx (mm) | std dy (mm) |\n|---|---|---|---|---|---|\n")
        for n in names:
            r = per_instrument[n]
            f.write("| {} | {} | {:.3f} [{:.3f}, {:.3f}] | {:.3f} | {:.2f} | {:.2f} |\n".format(
                n, r["n"], r["success_rate"], r["success_rate_ci95"][0], r["success_rate_ci95"][1], r["mean_score"],
                offsets[n]["dx_mm_std"], offsets[n]["dy_mm_std"]))
        f.write("\n![success](success_by_instrument.png)\n")
    return {"success_rate": success_rate, "mean_score": mean_score, "success": success, "per_instrument": per_instrument,
            "offsets": offsets, "summary_text": summary}


def main():
    if len(sys.argv) != 4 or sys.argv[1] not in ("mockup", "instruments"):
        sys.exit(__doc__)
    with open(sys.argv[2]) as f:
        results = json.load(f)
    out = sys.argv[3]
    print(json.dumps(mockup(results, out) if sys.argv[1] == "mockup" else instruments(results, out)))


if __name__ == "__main__":
    main()
