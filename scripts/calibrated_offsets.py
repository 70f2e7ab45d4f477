"""What the bundled demo's keypoints can tell about time when the geometry is known exactly
(docs/eval.md, "The calibrated geometry: what the keypoints hold").

No aligner is involved. The four cameras' Qualisys calibration (`Calib.qca.txt`: rotation,
position in mm, intrinsics in 1/64 px, distortion) gives every pair's fundamental matrix. The
keypoints are undistorted, cam02's left/right swaps are undone by that geometry (per frame and
limb group, the labels whose epipolar distances to the other cameras are least), and each pair's
offset is the one, on a grid of 0.02 frame within ±3 frames, that minimises the mean truncated
squared Sampson distance, B linearly interpolated. cam03's calibration fits the footage poorly
(median epipolar distances of 10-15 px against 5.5 on the others), so only the triple without
it, cam01-cam02-cam04, is meaningful.

It prints, for the three well-calibrated pairs:
- the whole clips' offsets at several truncations, the triple's consistency
  (o12 + o24 - o14), and each offset's jackknife standard error over the points;
- the offsets on each cut's overlap alone (original frames k .. 99-k), F still known.

Given the path of a viewsync binary, it also runs `viewsync align` on every pair's whole clips
with one point left out of both tracks, each point in turn, and prints that jackknife standard
error of the aligner's own offsets (6 x 17 alignments, a few minutes).

Needs numpy (the pose environment that scripts/setup.sh makes has it):

    cargo build --release -p viewsync
    ~/.local/share/viewsync/pose/bin/python scripts/calibrated_offsets.py [target/release/viewsync]
"""

import csv
import itertools
import json
import os
import re
import subprocess
import sys
import tempfile

import numpy as np

from fixed_f_windows import load  # frames x points x 2, NaN where missing

DEMO = os.path.join(os.path.dirname(__file__), "..", "data", "real", "pose2sim_demo")
CAMS = ["cam01", "cam02", "cam03", "cam04"]
GOOD = ["cam01", "cam02", "cam04"]  # cam03's calibration does not fit the footage
# World to camera: the calibration's rotation as given, camera y and z flipped. Of the 16
# conventions (rotation or its transpose, each axis's sign), this one has the least epipolar
# distances on every pair; the script checks that it still does.
FLIP = np.diag([1.0, -1.0, -1.0])
GRID = np.arange(-3.0, 3.0001, 0.02)
TAUS_SCALES = [3.0, 5.0, 10.0, 20.0, np.inf]  # truncations, robust noise scales
CUTS = [0, 5, 10, 20, 30]
SWAPS = {"arms": ["shoulder", "elbow", "wrist"], "legs": ["hip", "knee", "ankle"], "face": ["eye", "ear"]}


def calibration():
    text = open(os.path.join(DEMO, "Calib.qca.txt")).read()
    cams = {}
    pattern = r'serial="(cam\d+)".*?<transform([^>]*)>.*?<intrinsic([^>]*)>'
    for m in re.finditer(pattern, text, re.S):
        t = dict(re.findall(r'(\w+)="([^"]*)"', m.group(2)))
        i = dict(re.findall(r'(\w+)="([^"]*)"', m.group(3)))
        r = np.array([[float(t[f"r{a}{b}"]) for b in (1, 2, 3)] for a in (1, 2, 3)])
        c = np.array([float(t[k]) for k in "xyz"])
        k = np.array(
            [
                [float(i["focalLengthU"]) / 64, 0, float(i["centerPointU"]) / 64],
                [0, float(i["focalLengthV"]) / 64, float(i["centerPointV"]) / 64],
                [0, 0, 1],
            ]
        )
        dist = [float(i[n]) for n in ("radialDistortion1", "radialDistortion2", "tangentalDistortion1", "tangentalDistortion2")]
        cams[m.group(1)] = (r, c, k, dist)
    return cams


def projection(cam, transpose=False, flip=FLIP):
    r, c, k, _ = cam
    m = flip @ (r.T if transpose else r)
    return k @ np.hstack([m, (-m @ c)[:, None]])


def fundamental(pa, pb):
    """F with x_b^T F x_a = 0."""
    centre = np.linalg.svd(pa)[2][-1]
    e = pb @ centre
    ex = np.array([[0, -e[2], e[1]], [e[2], 0, -e[0]], [-e[1], e[0], 0]])
    return ex @ pb @ np.linalg.pinv(pa)


def point_names(path):
    """The point names of a track CSV, in file order (the order `load` puts them in)."""
    return list(dict.fromkeys(r["point"] for r in csv.DictReader(open(path))))


def undistort(x, cam):
    _, _, k, (k1, k2, p1, p2) = cam
    u0 = (x[..., 0] - k[0, 2]) / k[0, 0]
    v0 = (x[..., 1] - k[1, 2]) / k[1, 1]
    u, v = u0.copy(), v0.copy()
    for _ in range(10):
        r2 = u * u + v * v
        radial = 1 + k1 * r2 + k2 * r2 * r2
        u = (u0 - (2 * p1 * u * v + p2 * (r2 + 2 * u * u))) / radial
        v = (v0 - (p1 * (r2 + 2 * v * v) + 2 * p2 * u * v)) / radial
    return np.stack([u * k[0, 0] + k[0, 2], v * k[1, 1] + k[1, 2]], -1)


def sampson2(f, a, b):
    """Squared Sampson distances of a <-> b (any leading shape)."""
    ah = np.concatenate([a, np.ones(a.shape[:-1] + (1,))], -1)
    bh = np.concatenate([b, np.ones(b.shape[:-1] + (1,))], -1)
    fa = ah @ f.T
    ftb = bh @ f
    e = (bh * fa).sum(-1)
    return e * e / (fa[..., 0] ** 2 + fa[..., 1] ** 2 + ftb[..., 0] ** 2 + ftb[..., 1] ** 2)


def interpolate(x, t):
    i = np.clip(np.floor(t).astype(int), 0, len(x) - 2)
    w = (t - i)[:, None, None]
    return x[i] * (1 - w) + x[i + 1] * w


def offset(f, a, b, tau2, lo=0, hi=None, points=None):
    """B's time at A's frame i is i + offset, over A's frames lo..hi; the grid's minimiser."""
    hi = len(a) - 1 if hi is None else hi
    i = np.arange(lo, hi + 1)
    best = (np.inf, np.nan)
    for o in GRID:
        t = i + o
        ok = (t >= 0) & (t <= len(b) - 1)
        d = sampson2(f, a[i[ok]], interpolate(b, t[ok]))
        if points is not None:
            d = d[:, points]
        d = d[np.isfinite(d)]
        j = np.minimum(d, tau2).mean()
        if j < best[0]:
            best = (j, o)
    return best[1]


def repair(b, names, others):
    """Undo b's left/right swaps, frame by frame and limb group, against the other cameras at the
    same frame (the cameras are synchronous to a frame)."""
    b = b.copy()
    for group, parts in SWAPS.items():
        pairs = [(names.index("left_" + p), names.index("right_" + p)) for p in parts]
        left = [l for l, _ in pairs]
        right = [r for _, r in pairs]
        for j in range(len(b)):
            keep = swap = 0.0
            for f, a in others:
                for x, y in ((left, right), (right, left)):
                    k = sampson2(f, a[j, x], b[j, x])
                    s = sampson2(f, a[j, x], b[j, y])
                    ok = np.isfinite(k) & np.isfinite(s)
                    keep += np.minimum(k[ok], 900).sum()
                    swap += np.minimum(s[ok], 900).sum()
            if swap < 0.5 * keep:
                b[j, left + right] = b[j, right + left]
    return b


def jackknife_se(values):
    n = len(values)
    m = sum(values) / n
    return np.sqrt((n - 1) / n * sum((v - m) ** 2 for v in values))


def aligner_jackknife(viewsync):
    """The aligner's offsets on the whole clips, one point left out of both tracks in turn."""
    files = {c: os.path.join(DEMO, "keypoints", f"{c}.csv") for c in CAMS}
    lines = {c: open(files[c]).read().splitlines() for c in CAMS}
    names = list(dict.fromkeys(row.split(",")[1] for row in lines["cam01"][1:]))
    print(f"\nviewsync align, one of the {len(names)} points left out in turn, jackknife standard error, frames:")
    with tempfile.TemporaryDirectory() as tmp:
        for a, b in itertools.combinations(CAMS, 2):
            found = []
            for p in names:
                paths = []
                for c in (a, b):
                    path = os.path.join(tmp, f"{c}.csv")
                    with open(path, "w") as out:
                        out.write("\n".join(r for r in lines[c] if r.split(",")[1] != p) + "\n")
                    paths.append(path)
                report = os.path.join(tmp, "report.json")
                subprocess.run(
                    [viewsync, "align", *paths, "-o", os.path.join(tmp, "a.csv"), "--report", report],
                    check=True,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
                found.append((json.load(open(report))["offset_frames"], p))
            lo, hi = min(found), max(found)
            print(
                f"  {a}-{b}: {jackknife_se([o for o, _ in found]):.2f} (leave-one-out offsets "
                f"{lo[0]:+.2f} without {lo[1]} .. {hi[0]:+.2f} without {hi[1]})"
            )


def main():
    cams = calibration()
    paths = {c: os.path.join(DEMO, "keypoints", f"{c}.csv") for c in CAMS}
    names = point_names(paths["cam01"])
    assert all(point_names(p) == names for p in paths.values()), "the tracks name other points"
    x = {c: undistort(load(paths[c]), cams[c]) for c in CAMS}

    def median_px(conv):
        out = []
        for a, b in itertools.combinations(CAMS, 2):
            f = fundamental(projection(cams[a], *conv), projection(cams[b], *conv))
            out.append(np.nanmedian(np.sqrt(sampson2(f, x[a], x[b]))))
        return out

    conventions = [(t, np.diag(s)) for t in (False, True) for s in itertools.product((1.0, -1.0), repeat=3)]
    scored = sorted((np.median(median_px(c)), n) for n, c in enumerate(conventions))
    chosen = median_px((False, FLIP))
    assert abs(np.median(chosen) - scored[0][0]) < 1e-9, "another convention fits better"
    print(
        "median epipolar distance at offset 0, px: "
        + ", ".join(f"{a}-{b} {d:.2f}" for (a, b), d in zip(itertools.combinations(CAMS, 2), chosen))
        + f" (the next convention's median over pairs: {scored[1][0]:.1f})"
    )

    fs = {
        (a, b): fundamental(projection(cams[a]), projection(cams[b]))
        for a, b in itertools.combinations(CAMS, 2)
    }
    x["cam02"] = repair(x["cam02"], names, [(fs[("cam01", "cam02")], x["cam01"]), (fs[("cam02", "cam04")].T, x["cam04"])])
    pairs = list(itertools.combinations(GOOD, 2))
    scale = {}
    for a, b in pairs:
        d = np.sqrt(sampson2(fs[(a, b)], x[a], x[b]))
        scale[(a, b)] = 1.4826 * np.nanmedian(d)

    print("\nwhole clips (100 frames), offset of B against A, frames:")
    print("| truncation (noise scales) | " + " | ".join(f"{a}-{b}" for a, b in pairs) + " | triple o12 + o24 - o14 |")
    print("|---" * (len(pairs) + 2) + "|")
    for tau in TAUS_SCALES:
        o = {p: offset(fs[p], x[p[0]], x[p[1]], (tau * scale[p]) ** 2) for p in pairs}
        triple = o[("cam01", "cam02")] + o[("cam02", "cam04")] - o[("cam01", "cam04")]
        cells = " | ".join(f"{o[p]:+.2f}" for p in pairs)
        print(f"| {tau:g} | {cells} | {triple:+.2f} |")

    tau = 10.0
    print(f"\njackknife over the {len(names)} points (truncation {tau:g} scales), standard error, frames:")
    for p in pairs:
        t2 = (tau * scale[p]) ** 2
        each = np.array([offset(fs[p], x[p[0]], x[p[1]], t2, points=[q for q in range(len(names)) if q != k]) for k in range(len(names))])
        print(f"  {p[0]}-{p[1]}: {jackknife_se(list(each)):.2f} (leave-one-out offsets {each.min():+.2f} .. {each.max():+.2f})")

    print(f"\neach cut's overlap alone (A's frames k .. 99-k), F known, truncation {tau:g} scales:")
    print("| pair | " + " | ".join(f"k = {k}" for k in CUTS) + " |")
    print("|---" * (len(CUTS) + 1) + "|")
    for p in pairs:
        t2 = (tau * scale[p]) ** 2
        cells = " | ".join(f"{offset(fs[p], x[p[0]], x[p[1]], t2, k, 99 - k):+.2f}" for k in CUTS)
        print(f"| {p[0]}-{p[1]} | {cells} |")

    if len(sys.argv) > 1:
        aligner_jackknife(sys.argv[1])


if __name__ == "__main__":
    main()
