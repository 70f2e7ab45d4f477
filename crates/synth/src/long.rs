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
    let first = clips.first()?;
    let np = first.points.len();
    if np == 0
        || clips
            .iter()
            .any(|c| c.n_frames == 0 || c.points != first.points || c.xyz.len() != c.n_frames * np)
    {
        return None;
    }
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
        let clip = &centred[c % clips.len()];
        let n = clip.len() / np;
        // The jump from the previous pose to this clip's first, faded out over the blend.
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
        c += 1;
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
}
