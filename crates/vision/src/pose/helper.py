# viewsync's pose helper: MediaPipe Pose (the legacy `solutions.pose` graph with
# `pose_landmark_full.tflite` and `pose_detection.tflite`, both inside the mediapipe 0.10.21
# wheel; nothing is downloaded) run as a program, the way ffmpeg is. viewsync starts it with
# `python -c` and reads its standard output, one line per result; the person choice, the
# keypoint names and the files are viewsync's (Rust) business.
#
#   discover VIDEO K1,K2,...      people on the key frames: the whole frame, then tiles (small
#                                 people in the background are missed on the whole frame);
#                                 then one `follow EVERY SPEC WORKERS` line is read from standard input
#   follow EVERY SPEC WORKERS     every person of SPEC followed through the video (long clips in
#                                 segments), each on a thread of their own (the runtime releases
#                                 Python's lock while it infers), at most WORKERS (about; one
#                                 decoder per segment) busy at a time. SPEC, a
#                                 file: "person ID full" (the whole frame in video mode: the
#                                 detector runs only when the landmark tracker loses the person),
#                                 "person ID crop" (a square crop that follows them), either
#                                 with a stride S after it ("person ID full S": only frames
#                                 k with k % S == 0 of each segment, a probe), "box ID
#                                 frame x0 y0 x1 y1" (their boxes on the key frames) and "mask ID
#                                 frame x0 y0 x1 y1" (another person's box, painted out of ID's
#                                 crop)
#
# Output lines: `meta W H FPS N`, `det KEYFRAME SOURCE x y v ...` (33 landmarks, pixels),
# `f ID FRAME x y v ...` or `f ID FRAME none`, `stat NAME SECONDS` (where the time went),
# `done`, `error MESSAGE`.
import math
import os
import queue
import sys
import threading
import time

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


# Key frames searched side by side (each searcher a runtime of its own: both cores).
SEARCHERS = 2
# A clip of at least twice this many frames is followed in segments (each person's tracker
# restarted on each) ...
MIN_SEGMENT_FRAMES = 240
# ... of about this many frames (at least two) ...
SEGMENT_FRAMES = 1800
# ... each started this many frames early, the frames before its own not said: the tracker's
# crop has converged again by its first frame.
WARMUP_FRAMES = 30
# Key frames further apart than this are sought rather than decoded in turn (a seek decodes
# from the stream's previous key frame, often 250 frames before).
SEEK_GAP = 500
# A person not found on this many frames in a row ...
LOST_PATIENCE = 8
# ... is looked for on one frame in this many until found again (the detector costs about
# two-thirds of the landmark model; a bystander seen once was looked for on every frame).
LOST_RETRY = 4
# Decoded frames waiting for the people's threads (each a 1080p frame: 6 MB).
QUEUE_FRAMES = 4

_out = threading.Lock()


def say(line):
    with _out:
        print(line, flush=True)


class Stats:
    """Seconds per stage, summed over threads (printed as `stat` lines)."""

    def __init__(self):
        self.lock = threading.Lock()
        self.s = {}

    def add(self, name, t0):
        dt = time.perf_counter() - t0
        with self.lock:
            self.s[name] = self.s.get(name, 0.0) + dt

    def say(self):
        for k, v in sorted(self.s.items()):
            say("stat %s %.4f" % (k, v))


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
    say("meta %d %d %.6f %d" % (w, h, fps, n))
    return cap, w, h


def seek_frames(cap, keys, q, stats):
    """The key frames, each sought (decoded from the stream's key frame before it)."""
    try:
        for k in keys:
            t0 = time.perf_counter()
            cap.set(cv2.CAP_PROP_POS_FRAMES, k)
            ok, frame = cap.read()
            stats.add("discover_decode", t0)
            if ok:
                q.put((k, frame))
    finally:
        q.put(None)


def drain(q):
    while True:
        item = q.get()
        if item is None:
            return
        yield item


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


def search(est, rgb, tiles, w, h):
    """The people of one key frame: the whole frame first, then the tiles on a copy where
    every person found so far is painted grey (the detector reports one person per image, the
    most prominent)."""
    kept = []
    masked = rgb.copy()
    for i, (x, y, tw, th) in enumerate(tiles):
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
    return kept


def discover(path, keys, stats):
    cap, w, h = open_video(path)
    s = min(w, h)
    tiles = [(0, 0, w, h)]
    cs = s // 2
    # Tiles of half the short side, half-overlapping: a person cut by one tile's edge is whole
    # in the next (two-thirds tiles measured worse: a false person on the floor of cam01, and
    # the bystander of cam02 merged with the performer).
    for y in range(0, max(h - cs, 0) + 1, cs // 2):
        for x in range(0, max(w - cs, 0) + 1, cs // 2):
            tiles.append((x, y, cs, cs))
    order = {k: n for n, k in enumerate(keys)}
    q = queue.Queue(maxsize=QUEUE_FRAMES)
    if max((b - a for a, b in zip(keys, keys[1:])), default=0) > SEEK_GAP:
        # Key frames far apart (a long clip): each one sought.
        decoder = threading.Thread(target=seek_frames, args=(cap, keys, q, stats), daemon=True)
    else:
        # Close together: decoded in turn, the others only decoded (3.2 s of seeks for 12 key
        # frames of a 600-frame 1080p clip, against 1.5 s to decode it all).
        cap.release()
        block = [(0, 0, max(keys, default=0) + 1)]
        decoder = threading.Thread(
            target=block_frames, args=(path, block, lambda k: k in order, [q], stats, "discover_decode"), daemon=True
        )
    decoder.start()
    # Two searchers, each with a runtime of its own, take the key frames as they are decoded;
    # the results are said in key-frame order.
    found = {}
    cond = threading.Condition()

    def searcher():
        est = mp_pose.Pose(static_image_mode=True, model_complexity=1, enable_segmentation=False)
        while True:
            item = q.get()
            if item is None:
                q.put(None)  # for the other searcher
                return
            k, frame = item
            if k == "start":
                continue  # the one segment's marker
            # Tiles (about twenty detector runs) on every TILED_EVERY-th key frame, the whole
            # frame on the others: the search for small people costs once, not per key frame.
            searched = tiles if order[k] % TILED_EVERY == 0 else tiles[:1]
            t0 = time.perf_counter()
            rgb = cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)
            kept = search(est, rgb, searched, w, h)
            stats.add("discover_model", t0)
            with cond:
                found[k] = kept
                cond.notify_all()

    workers = [threading.Thread(target=guarded(searcher, q), daemon=True) for _ in range(SEARCHERS)]
    for t in workers:
        t.start()
    for k in keys:
        with cond:
            while k not in found and any(t.is_alive() for t in workers):
                cond.wait(0.1)
        for i, b, lms in found.get(k, []):
            say("det %d %s %s" % (k, "full" if i == 0 else "tile", fmt(lms)))
    for t in workers:
        t.join()
    decoder.join()
    say("done")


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


def read_spec(path):
    """The people to follow: {id: (mode, keyboxes, {other: keyboxes}, stride)}, in the file's
    order."""
    people = {}
    with open(path) as f:
        for line in f:
            v = line.split()
            if len(v) in (3, 4) and v[0] == "person":
                people[v[1]] = (v[2], [], {}, max(1, int(v[3])) if len(v) == 4 else 1)
            elif len(v) == 7 and v[0] == "box" and v[1] in people:
                people[v[1]][1].append((int(v[2]), [float(x) for x in v[3:]]))
            elif len(v) == 8 and v[0] == "mask" and v[1] in people:
                people[v[1]][2].setdefault(v[2], []).append((int(v[3]), [float(x) for x in v[4:]]))
    for pid, (mode, keyboxes, _, _) in people.items():
        if mode == "crop" and not keyboxes:
            fail("no boxes for the crop of person %s" % pid)
    return people


def rows_cols(y0, y1, x0, x1, h, w):
    """A numpy slice `[y0:y1, x0:x1]` of an h × w frame as explicit bounds (numpy's own
    reading of negative and past-the-end ends)."""
    ys, ye, _ = slice(y0, y1).indices(h)
    xs, xe, _ = slice(x0, x1).indices(w)
    return ys, max(ye, ys), xs, max(xe, xs)


def paint(crop, rect, cy, cx, value=None, source=None):
    """Paints (or copies from source) the frame rectangle `rect` where it meets the crop at
    (cy, cx)."""
    ys, ye, xs, xe = rect
    side_y, side_x = crop.shape[:2]
    a, b = max(ys - cy, 0), min(ye - cy, side_y)
    c, d = max(xs - cx, 0), min(xe - cx, side_x)
    if a < b and c < d:
        if source is None:
            crop[a:b, c:d] = value
        else:
            crop[a:b, c:d] = source[a:b, c:d]


def follower(pid, mode, keyboxes, others, stride, w, h, q, stats):
    """One person through the frames of q, on a thread (one runtime of their own): at each
    segment's start the tracker starts again; the frames before the segment's first (its
    warm-up) are followed but not said. A stride S > 1 (a probe) takes only the frames k with
    k % S == 0."""
    est = mp_pose.Pose(
        static_image_mode=False,
        model_complexity=1,
        smooth_landmarks=False,
        enable_segmentation=False,
    )
    if mode == "crop":
        side = max(max(b[2] - b[0], b[3] - b[1]) for _, b in keyboxes) * CROP_MARGIN
        side = int(min(side, w, h))
    last = None
    lost = 0  # frames in a row without the person
    first = 0
    started = False
    for k, frame in drain(q):
        if k == "start":
            if started:
                est.reset()
            started, first, last, lost = True, frame, None, 0
            continue
        if k % stride != 0:
            continue
        if lost >= LOST_PATIENCE and (lost - LOST_PATIENCE) % LOST_RETRY != 0:
            # Gone for a while (out of view, or a figure seen once): looked for again on every
            # LOST_RETRY-th frame only, not with a detector run on each.
            lost += 1
            if k >= first:
                say("f %s %d none" % (pid, k))
            continue
        t0 = time.perf_counter()
        if mode == "full":
            rgb = cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)
            stats.add("prepare", t0)
            t0 = time.perf_counter()
            lms = landmarks(est.process(rgb), w, h, 0, 0)
            stats.add("model", t0)
        else:
            if last is None:
                # The nearest key frame's box seeds (and re-seeds) the crop.
                _, b = min(keyboxes, key=lambda kb: abs(kb[0] - k))
            else:
                b = last
            cx, cy = (b[0] + b[2]) / 2, (b[1] + b[3]) / 2
            x0 = int(min(max(cx - side / 2, 0), w - side))
            y0 = int(min(max(cy - side / 2, 0), h - side))
            # Only the crop is converted and painted (the same pixels as painting the whole
            # frame and cropping it).
            crop = cv2.cvtColor(np.ascontiguousarray(frame[y0 : y0 + side, x0 : x0 + side]), cv2.COLOR_BGR2RGB)
            if others:
                # The other people painted out (their boxes between key frames, grown), except
                # where they overlap the person followed.
                original = crop.copy()
                for kb in others.values():
                    o = interpolate(kb, k)
                    x0o, y0o = max(int(o[0] - MASK_GROW * (o[2] - o[0])), 0), max(int(o[1] - MASK_GROW * (o[3] - o[1])), 0)
                    x1o, y1o = int(o[2] + MASK_GROW * (o[2] - o[0])) + 1, int(o[3] + MASK_GROW * (o[3] - o[1])) + 1
                    paint(crop, rows_cols(y0o, y1o, x0o, x1o, h, w), y0, x0, value=128)
                x0b, y0b = max(int(b[0]), 0), max(int(b[1]), 0)
                paint(crop, rows_cols(y0b, int(b[3]) + 1, x0b, int(b[2]) + 1, h, w), y0, x0, source=original)
            stats.add("prepare", t0)
            t0 = time.perf_counter()
            lms = landmarks(est.process(crop), side, side, x0, y0)
            stats.add("model", t0)
            last = box(lms) if lms is not None else None
        lost = lost + 1 if lms is None else 0
        if k < first:
            continue
        if lms is None:
            say("f %s %d none" % (pid, k))
        else:
            say("f %s %d %s" % (pid, k, fmt(lms)))


def guarded(work, q):
    """Runs a thread's work; on a failure says it and keeps taking q's frames (the decoder must
    not wait on a queue nobody reads)."""

    def run(*args):
        try:
            work(*args)
        except Exception as e:  # noqa: BLE001 - said to viewsync, which stops with it
            say("error the pose runtime failed: %s" % e)
            for _ in drain(q):
                pass
            q.put(None)  # for another reader of q

    return run


def segments(n):
    """The clip's segments `(warm-up start, first, stop)`, followed independently (on both
    cores when they are free): a function of the frame count alone, so the keypoints do not
    depend on the machine or on what else runs."""
    if n < 2 * MIN_SEGMENT_FRAMES:
        return [(0, 0, None)]
    count = max(2, -(-n // SEGMENT_FRAMES))
    starts = [n * j // count for j in range(count)]
    stops = starts[1:] + [None]
    return [(max(s - WARMUP_FRAMES, 0), s, e) for s, e in zip(starts, stops)]


def block_frames(path, block, wanted, queues, stats, name):
    """The wanted frames of consecutive segments decoded once, in order (the others only
    decoded), onto every queue: before each segment a `("start", first)` marker, then its
    warm-up frames (replayed from the previous segment's last ones), then its own; None at the
    end. In turn, not by seeking: a seek cannot be trusted to land on the frame asked for in
    every container."""
    cap = cv2.VideoCapture(path)
    recent = []  # the last WARMUP_FRAMES wanted frames
    k, seg = 0, 0
    put = lambda item: [q.put(item) for q in queues]  # noqa: E731
    try:
        put(("start", block[0][1]))
        while True:
            stop = block[seg][2]
            if stop is not None and k >= stop:
                seg += 1
                if seg == len(block):
                    break
                warm, first, _ = block[seg]
                put(("start", first))
                for j, f in recent:
                    if j >= warm:
                        put((j, f))
                continue
            t0 = time.perf_counter()
            if k < block[0][0] or not wanted(k):
                ok = cap.grab()
                stats.add(name, t0)
                if not ok:
                    break
                k += 1
                continue
            ok, frame = cap.read()
            stats.add(name, t0)
            if not ok:
                break
            recent.append((k, frame))
            del recent[:-WARMUP_FRAMES]
            put((k, frame))
            k += 1
    finally:
        cap.release()
        for q in queues:
            q.put(None)


def follow(path, every, spec_path, workers, stats):
    people = read_spec(spec_path)
    if not people:
        fail("nobody to follow")
    cap, w, h = open_video(path)
    n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    cap.release()
    segs = segments(n)
    # Runs of consecutive segments side by side when there are fewer people than workers, each
    # run decoded once for all its people (a probe counts for its share of the frames).
    load = sum(1.0 / p[3] for p in people.values())
    runs = min(max(1, math.ceil(workers / load - 1e-9)), len(segs))
    blocks = [segs[len(segs) * r // runs : len(segs) * (r + 1) // runs] for r in range(runs)]
    threads = []
    decoders = []
    for block in blocks:
        queues = [queue.Queue(maxsize=QUEUE_FRAMES) for _ in people]
        d = threading.Thread(
            target=block_frames, args=(path, block, lambda k: k % every == 0, queues, stats, "decode"), daemon=True
        )
        decoders.append(d)
        for (pid, (mode, kb, others, stride)), q in zip(people.items(), queues):
            threads.append(
                threading.Thread(
                    target=guarded(follower, q), args=(pid, mode, kb, others, stride, w, h, q, stats), daemon=True
                )
            )
    for t in decoders + threads:
        t.start()
    for t in threads + decoders:
        t.join()


def main(argv):
    stats = Stats()
    if len(argv) >= 3 and argv[0] == "discover":
        keys = [int(x) for x in argv[2].split(",") if x]
        discover(argv[1], keys, stats)
        # Then the people to follow, in one line.
        for raw in sys.stdin:
            line = raw.split()
            if len(line) == 4 and line[0] == "follow":
                follow(argv[1], max(1, int(line[1])), line[2], max(1, int(line[3])), stats)
                stats.say()
                say("done")
    elif len(argv) >= 1 and argv[0] == "check":
        say("ok")
    else:
        fail("usage: discover VIDEO KEYS, then `follow EVERY SPEC WORKERS` on standard input | check")


main(sys.argv[1:])
