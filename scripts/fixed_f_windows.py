"""What a cut of the demo would give if the geometry were known (docs/eval.md, "What the
footage supports").

For each pair of the bundled demo's cameras it fits the whole clips with `viewsync align`, keeps
that fit's F fixed, and finds the offset that minimises the same truncated squared Sampson
distance (10 noise scales) on each cut's overlap alone: original frames k .. 99-k, the frames a
cut of k leaves in common. A cut's own fit has to refit F on those frames; here F is known.

The keypoints are taken as they are (no left/right repair), so the cam02 pairs, whose labels are
swapped over frames 41-73, are not meaningful here. Needs numpy (the pose environment that
scripts/setup.sh makes has it):

    cargo build --release -p viewsync
    ~/.local/share/viewsync/pose/bin/python scripts/fixed_f_windows.py target/release/viewsync
"""

import csv
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

KEYPOINTS = os.path.join(os.path.dirname(__file__), "..", "data", "real", "pose2sim_demo", "keypoints")
PAIRS = [("01", "03"), ("01", "04"), ("03", "04")]
CUTS = [0, 5, 10, 20, 30]  # 0: the whole clips
TAU_SCALES = 10.0  # the offset objective's truncation (WIDE_TAU_SCALES)


def load(path):
    """frames × points × 2, NaN where missing, points in file order."""
    rows = list(csv.DictReader(open(path)))
    names = list(dict.fromkeys(r["point"] for r in rows))
    n = max(int(r["frame"]) for r in rows) + 1
    x = np.full((n, len(names), 2), np.nan)
    for r in rows:
        if r["x"] and r["y"]:
            x[int(r["frame"]), names.index(r["point"])] = (float(r["x"]), float(r["y"]))
    return x


def at(x, t):
    """Linear interpolation at time t (None outside the clip)."""
    k = int(np.floor(t))
    u = t - k
    if u == 0 and 0 <= k < len(x):
        return x[k]
    if k < 0 or k + 1 >= len(x):
        return None
    return x[k] * (1 - u) + x[k + 1] * u


def sampson(f, a, b):
    """Sampson distances of a ↔ b under x_bᵀ F x_a = 0."""
    ah = np.c_[a, np.ones(len(a))]
    bh = np.c_[b, np.ones(len(b))]
    e = np.einsum("ij,jk,ik->i", bh, f, ah)
    fa = ah @ f.T
    ftb = bh @ f
    return np.abs(e) / np.sqrt(fa[:, 0] ** 2 + fa[:, 1] ** 2 + ftb[:, 0] ** 2 + ftb[:, 1] ** 2)


def main():
    viewsync = sys.argv[1] if len(sys.argv) > 1 else "viewsync"
    with tempfile.TemporaryDirectory() as tmp:
        for ca, cb in PAIRS:
            pa, pb = (os.path.join(KEYPOINTS, f"cam{c}.csv") for c in (ca, cb))
            report = os.path.join(tmp, "report.json")
            subprocess.run(
                [viewsync, "align", pa, pb, "-o", os.path.join(tmp, "a.csv"), "--report", report],
                check=True,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
            r = json.load(open(report))
            f = np.array(r["fundamental_matrix"])
            tau2 = (TAU_SCALES * r["noise_px"]) ** 2
            a, b = load(pa), load(pb)

            def objective(o, lo, hi):
                d = []
                for i in range(lo, hi + 1):
                    bi = at(b, i + o)
                    if bi is not None:
                        s = sampson(f, a[i], bi)
                        d.extend(s[np.isfinite(s)])
                return np.mean(np.minimum(np.square(d), tau2))

            grid = np.arange(-3.0, 3.0001, 0.05)
            found = []
            for k in CUTS:
                j = [objective(o, k, len(a) - 1 - k) for o in grid]
                found.append(f"k={k}: {grid[int(np.argmin(j))]:+.2f}")
            print(f"cam{ca}-cam{cb}: whole clip {r['offset_frames']:+.2f}; F fixed, on each cut's overlap: " + ", ".join(found))


if __name__ == "__main__":
    main()
