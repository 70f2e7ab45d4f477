"""The Python package against the command line, and its own contract: numpy and pandas in and
out, exceptions, pickling, threads and Dask."""
import csv
import pickle
import subprocess
import threading

import numpy as np
import pandas as pd
import pytest

import viewsync


def read_path(p):
    with open(p, newline="") as f:
        return np.array([[int(r["frame_a"]), int(r["frame_b"])] for r in csv.DictReader(f)])


def read_mapping(p):
    with open(p, newline="") as f:
        rows = list(csv.DictReader(f))
    keys = list(rows[0].keys())
    return np.array([[float(r[keys[0]]), float(r[keys[1]])] for r in rows])


def test_numpy_and_files_give_the_cli_path(cli, cams, tmp_path):
    a_csv, b_csv = cams[0], cams[1]
    out, mp = tmp_path / "p.csv", tmp_path / "m.csv"
    subprocess.run([cli, "align", str(a_csv), str(b_csv), "-o", str(out), "--mapping", str(mp)], check=True, capture_output=True)
    want, want_map = read_path(out), read_mapping(mp)
    # From the files, and from numpy arrays built from a pandas read of the same files.
    al = viewsync.align(str(a_csv), str(b_csv))
    np.testing.assert_array_equal(al.path, want)
    ta = viewsync.Track.from_pandas(pd.read_csv(a_csv))
    tb = viewsync.Track.from_pandas(pd.read_csv(b_csv))
    ta2 = viewsync.Track.from_numpy(ta.xy, ta.names, ta.frames, ta.confidence)
    al2 = viewsync.align(ta2, tb)
    np.testing.assert_array_equal(al2.path, want)
    np.testing.assert_allclose(al2.mapping, al.mapping, atol=1e-9, rtol=0)
    # The CLI writes the mapping with 4 decimals.
    np.testing.assert_allclose(al2.mapping, want_map, atol=0.5e-4 + 1e-9, rtol=0)
    assert al2.time_model in ("affine", "warp")
    assert al2.fundamental_matrix.shape == (3, 3)
    assert 0.0 <= al2.confidence <= 1.0
    assert abs(al2.offset) < 1.5 and abs(al2.rate - 1) < 0.01
    df = al2.to_pandas()
    assert list(df.columns) == ["frame_a", "frame_b", "cost"] and len(df) == len(want)


def test_self_alignment_is_the_diagonal(cams):
    t = viewsync.read_track(cams[2])
    al = viewsync.align(t, t)
    assert (al.path[:, 0] == al.path[:, 1]).all()
    assert np.all(np.diff(al.path, axis=0) >= 0)


def test_pandas_round_trip_and_writing(cams, tmp_path):
    t = viewsync.read_track(cams[0])
    df = t.to_pandas()
    assert list(df.columns) == ["frame", "point", "x", "y", "confidence"]
    back = viewsync.Track.from_pandas(df)
    assert back == t
    np.testing.assert_array_equal(back.to_numpy(), t.xy)
    t.write(tmp_path / "t.csv")
    assert viewsync.read_track(tmp_path / "t.csv") == t


def test_pickling(cams):
    t = viewsync.read_track(cams[0])
    assert pickle.loads(pickle.dumps(t)) == t
    al = viewsync.align(t, viewsync.read_track(cams[3]))
    al2 = pickle.loads(pickle.dumps(al))
    np.testing.assert_array_equal(al.path, al2.path)
    assert al2.report == al.report


def test_frame_rates_time_a_50_fps_camera_at_their_ratio(cams):
    """Tracks that know their frame rates are timed at the rates' ratio; the rate travels
    through pickling and the report."""
    a = viewsync.read_track(cams[1]).with_fps(60)
    b = viewsync.read_track(cams[3])
    keep = [k for k in range(len(b)) if k % 6 != 5]
    b50 = viewsync.Track.from_numpy(b.xy[keep], b.names, fps=50)
    assert repr(b50).endswith("50 fps)") and pickle.loads(pickle.dumps(b50)) == b50
    assert b50 != b50.with_fps(None)
    al = viewsync.align(a, b50)
    assert (al.report["fps_a"], al.report["fps_b"]) == (60.0, 50.0)
    assert al.time_model == "affine" and abs(al.rate / (5 / 6) - 1) < 0.005 and abs(al.offset) < 1
    with pytest.raises(viewsync.InputError, match="frame rate"):
        a.with_fps(0)


def test_bad_inputs_raise_classes_with_the_cli_messages(cams, tmp_path):
    t = viewsync.read_track(cams[0])
    with pytest.raises(viewsync.InputError, match="shape"):
        viewsync.Track.from_numpy(np.zeros((4, 3)), ["a", "b", "c"])
    with pytest.raises(ValueError, match="names"):
        viewsync.Track.from_numpy(np.zeros((4, 3, 2)), ["a", "b"])
    with pytest.raises(viewsync.InputError, match="method 'nope'"):
        viewsync.align(t, t, method="nope")
    with pytest.raises(viewsync.InputError, match="time 'sometimes'"):
        viewsync.align(t, t, time="sometimes")
    other = viewsync.Track.from_numpy(t.xy, [f"x{k}" for k in range(len(t.names))])
    with pytest.raises(viewsync.InputError, match="share no point name"):
        viewsync.align(t, other)
    bad = tmp_path / "bad.csv"
    bad.write_text("frame,point,x,y\n0,a,1,2\n0,a,oops,3\n")
    with pytest.raises(viewsync.InputError, match="bad.csv"):
        viewsync.read_track(bad)
    with pytest.raises(viewsync.GeometryError):
        same = np.zeros((2, 8, 2))
        viewsync.align(t, t, anchors=same, method="fmatrix")
    with pytest.raises(viewsync.InputError, match="min_overlap"):
        viewsync.align(t, t, min_overlap=1.5)
    with pytest.raises(viewsync.InputError):
        viewsync.align(t, 42)


def test_two_threads_give_the_serial_results(cams):
    tracks = [viewsync.read_track(c) for c in cams]
    pairs = [(0, 1), (2, 3)]
    serial = [viewsync.align(tracks[a], tracks[b], threads=1).path for a, b in pairs]
    got = [None, None]

    def work(k):
        a, b = pairs[k]
        got[k] = viewsync.align(tracks[a], tracks[b], threads=1).path

    th = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for x in th:
        x.start()
    for x in th:
        x.join()
    for s, g in zip(serial, got):
        np.testing.assert_array_equal(s, g)


def test_sync_recognize_coach(cams):
    r = viewsync.sync([str(c) for c in cams])
    assert r["names"] == ["cam01", "cam02", "cam03", "cam04"]
    assert r["offsets"] is not None and all(abs(o["offset_frames"]) <= 1.0 for o in r["offsets"])
    tracks = [viewsync.read_track(c) for c in cams]
    lib = [("walk", f"cam0{k + 1}", t) for k, t in enumerate(tracks[1:])]
    top = viewsync.recognize(lib, tracks[0], top=2)
    assert len(top) == 2 and top[0][2] <= top[1][2]
    rep = viewsync.coach(tracks[0], tracks[3], fps=60)
    assert "findings" in rep and rep["fps"] == 60


def test_dask_equals_serial(cams):
    from dask.distributed import Client, LocalCluster

    import viewsync.dask as vd

    tracks = [viewsync.read_track(c) for c in cams]
    sessions = [tracks[:3], tracks[1:], [str(c) for c in cams[::2]]]
    names = [["cam01", "cam02", "cam03"], ["cam02", "cam03", "cam04"], ["cam01", "cam03"]]
    serial = [viewsync.sync(s, names=n, threads=1) for s, n in zip(sessions, names)]
    lib = [(f"label{k % 2}", f"cam0{k + 1}", t) for k, t in enumerate(tracks)]
    queries = [tracks[0], tracks[3]]
    serial_rec = [viewsync.recognize(lib, q, top=3, threads=1) for q in queries]
    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None) as cluster, Client(cluster) as client:
        got = vd.sync_sessions(client, sessions, names=names)
        rec = vd.recognize_many(client, lib, queries, top=3, chunk=2)
    assert got == serial
    assert rec == serial_rec


def test_docstring_examples_run():
    import doctest

    import viewsync.dask

    r = doctest.testmod(viewsync)
    assert r.attempted > 0 and r.failed == 0
    assert doctest.testmod(viewsync.dask).failed == 0


def test_the_readme_example_runs(monkeypatch):
    """The README's first Python example, as written (run from the repository's root)."""
    import pathlib
    import re

    root = pathlib.Path(__file__).resolve().parents[2]
    text = (root / "README.md").read_text()
    section = text[text.index("## Python") :]
    code = re.findall(r"```python\n(.*?)```", section, re.S)[0]
    monkeypatch.chdir(root)
    exec(compile(code, "README.md", "exec"), {})


def test_pose_from_a_real_clip():
    """`viewsync.pose` on the first 10 frames of the demo's cam02 equals the CLI's reference."""
    import pathlib

    root = pathlib.Path(__file__).resolve().parents[2]
    data = root / "crates" / "cli" / "tests" / "data" / "pose"
    t = viewsync.pose(data / "cam02_first10.mp4")
    ref = viewsync.read_track(data / "cam02_first10.csv", max_gap=0)
    assert t.names == ref.names and len(t) == 10
    assert ref.fps is None and t.fps == 60.0  # the container's rate
    # The same keypoints, to another CPU's rounding, which the tracker's crop carries from frame
    # to frame (the CLI's pose test: within 2 px, median 0.25 px).
    np.testing.assert_array_equal(np.isnan(t.xy), np.isnan(ref.xy))
    d = np.linalg.norm(t.xy - ref.xy, axis=-1)
    d = d[np.isfinite(d)]
    assert d.max() <= 2.0 and np.median(d) <= 0.25, (d.max(), np.median(d))
    with pytest.raises(viewsync.InputError, match="person"):
        viewsync.pose(data / "cam02_first10.mp4", person=7)


def test_frame_times_travel_and_align_in_time(cli, tmp_path):
    """A track's times (a `time` column) are read, pickled, compared, and aligned in time:
    B with a run of dropped frames is matched within a frame of B in time."""
    import pathlib

    motion = pathlib.Path(__file__).resolve().parents[2] / "data" / "motions" / "getup_faceup.csv"
    case = tmp_path / "case"
    subprocess.run(
        [cli, "synth", "-o", str(case), "--motion", str(motion), "--affine", "--drops", "0.02",
         "--drop-run", "10", "--seed", "3", "--noise", "1"],
        check=True, capture_output=True,
    )
    a = viewsync.read_track(case / "A.csv")
    b = viewsync.read_track(case / "B.csv")
    assert b.times is not None and len(b.times) == len(b) and np.all(np.diff(b.times) > 0)
    assert pickle.loads(pickle.dumps(b)) == b
    assert b != viewsync.Track(b.frames, b.names, b.xy)
    with pytest.raises(viewsync.InputError, match="times must increase"):
        viewsync.Track.from_numpy(b.xy, b.names, times=np.zeros(len(b)))
    al = viewsync.align(a, b)
    assert al.offset_seconds is not None and al.report["offset_seconds"] == al.offset_seconds
    gt = np.loadtxt(case / "gt.csv", delimiter=",", skiprows=1)
    m = dict(zip(al.mapping[:, 0].astype(int), al.mapping[:, 1]))
    fps = 1 / np.median(np.diff(b.times))
    t_of = lambda x: np.interp(x, b.frames, b.times)
    err = [abs(t_of(m[int(fa)]) - t_of(fb)) * fps for fa, fb in gt if int(fa) in m]
    assert len(err) >= 0.98 * len(gt) and np.mean(np.array(err) <= 1) >= 0.98
