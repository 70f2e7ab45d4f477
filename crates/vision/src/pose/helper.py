# viewsync's pose helper: MediaPipe Pose (the legacy `solutions.pose` graph with
# `pose_landmark_full.tflite` and `pose_detection.tflite`, both inside the mediapipe 0.10.21
# wheel; nothing is downloaded) run as a program, the way ffmpeg is. viewsync starts it with
# `python -c` and reads its standard output, one line per result; the person choice, the
# keypoint names and the files are viewsync's (Rust) business.
#
#   discover VIDEO K1,K2,...      people on the key frames: the whole frame, then tiles (small
#                                 people in the background are missed on the whole frame);
#                                 then `track ...` lines are read from standard input and run in
#                                 turn, one per person followed (one start of the runtime)
#   track VIDEO EVERY full        the whole frame in video mode (the detector runs only when the
#                                 landmark tracker loses the person)
#   track VIDEO EVERY crop BOXES  a square crop that follows one person (BOXES: "frame x0 y0 x1
#                                 y1" lines, the person's boxes on the key frames, and "mask ID
#                                 frame x0 y0 x1 y1" lines, the other people's, painted out)
#
# Output lines: `meta W H FPS N`, `det KEYFRAME SOURCE x y v ...` (33 landmarks, pixels),
# `f FRAME x y v ...` or `f FRAME none`, `error MESSAGE`.
import os
import sys

os.environ.setdefault("GLOG_minloglevel", "2")
os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")


def fail(msg):
    print("error " + msg, flush=True)
    sys.exit(3)


try:
    import cv2
    import numpy as np
    from mediapipe.python.solutions import pose as mp_pose
except Exception as e:  # noqa: BLE001 - any import failure means the runtime is missing
    fail("pose runtime not importable: %s" % e)

# Landmarks whose visibility is below this are not evidence of a person (tiles, discovery).
MIN_DET_VISIBILITY = 0.6
# A detection whose box lies this much inside a larger one is a part of that person.
INSIDE_FRACTION = 0.5
# A person smaller than this fraction of the frame's height is not looked for.
MIN_HEIGHT_FRACTION = 0.08
# Key frames searched on tiles: one in this many (the others on the whole frame only).
TILED_EVERY = 4
# A tile painted out over more than this fraction is not searched.
MASKED_FRACTION = 0.5
# Other people's boxes are painted out grown by this fraction (they move between key frames).
MASK_GROW = 0.15
# The crop that follows a person: this many times the person's box, square.
CROP_MARGIN = 1.6


def open_video(path):
    cap = cv2.VideoCapture(path)
    if not cap.isOpened():
        fail("cannot decode the video")
    w = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH))
    h = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
    fps = cap.get(cv2.CAP_PROP_FPS) or 0.0
    n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    if w <= 0 or h <= 0:
        fail("cannot decode the video")
    print("meta %d %d %.6f %d" % (w, h, fps, n), flush=True)
    return cap, w, h


def landmarks(result, sx, sy, ox, oy):
    if not result.pose_landmarks:
        return None
    return [(l.x * sx + ox, l.y * sy + oy, l.visibility) for l in result.pose_landmarks.landmark]


def box(lms):
    xs = [p[0] for p in lms if p[2] >= 0.5] or [p[0] for p in lms]
    ys = [p[1] for p in lms if p[2] >= 0.5] or [p[1] for p in lms]
    return min(xs), min(ys), max(xs), max(ys)


def fmt(lms):
    return " ".join("%.2f %.2f %.3f" % p for p in lms)


def discover(path, keys):
    cap, w, h = open_video(path)
    est = mp_pose.Pose(static_image_mode=True, model_complexity=1, enable_segmentation=False)
    s = min(w, h)
    tiles = [(0, 0, w, h)]
    cs = s // 2
    # Tiles of half the short side, half-overlapping: a person cut by one tile's edge is whole
    # in the next (two-thirds tiles measured worse: a false person on the floor of cam01, and
    # the bystander of cam02 merged with the performer).
    for y in range(0, max(h - cs, 0) + 1, cs // 2):
        for x in range(0, max(w - cs, 0) + 1, cs // 2):
            tiles.append((x, y, cs, cs))
    for n, k in enumerate(keys):
        # Tiles (about twenty detector runs) on every TILED_EVERY-th key frame, the whole frame
        # on the others: the search for small people costs once, not per key frame.
        searched = tiles if n % TILED_EVERY == 0 else tiles[:1]
        cap.set(cv2.CAP_PROP_POS_FRAMES, k)
        ok, frame = cap.read()
        if not ok:
            continue
        rgb = cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)
        # The whole frame first, then the tiles on a copy where every person found so far is
        # painted grey: the detector reports one person per image, the most prominent.
        kept = []
        masked = rgb.copy()
        for i, (x, y, tw, th) in enumerate(searched):
            if i > 0 and (masked[y : y + th, x : x + tw] == 128).all(axis=2).mean() > MASKED_FRACTION:
                continue  # a tile mostly painted out holds nobody new
            src = rgb if i == 0 else masked
            crop = np.ascontiguousarray(src[y : y + th, x : x + tw])
            lms = landmarks(est.process(crop), tw, th, x, y)
            if lms is None:
                continue
            vis = sum(p[2] for p in lms) / len(lms)
            b = box(lms)
            if vis < MIN_DET_VISIBILITY or (b[3] - b[1]) < MIN_HEIGHT_FRACTION * h:
                continue
            # A part of a person already found (seen again in a tile) is not a new person.
            area = max((b[2] - b[0]) * (b[3] - b[1]), 1e-9)
            inside = False
            for _, c, _ in kept:
                iw = max(0.0, min(b[2], c[2]) - max(b[0], c[0]))
                ih = max(0.0, min(b[3], c[3]) - max(b[1], c[1]))
                if iw * ih / area > INSIDE_FRACTION:
                    inside = True
                    break
            if inside:
                continue
            kept.append((i, b, lms))
            x0, y0 = max(int(b[0]), 0), max(int(b[1]), 0)
            masked[y0 : int(b[3]) + 1, x0 : int(b[2]) + 1] = 128
        for i, b, lms in kept:
            print("det %d %s %s" % (k, "full" if i == 0 else "tile", fmt(lms)), flush=True)
    print("done", flush=True)


def interpolate(keyboxes, k):
    """A box at frame k, linearly between key frames, held beyond the ends."""
    kb = sorted(keyboxes)
    if k <= kb[0][0]:
        return kb[0][1]
    for (f0, b0), (f1, b1) in zip(kb, kb[1:]):
        if f0 <= k <= f1:
            t = (k - f0) / max(f1 - f0, 1)
            return [u + t * (v - u) for u, v in zip(b0, b1)]
    return kb[-1][1]


def track(path, every, mode, boxes_path):
    cap, w, h = open_video(path)
    est = mp_pose.Pose(
        static_image_mode=False,
        model_complexity=1,
        smooth_landmarks=False,
        enable_segmentation=False,
    )
    keyboxes = []
    others = {}
    if mode == "crop":
        with open(boxes_path) as f:
            for line in f:
                v = line.split()
                if len(v) == 5:
                    keyboxes.append((int(v[0]), [float(x) for x in v[1:]]))
                elif len(v) == 7 and v[0] == "mask":
                    others.setdefault(v[1], []).append((int(v[2]), [float(x) for x in v[3:]]))
        if not keyboxes:
            fail("no boxes for the crop")
        side = max(max(b[2] - b[0], b[3] - b[1]) for _, b in keyboxes) * CROP_MARGIN
        side = int(min(side, w, h))
    last = None
    k = 0
    while True:
        if k % every != 0:
            if not cap.grab():
                break
            k += 1
            continue
        ok, frame = cap.read()
        if not ok:
            break
        rgb = cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)
        if mode == "full":
            lms = landmarks(est.process(rgb), w, h, 0, 0)
        else:
            if last is None:
                # The nearest key frame's box seeds (and re-seeds) the crop.
                _, b = min(keyboxes, key=lambda kb: abs(kb[0] - k))
            else:
                b = last
            if others:
                # The other people painted out (their boxes between key frames), except
                # where they overlap the person followed.
                painted = rgb.copy()
                for kb in others.values():
                    o = interpolate(kb, k)
                    x0o, y0o = max(int(o[0] - MASK_GROW * (o[2] - o[0])), 0), max(int(o[1] - MASK_GROW * (o[3] - o[1])), 0)
                    x1o, y1o = int(o[2] + MASK_GROW * (o[2] - o[0])) + 1, int(o[3] + MASK_GROW * (o[3] - o[1])) + 1
                    painted[y0o:y1o, x0o:x1o] = 128
                x0b, y0b = max(int(b[0]), 0), max(int(b[1]), 0)
                painted[y0b : int(b[3]) + 1, x0b : int(b[2]) + 1] = rgb[y0b : int(b[3]) + 1, x0b : int(b[2]) + 1]
                rgb = painted
            cx, cy = (b[0] + b[2]) / 2, (b[1] + b[3]) / 2
            x0 = int(min(max(cx - side / 2, 0), w - side))
            y0 = int(min(max(cy - side / 2, 0), h - side))
            crop = np.ascontiguousarray(rgb[y0 : y0 + side, x0 : x0 + side])
            lms = landmarks(est.process(crop), side, side, x0, y0)
            last = box(lms) if lms is not None else None
        if lms is None:
            print("f %d none" % k, flush=True)
        else:
            print("f %d %s" % (k, fmt(lms)), flush=True)
        k += 1
    print("done", flush=True)


def main(argv):
    if len(argv) >= 3 and argv[0] == "discover":
        keys = [int(x) for x in argv[2].split(",") if x]
        discover(argv[1], keys)
        # Then one person after the other, as many `track` lines as are sent (each ends with
        # `done`), until the input closes.
        for raw in sys.stdin:
            line = raw.split()
            if len(line) >= 3 and line[0] == "track":
                track(argv[1], max(1, int(line[1])), line[2], line[3] if len(line) > 3 else None)
    elif len(argv) >= 4 and argv[0] == "track":
        track(argv[1], max(1, int(argv[2])), argv[3], argv[4] if len(argv) > 4 else None)
    elif len(argv) >= 1 and argv[0] == "check":
        print("ok", flush=True)
    else:
        fail("usage: discover VIDEO KEYS | track VIDEO EVERY full|crop [BOXES] | check")


main(sys.argv[1:])
