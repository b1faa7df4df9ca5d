#!/usr/bin/python3
"""Compares two `platehand detect --json` outputs of the same rendered frames: the marker
poses' reprojection errors and, against `sim render-board`'s corners_truth.json, the corner
errors (median and p90 of each).
usage: refinement_compare.py DEFAULT.jsonl NONE.jsonl CORNERS_TRUTH.json
Exit 1, saying why, when the default refinement is worse than none on any of them (a p90
may be up to 10 % above none's: the figures of 300 markers move by that much)."""
import json
import sys

import numpy as np


def load(path, truth):
    reprojection, corner, markers = [], [], 0
    with open(path) as f:
        for line in f:
            frame = json.loads(line)
            true_corners = truth.get(frame["frame"], {})
            for m in frame["markers"]:
                markers += 1
                if "reprojection_error_px" in m:
                    reprojection.append(m["reprojection_error_px"])
                t = true_corners.get(str(m["id"]))
                if t is not None:
                    corner += [float(np.hypot(c[0] - q[0], c[1] - q[1])) for c, q in zip(m["corners"], t)]
    if not reprojection or not corner:
        sys.exit("%s: no marker pose or no marker with a true corner" % path)
    r, c = np.asarray(reprojection), np.asarray(corner)
    return {"markers": markers, "reprojection_median": float(np.median(r)), "reprojection_p90": float(np.percentile(r, 90)),
            "corner_median": float(np.median(c)), "corner_p90": float(np.percentile(c, 90))}


def main():
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    with open(sys.argv[3]) as f:
        truth = json.load(f)
    default, none = load(sys.argv[1], truth), load(sys.argv[2], truth)
    print("default: %s\nnone:    %s" % (default, none))
    if default["markers"] != none["markers"]:
        sys.exit("the two runs found different markers (%d, %d)" % (default["markers"], none["markers"]))
    for what in ("reprojection", "corner"):
        if default[what + "_median"] > none[what + "_median"]:
            sys.exit("the default refinement's median %s error %.3f px is above none's %.3f px"
                     % (what, default[what + "_median"], none[what + "_median"]))
        if default[what + "_p90"] > 1.1 * none[what + "_p90"]:
            sys.exit("the default refinement's p90 %s error %.3f px is above none's %.3f px by over 10 %%"
                     % (what, default[what + "_p90"], none[what + "_p90"]))


if __name__ == "__main__":
    main()
