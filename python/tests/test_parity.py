"""The Python package and the command line on the same cases: the same answers, the same
refusals (issue 36, item 2). Each case runs both front ends and compares what they give."""
import json
import pathlib
import subprocess

import numpy as np
import pytest

import viewsync

ROOT = pathlib.Path(__file__).resolve().parents[2]


def run(cli, *args, ok=True):
    r = subprocess.run([cli, *map(str, args)], capture_output=True, text=True)
    if ok:
        assert r.returncode == 0, r.stderr
    return r


def read_path(p):
    rows = pathlib.Path(p).read_text().splitlines()[1:]
    return np.array([[int(v) for v in r.split(",")[:2]] for r in rows])


@pytest.fixture(scope="module")
def telephoto(cli, tmp_path_factory):
    """A generated pair of nearly affine cameras, and its first four anchors only."""
    d = tmp_path_factory.mktemp("telephoto")
    run(cli, "synth", "--motion", ROOT / "data/motions/dance_a.csv", "--points",
        "head,left_wrist,right_wrist,left_ankle,right_ankle", "--telephoto", "20", "--seed", "3", "-o", d)
    lines = (d / "anchors.csv").read_text().splitlines()
    (d / "anchors4.csv").write_text("\n".join(lines[:5]) + "\n")
    return d


@pytest.mark.parametrize("method", ["fmatrix+affine", "rank+affine"])
def test_an_affine_label_takes_four_anchors_in_both(cli, telephoto, tmp_path, method):
    """The anchors are checked for the label's camera model: 4 suffice for `+affine`."""
    d = telephoto
    out = tmp_path / "p.csv"
    run(cli, "align", d / "A.csv", d / "B.csv", "--anchors", d / "anchors4.csv", "--method", method, "-o", out)
    al = viewsync.align(str(d / "A.csv"), str(d / "B.csv"), anchors=str(d / "anchors4.csv"), method=method)
    np.testing.assert_array_equal(al.path, read_path(out))


def test_four_anchors_are_too_few_for_a_perspective_label_in_both(cli, telephoto, tmp_path):
    d = telephoto
    r = run(cli, "align", d / "A.csv", d / "B.csv", "--anchors", d / "anchors4.csv", "--method", "fmatrix",
            "-o", tmp_path / "p.csv", ok=False)
    assert r.returncode == 2 and "at least 8" in r.stderr
    with pytest.raises(viewsync.GeometryError, match="at least 8"):
        viewsync.align(str(d / "A.csv"), str(d / "B.csv"), anchors=str(d / "anchors4.csv"), method="fmatrix")


def test_recognize_gives_the_cli_ranking(cli, cams, tmp_path):
    """Recognition's defaults, and the coarse-to-fine ranking, in both: the same labels and
    distances as `viewsync recognize --json`, with and without a method given."""
    lib = tmp_path / "lib"
    for k, c in enumerate(cams[1:]):
        (lib / f"label{k % 2}").mkdir(parents=True, exist_ok=True)
        (lib / f"label{k % 2}" / c.name).write_text(c.read_text())
    entries = [(f"label{k % 2}", c.stem, viewsync.read_track(c)) for k, c in enumerate(cams[1:])]
    for method in [None, "epipolar"]:
        extra = [] if method is None else ["--method", method]
        for top in [1, 2]:
            got = json.loads(run(cli, "recognize", "--library", lib, "--query", cams[0], "--top", top, "--json", *extra).stdout)
            # One label: the pruned ranking's nearest entry; more: every entry (as the CLI does).
            mine = viewsync.recognize(entries, cams[0], top=1 if top == 1 else len(entries), method=method)
            # The CLI prints labels (each label's nearest entry); Python, entries.
            labels = []
            for label, _, d in mine:
                if label not in [l for l, _ in labels]:
                    labels.append((label, d))
            want = [(t["label"], t["distance"]) for t in got]
            assert [l for l, _ in labels[: len(want)]] == [l for l, _ in want]
            np.testing.assert_allclose([d for _, d in labels[: len(want)]], [d for _, d in want], rtol=1e-9)


def test_duplicate_names_are_refused_by_both(cli, cams, tmp_path):
    other = tmp_path / "again"
    other.mkdir()
    (other / cams[0].name).write_text(cams[0].read_text())
    r = run(cli, "sync", cams[0], other / cams[0].name, "-o", tmp_path / "out", ok=False)
    assert r.returncode == 2 and "two tracks are named 'cam01'" in r.stderr
    t = viewsync.read_track(cams[0])
    with pytest.raises(viewsync.InputError, match="two tracks are named 'cam01'"):
        viewsync.sync([t, t], names=["cam01", "cam01"])


def test_a_video_reads_as_the_cli_reads_it(cli, tmp_path):
    """A video stands in for its keypoints with the same person and gap filling: the CLI's
    `pose` output, gaps filled as `align` fills them, equals `read_track` of the video."""
    clip = ROOT / "crates/cli/tests/data/pose/cam02_first10.mp4"
    out = tmp_path / "t.csv"
    run(cli, "pose", clip, "-o", out)
    for max_gap in [0, 10]:
        want = viewsync.read_track(out, max_gap=max_gap)
        got = viewsync.read_track(clip, max_gap=max_gap)
        assert got.names == want.names and len(got) == len(want)
        np.testing.assert_allclose(got.xy, want.xy, atol=1e-3, equal_nan=True)
    with pytest.raises(viewsync.InputError, match="person"):
        viewsync.read_track(clip, person=7)


def gapped(src, dst, frames):
    """`src` with every point missing at `frames` (x, y left empty)."""
    lines = pathlib.Path(src).read_text().splitlines()
    out = [lines[0]]
    for l in lines[1:]:
        v = l.split(",")
        if int(v[0]) in frames:
            v[2] = v[3] = ""
        out.append(",".join(v))
    pathlib.Path(dst).write_text("\n".join(out) + "\n")


def test_a_long_gap_is_a_missing_observation_in_both(cli, cams, tmp_path):
    """30 frames without the performer: the default method aligns (the same path in both, the
    gap reported); a method that needs complete frames refuses it in both, naming max_gap."""
    b = tmp_path / "cam02.csv"
    gapped(cams[1], b, range(40, 70))
    p, rep = tmp_path / "p.csv", tmp_path / "r.json"
    run(cli, "align", cams[0], b, "-o", p, "--report", rep)
    report = json.loads(rep.read_text())
    assert report["frames_unobserved"] == {"a": [], "b": [[40, 69]]}
    got = viewsync.align(viewsync.read_track(cams[0]), viewsync.read_track(b))
    np.testing.assert_array_equal(got.path, read_path(p))
    assert got.report["frames_unobserved"] == report["frames_unobserved"]
    r = run(cli, "align", cams[0], b, "--method", "euclidean", "-o", tmp_path / "q.csv", ok=False)
    assert r.returncode == 2 and "--max-gap" in r.stderr
    with pytest.raises(viewsync.InputError, match="max_gap|missing for 30 frames|no point has a value"):
        viewsync.align(viewsync.read_track(cams[0]), viewsync.read_track(b), method="euclidean")


def test_an_inconsistent_sync_names_the_camera_in_both(cli, cams, tmp_path):
    """A camera of another performance (cam04 played backwards): exit 3 and its name on the
    command line, `inconsistent` in Python."""
    lines = cams[3].read_text().splitlines()
    rows = [l.split(",") for l in lines[1:]]
    last = max(int(r[0]) for r in rows)
    order = {}
    for r in rows:
        order.setdefault(r[1], len(order))
    rows = sorted(([str(last - int(r[0]))] + r[1:] for r in rows), key=lambda r: (int(r[0]), order[r[1]]))
    other = tmp_path / "other.csv"
    other.write_text(lines[0] + "\n" + "\n".join(",".join(r) for r in rows) + "\n")
    r = run(cli, "sync", cams[0], cams[1], cams[2], other, "-o", tmp_path / "out", ok=False)
    assert r.returncode == 3 and "'other' does not fit" in r.stdout, r.stdout + r.stderr
    ts = [viewsync.read_track(c) for c in [cams[0], cams[1], cams[2], other]]
    got = viewsync.sync(ts, names=["cam01", "cam02", "cam03", "other"])
    assert got["inconsistent"] == ["other"]


BODY_25 = ["nose", "neck", "right_shoulder", "right_elbow", "right_wrist", "left_shoulder", "left_elbow",
           "left_wrist", "mid_hip", "right_hip", "right_knee", "right_ankle", "left_hip", "left_knee",
           "left_ankle", "right_eye", "left_eye", "right_ear", "left_ear", "left_big_toe", "left_small_toe",
           "left_heel", "right_big_toe", "right_small_toe", "right_heel"]


def two_people_openpose(cli, d, seed, swap):
    """A generated view of two people (the dance, and the same dance 20 frames later 1.3 m to the
    side) as an OpenPose folder with both in every frame; `swap(frame)` lists the second first."""
    rows = [l.split(",") for l in (ROOT / "data/motions/dance_a.csv").read_text().splitlines()[1:]]
    by = {}
    for r in rows:
        by.setdefault(int(r[0]), []).append(r)
    last = max(by)
    out = ["frame,point,X,Y,Z"]
    for f in range(70):
        out += ["%d,%s#0,%s,%s,%s" % (f, r[1], r[2], r[3], r[4]) for r in by[f]]
        out += ["%d,%s#1,%f,%f,%s" % (f, r[1], float(r[2]) + 1.3, float(r[3]) + 0.4, r[4]) for r in by[min(f + 20, last)]]
    (d / "two.csv").write_text("\n".join(out) + "\n")
    v = d / ("v%d" % seed)
    run(cli, "synth", "--motion", d / "two.csv", "--seed", seed, "--noise", "1", "-o", v)
    pts = {}
    for l in (v / "A.csv").read_text().splitlines()[1:]:
        f, p, x, y = l.split(",")[:4]
        pts.setdefault(int(f), {})[p] = (float(x), float(y))
    op = d / ("op%d" % seed)
    op.mkdir()
    for f, ps in pts.items():
        def person(k):
            kp = []
            for n in BODY_25:
                xy = ps.get("%s#%d" % (n, k))
                kp += [xy[0], xy[1], 0.9] if xy else [0, 0, 0]
            return {"person_id": [-1], "pose_keypoints_2d": kp}
        people = [person(1), person(0)] if swap(f) else [person(0), person(1)]
        (op / ("video_%012d_keypoints.json" % f)).write_text(json.dumps({"version": 1.3, "people": people}))
    return op


def test_two_people_are_told_apart_alike_in_both(cli, tmp_path):
    """Two OpenPose folders with two people each, listed in another order in the second (and
    changing order from frame to frame): `align` on the command line and `read_people` +
    `identify` + `align` in Python follow the same person and give the same path."""
    a = two_people_openpose(cli, tmp_path, 40, lambda f: False)
    b = two_people_openpose(cli, tmp_path, 41, lambda f: (f * 7 + 3) % 5 < 2)
    r = run(cli, "align", a, b, "-o", tmp_path / "p.csv")
    assert "people: op41: person" in r.stderr, r.stderr
    cams = [viewsync.read_people(a), viewsync.read_people(b)]
    assert [len(c) for c in cams] == [2, 2]
    ids = viewsync.identify(cams, names=["op40", "op41"])
    chosen = int(r.stderr.split("people: op41: person ")[1].split(" ")[0])
    assert ids["cameras"][1]["chosen"] == chosen
    assert not ids["cameras"][1]["close"]
    best, runner = ids["cameras"][1]["best"]["score"], ids["cameras"][1]["runner_up"]["score"]
    assert runner > 3 * best, (best, runner)
    # Both people are matched in both: both time the pair, in both front ends.
    assert "the timing uses the 2 people" in r.stderr, r.stderr
    assert ids["timing_identities"] == [0, 1]
    assert all(t.names[0].endswith("@0") for t in ids["timing"])
    got = viewsync.align(ids["timing"][0], ids["timing"][1])
    np.testing.assert_array_equal(got.path, read_path(tmp_path / "p.csv"))
    # Synchronous views of one event: the diagonal, whoever is followed (the other would be
    # 20 frames off).
    assert abs(got.offset) <= 1.0, got.report
    with pytest.raises(viewsync.InputError):
        viewsync.identify(cams, names=["op40", "op41"], person={"cam9": 1})


def report_of(cli, tmp_path, *args):
    out, rep = tmp_path / "p.csv", tmp_path / "r.json"
    run(cli, "align", *args, "-o", out, "--report", rep)
    return read_path(out), json.loads(rep.read_text())


def same_report(got, want):
    """Reports equal: every field, floats to the last digits JSON keeps."""
    assert set(got) == set(want)
    for k in want:
        if isinstance(want[k], float) or (isinstance(want[k], list) and want[k] and isinstance(want[k][0], list)
                                          and want[k][0] and isinstance(want[k][0][0], float)):
            np.testing.assert_allclose(np.array(got[k], dtype=float), np.array(want[k], dtype=float), rtol=1e-12, atol=0)
        else:
            assert got[k] == want[k], k


@pytest.mark.parametrize(
    "flags, kwargs",
    [
        ([], {}),
        (["--time", "affine"], {"time": "affine"}),
        (["--time", "warp"], {"time": "warp"}),
        (["--min-overlap", "0.5"], {"min_overlap": 0.5}),
        (["--method", "euclidean"], {"method": "euclidean"}),
        (["--method", "epipolar+dtw"], {"method": "epipolar+dtw"}),
        (["--subsequence"], {"subsequence": True}),
    ],
)
def test_align_options_give_the_cli_path_and_report(cli, cams, tmp_path, flags, kwargs):
    """Every option both offer: the same path and the same `--report`, word for word."""
    path, want = report_of(cli, tmp_path, cams[0], cams[2], *flags)
    al = viewsync.align(cams[0], cams[2], **kwargs)
    np.testing.assert_array_equal(al.path, path)
    same_report(al.report, want)
    assert al.warnings == want["warnings"]


def test_align_with_anchors_gives_the_cli_report(cli, telephoto, tmp_path):
    d = telephoto
    path, want = report_of(cli, tmp_path, d / "A.csv", d / "B.csv", "--anchors", d / "anchors.csv", "--method", "rank")
    al = viewsync.align(d / "A.csv", d / "B.csv", anchors=d / "anchors.csv", method="rank")
    np.testing.assert_array_equal(al.path, path)
    same_report(al.report, want)
    # Anchors as an array: the same.
    rows = [l.split(",") for l in (d / "anchors.csv").read_text().splitlines()[1:]]
    arr = np.array([[[float(r[0]), float(r[1])] for r in rows], [[float(r[2]), float(r[3])] for r in rows]])
    np.testing.assert_array_equal(viewsync.align(d / "A.csv", d / "B.csv", anchors=arr, method="rank").path, path)
    with pytest.raises(viewsync.InputError, match=r"shape \(2, k, 2\)"):
        viewsync.align(d / "A.csv", d / "B.csv", anchors=arr[0], method="rank")


@pytest.mark.parametrize("reference, time", [(0, None), (2, None), (0, "warp")])
def test_sync_gives_the_cli_sync_json(cli, cams, tmp_path, reference, time):
    """`OUT/sync.json` of the command line is Python's `SyncResult.to_dict()` without the
    pairs (the same serde value), for the options both offer."""
    out = tmp_path / "out"
    extra = [] if time is None else ["--time", time]
    cl = run(cli, "sync", *cams, "-o", out, "--reference", cams[reference].stem, *extra, ok=False)
    # Exit 3: a camera named inconsistent (then Python's `inconsistent` names it too).
    assert cl.returncode in (0, 3), cl.stderr
    want = json.loads((out / "sync.json").read_text())
    r = viewsync.sync([str(c) for c in cams], reference=reference, time=time)
    got = r.to_dict()
    pairs = got.pop("pairs")
    assert got.keys() == want.keys()
    for k in want:
        if k in ("to_reference", "consistency", "offsets", "median_consistency"):
            assert json.dumps(got[k]) == json.dumps(want[k]) or np.allclose(
                np.array(pd_flat(got[k])), np.array(pd_flat(want[k])), rtol=1e-12, atol=0
            ), k
        else:
            assert got[k] == want[k], k
    # Each pair's path is the command line's pairs/<a>__<b>.csv.
    for p in pairs:
        np.testing.assert_array_equal(np.array(p["path"]), read_path(out / "pairs" / f"{p['a']}__{p['b']}.csv"))
    assert r["offsets"] == got["offsets"] and r.names == want["names"]
    assert (cl.returncode == 3) == bool(want["inconsistent"]) == bool(r.inconsistent)


def pd_flat(v):
    """Every number of a nested value, in order."""
    if isinstance(v, dict):
        return [x for k in sorted(v) for x in pd_flat(v[k])]
    if isinstance(v, (list, tuple)):
        return [x for e in v for x in pd_flat(e)]
    return [v] if isinstance(v, (int, float)) and not isinstance(v, bool) else []


def test_coach_gives_the_cli_report_json(cli, cams, tmp_path):
    out = tmp_path / "coach"
    run(cli, "coach", "--master", cams[0], "--trainee", cams[3], "--fps", "60", "-o", out)
    want = json.loads((out / "report.json").read_text())
    got = viewsync.coach(cams[0], cams[3], fps=60).to_dict()
    assert got.keys() == want.keys()
    assert got["findings"] == want["findings"]
    np.testing.assert_allclose(pd_flat(got), pd_flat(want), rtol=1e-12, atol=0)
