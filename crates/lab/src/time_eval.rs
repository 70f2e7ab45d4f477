//! `viewsync eval --suite time`: cameras that do not film at a constant rate.
//!
//! Per seed and variant, an affine case (cameras of one event, all 18 joints, no anchors) whose
//! A films at a variable frame rate (inter-frame intervals jittered) and/or whose B drops frames
//! (a fraction at random, and a run), both tracks carrying every frame's capture time
//! ([`viewsync_synth::Timing`]). Each case is aligned twice: with the times (the alignment works
//! in time), and with the times removed (frame numbers taken for time, what viewsync did before
//! and what peers do). Scored in time: for every frame of A the truth covers, the error of the
//! mapped time in B in B's nominal frames (1 / B's frame rate).
use crate::LabError as AppError;
use serde::Serialize;
use viewsync_pipeline::timing::lerp;
use viewsync_pipeline::Aligner;
use viewsync_synth::{synthesize, Source, SynthOptions, Timing};
use viewsync_types::{Mapping, Motion, Track};

/// A variant of the suite: its name and timing.
#[derive(Debug, Clone, Copy)]
pub struct Variant {
    /// Name in the table.
    pub name: &'static str,
    /// The cameras' timing.
    pub timing: Timing,
}

const fn variant(name: &'static str, jitter: f64, drops: f64, drop_run: usize) -> Variant {
    Variant {
        name,
        timing: Timing {
            jitter,
            drops,
            drop_run,
        },
    }
}

/// The cases: ±20 % jitter, 2 % of frames dropped and a run of 10, and both.
pub const VARIANTS: [Variant; 3] = [
    variant("vfr ±20%", 0.2, 0.0, 0),
    variant("drops 2% + run 10", 0.0, 0.02, 10),
    variant("vfr ±20% + drops 2% + run 10", 0.2, 0.02, 10),
];

/// Values nothing was set with: more jitter, more drops and a longer run, a short run.
pub const VARIED: [Variant; 3] = [
    variant("vfr ±35%", 0.35, 0.0, 0),
    variant("drops 5% + run 25", 0.0, 0.05, 25),
    variant("vfr ±10% + drops 1% + run 4", 0.1, 0.01, 4),
];

/// One case's figures.
#[derive(Debug, Clone, Serialize)]
pub struct TimeCase {
    /// The variant's name.
    pub variant: String,
    /// Seed.
    pub seed: u64,
    /// The clip.
    pub clip: String,
    /// Frames of A the truth covers.
    pub frames: usize,
    /// With the times: % of those frames within 1 frame of B in time.
    pub within_1: f64,
    /// With the times: median error, B's frames.
    pub median: f64,
    /// Frame numbers taken for time: % within 1 frame.
    pub frames_within_1: f64,
    /// Frame numbers taken for time: median error.
    pub frames_median: f64,
    /// With the times: the alignment's confidence.
    pub confidence: f64,
    /// With the times: affine or warp.
    pub time_model: String,
    /// With the times: |offset_seconds − truth| in B's frames, at A's first frame of the overlap.
    pub seconds_error: Option<f64>,
    /// With the times: the warnings.
    pub warnings: Vec<String>,
}

/// `t` without its frame times.
fn untimed(t: &Track) -> Track {
    let mut u = t.clone();
    u.times = None;
    u
}

/// Errors in time of a mapping against the truth (both in B's frame numbers), B's nominal frames.
fn errors(mapping: &Mapping, truth: &Mapping, b: &Track) -> Vec<f64> {
    let frames: Vec<f64> = b.frames.iter().map(|&f| f as f64).collect();
    let times = b.times.as_deref().unwrap_or(&[]);
    let fps = b.time_base().map_or(1.0, |t| t.fps);
    let time_of = |x: f64| lerp(&frames, times, x);
    truth
        .frame_a
        .iter()
        .zip(&truth.frame_b)
        .map(|(fa, &tb)| match mapping.frame_a.binary_search(fa) {
            Ok(k) => (time_of(mapping.frame_b[k]) - time_of(tb)).abs() * fps,
            Err(_) => f64::INFINITY, // a frame the truth covers left unmatched
        })
        .collect()
}

fn within(e: &[f64], lim: f64) -> f64 {
    100.0 * e.iter().filter(|&&x| x <= lim).count() as f64 / e.len().max(1) as f64
}

fn median(e: &[f64]) -> f64 {
    let mut v = e.to_vec();
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// Runs `variants` × `seeds` cases at noise `noise` px over `clips`.
pub fn run(
    clips: &[(String, Motion)],
    variants: &[Variant],
    seeds: u64,
    noise: f64,
    aligner: &Aligner,
    progress: &dyn Fn(usize, usize),
) -> Result<Vec<TimeCase>, AppError> {
    if clips.is_empty() {
        return Err(AppError::options("clips", "the time suite needs motion clips"));
    }
    let total = variants.len() * seeds as usize;
    let mut out = Vec::new();
    for (v, variant) in variants.iter().enumerate() {
        for seed in 0..seeds {
            out.push(run_case(clips, variant, seed, noise, aligner)?);
            progress(v * seeds as usize + seed as usize + 1, total);
        }
    }
    Ok(out)
}

/// One case of [`run`].
pub fn run_case(
    clips: &[(String, Motion)],
    variant: &Variant,
    seed: u64,
    noise: f64,
    aligner: &Aligner,
) -> Result<TimeCase, AppError> {
    let (clip, motion) = &clips[seed as usize % clips.len()];
    let case = synthesize(&SynthOptions {
        affine: true,
        timing: variant.timing,
        ..SynthOptions::new(
            Source::Motion {
                motion: motion.clone(),
                points: Vec::new(),
            },
            seed.wrapping_mul(7_919).wrapping_add(17),
            noise,
        )
    })?;
    let timed = aligner.align(&case.a, &case.b, None)?;
    let plain = aligner.align(&untimed(&case.a), &untimed(&case.b), None)?;
    let e = errors(&timed.mapping, &case.truth, &case.b);
    let ep = errors(&plain.mapping, &case.truth, &case.b);
    let seconds_error = match (timed.seconds, case.seconds, case.a.times.as_ref(), case.b.time_base()) {
        (Some((o, r)), Some((to, tr)), Some(ta), Some(bb)) => {
            let t = case.truth.frame_a.first().map_or(ta[0], |&f| ta[f as usize]);
            Some(((o + r * t) - (to + tr * t)).abs() * bb.fps)
        }
        _ => None,
    };
    Ok(TimeCase {
        variant: variant.name.to_string(),
        seed,
        clip: clip.clone(),
        frames: e.len(),
        within_1: within(&e, 1.0),
        median: median(&e),
        frames_within_1: within(&ep, 1.0),
        frames_median: median(&ep),
        confidence: timed.confidence(),
        time_model: timed.time_model().name().to_string(),
        seconds_error,
        warnings: timed.warnings().iter().map(ToString::to_string).collect(),
    })
}

/// The table: one row per case, then per variant the frames pooled.
pub fn table(cases: &[TimeCase], noise: f64) -> String {
    let mut s = format!(
        "time suite at {noise} px: error in time, B's frames (1 / B's rate)\n\n| variant | seed | clip | frames | ≤1 frame % | median | frame numbers: ≤1 % | median | confidence | time | offset_seconds error, frames | warnings |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    );
    for c in cases {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {:.1} | {:.3} | {:.1} | {:.2} | {:.3} | {} | {} | {} |\n",
            c.variant,
            c.seed,
            c.clip,
            c.frames,
            c.within_1,
            c.median,
            c.frames_within_1,
            c.frames_median,
            c.confidence,
            c.time_model,
            c.seconds_error.map_or("-".into(), |e| format!("{e:.3}")),
            c.warnings.len()
        ));
    }
    s.push_str("\n| variant | cases | frames | ≤1 frame % (pooled) | cases ≥ 98 % | frame numbers: ≤1 % (pooled) | warned |\n|---|---|---|---|---|---|---|\n");
    let mut names: Vec<&str> = cases.iter().map(|c| c.variant.as_str()).collect();
    names.dedup();
    for n in names {
        let cs: Vec<&TimeCase> = cases.iter().filter(|c| c.variant == n).collect();
        let frames: usize = cs.iter().map(|c| c.frames).sum();
        let pooled = |f: &dyn Fn(&TimeCase) -> f64| {
            cs.iter().map(|c| f(c) * c.frames as f64).sum::<f64>() / frames.max(1) as f64
        };
        s.push_str(&format!(
            "| {n} | {} | {frames} | {:.2} | {} | {:.2} | {} |\n",
            cs.len(),
            pooled(&|c| c.within_1),
            cs.iter().filter(|c| c.within_1 >= 98.0).count(),
            pooled(&|c| c.frames_within_1),
            cs.iter().filter(|c| !c.warnings.is_empty()).count()
        ));
    }
    s
}
