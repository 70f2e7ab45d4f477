"""viewsync: view-invariant temporal alignment of keypoint tracks and videos.

The same library as the ``viewsync`` command line (Rao, Gritai, Shah & Syeda-Mahmood, ICCV 2003,
and beyond), numpy-first::

    >>> import numpy as np, viewsync
    >>> t = np.linspace(0, 4 * np.pi, 120)
    >>> pts = np.stack([np.cos(t * k) for k in (1, 2, 3)], -1)        # 3 points on a curve
    >>> xy = np.stack([300 + 80 * pts, 240 + 60 * np.sin(pts)], -1)   # (frames, points, 2)
    >>> a = viewsync.Track.from_numpy(xy, ["p1", "p2", "p3"])
    >>> al = viewsync.align(a, a, method="euclidean")
    >>> bool((al.path[:, 0] == al.path[:, 1]).all())                # self-alignment: diagonal
    True

Every call releases the GIL while it works (two Python threads aligning two pairs run on two
cores), ``threads=`` bounds the cores one call uses, and Ctrl-C cancels a long call. Errors are
exception classes (:class:`InputError` is a :class:`ValueError`) with the command line's
messages. :mod:`viewsync.dask` runs many sessions, or recognition against a large library, on a
Dask cluster.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from os import PathLike
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native

__all__ = [
    "Track",
    "Alignment",
    "read_track",
    "read_people",
    "identify",
    "align",
    "sync",
    "timeline",
    "recognize",
    "RECOGNITION_METHOD",
    "coach",
    "pose",
    "ViewsyncError",
    "InputError",
    "GeometryError",
    "NoOverlapError",
    "PoseError",
]


class ViewsyncError(Exception):
    """Base class of viewsync's errors."""


class InputError(ViewsyncError, ValueError):
    """An input viewsync refuses: a malformed file, mismatched shapes, an unknown option, …"""


class GeometryError(ViewsyncError):
    """The two views' geometry cannot be estimated (degenerate or too few anchors, …)."""


class NoOverlapError(ViewsyncError):
    """The recordings do not overlap (or by less than the minimum overlap)."""


class PoseError(ViewsyncError):
    """The pose runtime is missing or failed, or nobody was found in the video."""


_KINDS = {
    "input": InputError,
    "geometry": GeometryError,
    "no_overlap": NoOverlapError,
    "pose": PoseError,
}


def _call(fn, *args, **kwargs):
    """Calls a native function, turning its errors into viewsync's exception classes."""
    try:
        return fn(*args, **kwargs)
    except _native.NativeError as e:
        kind, message = e.args
        if kind == "cancelled":
            raise KeyboardInterrupt(message) from None
        raise _KINDS.get(kind, ViewsyncError)(message) from None


def _f64(a) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a, dtype="<f8"))


class Track:
    """Keypoints per frame: ``xy`` of shape ``(frames, points, 2)`` (NaN for missing), point
    ``names``, integer ``frames``, optional ``confidence`` of shape ``(frames, points)`` and
    optional ``fps`` (frames per second: a video's own rate, or given). Two tracks that both
    know their ``fps`` are timed at the rate their ratio gives (50 against 60 fps: 0.8333).

    Build one with :meth:`from_numpy`, :meth:`from_pandas` or :func:`read_track`. Tracks pickle.
    """

    __slots__ = ("frames", "names", "xy", "confidence", "fps")

    def __init__(self, frames, names, xy, confidence=None, fps=None):
        self.frames = np.asarray(frames, dtype=np.int64)
        self.names = [str(n) for n in names]
        self.xy = _f64(xy).reshape(len(self.frames), len(self.names), 2)
        self.confidence = None if confidence is None else _f64(confidence).reshape(len(self.frames), len(self.names))
        self.fps = None if fps is None else float(fps)

    @classmethod
    def _from_parts(cls, parts) -> "Track":
        frames, names, coords, conf, fps = parts
        n, p = len(frames), len(names)
        xy = np.frombuffer(coords, dtype="<f8").reshape(n, p, 2).copy()
        c = None if conf is None else np.frombuffer(conf, dtype="<f8").reshape(n, p).copy()
        return cls(frames, names, xy, c, fps)

    def _parts(self):
        conf = None if self.confidence is None else _f64(self.confidence).tobytes()
        return (self.frames.tolist(), list(self.names), _f64(self.xy).tobytes(), conf, self.fps)

    def with_fps(self, fps: Optional[float]) -> "Track":
        """The same track with its frame rate set (``None``: unknown).

        >>> import numpy as np, viewsync
        >>> viewsync.Track.from_numpy(np.zeros((5, 2, 2)), ["a", "b"]).with_fps(50)
        Track(5 frames, 2 points, 50 fps)
        """
        if fps is not None:
            _call(_native.check_fps, float(fps))
        return Track(self.frames, self.names, self.xy, self.confidence, fps)

    @classmethod
    def from_numpy(
        cls,
        xy,
        names: Sequence[str],
        frames=None,
        confidence=None,
        max_gap: Optional[int] = None,
        fps: Optional[float] = None,
    ) -> "Track":
        """A track from ``xy`` of shape ``(frames, points, 2)``, NaN for missing values.

        ``frames`` defaults to ``0..n``. Missing values stay missing (``max_gap`` None: the
        default method takes them as missing observations, as the command line does); with
        ``max_gap`` a number they are filled as the command line fills them for the methods
        that need complete frames (one point per frame: runs of at most ``max_gap`` missing
        frames interpolated; several points: frames where every point is missing).

        >>> import numpy as np, viewsync
        >>> t = viewsync.Track.from_numpy(np.zeros((5, 2, 2)), ["a", "b"])
        >>> t.xy.shape, t.frames.tolist()
        ((5, 2, 2), [0, 1, 2, 3, 4])
        """
        xy = _f64(xy)
        if xy.ndim != 3 or xy.shape[2] != 2:
            raise InputError(f"xy must have shape (frames, points, 2), got {xy.shape}")
        if xy.shape[1] != len(names):
            raise InputError(f"xy has {xy.shape[1]} points but {len(names)} names were given")
        n = xy.shape[0]
        f = np.arange(n, dtype=np.int64) if frames is None else np.asarray(frames, dtype=np.int64)
        t = cls(f, names, xy, confidence, fps)
        return cls._from_parts(_call(_native.make_track, t._parts(), max_gap))

    @classmethod
    def from_pandas(cls, df, max_gap: Optional[int] = None) -> "Track":
        """A track from the long form: columns ``frame, point, x, y[, confidence]`` (one row per
        frame and point, as the track CSV)."""
        for c in ("frame", "point", "x", "y"):
            if c not in df.columns:
                raise InputError(f"missing column '{c}' (need frame, point, x, y[, confidence])")
        names = list(dict.fromkeys(df["point"].astype(str)))
        frames = np.array(sorted(set(int(v) for v in df["frame"])), dtype=np.int64)
        fi = {f: k for k, f in enumerate(frames.tolist())}
        pi = {p: k for k, p in enumerate(names)}
        xy = np.full((len(frames), len(names), 2), np.nan)
        conf = np.full((len(frames), len(names)), np.nan) if "confidence" in df.columns else None
        seen = set()
        for row in df.itertuples(index=False):
            f, p = fi[int(row.frame)], pi[str(row.point)]
            if (f, p) in seen:
                raise InputError(f"frame {int(row.frame)}, point '{row.point}' appears twice")
            seen.add((f, p))
            xy[f, p] = (row.x, row.y)
            if conf is not None:
                conf[f, p] = row.confidence
        if conf is not None:
            conf = np.nan_to_num(conf, nan=0.0)
        return cls.from_numpy(xy, names, frames, conf, max_gap=max_gap)

    def to_numpy(self) -> np.ndarray:
        """The coordinates, shape ``(frames, points, 2)``."""
        return self.xy.copy()

    def to_pandas(self):
        """The long form (``frame, point, x, y[, confidence]``) as a pandas DataFrame."""
        import pandas as pd

        n, p = len(self.frames), len(self.names)
        d = {
            "frame": np.repeat(self.frames, p),
            "point": np.tile(np.array(self.names, dtype=object), n),
            "x": self.xy[:, :, 0].ravel(),
            "y": self.xy[:, :, 1].ravel(),
        }
        if self.confidence is not None:
            d["confidence"] = self.confidence.ravel()
        return pd.DataFrame(d)

    def write(self, path: Union[str, PathLike]) -> None:
        """Writes the track CSV (long form), atomically."""
        _call(_native.write_track, self._parts(), str(path))

    def __len__(self) -> int:
        return len(self.frames)

    def __repr__(self) -> str:
        rate = "" if self.fps is None else f", {self.fps:g} fps"
        return f"Track({len(self.frames)} frames, {len(self.names)} points{rate})"

    def __eq__(self, other) -> bool:
        if not isinstance(other, Track):
            return NotImplemented
        same_conf = (self.confidence is None) == (other.confidence is None) and (
            self.confidence is None or np.array_equal(self.confidence, other.confidence, equal_nan=True)
        )
        return (
            self.names == other.names
            and np.array_equal(self.frames, other.frames)
            and np.array_equal(self.xy, other.xy, equal_nan=True)
            and same_conf
            and self.fps == other.fps
        )

    def __getstate__(self):
        return (self.frames, self.names, self.xy, self.confidence, self.fps)

    def __setstate__(self, s):
        # A pickle from before frame rates has four fields.
        self.frames, self.names, self.xy, self.confidence = s[:4]
        self.fps = s[4] if len(s) > 4 else None


def read_track(path: Union[str, PathLike], format: Optional[str] = None, person: int = 0, max_gap: Optional[int] = None) -> Track:
    """Reads a track in any format the command line reads: track CSV (long or wide), an OpenPose
    JSON folder, COCO keypoint JSON, a DeepLabCut CSV (``format`` detected from the path), or a
    video (its body keypoints, as :func:`pose` finds them: the ``person`` asked for, 0 the one
    doing the movement). Missing values stay missing, and skipped frame numbers become missing
    frames; ``max_gap`` a number fills runs of at most that many frames and refuses longer ones
    (what the command line does for the methods that need complete frames). :func:`align` and
    :func:`sync` fill what their method needs, as the command line does."""
    return Track._from_parts(_call(_native.read_track, str(path), format, person, max_gap))


def read_people(path: Union[str, PathLike], format: Optional[str] = None, max_gap: Optional[int] = None) -> List[Track]:
    """Every person of an input, each a :class:`Track`: a video's people followed through the
    clip (the one who moves most for their size first; needs the pose runtime), a multi-person
    OpenPose folder's or COCO file's people linked across frames, a track file's one."""
    return [Track._from_parts(p) for p in _call(_native.read_people, str(path), format, max_gap)]


def identify(cameras, names: Optional[Sequence[str]] = None, person=None, threads: Optional[int] = None) -> Dict[str, Any]:
    """Who is who across cameras (as ``viewsync sync`` does with several people): ``cameras`` a
    list per camera of its people's tracks (as :func:`read_people` gives them). Each camera's
    people are matched to those of the camera that sees the most by one geometry; the person
    followed is the one who moves most. ``person``: an int for every camera, or ``{name: k}``.
    Returns a dict with ``hub``, ``performer``, ``motion`` and per camera ``chosen`` (the index
    followed), ``identity``, ``close`` (the runner-up fits nearly as well), ``forced``,
    ``unmatched``, ``best`` and ``runner_up`` matchings (``score``, per-person ``slots``), and
    ``tracks``: each camera's track of the person followed, and ``timing``: the tracks
    ``viewsync sync`` times the cameras on (every person matched in several cameras side by
    side, ``<point>@<identity>``, or the same as ``tracks`` when only the performer is matched),
    both ready for :func:`sync`."""
    cams = [[_track(t) for t in people] for people in cameras]
    if names is None:
        names = ["cam%d" % (k + 1) for k in range(len(cams))]
    names = list(names)
    if person is None:
        overrides = [None] * len(cams)
    elif isinstance(person, int):
        overrides = [person] * len(cams)
    else:
        unknown = [n for n in person if n not in names]
        if unknown:
            raise InputError("person: no camera is named %s (cameras: %s)" % (", ".join(map(repr, unknown)), ", ".join(names)))
        overrides = [person.get(n) for n in names]
    text, timing = _call(_native.identify, [[t._parts() for t in people] for people in cams], names, overrides, threads)
    out = json.loads(text)
    out["tracks"] = [cams[c][cam["chosen"]] for c, cam in enumerate(out["cameras"])]
    out["timing"] = out["tracks"] if timing is None else [Track._from_parts(p) for p in timing]
    return out


def _track(t) -> Track:
    if isinstance(t, Track):
        return t
    if isinstance(t, (str, PathLike)):
        return read_track(t)
    raise InputError(f"expected a viewsync.Track or a path, got {type(t).__name__}")


def _anchors(anchors):
    if anchors is None:
        return None
    if isinstance(anchors, (str, PathLike)):
        return _call(_native.read_anchors, str(anchors))
    a = np.asarray(anchors, dtype=float)
    if a.ndim != 3 or a.shape[0] != 2 or a.shape[2] != 2:
        raise InputError("anchors must have shape (2, k, 2): the points in A, then in B")
    return (a[0].tolist(), a[1].tolist())


@dataclass
class Alignment:
    """The result of :func:`align`: ``path`` (``(n, 2)`` int array of frame pairs, monotone),
    ``mapping`` (``(frames of A, 2)``: A's frame and B's fractional time), ``offset``, ``rate``
    (``frame_b = offset + rate · frame_a``), ``confidence``, ``fundamental_matrix`` and
    ``report`` (the ``--report`` JSON as a dict)."""

    path: np.ndarray
    costs: np.ndarray
    mapping: np.ndarray
    report: Dict[str, Any] = field(default_factory=dict)

    @property
    def offset(self) -> Optional[float]:
        return self.report.get("offset_frames")

    @property
    def rate(self) -> Optional[float]:
        return self.report.get("rate")

    @property
    def confidence(self) -> Optional[float]:
        return self.report.get("confidence")

    @property
    def time_model(self) -> str:
        return self.report.get("time_model", "")

    @property
    def fundamental_matrix(self) -> Optional[np.ndarray]:
        f = self.report.get("fundamental_matrix")
        return None if f is None else np.array(f)

    def to_pandas(self):
        """The path as a DataFrame (``frame_a, frame_b, cost``, the alignment CSV's columns)."""
        import pandas as pd

        return pd.DataFrame({"frame_a": self.path[:, 0], "frame_b": self.path[:, 1], "cost": self.costs})


def align(
    a,
    b,
    anchors=None,
    method: str = "epipolar",
    time: str = "auto",
    min_overlap: Optional[float] = None,
    subsequence: bool = False,
    threads: Optional[int] = None,
) -> Alignment:
    """Aligns track (or video, or file) ``b`` to ``a``.

    - ``anchors``: ``(2, k, 2)`` array (points in A, then in B), an anchors CSV path, or None
      (the default method needs none with several points per frame).
    - ``method``: ``epipolar`` (default, the best measured), ``rank``, ``euclidean``, ``fmatrix``,
      ``linear``, or any label of ``viewsync eval`` (``rank+eq6+pyr3seed``, ``epipolar+dtw``…).
    - ``time``: ``auto`` (chooses by the evidence), ``affine`` (cameras filming one event: offset
      and rate, partial overlap), ``warp`` (a free warp: different performances).
    - ``min_overlap``: the shortest overlap accepted, fraction of the shorter track (default 1/3).
    - ``subsequence``: the shorter track is an excerpt of the longer.
    - ``threads``: cores to use (default all; more than the cores are not used).

    The path is identical to ``viewsync align`` on the same files.
    """
    ta, tb = _track(a), _track(b)
    path, costs, fa, fb, report = _call(
        _native.align,
        ta._parts(),
        tb._parts(),
        _anchors(anchors),
        method,
        time,
        min_overlap,
        subsequence,
        threads,
    )
    return Alignment(
        path=np.array(path, dtype=np.int64).reshape(-1, 2),
        costs=np.array(costs, dtype=float),
        mapping=np.column_stack([np.array(fa, dtype=float), np.array(fb, dtype=float)]),
        report=json.loads(report),
    )


def sync(tracks, names: Optional[Sequence[str]] = None, reference: int = 0, method: str = "epipolar", time: str = "auto", threads: Optional[int] = None) -> Dict[str, Any]:
    """N recordings onto one timeline (``viewsync sync``): a dict with ``names``, ``reference``,
    ``to_reference`` (``(name, frame, reference_frame)`` rows), ``consistency`` (triples),
    ``median_consistency``, ``offsets`` (per sequence ``offset_frames``, ``rate``,
    ``confidence``, when every pair is affine) and ``pairs`` (each pair's path and report)."""
    ts = [_track(t) for t in tracks]
    if names is None:
        names = [_name(t, k) for k, t in enumerate(tracks)]
    return json.loads(_call(_native.sync, [t._parts() for t in ts], list(names), reference, method, time, threads))


def timeline(tracks, pairs: Sequence[Tuple[int, int]], alignments: Sequence["Alignment"], names: Optional[Sequence[str]] = None, reference: int = 0) -> Dict[str, Any]:
    """The timeline of N tracks from their pairs' alignments made elsewhere (``alignments[k]``
    aligns ``tracks[i]`` to ``tracks[j]`` for ``pairs[k] == (i, j)``, ``i < j``, every pair once):
    what :func:`sync` returns without ``pairs``. :mod:`viewsync.dask` uses it to run one task
    per pair."""
    ts = [_track(t) for t in tracks]
    if names is None:
        names = [_name(t, k) for k, t in enumerate(tracks)]
    parts = []
    for (i, j), al in zip(pairs, alignments):
        r = al.report
        line = None if r.get("offset_frames") is None or r.get("rate") is None else (r["offset_frames"], r["rate"])
        conf = r.get("confidence") or 0.0
        parts.append((int(i), int(j), r.get("time_model", "warp"), line, float(conf), al.mapping[:, 0].astype(np.int64).tolist(), al.mapping[:, 1].tolist()))
    return json.loads(_call(_native.timeline, [t._parts() for t in ts], list(names), parts, reference))


def _name(t, k: int) -> str:
    if isinstance(t, (str, PathLike)):
        import os.path

        return os.path.splitext(os.path.basename(str(t)))[0]
    return f"seq{k + 1}"


#: Recognition's default method, as ``viewsync recognize`` runs it (the label the library
#: gives): the default method with a free warp over whole sequences, DTW's path, few
#: alternations from the uniform warp.
RECOGNITION_METHOD = _native.recognition_method()


def recognize(library: Sequence[Tuple[str, Any]], query, top: int = 1, method: Optional[str] = None, threads: Optional[int] = None, exhaustive: bool = False) -> List[Tuple[str, str, float]]:
    """The ``top`` library entries nearest to ``query`` by view-invariant matching:
    ``[(label, name, distance)]``, nearest first. ``library`` holds ``(label, track)`` or
    ``(label, name, track)`` items. Entries that cannot be aligned are skipped with a warning.
    As ``viewsync recognize``: without ``method``, recognition's defaults
    (:data:`RECOGNITION_METHOD`); with one, the time model and warp of recognition unless the
    label sets them; coarse to fine for ``top=1`` (the same answer as ``exhaustive=True``,
    faster)."""
    import warnings

    entries = []
    for k, item in enumerate(library):
        if len(item) == 2:
            label, t = item
            name = _name(t, k)
        else:
            label, name, t = item
        entries.append((str(label), str(name), _track(t)._parts()))
    ranked, skipped = _call(_native.recognize, entries, _track(query)._parts(), method, top, exhaustive, threads)
    for k, why in skipped:
        warnings.warn(f"library entry {entries[k][1]} skipped: {why}", stacklevel=2)
    return [(entries[k][0], entries[k][1], d) for k, d in ranked[: max(0, top)]]


def coach(master, trainee, fps: float = 30.0, anchors=None, threads: Optional[int] = None) -> Dict[str, Any]:
    """Compares a trainee with a master (``viewsync coach``): the report as a dict (pauses,
    slower and faster segments, deviations, findings, per-point deviation)."""
    return json.loads(
        _call(_native.coach, _track(master)._parts(), _track(trainee)._parts(), fps, _anchors(anchors), threads)
    )


def pose(video: Union[str, PathLike], person: Union[str, int] = "auto", every: int = 1, all_landmarks: bool = False, min_visibility: float = 0.5) -> Track:
    """Body keypoints of one person through a video (``viewsync pose``): 17 COCO names (33 with
    ``all_landmarks``), the person present and moving most by default (``person=K`` for the
    K-th of the ranking). Needs the pose runtime (``scripts/setup.sh`` installs it)."""
    k = None if person == "auto" else int(person)
    return Track._from_parts(_call(_native.pose, str(video), k, every, all_landmarks, min_visibility))
