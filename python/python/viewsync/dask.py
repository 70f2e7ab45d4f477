"""viewsync on a Dask cluster: many sessions synchronised, and recognition against a large
library, with any ``dask.distributed`` client (a ``LocalCluster`` on one machine, or a scheduler
and workers started with Dask's own commands on many)::

    from dask.distributed import Client, LocalCluster
    import viewsync, viewsync.dask

    if __name__ == "__main__":          # worker processes are spawned: the guard is needed
        client = Client(LocalCluster(n_workers=2, processes=True, threads_per_worker=1))
        sessions = [[viewsync.read_track(p) for p in paths] for paths in all_session_paths]
        results = viewsync.dask.sync_sessions(client, sessions)

One task per pair (each aligned with one thread: the cluster supplies the parallelism), then
one task per session that gathers its pairs into offsets, consistency and mappings with the same
code as :func:`viewsync.sync` (``viewsync.timeline``), so the results equal the serial ones.
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence

import viewsync

__all__ = ["sync_sessions", "recognize_many"]


def _read(t):
    return t if isinstance(t, viewsync.Track) else viewsync.read_track(t)


def _align_pair(a, b, method, time):
    return viewsync.align(a, b, method=method, time=time, threads=1)


def _assemble(tracks, names, reference, ij, *alignments):
    return viewsync.timeline(tracks, ij, list(alignments), names=names, reference=reference)


def sync_sessions(
    client,
    sessions: Sequence[Sequence[Any]],
    names: Optional[Sequence[Sequence[str]]] = None,
    reference: int = 0,
    method: str = "epipolar",
    time: str = "auto",
) -> List[Dict[str, Any]]:
    """Synchronises every session (a list of tracks, or of video/track paths on a shared
    filesystem: read where the task runs) on the cluster: one task per pair of a session's
    tracks, one task per session gathering its pairs; the :class:`viewsync.SyncResult` of
    :func:`viewsync.sync`, in the sessions' order."""
    futures = []
    for k, s in enumerate(sessions):
        nm = list(names[k]) if names is not None else viewsync.default_names(list(s))
        tracks = [client.submit(_read, t, pure=False) if not isinstance(t, viewsync.Track) else t for t in s]
        ij = [(i, j) for i in range(len(s)) for j in range(i + 1, len(s))]
        pairs = [client.submit(_align_pair, tracks[i], tracks[j], method, time, pure=False) for i, j in ij]
        futures.append(client.submit(_assemble, tracks, nm, reference, ij, *pairs, pure=False))
    return client.gather(futures)


def _rank_chunk(chunk, query, method):
    # Every entry's distance (no top cut), with its index in the whole library: chunks are
    # merged on the client in the serial order (distance, then index).
    lib = [(label, name, t) for _, label, name, t in chunk]
    index = {name: i for i, _, name, _ in chunk}
    return [(label, name, d, index[name]) for label, name, d in viewsync.recognize(lib, query, top=len(lib), method=method, threads=1)]


def recognize_many(client, library: Sequence[Any], queries: Sequence[Any], top: int = 1, method: Optional[str] = None, chunk: int = 8) -> List[List[Any]]:
    """Recognition of every query against the library on the cluster: the library is scattered
    to the workers once (in chunks of ``chunk`` entries), every query mapped over the chunks,
    and the ``top`` nearest kept per query — the same answer as :func:`viewsync.recognize`."""
    items = []
    auto = viewsync.default_names([item[-1] for item in library])
    for k, item in enumerate(library):
        if len(item) == 2:
            label, t = item
            items.append((k, label, auto[k], _read(t)))
        else:
            label, name, t = item
            items.append((k, label, name, _read(t)))
    if len({it[2] for it in items}) != len(items):
        raise viewsync.InputError("library entries need distinct names")
    chunks = [items[i : i + chunk] for i in range(0, len(items), max(1, chunk))]
    scattered = client.scatter(chunks, broadcast=False)
    out = []
    per_query = []
    for q in queries:
        qt = _read(q)
        per_query.append([client.submit(_rank_chunk, c, qt, method, pure=False) for c in scattered])
    for futs in per_query:
        merged = [r for part in client.gather(futs) for r in part]
        merged.sort(key=lambda r: (r[2], r[3]))
        out.append([(label, name, d) for label, name, d, _ in merged[: max(0, top)]])
    return out
