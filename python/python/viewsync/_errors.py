"""viewsync's exception classes. The native module raises them, choosing the class from the
library's typed error; a cancelled call (Ctrl-C) raises ``KeyboardInterrupt``."""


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
