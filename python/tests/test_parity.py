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
