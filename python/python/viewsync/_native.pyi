"""Type stubs of the native module (use the functions of `viewsync`, which wrap these)."""
from typing import List, Optional, Sequence, Tuple

TrackParts = Tuple[List[int], List[str], bytes, Optional[bytes], Optional[float]]
AnchorParts = Tuple[List[List[float]], List[List[float]]]

class NativeError(Exception):
    """args: (kind, message); kind is input, geometry, no_overlap, pose, cancelled or internal."""

def make_track(parts: TrackParts, max_gap: int = 10) -> TrackParts: ...
def read_track(path: str, format: Optional[str] = None, person: int = 0, max_gap: int = 10) -> TrackParts: ...
def read_people(path: str, format: Optional[str] = None, max_gap: Optional[int] = None) -> List[TrackParts]: ...
def identify(cameras: List[List[TrackParts]], names: List[str], overrides: List[Optional[int]], threads: Optional[int] = None) -> str: ...
def write_track(parts: TrackParts, path: str) -> None: ...
def read_anchors(path: str) -> AnchorParts: ...
def align(
    a: TrackParts,
    b: TrackParts,
    anchors: Optional[AnchorParts] = None,
    method: str = "epipolar",
    time: Optional[str] = None,
    min_overlap: Optional[float] = None,
    subsequence: bool = False,
    threads: Optional[int] = None,
) -> Tuple[List[Tuple[int, int]], List[float], List[int], List[float], str]: ...
def sync(
    tracks: Sequence[TrackParts],
    names: Sequence[str],
    reference: int = 0,
    method: str = "epipolar",
    time: Optional[str] = None,
    threads: Optional[int] = None,
) -> str: ...
def recognition_method() -> str: ...
def check_fps(fps: float) -> None: ...
def recognize(
    library: Sequence[Tuple[str, str, TrackParts]],
    query: TrackParts,
    method: Optional[str] = None,
    top: int = 1,
    exhaustive: bool = False,
    threads: Optional[int] = None,
) -> Tuple[List[Tuple[int, float]], List[Tuple[int, str]]]: ...
def coach(
    master: TrackParts,
    trainee: TrackParts,
    fps: float = 30.0,
    anchors: Optional[AnchorParts] = None,
    threads: Optional[int] = None,
) -> str: ...
def pose(
    video: str,
    person: Optional[int] = None,
    every: int = 1,
    all_landmarks: bool = False,
    min_visibility: float = 0.5,
) -> TrackParts: ...
