//! Who is who: the people found on the key frames linked into identities, and ranked by how
//! much of the clip each is present and moving. Pure functions (no I/O), tested on their own.

/// One person found on one key frame: 33 MediaPipe landmarks `[x, y, visibility]` in pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// The key frame (video frame index).
    pub keyframe: usize,
    /// Found on the whole frame (what the tracker follows by itself), not on a tile.
    pub whole_frame: bool,
    /// The landmarks.
    pub landmarks: Vec<[f64; 3]>,
}

/// Landmarks at or above this visibility make a person's box and motion.
const BOX_VISIBILITY: f64 = 0.5;
/// Two detections on neighbouring key frames are one person when their boxes' centres are
/// closer than this many box heights (a walker covers about half a height a second).
pub const LINK_HEIGHTS: f64 = 1.0;
/// A person moved between two key frames when their visible landmarks moved by more than this
/// fraction of their height on average (estimator noise and a bystander's gestures stay below
/// it: 2 % counted the demo's bystander as moving).
pub const MOVING_FRACTION: f64 = 0.05;

impl Detection {
    /// The box `[x0, y0, x1, y1]` of the visible landmarks (all when none is visible).
    pub fn bbox(&self) -> [f64; 4] {
        bbox(&self.landmarks)
    }
}

/// The box of landmarks (visible ones, or all when none is).
pub fn bbox(lms: &[[f64; 3]]) -> [f64; 4] {
    let vis: Vec<&[f64; 3]> = lms.iter().filter(|p| p[2] >= BOX_VISIBILITY).collect();
    let pts: Vec<&[f64; 3]> = if vis.is_empty() { lms.iter().collect() } else { vis };
    let mut b = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
    for p in pts {
        b[0] = b[0].min(p[0]);
        b[1] = b[1].min(p[1]);
        b[2] = b[2].max(p[0]);
        b[3] = b[3].max(p[1]);
    }
    b
}

fn centre(b: &[f64; 4]) -> [f64; 2] {
    [(b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0]
}

fn height(b: &[f64; 4]) -> f64 {
    (b[3] - b[1]).max(b[2] - b[0]).max(1.0)
}

/// Distance between two boxes' centres in box heights (the mean of the two).
pub fn box_distance(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    let (ca, cb) = (centre(a), centre(b));
    (ca[0] - cb[0]).hypot(ca[1] - cb[1]) / (0.5 * (height(a) + height(b)))
}

/// One person through the key frames.
#[derive(Debug, Clone, PartialEq)]
pub struct Person {
    /// Indices into the detections, one per key frame where the person was found.
    pub detections: Vec<usize>,
    /// Key frames where the person is present and moved since (or until) a neighbouring one.
    pub active: usize,
    /// Key frames where the person is present.
    pub present: usize,
    /// Total motion (visible landmarks' mean displacement between key frames, in heights).
    pub motion: f64,
    /// Every detection of the person was on the whole frame.
    pub whole_frame: bool,
}

impl Person {
    /// The person's boxes on the key frames: `(frame, box)`.
    pub fn boxes(&self, dets: &[Detection]) -> Vec<(usize, [f64; 4])> {
        self.detections
            .iter()
            .map(|&d| (dets[d].keyframe, dets[d].bbox()))
            .collect()
    }

    /// The person's box at `frame`, linearly between key frames, held beyond the ends.
    pub fn box_at(&self, dets: &[Detection], frame: usize) -> Option<[f64; 4]> {
        let b = self.boxes(dets);
        let k = b.partition_point(|x| x.0 <= frame);
        match (k.checked_sub(1).map(|i| b[i]), b.get(k)) {
            (Some(x), Some(y)) => {
                let t = (frame - x.0) as f64 / (y.0 - x.0).max(1) as f64;
                Some(std::array::from_fn(|i| x.1[i] + t * (y.1[i] - x.1[i])))
            }
            (Some(x), None) => Some(x.1),
            (None, Some(y)) => Some(y.1),
            (None, None) => None,
        }
    }
}

/// Mean displacement of the landmarks visible in both, in the first box's heights.
fn displacement(a: &Detection, b: &Detection) -> f64 {
    let h = height(&a.bbox());
    let d: Vec<f64> = a
        .landmarks
        .iter()
        .zip(&b.landmarks)
        .filter(|(p, q)| p[2] >= BOX_VISIBILITY && q[2] >= BOX_VISIBILITY)
        .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]) / h)
        .collect();
    if d.is_empty() {
        0.0
    } else {
        d.iter().sum::<f64>() / d.len() as f64
    }
}

/// Links the detections (in key-frame order) into people and ranks them: most key frames
/// present and moving first, then most present, then the most motion, then the one the
/// whole-frame tracker finds by itself, then the largest. Index 0 is the default
/// choice.
pub fn people(dets: &[Detection]) -> Vec<Person> {
    let mut order: Vec<usize> = (0..dets.len()).collect();
    order.sort_by_key(|&i| dets[i].keyframe);
    let mut tracks: Vec<Vec<usize>> = Vec::new();
    let mut k = 0;
    while k < order.len() {
        let frame = dets[order[k]].keyframe;
        let group: Vec<usize> = order[k..]
            .iter()
            .copied()
            .take_while(|&i| dets[i].keyframe == frame)
            .collect();
        k += group.len();
        // Greedy one-to-one matching by distance to each track's last box.
        let mut cand: Vec<(f64, usize, usize)> = Vec::new();
        for (ti, t) in tracks.iter().enumerate() {
            let last = &dets[*t.last().expect("tracks are never empty")];
            for &d in &group {
                let dist = box_distance(&last.bbox(), &dets[d].bbox());
                if dist < LINK_HEIGHTS {
                    cand.push((dist, ti, d));
                }
            }
        }
        cand.sort_by(|x, y| x.0.total_cmp(&y.0));
        let (mut used_t, mut used_d) = (vec![false; tracks.len()], Vec::new());
        for (_, ti, d) in cand {
            if !used_t[ti] && !used_d.contains(&d) {
                used_t[ti] = true;
                used_d.push(d);
                tracks[ti].push(d);
            }
        }
        for d in group {
            if !used_d.contains(&d) {
                tracks.push(vec![d]);
            }
        }
    }
    let mut out: Vec<Person> = tracks
        .into_iter()
        .map(|t| {
            let moves: Vec<f64> = t.windows(2).map(|w| displacement(&dets[w[0]], &dets[w[1]])).collect();
            let active = (0..t.len())
                .filter(|&i| {
                    let before = i.checked_sub(1).map(|j| moves[j]).unwrap_or(0.0);
                    let after = moves.get(i).copied().unwrap_or(0.0);
                    before.max(after) > MOVING_FRACTION
                })
                .count();
            Person {
                active,
                present: t.len(),
                motion: moves.iter().sum(),
                whole_frame: t.iter().all(|&d| dets[d].whole_frame),
                detections: t,
            }
        })
        .collect();
    let size = |p: &Person| -> f64 { p.detections.iter().map(|&d| height(&dets[d].bbox())).sum() };
    out.sort_by(|a, b| {
        b.active
            .cmp(&a.active)
            .then(b.present.cmp(&a.present))
            .then(b.motion.total_cmp(&a.motion))
            .then(b.whole_frame.cmp(&a.whole_frame))
            .then(size(b).total_cmp(&size(a)))
    });
    out
}

/// Two followers whose paths are within this many heights of each other's distance to a
/// shared set of landmarks cannot say whose they are: both lose the frame.
const AMBIGUOUS_HEIGHTS: f64 = 0.1;

/// Median distance between the landmarks two results share (visible in both), in the first's
/// heights; `None` when they share fewer than three.
fn coincidence(a: &[[f64; 3]], b: &[[f64; 3]]) -> Option<f64> {
    let h = height(&bbox(a));
    let mut d: Vec<f64> = a
        .iter()
        .zip(b)
        .filter(|(p, q)| p[2] >= BOX_VISIBILITY && q[2] >= BOX_VISIBILITY)
        .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]) / h)
        .collect();
    if d.len() < 3 {
        return None;
    }
    d.sort_by(f64::total_cmp);
    Some(d[d.len() / 2])
}

/// People who pass in front of each other: where two followers' landmarks coincide on a frame
/// (median distance below `same_heights` body heights), both landed on one person. The one
/// whose own path (`paths[person][frame]`, the box between key frames) lies farther from those
/// landmarks loses the frame (`None`: missing, never someone else's keypoints); when neither
/// path is clearly nearer, both lose it. `kept[person][frame]`: each follower's landmarks, the
/// frames in the same order for everyone.
pub fn separate(kept: &mut [Vec<Option<Vec<[f64; 3]>>>], paths: &[Vec<Option<[f64; 4]>>], same_heights: f64) {
    let n = kept.len();
    let frames = kept.iter().map(|k| k.len()).min().unwrap_or(0);
    for f in 0..frames {
        for i in 0..n {
            for j in i + 1..n {
                let (Some(a), Some(b)) = (&kept[i][f], &kept[j][f]) else {
                    continue;
                };
                if coincidence(a, b).is_none_or(|d| d >= same_heights) {
                    continue;
                }
                let off = |k: usize, l: &[[f64; 3]]| {
                    paths
                        .get(k)
                        .and_then(|p| p.get(f).copied().flatten())
                        .map_or(f64::INFINITY, |b| box_distance(&b, &bbox(l)))
                };
                let (di, dj) = (off(i, a), off(j, b));
                if (di - dj).abs() <= AMBIGUOUS_HEIGHTS || (di.is_infinite() && dj.is_infinite()) {
                    kept[i][f] = None;
                    kept[j][f] = None;
                } else if di > dj {
                    kept[i][f] = None;
                } else {
                    kept[j][f] = None;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stick figure of 33 landmarks in a box at `(x, y)`, `h` tall, arms at `arm`.
    fn figure(keyframe: usize, x: f64, y: f64, h: f64, arm: f64, whole: bool) -> Detection {
        let landmarks = (0..33)
            .map(|i| {
                let f = i as f64 / 32.0;
                let dx = if (13..=22).contains(&i) { arm } else { 0.0 };
                [x + 0.3 * h * (f - 0.5) + dx, y + h * f, 0.9]
            })
            .collect();
        Detection {
            keyframe,
            whole_frame: whole,
            landmarks,
        }
    }

    #[test]
    fn the_person_who_moves_wins_over_one_who_stands() {
        let mut d = Vec::new();
        for (k, f) in [0usize, 30, 60, 90].iter().enumerate() {
            // A bystander standing still in front (larger), and a walker.
            d.push(figure(*f, 100.0, 100.0, 400.0, 0.0, true));
            d.push(figure(
                *f,
                500.0 + 60.0 * k as f64,
                120.0,
                300.0,
                30.0 * (k % 2) as f64,
                false,
            ));
        }
        let p = people(&d);
        assert_eq!(p.len(), 2);
        assert_eq!(p[0].present, 4);
        assert!(!p[0].whole_frame, "the walker was found on tiles");
        assert!(d[p[0].detections[0]].landmarks[0][0] > 400.0, "the walker is first");
        assert_eq!(p[1].active, 0);
    }

    #[test]
    fn present_most_of_the_time_beats_a_passer_by() {
        let mut d = Vec::new();
        for (k, f) in [0usize, 30, 60, 90, 120].iter().enumerate() {
            d.push(figure(*f, 100.0 + 30.0 * k as f64, 100.0, 300.0, 0.0, true));
        }
        // Someone running through on two key frames only.
        d.push(figure(60, 700.0, 100.0, 300.0, 0.0, false));
        d.push(figure(90, 850.0, 100.0, 300.0, 0.0, false));
        let p = people(&d);
        assert_eq!(p[0].present, 5);
        assert_eq!(p[1].present, 2);
    }

    #[test]
    fn boxes_are_interpolated_between_key_frames_and_held_beyond() {
        let d = vec![
            figure(10, 0.0, 0.0, 100.0, 0.0, true),
            figure(20, 50.0, 0.0, 100.0, 0.0, true),
        ];
        let p = people(&d);
        assert_eq!(p.len(), 1);
        let b0 = p[0].box_at(&d, 10).unwrap();
        let b = p[0].box_at(&d, 15).unwrap();
        assert!((b[0] - b0[0] - 25.0).abs() < 1e-9);
        assert_eq!(p[0].box_at(&d, 0), p[0].box_at(&d, 10));
        assert_eq!(p[0].box_at(&d, 99), p[0].box_at(&d, 20));
    }

    #[test]
    fn no_detections_no_people() {
        assert!(people(&[]).is_empty());
    }

    #[test]
    fn a_crossing_leaves_the_frame_to_the_person_whose_path_leads_there() {
        // Two followers; on frame 1 both landed on person A (at x = 0), whose path is there;
        // person B's path is at x = 500.
        let a = figure(0, 0.0, 0.0, 300.0, 0.0, true).landmarks;
        let b = figure(0, 500.0, 0.0, 300.0, 0.0, true).landmarks;
        let mut kept = vec![
            vec![Some(a.clone()), Some(a.clone()), Some(a.clone())],
            vec![Some(b.clone()), Some(a.clone()), Some(b.clone())],
        ];
        let pa = Some(bbox(&a));
        let pb = Some(bbox(&b));
        let paths = vec![vec![pa; 3], vec![pb; 3]];
        separate(&mut kept, &paths, 0.1);
        assert!(kept[0].iter().all(|f| f.is_some()), "A keeps every frame");
        assert!(
            kept[1][1].is_none(),
            "B's follower on A is missing, not A's keypoints under B's name"
        );
        assert!(kept[1][0].is_some() && kept[1][2].is_some());
        // Where neither path leads (both far), both lose it.
        let mut kept = vec![vec![Some(a.clone())], vec![Some(a.clone())]];
        let far = Some(bbox(&figure(0, 2000.0, 0.0, 300.0, 0.0, true).landmarks));
        separate(&mut kept, &[vec![far], vec![far]], 0.1);
        assert!(kept[0][0].is_none() && kept[1][0].is_none());
    }
}
