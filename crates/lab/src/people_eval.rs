//! `viewsync eval --suite people`: two people in every camera, and the cameras must follow the
//! same one ([`viewsync_pipeline::people`]).
//!
//! Per seed, one event filmed by [`VIEWS`] cameras (the first at the clip's pace, the others
//! time-warped, as `sync --evaluate`; all 18 joints, no anchors): the performer (a mocap clip)
//! and a second person beside them, on even seeds another clip, on odd seeds the same clip
//! [`SHIFT_FRAMES`] later (the hard case: the same movement, so any one camera pair fits either
//! person). The second person walks past the performer during the clip, so in the cameras on
//! their side they cross in front: where one hides the other (the nearer one's box over the
//! farther one's points), the farther one's points are missing. Each camera lists its two
//! people in a random order. Scored: whether every camera follows the same person, and then
//! the frames within 1 frame of the truth after `sync` of the followed tracks.
use crate::LabError as AppError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::collections::HashMap;
use viewsync_pipeline::people::{identify, tracks_to_time, Candidates};
use viewsync_pipeline::sync::{invert, sync};
use viewsync_pipeline::{Aligner, Silent};
use viewsync_synth::{synthesize, Source, SynthOptions};
use viewsync_types::{Motion, Track};

/// Cameras per case.
pub const VIEWS: usize = 4;
/// The second person of odd seeds does the performer's clip this many frames later.
pub const SHIFT_FRAMES: (usize, usize) = (15, 40);
/// The second person stands this far from the performer (metres), sideways, and walks by
/// this much over the clip.
pub const BESIDE_M: (f64, f64) = (0.9, 1.4);
const WALK_M: f64 = 2.5;
/// A hiding person's box is grown by this fraction before it hides the other's points.
const HIDE_GROW: f64 = 0.1;

/// One case's figures.
#[derive(Debug, Clone, Serialize)]
pub struct PeopleCase {
    /// Seed.
    pub seed: u64,
    /// The performer's clip, and the second person's (`<clip>+<k>`: the same clip k frames later).
    pub clips: (String, String),
    /// Every camera followed the same person.
    pub same_person: bool,
    /// The person followed (0 = the performer, 1 = the second), when the same in every camera.
    pub person: Option<usize>,
    /// Per camera: the true person followed.
    pub followed: Vec<usize>,
    /// Per camera but the reference: % of its frames within 1 frame of the truth.
    pub within_1: Vec<f64>,
    /// Cameras whose choice was close (runner-up within the margin).
    pub close: usize,
    /// Cameras `sync` found inconsistent.
    pub misfits: usize,
    /// (frame, point) values hidden by the other person, % of all.
    pub hidden_pct: f64,
}

/// The second person's 3-D points at the performer's frame `f`: the clip `other` (at its own
/// pace, `shift` frames later) moved beside the performer and walking by.
#[allow(clippy::too_many_arguments)]
fn second_at(
    other: &Motion,
    shift: usize,
    f: usize,
    n: usize,
    base: [f64; 3],
    root: [f64; 3],
    side: [f64; 2],
    p: usize,
) -> [f64; 3] {
    // The event ends before either clip does (see `run_case`): no frame is held or replayed.
    let x = other.at((f + shift).min(other.n_frames - 1), p);
    let r0 = other.at(0, 0);
    let u = f as f64 / (n - 1).max(1) as f64 - 0.5;
    // Along the side direction's perpendicular: walking past.
    let walk = [-side[1] * WALK_M * u, side[0] * WALK_M * u];
    [
        x[0] - r0[0] + root[0] + base[0] + walk[0],
        x[1] - r0[1] + root[1] + base[1] + walk[1],
        x[2],
    ]
}

/// One person's points (`names` of `np`) out of a track that holds both (`@0`, `@1`).
fn person_of(t: &Track, person: usize, np: usize) -> Result<Track, AppError> {
    let keep: Vec<usize> = (person * np..(person + 1) * np).collect();
    let mut s = t.select_points(&keep);
    s.points = s
        .points
        .iter()
        .map(|n| n.trim_end_matches(&format!("@{person}")).to_string())
        .collect();
    Ok(s)
}

/// Hides the farther person's points that fall inside the nearer one's box (grown by
/// [`HIDE_GROW`]), frame by frame, from the noise-free projections `clean` and depths `depth`
/// (frame-major, both people's points: `2 * np` per frame). Returns the values hidden.
fn hide(t: &mut Track, clean: &[[f64; 2]], depth: &[f64], np: usize) -> usize {
    let all = 2 * np;
    let mut hidden = 0;
    for f in 0..t.len() {
        let row = &clean[f * all..(f + 1) * all];
        let d = &depth[f * all..(f + 1) * all];
        let mean = |k: usize| d[k * np..(k + 1) * np].iter().sum::<f64>() / np as f64;
        let (near, far) = if mean(0) < mean(1) { (0, 1) } else { (1, 0) };
        let pts = &row[near * np..(near + 1) * np];
        let (lo, hi) = pts
            .iter()
            .fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), p| {
                ([lo[0].min(p[0]), lo[1].min(p[1])], [hi[0].max(p[0]), hi[1].max(p[1])])
            });
        let g = [(hi[0] - lo[0]) * HIDE_GROW, (hi[1] - lo[1]) * HIDE_GROW];
        for p in 0..np {
            let q = row[far * np + p];
            if q[0] >= lo[0] - g[0] && q[0] <= hi[0] + g[0] && q[1] >= lo[1] - g[1] && q[1] <= hi[1] + g[1] {
                t.coords[f * all + far * np + p] = [f64::NAN; 2];
                hidden += 1;
            }
        }
    }
    hidden
}

/// Runs the suite: `seeds` cases at noise `noise` px over `clips`.
pub fn run(
    clips: &[(String, Motion)],
    seeds: u64,
    noise: f64,
    aligner: &Aligner,
    progress: &dyn Fn(usize, usize),
) -> Result<Vec<PeopleCase>, AppError> {
    if clips.len() < 2 {
        return Err(AppError::options("clips", "the people suite needs at least two clips"));
    }
    let mut out = Vec::new();
    for seed in 0..seeds {
        out.push(run_case(clips, seed, noise, aligner)?);
        progress(seed as usize + 1, seeds as usize);
    }
    Ok(out)
}

/// One case of [`run`].
pub fn run_case(clips: &[(String, Motion)], seed: u64, noise: f64, aligner: &Aligner) -> Result<PeopleCase, AppError> {
    run_case_with(clips, seed, noise, aligner, None)
}

/// [`run_case`], with `follow = Some(p)`: person `p` (0 = the performer) followed in every
/// camera instead of the choice (what the timing would be with the other person).
pub fn run_case_with(
    clips: &[(String, Motion)],
    seed: u64,
    noise: f64,
    aligner: &Aligner,
    follow: Option<usize>,
) -> Result<PeopleCase, AppError> {
    let mut rng = ChaCha8Rng::seed_from_u64(0x9e0_91e ^ seed);
    let (name, motion) = &clips[seed as usize % clips.len()];
    let same = seed % 2 == 1;
    let (other_name, other, shift) = if same {
        let k = rng.gen_range(SHIFT_FRAMES.0..=SHIFT_FRAMES.1);
        (format!("{name}+{k}"), motion, k)
    } else {
        // Another clip: the next ones in turn (never the performer's).
        let k = (seed as usize % clips.len() + 1 + (seed as usize / 2) % (clips.len() - 1)) % clips.len();
        let (n2, m2) = &clips[k];
        (n2.clone(), m2, 0)
    };
    let np = motion.points.len();
    if other.points != motion.points {
        return Err(AppError::options("clips", "the clips must have the same points"));
    }
    // The event: as long as both people have frames of their clip to play (the same clip
    // `shift` frames later ends `shift` frames early).
    let n = motion.n_frames.min(other.n_frames - shift);
    let angle: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
    let side = [angle.cos(), angle.sin()];
    let dist = rng.gen_range(BESIDE_M.0..BESIDE_M.1);
    let base = [side[0] * dist, side[1] * dist, 0.0];
    let root = motion.at(0, 0);
    // Both people as one motion: the performer's points `@0`, the second's `@1`.
    let mut xyz = Vec::with_capacity(n * 2 * np);
    for f in 0..n {
        for p in 0..np {
            xyz.push(motion.at(f, p));
        }
        for p in 0..np {
            xyz.push(second_at(other, shift, f, n, base, root, side, p));
        }
    }
    let names: Vec<String> = (0..2)
        .flat_map(|k| motion.points.iter().map(move |p| format!("{p}@{k}")))
        .collect();
    let both = Motion {
        n_frames: n,
        points: names,
        xyz,
    };
    let mut cameras = Vec::new();
    let mut truth_of: Vec<Vec<usize>> = Vec::new();
    let mut truth_time: Vec<Vec<f64>> = Vec::new();
    let (mut hidden, mut values) = (0usize, 0usize);
    for v in 0..VIEWS {
        let source = Source::Motion {
            motion: both.clone(),
            points: Vec::new(),
        };
        let case = synthesize(&SynthOptions::new(source, seed * 1000 + v as u64, noise))?;
        let (mut t, view) = if v == 0 {
            (case.a.clone(), 0)
        } else {
            (case.b.clone(), 1)
        };
        truth_time.push(if v == 0 {
            case.a.frames.iter().map(|&f| f as f64).collect()
        } else {
            invert(&case.truth, &case.b.frames)
        });
        hidden += hide(&mut t, &case.scene.clean[view], &case.scene.depth[view], np);
        values += t.coords.len();
        let mut people = vec![person_of(&t, 0, np)?, person_of(&t, 1, np)?];
        let swap = rng.gen_bool(0.5);
        if swap {
            people.swap(0, 1);
        }
        truth_of.push(if swap { vec![1, 0] } else { vec![0, 1] });
        cameras.push(Candidates {
            name: format!("view{v}"),
            people,
        });
    }
    let overrides: Vec<Option<usize>> = match follow {
        Some(p) => truth_of.iter().map(|t| t.iter().position(|&q| q == p)).collect(),
        None => Vec::new(),
    };
    let ids = identify(&cameras, &overrides, aligner, &Silent)?;
    let followed: Vec<usize> = ids
        .cameras
        .iter()
        .enumerate()
        .map(|(c, ch)| ch.chosen.map_or(usize::MAX, |k| truth_of[c][k]))
        .collect();
    let same_person = followed.iter().all(|&p| p == followed[0] && p != usize::MAX);
    let close = ids.cameras.iter().filter(|c| c.is_close()).count();
    // Timed as `sync` times them: every person matched in several cameras, else the one followed.
    let (tracks, _) = tracks_to_time(&cameras, &ids)?;
    let r = sync(&tracks, 0, &HashMap::new(), aligner, &Silent)?;
    let mut within_1 = Vec::new();
    for s in 1..tracks.len() {
        let est: Vec<f64> = r.to_reference.iter().filter(|x| x.0 == s).map(|x| x.2).collect();
        let truth = &truth_time[s];
        let ok = est.iter().zip(truth).filter(|(e, t)| (*e - *t).abs() <= 1.0).count();
        within_1.push(100.0 * ok as f64 / est.len().max(1) as f64);
    }
    Ok(PeopleCase {
        seed,
        clips: (name.clone(), other_name),
        same_person,
        person: same_person.then_some(followed[0]),
        followed,
        within_1,
        close,
        misfits: r.misfits.len(),
        hidden_pct: 100.0 * hidden as f64 / values.max(1) as f64,
    })
}

/// The suite's table and its summary lines.
pub fn table(cases: &[PeopleCase], noise: f64) -> String {
    let mut s = String::from(
        "| seed | performer | second person | same person | followed | ≤1 frame % (per camera) | close | inconsistent | hidden % |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for c in cases {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {:.1} |\n",
            c.seed,
            c.clips.0,
            c.clips.1,
            if c.same_person { "yes" } else { "NO" },
            c.followed
                .iter()
                .map(|p| if *p == usize::MAX { "-".into() } else { p.to_string() })
                .collect::<Vec<_>>()
                .join(","),
            c.within_1
                .iter()
                .map(|w| format!("{w:.1}"))
                .collect::<Vec<_>>()
                .join(", "),
            c.close,
            c.misfits,
            c.hidden_pct
        ));
    }
    let same = cases.iter().filter(|c| c.same_person).count();
    let mut w: Vec<f64> = cases
        .iter()
        .filter(|c| c.same_person)
        .flat_map(|c| c.within_1.clone())
        .collect();
    w.sort_by(f64::total_cmp);
    let med = viewsync_core::stats::median(&w).unwrap_or(f64::NAN);
    s.push_str(&format!(
        "\npeople ({VIEWS} cameras, 18 joints, no anchors, {noise} px): the same person in every camera in {same} of {} cases ({:.1} %); then frames within 1 frame, median over cameras {med:.1} %\n",
        cases.len(),
        100.0 * same as f64 / cases.len().max(1) as f64
    ));
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hiding_removes_the_farther_persons_points_inside_the_nearer_ones_box() {
        // Two people of two points; the far one's first point inside the near one's box.
        let clean = vec![[0.0, 0.0], [10.0, 10.0], [5.0, 5.0], [50.0, 50.0]];
        let depth = vec![1.0, 1.0, 5.0, 5.0];
        let mut t = Track::new(vec![0], (0..4).map(|i| i.to_string()).collect(), clean.clone(), None).unwrap();
        assert_eq!(hide(&mut t, &clean, &depth, 2), 1);
        assert!(t.coords[2][0].is_nan() && t.coords[3][0].is_finite() && t.coords[0][0].is_finite());
    }
}
