"""viewsync's Python benchmark (not a test): pairs/s of 18-joint generated sessions with 1 and
2 Python threads in one process, and with 1 and 2 Dask worker processes, and Dask's overhead per
task. Run from the repository root after installing the wheel:

    python python/bench.py [--sessions 8]

Sessions are made with `viewsync synth` (the binary at target/release/viewsync): each is three
views of one motion clip, 18 joints, 2 px noise, no anchors.
"""
import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time

import viewsync


def make_sessions(k, binary, motions):
    clips = sorted(f for f in os.listdir(motions) if f.endswith(".csv"))
    out = []
    tmp = tempfile.mkdtemp()
    for s in range(k):
        clip = os.path.join(motions, clips[s % len(clips)])
        d = os.path.join(tmp, f"s{s}")
        subprocess.run([binary, "synth", "--motion", clip, "--seed", str(s + 1), "--noise", "2", "-o", d], check=True, capture_output=True)
        a, b = viewsync.read_track(os.path.join(d, "A.csv")), viewsync.read_track(os.path.join(d, "B.csv"))
        out.append((a, b))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sessions", type=int, default=8)
    args = ap.parse_args()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    binary = os.path.join(root, "target", "release", "viewsync")
    pairs = make_sessions(args.sessions, binary, os.path.join(root, "data", "motions"))
    n = len(pairs)
    t = time.perf_counter()
    serial = [viewsync.align(a, b, threads=1).path for a, b in pairs]
    one = n / (time.perf_counter() - t)
    per_pair = 1.0 / one
    print(f"1 thread: {one:.2f} pairs/s ({per_pair * 1000:.0f} ms per 18-joint pair)")
    got = [None] * n

    def work(ks):
        for k in ks:
            got[k] = viewsync.align(*pairs[k], threads=1).path

    t = time.perf_counter()
    th = [threading.Thread(target=work, args=(list(range(j, n, 2)),)) for j in range(2)]
    for x in th:
        x.start()
    for x in th:
        x.join()
    two = n / (time.perf_counter() - t)
    assert all((g == s).all() for g, s in zip(got, serial))
    print(f"2 Python threads: {two:.2f} pairs/s ({two / one:.2f}x), results identical")
    from dask.distributed import Client, LocalCluster

    def align_pair(a, b):
        t0 = time.perf_counter()
        path = viewsync.align(a, b, threads=1).path
        return path, time.perf_counter() - t0

    for workers in (1, 2):
        with LocalCluster(n_workers=workers, processes=True, threads_per_worker=1, dashboard_address=None) as c, Client(c) as client:
            sa = client.scatter([p[0] for p in pairs])
            sb = client.scatter([p[1] for p in pairs])
            client.gather([client.submit(align_pair, sa[0], sb[0], pure=False)])  # warm the workers
            t = time.perf_counter()
            res = client.gather([client.submit(align_pair, x, y, pure=False) for x, y in zip(sa, sb)])
            wall = time.perf_counter() - t
            rate = n / wall
            assert all((g[0] == s).all() for g, s in zip(res, serial))
            inside = sum(g[1] for g in res) / n
            print(f"Dask, {workers} worker process(es): {rate:.2f} pairs/s ({rate / one:.2f}x one thread), results identical")
            if workers == 1:
                dask_one = rate
                # Overhead per task: one worker's wall time per pair beyond the alignment itself
                # (timed inside the task, on the worker).
                overhead = wall / n - inside
                print(f"Dask overhead per pair: {overhead * 1000:.1f} ms ({100 * overhead / inside:.1f} % of one alignment, {inside * 1000:.0f} ms on the worker)")
            else:
                print(f"Dask 2 workers vs 1: {rate / dask_one:.2f}x")


if __name__ == "__main__":
    sys.exit(main())
