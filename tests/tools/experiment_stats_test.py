#!/usr/bin/python3
"""tools/experiment_stats.py on results it did not make: a mockup run's results.json with
trials marked as having released nothing (dx = dy = dyaw = 0). Their zeros must not enter
the spreads, and every spread must say its n.
usage: experiment_stats_test.py PLATEHAND SOURCE_DIR WORKDIR"""
import json
import os
import subprocess
import sys

import numpy as np


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def main():
    platehand, source, work = sys.argv[1:4]
    os.makedirs(work, exist_ok=True)
    out = os.path.join(work, "mockup")
    subprocess.run([platehand, "experiment", "mockup", "--reps", "1", "--seed", "1", "--out", out, "--json"],
                   check=True, stdout=subprocess.DEVNULL)
    with open(os.path.join(out, "results.json")) as f:
        results = json.load(f)
    trials = results["trials"]
    # Two CV trials released nothing (VL keeps every plate at the lip here): their offsets are zeros that mean nothing.
    cv = [t for t in trials if t["group"] == "CV"]
    for t in cv[:2]:
        t.update({"released": False, "score": 0.0, "dx_mm": 0.0, "dy_mm": 0.0, "dyaw_deg": 0.0})
    edited = os.path.join(work, "results_edited.json")
    with open(edited, "w") as f:
        json.dump(results, f)
    stats_out = os.path.join(work, "stats")
    os.makedirs(stats_out, exist_ok=True)
    proc = subprocess.run(["/usr/bin/python3", os.path.join(source, "tools", "experiment_stats.py"), "mockup", edited, stats_out],
                          check=True, capture_output=True, text=True)
    stats = json.loads(proc.stdout)
    released = [t for t in cv if t.get("released", True)]
    spread = stats["spread"]["CV"]
    if spread["x_mm"]["n"] != len(released) or spread["angle_deg"]["n"] != len(released):
        fail("CV's spread is over n = %s, expected the %d released trials" % (spread["x_mm"]["n"], len(released)))
    expected = float(np.std([t["dx_mm"] for t in released], ddof=1))
    if abs(spread["x_mm"]["std"] - expected) > 1e-9:
        fail("CV's std X %s, expected %s (ddof = 1 over the released trials)" % (spread["x_mm"]["std"], expected))
    with_zeros = float(np.std([t["dx_mm"] for t in cv], ddof=1))
    if abs(spread["x_mm"]["std"] - with_zeros) < 1e-9:
        fail("CV's std X counts the trials that released nothing")
    # Every bar's interval is a valid one at small n: never of zero width, always inside [0, 1].
    for bar in stats["score_by_orientation"]:
        lo, hi = bar["ci95"]
        if not (0.0 <= lo <= bar["mean_score"] <= hi <= 1.0) or hi - lo <= 0.0:
            fail("score interval %s for %s at %s deg" % (bar["ci95"], bar["strategy"], bar["orientation_deg"]))
    with open(os.path.join(stats_out, "report.md")) as f:
        report = f.read()
    # Three significant figures: no measured figure with more digits in the report's text.
    import re
    def significant(num):
        return len(num.replace(".", "").lstrip("0"))
    long_numbers = [m for m in re.findall(r"(?<![\w.\-])\d+\.\d+(?![\w.])", report) if significant(m) > 3]
    if long_numbers:
        fail("report.md prints figures beyond three significant figures: %s" % long_numbers[:5])
    if "n released" not in report:
        fail("report.md does not say the n behind its spreads")
    if "realism profile: study" not in report or "Ours against the study" not in report:
        fail("report.md does not name the realism profile or set the study's mean scores beside ours")
    # Every trial seated (the study profile's instruments): Wilson's upper bound of 10/10 is
    # 1 - 1e-16 in floating point; the plots must take it (their error bars are never negative).
    template = cv[2]
    perfect = {"experiment": "instruments", "seed": 1, "trials_per_instrument": 10, "provenance": results["provenance"],
               "trials": [dict(template, group=name, score=1.0, released=True)
                          for name in ("pipetting_station", "plate_sealer", "plate_reader") for _ in range(10)]}
    perfect_file = os.path.join(work, "results_perfect.json")
    with open(perfect_file, "w") as f:
        json.dump(perfect, f)
    perfect_out = os.path.join(work, "perfect")
    os.makedirs(perfect_out, exist_ok=True)
    proc = subprocess.run(["/usr/bin/python3", os.path.join(source, "tools", "experiment_stats.py"), "instruments", perfect_file,
                           perfect_out], capture_output=True, text=True)
    if proc.returncode != 0:
        fail("the statistics failed on instruments that all scored 1: " + proc.stderr[-400:])
    print("experiment_stats: spreads over %d released CV trials of %d, std X %.3f mm (%.3f with the zeros)"
          % (len(released), len(cv), spread["x_mm"]["std"], with_zeros))


if __name__ == "__main__":
    main()
