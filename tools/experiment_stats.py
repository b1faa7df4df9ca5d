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

# Every text on a figure at least the axis labels' size: captions and legends included.
TEXT_PT = 10
plt.rcParams.update({"font.size": TEXT_PT, "axes.labelsize": TEXT_PT, "legend.fontsize": TEXT_PT,
                     "legend.title_fontsize": TEXT_PT, "xtick.labelsize": TEXT_PT, "ytick.labelsize": TEXT_PT})
import numpy as np  # noqa: E402
from scipy import stats  # noqa: E402

STRATEGIES = ["VL", "CV", "CV+TF"]

# The study's Table 1 (section 4.1: 63 trials, 21 per strategy); mean differences are
# group 2 minus group 1 of the mean score, as statsmodels' pairwise_tukeyhsd reports them.
STUDY_TABLE_1 = {"F": 16.5372, "p": 1.9038e-06, "n": 63,
                 "tukey": [("CV", "CV+TF", 0.2619, 0.0477, True), ("CV", "VL", -0.3571, 0.0045, True),
                           ("CV+TF", "VL", -0.6190, 0.0, True)]}


# The study's section 4.2: each instrument 10 times, ±10 mm / ±5° re-posing, all seated.
STUDY_SECTION_4_2 = {"plate_sealer": (1.0, 10), "plate_reader": (1.0, 10), "pipetting_station": (1.0, 10)}

# The study's mean scores (section 4.1, Figure 8; n = 21 each): CV+TF's 95.14 %, and CV and VL
# from Table 1's mean differences to it.
STUDY_MEAN_SCORE = {"CV+TF": 0.9514, "CV": 0.9514 - 0.2619, "VL": 0.9514 - 0.6190}
STUDY_N_PER_STRATEGY = 21


def wilson(k, n, z=1.959964):
    """Wilson score 95% interval of a binomial rate k/n; None when n is 0."""
    if n == 0:
        return None
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return [float(max(0.0, c - h)), float(min(1.0, c + h))]


def g3(x):
    """Three significant figures, as a report should show a measured figure."""
    if x is None:
        return "n/a"
    if x == 0:
        return "0"
    return "{:.3g}".format(x)


def mean_ci95(values):
    """Mean and the half-width of its t-based 95% interval (0 with fewer than 2 values)."""
    v = np.asarray(values, dtype=float)
    if len(v) < 2:
        return float(np.mean(v)) if len(v) else 0.0, 0.0
    return float(np.mean(v)), float(stats.t.ppf(0.975, len(v) - 1) * np.std(v, ddof=1) / np.sqrt(len(v)))


def std_ci95(values):
    """Sample standard deviation and its chi-square 95% interval."""
    v = np.asarray(values, dtype=float)
    n = len(v)
    if n < 2:
        return 0.0, 0.0, 0.0
    sd = float(np.std(v, ddof=1))
    lo = sd * np.sqrt((n - 1) / stats.chi2.ppf(0.975, n - 1))
    hi = sd * np.sqrt((n - 1) / stats.chi2.ppf(0.025, n - 1))
    return sd, float(lo), float(hi)


def released(trials, group):
    """The trials of a group in which the plate was let go: a spread is over these alone (a
    trial with no release has no offset, and its zeros would shrink the spread)."""
    return [t for t in trials if t["group"] == group and t.get("released", True)]


def spread(trials, group, key):
    """Sample standard deviation (ddof = 1) of `key` over the released trials, with its n."""
    v = [t[key] for t in released(trials, group)]
    return {"std": float(np.std(v, ddof=1)) if len(v) >= 2 else None, "n": len(v)}


SCORE_DEFINITION = ("score: 1 = plate seated in the nest, 0.5 = minor misalignment (the study's), "
                    "0 = failure; judged by the simulator's referee from the world's truth")


def provenance_md(results):
    """The lines that let a reader reproduce and judge the report."""
    p = results.get("provenance", {})
    lines = ["- command: `{}`".format(p.get("command_line", "?")),
             "- the simulated world's realism profile: {} (docs/sim.md)".format(p.get("profile", "ideal")),
             "- build: platehand {} (commit {})".format(p.get("version", "?"), p.get("commit", "?")),
             "- seed: {}; robot config: {}; lab: {}".format(results.get("seed"), p.get("robot_config", "?"), p.get("lab", "?"))]
    n = p.get("noise_model")
    if n:
        lines.append("- noise model (simulated world): base after SLAM ±{} mm / ±{}°, after VL docking ±{} mm / ±{}°; "
                     "arm position σ {} mm, velocity σ {} mm/s; force σ {} N; plate grip error {} mm; camera mount "
                     "truth {} mm / {}° off the belief; {}".format(
                         g3(n["base_after_slam"]["mm"]), g3(n["base_after_slam"]["deg"]),
                         g3(n["base_after_vl_docking"]["mm"]), g3(n["base_after_vl_docking"]["deg"]),
                         g3(n["arm_position_sigma_mm"]), g3(n["arm_velocity_sigma_mm_s"]), g3(n["force_sigma_n"]),
                         g3(n["plate_grip_error_mm"]), g3(n["camera_mount_error"]["mm"]), g3(n["camera_mount_error"]["deg"]),
                         n.get("camera", "")))
    return "\n".join(lines) + "\n"


def caption(fig, text):
    fig.text(0.01, 0.01, text, fontsize=TEXT_PT, ha="left", va="bottom", wrap=True)


def score_ci95(scores):
    """Mean of 1 / 0.5 / 0 scores and a Wilson 95% interval for it, each trial counted as two
    half-trials (1: two successes, 0.5: one, 0: none). Valid at small n, never of zero width
    (a t-interval with n = 2 is either all of [0, 1] or nothing)."""
    n = len(scores)
    if n == 0:
        return 0.0, [0.0, 0.0]
    halves = int(round(2 * sum(scores)))
    return float(np.mean(scores)), wilson(halves, 2 * n)


def readable(name):
    """An instrument's or phase's name for a figure: words, not snake_case."""
    return name.replace("_", " ")


def mark_values(ax, xs, heights, colors):
    """A marker at each bar's top, so a bar of zero height is still seen."""
    for x, h, c in zip(xs, heights, colors):
        ax.plot([x], [h], marker="_", markersize=14, markeredgewidth=2.5, color=c)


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
    spreads = {s: {"x_mm": spread(trials, s, "dx_mm"), "y_mm": spread(trials, s, "dy_mm"),
                   "angle_deg": spread(trials, s, "dyaw_deg")} for s in STRATEGIES}
    std_mm = {s: {"x": spreads[s]["x_mm"]["std"], "y": spreads[s]["y_mm"]["std"]} for s in STRATEGIES}
    std_deg = {s: spreads[s]["angle_deg"]["std"] for s in STRATEGIES}
    # Execution order: each phase by its mean relative position within the trials that ran it.
    position = {}
    for t in trials:
        order = t.get("phase_order") or list(t["phases_s"])
        for k, ph in enumerate(order):
            position.setdefault(ph, []).append(k / max(1, len(order) - 1))
    phases = sorted({p for t in trials for p in t["phases_s"]}, key=lambda ph: (np.mean(position.get(ph, [1.0])), ph))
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
                if not np.isfinite(p_adj):  # two groups without variance: the test is undefined
                    p_adj = None
                tukey_rows.append({"group1": STRATEGIES[i], "group2": STRATEGIES[j], "meandiff": diff,
                                   "p_adj": p_adj, "reject": None if p_adj is None else bool(p_adj < 0.05)})
    except Exception as e:  # noqa: BLE001 - identical groups make the test undefined
        tukey_rows.append({"error": str(e)})
    F = float(F) if np.isfinite(F) else None
    p = float(p) if np.isfinite(p) else None

    # Plots: success by orientation (Figure 8), standard deviations (Figure 10), time (Figure 9).
    # Error bars are 95% intervals; legends sit outside the axes so they never cover data.
    reps = results["reps"]
    x = np.arange(len(orient))
    fig, ax = plt.subplots(figsize=(10, 5.4))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    score_bars = []  # what the figure draws, into stats.json
    for k, s in enumerate(STRATEGIES):
        cis = [score_ci95([t["score"] for t in trials if t["group"] == s and t["orientation_deg"] == o]) for o in orient]
        score_bars += [{"strategy": s, "orientation_deg": o, "mean_score": c[0], "ci95": c[1],
                        "interval": "wilson, each trial two half-trials"} for o, c in zip(orient, cis)]
        means = [c[0] for c in cis]
        xs = x + (k - 1) * 0.27
        ax.bar(xs, means, 0.27, yerr=[[max(0.0, m - c[1][0]) for m, c in zip(means, cis)], [max(0.0, c[1][1] - m) for m, c in zip(means, cis)]],
               capsize=2, label=s, color=colors[k])
        mark_values(ax, xs, means, [colors[k]] * len(xs))
    ax.set_xticks(x, [f"{int(o)}" for o in orient])
    ax.set_xlabel("mockup orientation (deg)")
    ax.set_ylabel("mean score")
    ax.set_ylim(-0.03, 1.15)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), title="strategy")
    ax.set_title("Placement score by orientation and strategy (n = {} per bar)".format(reps))
    caption(fig, "Bars: mean score (a mark at each top, so 0 shows); error bars: Wilson 95% interval, each trial "
                 "counted as two half-trials. " + SCORE_DEFINITION + ".")
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    fig.savefig(os.path.join(out, "success_by_orientation.png"), dpi=110)
    plt.close(fig)

    # Millimetres and degrees on their own panels: VL's degrees would hide every mm bar.
    fig, (ax_mm, ax_deg) = plt.subplots(1, 2, figsize=(10, 5.0))
    xs = np.arange(3)
    n_per = {s: len(released(trials, s)) for s in STRATEGIES}  # spreads: released trials only
    for off, axis, label in ((-0.2, "dx_mm", "X"), (0.2, "dy_mm", "Y")):
        vals = [std_ci95([t[axis] for t in released(trials, s)]) for s in STRATEGIES]
        ax_mm.bar(xs + off, [v[0] for v in vals], 0.4, label=label,
                  yerr=[[max(0.0, v[0] - v[1]) for v in vals], [max(0.0, v[2] - v[0]) for v in vals]], capsize=3)
    ax_mm.set_xticks(xs, ["{}\n(n = {})".format(s, n_per[s]) for s in STRATEGIES])
    ax_mm.set_ylabel("std of the plate's offset (mm)")
    ax_mm.legend(loc="upper left", bbox_to_anchor=(0.0, -0.2), ncol=2)
    vals = [std_ci95([t["dyaw_deg"] for t in released(trials, s)]) for s in STRATEGIES]
    ax_deg.bar(xs, [v[0] for v in vals], 0.5, color="tab:green",
               yerr=[[max(0.0, v[0] - v[1]) for v in vals], [max(0.0, v[2] - v[0]) for v in vals]], capsize=3)
    ax_deg.set_xticks(xs, ["{}\n(n = {})".format(s, n_per[s]) for s in STRATEGIES])
    ax_deg.set_ylabel("std of the plate's angle (deg)")
    fig.suptitle("Spread of the plate against the instrument")
    caption(fig, "Sample standard deviation (ddof = 1) over the trials that released the plate (n below each group); "
                 "error bars: its 95% chi-square interval.")
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(os.path.join(out, "std_by_strategy.png"), dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(10, 5.4))
    bottom = np.zeros(3)
    for ph in phases:  # execution order, bottom to top
        vals = np.array([time_s[s]["by_action"][ph] for s in STRATEGIES])
        ax.bar(STRATEGIES, vals, bottom=bottom, label=readable(ph))
        bottom += vals
    totals = [mean_ci95([t["duration_s"] for t in trials if t["group"] == s]) for s in STRATEGIES]
    ax.errorbar(STRATEGIES, [t[0] for t in totals], yerr=[t[1] for t in totals], fmt="none", ecolor="black", capsize=4)
    ax.set_ylabel("mean execution time (s, simulated)")
    ax.set_xticks(range(3), ["{}\n(n = {})".format(s, len([t for t in trials if t["group"] == s])) for s in STRATEGIES])
    handles, labels = ax.get_legend_handles_labels()
    # The legend reads as the stack does: the last phase on top.
    ax.legend(handles[::-1], labels[::-1], loc="upper left", bbox_to_anchor=(1.01, 1.0), title="phase (last on top)")
    ax.set_title("Execution time by strategy and phase (simulated time)")
    caption(fig, "Stacked: mean simulated time per phase, executed bottom to top; error bar: 95% t-interval of the "
                 "mean total (n trials per strategy).")
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(os.path.join(out, "time_by_strategy.png"), dpi=110)
    plt.close(fig)

    summary = "experiment mockup: {} reps x {} orientations\n".format(results["reps"], len(orient))
    for s in STRATEGIES:
        ci = per_strategy[s]["success_rate_ci95"]
        summary += "  {:6s} success_rate {} [{}, {}]  mean_score {}  std X {} mm  Y {} mm  angle {} deg (n = {} released)  time {} s\n".format(
            s, g3(success_rate[s]), g3(ci[0]), g3(ci[1]), g3(mean_score[s]), g3(std_mm[s]["x"]), g3(std_mm[s]["y"]), g3(std_deg[s]),
            spreads[s]["x_mm"]["n"], g3(time_s[s]["total"]))
    summary += "  ANOVA F = {}  p = {}\n".format(g3(F), g3(p))
    for r in tukey_rows:
        if "error" not in r:
            summary += "  Tukey {} vs {}: diff {:+.3g}  p-adj {}  reject {}\n".format(
                r["group1"], r["group2"], r["meandiff"], g3(r["p_adj"]), "n/a" if r["reject"] is None else r["reject"])
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write("# Mockup instrument experiment (study section 4.1)\n\n")
        f.write(provenance_md(results))
        f.write("- trials: {} repetitions x {} orientations x 3 strategies = {}\n\n".format(
            results["reps"], len(orient), len(trials)))
        f.write("`success_rate` is the fraction of placements scored 1 (seated), with its Wilson 95% interval. "
                "`mean_score` is the study's mean of 1 / 0.5 / 0 (seated / minor misalignment / failure), which the "
                "study plots as its success rate in Figure 8; `success` in results.json is an alias of it. "
                "Figures are given to three significant figures.\n\n")
        f.write("The standard deviations (ddof = 1) are over the trials that released the plate, n released; a trial "
                "with no release has no offset.\n\n")
        f.write("| strategy | n | success_rate [95% CI] | mean_score | n released | std X (mm) | std Y (mm) | std angle (deg) | time (s) |\n"
                "|---|---|---|---|---|---|---|---|---|\n")
        for s in STRATEGIES:
            r = per_strategy[s]
            f.write("| {} | {} | {} [{}, {}] | {} | {} | {} | {} | {} | {} |\n".format(
                s, r["n"], g3(r["success_rate"]), g3(r["success_rate_ci95"][0]), g3(r["success_rate_ci95"][1]),
                g3(r["mean_score"]), spreads[s]["x_mm"]["n"], g3(std_mm[s]["x"]), g3(std_mm[s]["y"]), g3(std_deg[s]),
                g3(time_s[s]["total"])))
        f.write("\nOurs against the study: each strategy's mean score beside the study's (Figure 8 and Table 1), "
                "and whether ours lies in the study's 95% interval (Wilson, n = {}).\n\n"
                "| strategy | mean_score (ours) | the study | the study's 95% interval | inside |\n|---|---|---|---|---|\n".format(
                    STUDY_N_PER_STRATEGY))
        for s in STRATEGIES:
            lo, hi = wilson(round(STUDY_MEAN_SCORE[s] * STUDY_N_PER_STRATEGY), STUDY_N_PER_STRATEGY)
            ours = per_strategy[s]["mean_score"]
            f.write("| {} | {} | {} | [{}, {}] | {} |\n".format(s, g3(ours), g3(STUDY_MEAN_SCORE[s]), g3(lo), g3(hi),
                                                          "yes" if lo <= ours <= hi else "no"))
        f.write("\nBy orientation (success_rate [95% CI] / mean_score, n = {} each):\n\n| strategy | ".format(results["reps"])
                + " | ".join("{} deg".format(int(o)) for o in orient) + " |\n|---|" + "---|" * len(orient) + "\n")
        for s in STRATEGIES:
            cells = []
            for o in orient:
                r = per_orientation[s][str(int(o))]
                cells.append("{} [{}, {}] / {}".format(g3(r["success_rate"]), g3(r["success_rate_ci95"][0]),
                                                      g3(r["success_rate_ci95"][1]), g3(r["mean_score"])))
            f.write("| {} | {} |\n".format(s, " | ".join(cells)))
        n_total = sum(per_strategy[s]["n"] for s in STRATEGIES)
        f.write("\nOne-way ANOVA on the score: F = {} (n = {}), p = {}; the study (Table 1): F = {} (n = {}), p = {}.\n\n"
                .format(g3(F), n_total, g3(p), g3(STUDY_TABLE_1["F"]), STUDY_TABLE_1["n"], g3(STUDY_TABLE_1["p"])))
        f.write("| group 1 | group 2 | mean difference (ours) | p-adj (ours) | reject (ours) | mean difference (study) | p-adj (study) | reject (study) |\n"
                "|---|---|---|---|---|---|---|---|\n")
        for g1, g2, d_study, p_study, r_study in STUDY_TABLE_1["tukey"]:
            ours = next((r for r in tukey_rows if "error" not in r and {r["group1"], r["group2"]} == {g1, g2}), None)
            if ours is None:
                f.write("| {} | {} | n/a | n/a | n/a | {} | {} | {} |\n".format(g1, g2, g3(d_study), g3(p_study), r_study))
                continue
            d = ours["meandiff"] if ours["group1"] == g1 else -ours["meandiff"]  # group 2 minus group 1
            f.write("| {} | {} | {} | {} | {} | {} | {} | {} |\n".format(
                g1, g2, g3(d), g3(ours["p_adj"]), "n/a" if ours["reject"] is None else ours["reject"], g3(d_study), g3(p_study), r_study))
        f.write("\n![Mean score by orientation and strategy, 95% intervals](success_by_orientation.png)\n\n"
                "*{}.*\n\n".format(SCORE_DEFINITION.capitalize()))
        f.write("![Spread of the plate: mm and degrees on separate panels](std_by_strategy.png)\n\n"
                "![Execution time by phase, in execution order](time_by_strategy.png)\n")
    return {"success_rate": success_rate, "mean_score": mean_score, "success": success, "per_strategy": per_strategy,
            "per_orientation": per_orientation, "by_orientation": by_orientation, "std_mm": std_mm, "std_deg": std_deg,
            "spread": spreads,
            "time_s": time_s, "anova": {"F": F, "p": p, "n": sum(len(v) for v in score.values())}, "tukey": tukey_rows,
            "score_by_orientation": score_bars,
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
    offsets = {}
    for n in names:
        x, y, a = spread(trials, n, "dx_mm"), spread(trials, n, "dy_mm"), spread(trials, n, "dyaw_deg")
        offsets[n] = {"dx_mm_std": x["std"], "dy_mm_std": y["std"], "dyaw_deg_std": a["std"], "n": x["n"]}
    fig, ax = plt.subplots(figsize=(8, 5.0))
    cis = [per_instrument[n]["success_rate_ci95"] for n in names]
    heights = [success_rate[n] for n in names]
    ax.bar(range(len(names)), heights,
           yerr=[[max(0.0, success_rate[n] - c[0]) for n, c in zip(names, cis)],
                 [max(0.0, c[1] - success_rate[n]) for n, c in zip(names, cis)]],
           capsize=4)
    mark_values(ax, range(len(names)), heights, ["tab:blue"] * len(names))
    ax.set_xticks(range(len(names)), ["{}\n(n = {})".format(readable(n), per_instrument[n]["n"]) for n in names])
    ax.set_ylim(-0.03, 1.15)
    ax.set_ylabel("success rate (fraction seated, CV+TF)")
    ax.set_title("Placements seated, by instrument")
    caption(fig, "Bars: the fraction of placements scored 1 (seated); error bars: Wilson 95% interval.")
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(os.path.join(out, "success_by_instrument.png"), dpi=110)
    plt.close(fig)
    summary = "experiment instruments: {} trials each\n".format(results["trials_per_instrument"])
    for n in names:
        ci = per_instrument[n]["success_rate_ci95"]
        summary += "  {:18s} success_rate {} [{}, {}]  mean_score {}\n".format(n, g3(success_rate[n]), g3(ci[0]), g3(ci[1]), g3(mean_score[n]))
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write("# Real-instrument experiment (study section 4.2)\n\n")
        f.write(provenance_md(results))
        rp = results.get("reposing", {"mm": 10, "deg": 5, "distribution": "uniform"})
        f.write("- trials: {} per instrument, {} in all; before each, the instrument is put back at its default pose and "
                "re-posed by ±{} mm / ±{}° ({}), the experiment's own variable (study section 4.2)\n\n".format(
                    results["trials_per_instrument"], len(trials), g3(rp["mm"]), g3(rp["deg"]), rp["distribution"]))
        f.write("`success_rate`: placements scored 1 (seated), with its Wilson 95% interval; `mean_score`: the mean of "
                "1 / 0.5 / 0; the standard deviations (ddof = 1) over the trials that released the plate (n released). "
                "Three significant figures.\n\n"
                "| instrument | n | success_rate [95% CI] | the study | mean_score | n released | std dx (mm) | std dy (mm) | std angle (deg) |\n"
                "|---|---|---|---|---|---|---|---|---|\n")
        for n in names:
            r = per_instrument[n]
            study = STUDY_SECTION_4_2.get(n)
            f.write("| {} | {} | {} [{}, {}] | {} | {} | {} | {} | {} | {} |\n".format(
                readable(n), r["n"], g3(r["success_rate"]), g3(r["success_rate_ci95"][0]), g3(r["success_rate_ci95"][1]),
                "{} (n = {})".format(g3(study[0]), study[1]) if study else "n/a",
                g3(r["mean_score"]), offsets[n]["n"], g3(offsets[n]["dx_mm_std"]), g3(offsets[n]["dy_mm_std"]),
                g3(offsets[n]["dyaw_deg_std"])))
        f.write("\nThe study (section 4.2) reports a 100% success rate for each instrument over 10 trials with the "
                "same re-posing; a rate of 1 in 10 trials has a Wilson 95% interval of [0.72, 1].\n")
        f.write("\n![Success rate by instrument, Wilson 95% intervals](success_by_instrument.png)\n\n"
                "*Success rate: the fraction of placements scored 1 (seated in the nest) by the simulator's referee.*\n")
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
