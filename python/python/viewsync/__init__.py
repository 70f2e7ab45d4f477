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

from ._errors import GeometryError, InputError, NoOverlapError, PoseError, ViewsyncError
from ._native import (
    Alignment,
    CoachReport,
    Ranking,
    SyncResult,
    Track,
    align,
    coach,
    default_names,
    identify,
    pose,
    read_people,
    read_track,
    recognition_method,
    recognize,
    sync,
    timeline,
)

__all__ = [
    "Track",
    "Alignment",
    "SyncResult",
    "CoachReport",
    "Ranking",
    "read_track",
    "read_people",
    "identify",
    "align",
    "sync",
    "timeline",
    "default_names",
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

#: Recognition's default method, as ``viewsync recognize`` runs it (the label the library
#: gives): the default method with a free warp over whole sequences, DTW's path, few
#: alternations from the uniform warp.
RECOGNITION_METHOD = recognition_method()
