//! The real-footage suite (`viewsync eval --suite real`): the Pose2Sim demo's four synchronous
//! cameras (raw MediaPipe keypoints, true offset 0 within ±1 frame), every pair as it is, cut to
//! known offsets (drop B's first k frames and A's last k, or the other way round: truth
//! `frame_b = frame_a ∓ k` on an overlap of n − 2k frames), and one camera resampled to 50 fps
//! (keep 5 frames of 6: rate 5/6), also cut. Errors are measured against that truth; the truth itself is
//! known to about ±1 frame (the dataset's README).
use crate::occlusion::{blanked, is_leg};
use crate::LabError;
use serde::Serialize;
use std::path::Path;
use viewsync_pipeline::{AlignOptions, Aligner, Par};
use viewsync_types::Track;

/// The cut offsets of the suite (frames).
pub const CUTS: [usize; 4] = [5, 10, 20, 30];

/// The suite's groups of cases.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Group {
    /// A pair as it is (truth 0).
    AsIs,
    /// One track cut by [`CUTS`] frames.
    Cut,
    /// B resampled to 50 fps.
    Fps50,
    /// B cut by [`FPS_CUTS`] frames, then resampled to 50 fps.
    Fps50Cut,
    /// [`Group::Fps50`] with both frame rates given (60 and 50 fps, as a video's container says).
    Fps50Given,
    /// [`Group::Fps50Cut`] with both frame rates given.
    Fps50CutGiven,
    /// B loses the performer for a while: the whole body for [`OCCLUDED_BODY`] frames, or the
    /// legs for [`OCCLUDED_LEGS`] frames; scored on the frames B observes.
    Occluded,
    /// B sees the performer only from frame [`LATE_FRAMES`] on (empty frames before).
    Late,
}

/// B's frames (indices, inclusive) without any keypoint in the `occluded` group's body case.
pub const OCCLUDED_BODY: (usize, usize) = (35, 64);
/// B's frames without the legs' keypoints in the `occluded` group's legs case.
pub const OCCLUDED_LEGS: (usize, usize) = (30, 69);
/// B's first frames without any keypoint in the `late` group.
pub const LATE_FRAMES: usize = 30;

/// The demo's frame rate, and the resampled camera's.
const DEMO_FPS: (f64, f64) = (60.0, 50.0);

/// One case and how the default method did.
#[derive(Debug, Clone, Serialize)]
pub struct RealCase {
    /// `camA-camB` and the variant (`as-is`, `cut+10`, `cut-10`, `50fps`, `50fps cut+10`).
    pub case: String,
    /// The case's group.
    pub group: Group,
    /// The true offset and rate (`frame_b = offset + rate · frame_a`).
    pub truth: (f64, f64),
    /// The estimate (the report's offset and rate), when the alignment ran.
    pub estimate: Option<(f64, f64)>,
    /// |offset error| at the middle of the true overlap, frames.
    pub offset_error: f64,
    /// |rate error| / rate.
    pub rate_error: f64,
    /// % of the true overlap's frames of A mapped within 1 frame of the truth.
    pub within_1: f64,
    /// The result's confidence.
    pub confidence: f64,
    /// The affine offset's standard error (frames; NaN for a warp or a failure).
    pub offset_se: f64,
    /// The time model used.
    pub time_model: String,
    /// The error, when the alignment failed.
    pub error: Option<String>,
}

/// Cuts of the 50 fps camera's cases (frames of 60 fps before resampling).
pub const FPS_CUTS: [usize; 2] = [10, 20];

/// For each index `i` of A (showing original frame `fa[i]`) inside B's span, the time in B
/// whose index `j` shows original frame `fb[j]` (`fb` increasing), interpolated between them.
fn resampled_truth(fa: &[usize], fb: &[usize]) -> Vec<(usize, f64)> {
    fa.iter()
        .enumerate()
        .filter_map(|(i, &o)| {
            let j = fb.partition_point(|&f| f < o);
            if j >= fb.len() || (j == 0 && fb[0] != o) {
                return None;
            }
            if fb[j] == o {
                Some((i, j as f64))
            } else {
                let (f0, f1) = (fb[j - 1] as f64, fb[j] as f64);
                Some((i, (j - 1) as f64 + (o as f64 - f0) / (f1 - f0)))
            }
        })
        .collect()
}

/// Runs the suite on the tracks `cam01.csv` … in `dir`.
pub fn run(dir: &Path, par: Par, progress: &(dyn Fn(usize, usize) + Sync)) -> Result<Vec<RealCase>, LabError> {
    let mut cams = Vec::new();
    for (name, p) in viewsync_io::library::csv_files(dir)? {
        cams.push((name, viewsync_io::track::load_track(&p, &Default::default())?.track));
    }
    if cams.len() < 2 {
        return Err(LabError::options(
            "real",
            format!("{}: needs at least two camera tracks", dir.display()),
        ));
    }
    // (name, A, B, truth offset, truth rate, truth time of B for A's index, A indices in truth overlap)
    type Job = (String, Group, Track, Track, f64, f64, Vec<(usize, f64)>);
    let mut jobs: Vec<Job> = Vec::new();
    for x in 0..cams.len() {
        for y in x + 1..cams.len() {
            let (a, b) = (&cams[x].1, &cams[y].1);
            let n = a.len().min(b.len());
            let pair = format!("{}-{}", cams[x].0, cams[y].0);
            let all: Vec<usize> = (0..n).collect();
            let (a0, b0) = (a.resample(&all)?, b.resample(&all)?);
            jobs.push((
                format!("{pair} as-is"),
                Group::AsIs,
                a0.clone(),
                b0.clone(),
                0.0,
                1.0,
                (0..n).map(|i| (i, i as f64)).collect(),
            ));
            for &k in &CUTS {
                if 3 * k >= n {
                    continue;
                }
                let head: Vec<usize> = (0..n - k).collect();
                let tail: Vec<usize> = (k..n).collect();
                // B loses its first k frames: frame_b = frame_a − k on A's frames k..n−k.
                jobs.push((
                    format!("{pair} cut+{k}"),
                    Group::Cut,
                    a.resample(&head)?,
                    b.resample(&tail)?,
                    -(k as f64),
                    1.0,
                    (k..n - k).map(|i| (i, (i - k) as f64)).collect(),
                ));
                jobs.push((
                    format!("{pair} cut-{k}"),
                    Group::Cut,
                    a.resample(&tail)?,
                    b.resample(&head)?,
                    k as f64,
                    1.0,
                    (0..n - 2 * k).map(|i| (i, (i + k) as f64)).collect(),
                ));
            }
            // B loses the performer (the body, or the legs) for a while, or sees them late.
            let (bl, bh) = OCCLUDED_BODY;
            if bh + 10 < n {
                jobs.push((
                    format!("{pair} body{}", bh - bl + 1),
                    Group::Occluded,
                    a0.clone(),
                    blanked(&b0, OCCLUDED_BODY, |_| true),
                    0.0,
                    1.0,
                    (0..n)
                        .filter(|i| !(bl..=bh).contains(i))
                        .map(|i| (i, i as f64))
                        .collect(),
                ));
                jobs.push((
                    format!("{pair} legs{}", OCCLUDED_LEGS.1 - OCCLUDED_LEGS.0 + 1),
                    Group::Occluded,
                    a0.clone(),
                    blanked(&b0, OCCLUDED_LEGS, is_leg),
                    0.0,
                    1.0,
                    (0..n).map(|i| (i, i as f64)).collect(),
                ));
            }
            if 3 * LATE_FRAMES < n {
                jobs.push((
                    format!("{pair} late{LATE_FRAMES}"),
                    Group::Late,
                    a0.clone(),
                    blanked(&b0, (0, LATE_FRAMES - 1), |_| true),
                    0.0,
                    1.0,
                    (LATE_FRAMES..n).map(|i| (i, i as f64)).collect(),
                ));
            }
            // B at 50 fps: keep 5 frames of every 6; B's index j shows frame j + ⌊j/5⌋.
            let at_50 = |frames: &[usize]| -> Vec<usize> {
                frames
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| j % 6 != 5)
                    .map(|(_, &f)| f)
                    .collect()
            };
            let kept = at_50(&all);
            let truth = resampled_truth(&all, &kept);
            jobs.push((
                format!("{pair} 50fps"),
                Group::Fps50,
                a0,
                b.resample(&kept)?,
                0.0,
                5.0 / 6.0,
                truth,
            ));
            // The 50 fps camera starting later or earlier as well: B cut as above, then resampled.
            for &k in &FPS_CUTS {
                if 3 * k >= n {
                    continue;
                }
                let head: Vec<usize> = (0..n - k).collect();
                let tail: Vec<usize> = (k..n).collect();
                for (sign, fa, fb) in [("+", &head, &tail), ("-", &tail, &head)] {
                    let kept = at_50(fb);
                    let truth = resampled_truth(fa, &kept);
                    let offset = truth.first().map_or(0.0, |&(i, t)| t - 5.0 / 6.0 * i as f64);
                    jobs.push((
                        format!("{pair} 50fps cut{sign}{k}"),
                        Group::Fps50Cut,
                        a.resample(fa)?,
                        b.resample(&kept)?,
                        offset,
                        5.0 / 6.0,
                        truth,
                    ));
                }
            }
        }
    }
    // The 50 fps camera's cases again with both frame rates known, as when videos are given.
    let given: Vec<Job> = jobs
        .iter()
        .filter(|j| matches!(j.1, Group::Fps50 | Group::Fps50Cut))
        .map(|(name, g, a, b, o, r, truth)| {
            let (mut a, mut b) = (a.clone(), b.clone());
            a.fps = Some(DEMO_FPS.0);
            b.fps = Some(DEMO_FPS.1);
            let g = if *g == Group::Fps50 {
                Group::Fps50Given
            } else {
                Group::Fps50CutGiven
            };
            (format!("{name} fps given"), g, a, b, *o, *r, truth.clone())
        })
        .collect();
    jobs.extend(given);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let total = jobs.len();
    let aligner = Aligner::new(AlignOptions::default());
    let cases: Vec<RealCase> = par.install(|| {
        use rayon::prelude::*;
        jobs.par_iter()
            .map(|(case, group, a, b, o, r, truth)| {
                let res = aligner.align(a, b, None);
                progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, total);
                let mut c = RealCase {
                    case: case.clone(),
                    group: *group,
                    truth: (*o, *r),
                    estimate: None,
                    offset_error: f64::NAN,
                    rate_error: f64::NAN,
                    within_1: 0.0,
                    confidence: 0.0,
                    offset_se: f64::NAN,
                    time_model: String::new(),
                    error: None,
                };
                match res {
                    Err(e) => c.error = Some(e.to_string()),
                    Ok(out) => {
                        let ok = truth
                            .iter()
                            .filter(|(i, t)| {
                                let fa = a.frames[*i];
                                out.mapping
                                    .frame_a
                                    .iter()
                                    .position(|&x| x == fa)
                                    .is_some_and(|k| (out.mapping.frame_b[k] - t).abs() <= 1.0)
                            })
                            .count();
                        c.within_1 = 100.0 * ok as f64 / truth.len().max(1) as f64;
                        c.confidence = out.confidence();
                        c.offset_se = out.report().offset_se_frames.unwrap_or(f64::NAN);
                        c.time_model = out.time_model().name().to_string();
                        if let Some((eo, er)) = out.line {
                            let mid = truth.get(truth.len() / 2).map_or(0.0, |t| t.0 as f64);
                            c.estimate = Some((eo, er));
                            let truth_mid = truth.get(truth.len() / 2).map_or(0.0, |t| t.1);
                            c.offset_error = (eo + er * mid - truth_mid).abs();
                            c.rate_error = (er - r).abs() / r;
                        }
                    }
                }
                c
            })
            .collect()
    });
    Ok(cases)
}

/// The suite's table: one row per case, then the summary lines and the reliability table.
pub fn table(cases: &[RealCase]) -> String {
    use viewsync_core::stats::median;
    let mut s = String::from("| case | truth offset, rate | estimate | offset error | rate error % | ≤1 frame % | confidence | time |\n|---|---|---|---|---|---|---|---|\n");
    for c in cases {
        let est = c.estimate.map_or("–".to_string(), |(o, r)| format!("{o:.2}, {r:.4}"));
        s.push_str(&format!(
            "| {} | {:.0}, {:.4} | {est} | {:.2} | {:.2} | {:.1} | {:.2} | {} |\n",
            c.case,
            c.truth.0,
            c.truth.1,
            c.offset_error,
            100.0 * c.rate_error,
            c.within_1,
            c.confidence,
            if let Some(e) = &c.error {
                format!("error: {e}")
            } else {
                c.time_model.clone()
            }
        ));
    }
    let group = |g: Group| -> Vec<&RealCase> { cases.iter().filter(|c| c.group == g).collect() };
    let summary = |name: &str, g: &[&RealCase]| -> String {
        let w: Vec<f64> = g.iter().map(|c| c.within_1).collect();
        let ok = g.iter().filter(|c| c.offset_error <= 1.0).count();
        format!(
            "{name}: {} runs, offset within 1 frame in {ok} ({:.0} %), frames within 1 frame median {:.1} %\n",
            g.len(),
            100.0 * ok as f64 / g.len().max(1) as f64,
            median(&w).unwrap_or(f64::NAN)
        )
    };
    s.push('\n');
    s.push_str(&summary("as-is", &group(Group::AsIs)));
    s.push_str(&summary("cut", &group(Group::Cut)));
    s.push_str(&summary("occluded (body or legs)", &group(Group::Occluded)));
    s.push_str(&summary("late start", &group(Group::Late)));
    for (name, g) in [
        ("50 fps", Group::Fps50),
        ("50 fps cut", Group::Fps50Cut),
        ("50 fps, frame rates given", Group::Fps50Given),
        ("50 fps cut, frame rates given", Group::Fps50CutGiven),
    ] {
        let fps = group(g);
        s.push_str(&summary(name, &fps));
        let rate_ok = fps.iter().filter(|c| c.rate_error <= 0.01).count();
        s.push_str(&format!("{name}: rate within 1 % in {rate_ok} of {}\n", fps.len()));
    }
    // The cases (as they are, cut, 50 fps), then with the 50 fps camera cut as well
    // (frame rates unknown, as from track files), then every case with the 50 fps camera's
    // frame rates given instead.
    let bins = |keep: &dyn Fn(Group) -> bool| {
        reliability(
            cases
                .iter()
                .filter(|c| keep(c.group))
                .map(|c| (c.confidence, c.within_1)),
        )
    };
    use Group::*;
    s.push_str(&format!("\n{}", bins(&|g| matches!(g, AsIs | Cut | Fps50))));
    s.push_str(&format!(
        "\nWith the 50 fps camera cut as well:\n\n{}",
        bins(&|g| matches!(g, AsIs | Cut | Fps50 | Fps50Cut))
    ));
    s.push_str(&format!(
        "\nThe same with the 50 fps camera's frame rates given:\n\n{}",
        bins(&|g| matches!(g, AsIs | Cut | Fps50Given | Fps50CutGiven))
    ));
    s.push_str(&format!(
        "\nEvery case (occluded and late starts included):\n\n{}",
        bins(&|_| true)
    ));
    s
}

/// The reliability table: cases binned by confidence, the mean % within 1 frame per bin.
pub fn reliability(cases: impl Iterator<Item = (f64, f64)>) -> String {
    const BINS: [(f64, f64); 5] = [(0.0, 0.2), (0.2, 0.4), (0.4, 0.6), (0.6, 0.8), (0.8, 1.01)];
    let all: Vec<(f64, f64)> = cases.collect();
    let mut s = String::from("| confidence | cases | ≤1 frame, mean % |\n|---|---|---|\n");
    for (lo, hi) in BINS {
        let v: Vec<f64> = all.iter().filter(|c| c.0 >= lo && c.0 < hi).map(|c| c.1).collect();
        let mean = if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        };
        s.push_str(&format!("| {lo:.1}–{:.1} | {} | {mean:.1} |\n", hi.min(1.0), v.len()));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_resampled_truth_interpolates_between_kept_frames() {
        // B keeps 5 frames of 6 of the original frames 2..14: indices 0..4 show 2..6, 5.. show 8...
        let fb: Vec<usize> = (2..14)
            .enumerate()
            .filter(|(j, _)| j % 6 != 5)
            .map(|(_, f)| f)
            .collect();
        assert_eq!(fb, vec![2, 3, 4, 5, 6, 8, 9, 10, 11, 12]);
        let fa: Vec<usize> = (0..10).collect();
        let t = resampled_truth(&fa, &fb);
        // A's frames 0 and 1 come before B's first; frame 7 falls between B's 4 (6) and 5 (8).
        assert_eq!(t[0], (2, 0.0));
        assert_eq!(t.iter().find(|x| x.0 == 7), Some(&(7, 4.5)));
        assert_eq!(t.last(), Some(&(9, 6.0)));
    }
}
