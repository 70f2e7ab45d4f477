//! A long performance from short clips: motion-capture clips played one after another.
use viewsync_types::Motion;

/// Frames over which one clip's pose turns into the next's (half a second at 30 fps): the
/// joints then move continuously, as a performer's do between two moves.
pub const BLEND_FRAMES: usize = 15;

/// `frames` frames of the `clips` played in turn (cyclically), each centred on its own mean
/// floor position (so the performance stays in one place however far a clip walks), and each
/// clip's start blended into the previous clip's last pose over [`BLEND_FRAMES`]. Clips must
/// share their point names; `None` when there is no clip, a clip is empty, or the points differ.
///
/// ```
/// use viewsync_types::Motion;
/// let clip = Motion { n_frames: 3, points: vec!["p".into()], xyz: vec![[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [2.0, 0.0, 1.0]] };
/// let long = viewsync_synth::long::chain(&[clip], 10).unwrap();
/// assert_eq!(long.n_frames, 10);
/// ```
pub fn chain(clips: &[Motion], frames: usize) -> Option<Motion> {
    let (first, np) = clips_in_turn(clips)?;
    // Each clip centred on its mean floor position (x, y); heights kept.
    let centred: Vec<Vec<[f64; 3]>> = clips
        .iter()
        .map(|c| {
            let k = c.xyz.len() as f64;
            let mx = c.xyz.iter().map(|p| p[0]).sum::<f64>() / k;
            let my = c.xyz.iter().map(|p| p[1]).sum::<f64>() / k;
            c.xyz.iter().map(|p| [p[0] - mx, p[1] - my, p[2]]).collect()
        })
        .collect();
    let mut xyz: Vec<[f64; 3]> = Vec::with_capacity(frames * np);
    let mut c = 0;
    while xyz.len() < frames * np {
        append_blended(&mut xyz, &centred[c % clips.len()], np, frames);
        c += 1;
    }
    Some(Motion {
        n_frames: frames,
        points: first.points.clone(),
        xyz,
    })
}

/// The first clip and the points per frame, when every clip is whole and has its points.
fn clips_in_turn(clips: &[Motion]) -> Option<(&Motion, usize)> {
    let first = clips.first()?;
    let np = first.points.len();
    let whole = |c: &Motion| c.n_frames > 0 && c.points == first.points && c.xyz.len() == c.n_frames * np;
    (np > 0 && clips.iter().all(whole)).then_some((first, np))
}

/// `clip`'s frames appended to `xyz` (frames of `np` points) until it holds `frames` frames, the
/// jump from `xyz`'s last pose to the clip's first faded out over [`BLEND_FRAMES`].
fn append_blended(xyz: &mut Vec<[f64; 3]>, clip: &[[f64; 3]], np: usize, frames: usize) {
    let n = clip.len() / np;
    let jump: Vec<[f64; 3]> = match xyz.len().checked_sub(np) {
        Some(last) => (0..np)
            .map(|p| {
                let (a, b) = (xyz[last + p], clip[p]);
                [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
            })
            .collect(),
        None => vec![[0.0; 3]; np],
    };
    for f in 0..n {
        if xyz.len() >= frames * np {
            break;
        }
        let u = 1.0 - (f as f64 / BLEND_FRAMES as f64).min(1.0);
        let w = u * u * (3.0 - 2.0 * u);
        for p in 0..np {
            let (x, d) = (clip[f * np + p], jump[p]);
            xyz.push([x[0] + w * d[0], x[1] + w * d[1], x[2] + w * d[2]]);
        }
    }
}

/// Shortest piece of a clip [`performance`] plays (frames of the clip): about a second, one
/// movement.
pub const PIECE_MIN_FRAMES: usize = 30;
/// The speed range [`performance`] plays each piece at (a performer faster or slower).
pub const PIECE_SPEEDS: (f64, f64) = (0.8, 1.25);

/// `frames` frames of a performance that never repeats: pieces of the `clips` (a clip at
/// random, never the same twice running when there are several; a random stretch of it, at
/// least [`PIECE_MIN_FRAMES`] long; played at a random speed in [`PIECE_SPEEDS`]; turned to a
/// random heading about the vertical), each centred on its own mean floor position and
/// blended into the last pose over [`BLEND_FRAMES`]. Unlike [`chain`], no stretch of it is
/// another's copy: a long recording's alignment has one answer. Reproducible from `seed`;
/// `None` as for [`chain`].
///
/// ```
/// use viewsync_types::Motion;
/// let clip = Motion { n_frames: 40, points: vec!["p".into()], xyz: (0..40).map(|f| [f as f64 * 0.01, 0.0, 1.0]).collect() };
/// let long = viewsync_synth::long::performance(&[clip], 500, 7).unwrap();
/// assert_eq!(long.n_frames, 500);
/// ```
pub fn performance(clips: &[Motion], frames: usize, seed: u64) -> Option<Motion> {
    use rand::{Rng, SeedableRng};
    let (first, np) = clips_in_turn(clips)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut xyz: Vec<[f64; 3]> = Vec::with_capacity(frames * np);
    let mut last: Option<usize> = None;
    while xyz.len() < frames * np {
        let c = loop {
            let c = rng.gen_range(0..clips.len());
            if clips.len() == 1 || Some(c) != last {
                break c;
            }
        };
        last = Some(c);
        let clip = &clips[c];
        let n = clip.n_frames;
        let len = rng.gen_range(PIECE_MIN_FRAMES.min(n)..=n);
        let start = rng.gen_range(0..=n - len);
        let speed = rng.gen_range(PIECE_SPEEDS.0..PIECE_SPEEDS.1);
        let (s, c0) = rng.gen_range(0.0..std::f64::consts::TAU).sin_cos();
        // The piece resampled at `speed` (linear between the clip's frames).
        let out = (((len - 1) as f64 / speed).floor() as usize + 1).max(1);
        let mut piece: Vec<[f64; 3]> = Vec::with_capacity(out * np);
        for k in 0..out {
            let t = start as f64 + k as f64 * speed;
            let f0 = (t.floor() as usize).min(start + len - 1);
            let f1 = (f0 + 1).min(start + len - 1);
            let u = t - f0 as f64;
            for p in 0..np {
                let (x0, x1) = (clip.xyz[f0 * np + p], clip.xyz[f1 * np + p]);
                piece.push([0, 1, 2].map(|d| x0[d] + u * (x1[d] - x0[d])));
            }
        }
        // Centred on its mean floor position, turned about the vertical.
        let k = piece.len() as f64;
        let mx = piece.iter().map(|p| p[0]).sum::<f64>() / k;
        let my = piece.iter().map(|p| p[1]).sum::<f64>() / k;
        for p in piece.iter_mut() {
            let (x, y) = (p[0] - mx, p[1] - my);
            *p = [c0 * x - s * y, s * x + c0 * y, p[2]];
        }
        append_blended(&mut xyz, &piece, np, frames);
    }
    Some(Motion {
        n_frames: frames,
        points: first.points.clone(),
        xyz,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clips_join_continuously() {
        let clip = |x0: f64| Motion {
            n_frames: 40,
            points: vec!["p".into()],
            xyz: (0..40).map(|f| [x0 + f as f64 * 0.01, 0.0, 1.0]).collect(),
        };
        let long = chain(&[clip(0.0), clip(5.0)], 200).unwrap();
        assert_eq!(long.xyz.len(), 200);
        // No step between consecutive frames is much larger than the clips' own.
        let worst = long
            .xyz
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).abs())
            .fold(0.0, f64::max);
        assert!(worst < 0.1, "largest step {worst}");
        let other = Motion {
            points: vec!["q".into()],
            ..clip(0.0)
        };
        assert!(chain(&[clip(0.0), other], 10).is_none());
        assert!(chain(&[], 10).is_none());
    }

    /// A performance has one answer: no stretch of it is a copy of another (the chained clips
    /// repeat with their period).
    #[test]
    fn a_performance_does_not_repeat() {
        let clip = Motion {
            n_frames: 60,
            points: vec!["p".into(), "q".into()],
            xyz: (0..60)
                .flat_map(|f| {
                    let t = f as f64 * 0.1;
                    [[1.0 + t.cos(), t.sin(), 1.0], [0.3 * t, -0.5, 1.0 + 0.2 * t.sin()]]
                })
                .collect(),
        };
        // The closest pair of 30-frame windows at least 30 frames apart (RMS over points, m).
        let closest = |m: &Motion| {
            let win = 30;
            let mut best = f64::INFINITY;
            for i in (0..m.n_frames - win).step_by(3) {
                for j in (i + win..m.n_frames - win).step_by(1) {
                    let mut ss = 0.0;
                    for k in 0..win {
                        for p in 0..2 {
                            let (x, y) = (m.xyz[(i + k) * 2 + p], m.xyz[(j + k) * 2 + p]);
                            ss += (0..3).map(|d| (x[d] - y[d]).powi(2)).sum::<f64>();
                        }
                    }
                    best = f64::min(best, (ss / (2 * win) as f64).sqrt());
                }
            }
            best
        };
        let chained = chain(std::slice::from_ref(&clip), 600).unwrap();
        let played = performance(std::slice::from_ref(&clip), 600, 3).unwrap();
        assert_eq!(played.xyz.len(), 600 * 2);
        assert!(closest(&chained) < 1e-9, "the chain repeats");
        let d = closest(&played);
        assert!(d > 0.05, "closest windows {d} m apart");
        // Continuous: no step much larger than the clip's own (0.1 m per frame at most, ×1.25).
        let worst = played
            .xyz
            .chunks(2)
            .collect::<Vec<_>>()
            .windows(2)
            .map(|w| {
                (0..2)
                    .map(|p| (0..3).map(|d| (w[1][p][d] - w[0][p][d]).powi(2)).sum::<f64>().sqrt())
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        assert!(worst < 0.3, "largest step {worst}");
        assert_eq!(
            performance(std::slice::from_ref(&clip), 600, 3).unwrap().xyz,
            played.xyz
        );
    }
}
