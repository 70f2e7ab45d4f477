//! The coach evaluated on generated trainees with an injected pause and deviation.
use crate::LabError as AppError;
use serde::Serialize;
use viewsync_pipeline::coach::coach;
use viewsync_pipeline::{AlignOptions, Aligner, Par};
use viewsync_synth::{synthesize, Source, SynthOptions};
use viewsync_types::Motion;

/// A deviation found: first and last trainee frame, the first-ranked point.
pub type FoundDeviation = (i64, i64, String);

/// One evaluated case of [`evaluate`].
#[derive(Debug, Clone, Serialize)]
pub struct EvalCase {
    /// Seed.
    pub seed: u64,
    /// The injected pause was found within ±3 frames at both ends.
    pub pause_found: bool,
    /// IoU of the best reported deviation with the injected one.
    pub deviation_iou: f64,
    /// Peak of the deviation level (1 = the threshold) inside the injected deviation.
    pub peak_level: f64,
    /// The altered point was ranked first.
    pub point_first: bool,
    /// Deviations reported for the same trainee without the alteration (should be 0).
    pub false_deviations: usize,
    /// The injected pause (trainee frames, inclusive) and the pauses found.
    pub pause: ((i64, i64), Vec<(i64, i64)>),
    /// The injected deviation (trainee frames, inclusive) and the deviations found, with their
    /// first-ranked point.
    pub deviation: ((i64, i64), Vec<FoundDeviation>),
}

/// The coach evaluation: per seed, a trainee made from the master (all points) seen from
/// another viewpoint, time-warped with an injected pause, σ = `noise` px, and one point moved
/// differently for `DEV_FRAMES` frames; and the same trainee unaltered.
pub fn evaluate(motion: &Motion, seeds: u64, noise: f64, point: &str, par: Par) -> Result<Vec<EvalCase>, AppError> {
    if seeds == 0 {
        return Err(AppError::options("seeds", "must be at least 1"));
    }
    const DEV_FRAMES: usize = 20;
    let mut out = Vec::new();
    for seed in 0..seeds {
        let base = SynthOptions {
            pause: true,
            ..SynthOptions::new(
                Source::Motion {
                    motion: motion.clone(),
                    points: Vec::new(),
                },
                500 + seed,
                noise,
            )
        };
        let plain = synthesize(&base)?;
        let (p0, p1) = plain
            .pause_frames
            .ok_or_else(|| AppError::Input("the case has no pause (clip too short)".into()))?;
        let n_b = plain.b.len();
        // The deviation sits away from the pause, in whichever half has room.
        let dev_start = if p0 > DEV_FRAMES + 10 {
            (p0 - DEV_FRAMES) / 2
        } else {
            (p1 + n_b - DEV_FRAMES) / 2
        };
        if n_b < DEV_FRAMES + 2 {
            return Err(AppError::Input(format!(
                "the clip is too short for a {DEV_FRAMES}-frame deviation"
            )));
        }
        let dev_start = dev_start.min(n_b - DEV_FRAMES - 1);
        let altered = synthesize(&SynthOptions {
            deviation: Some((point.to_string(), dev_start, DEV_FRAMES)),
            ..base
        })?;
        let aligner = Aligner::new(AlignOptions::default()).with_par(par);
        let a = coach(&altered.a, &altered.b, None, &aligner, 30.0)?;
        let pause_found = a
            .report
            .pauses
            .iter()
            .any(|s| (s.start - p0 as i64).abs() <= 3 && (s.end - p1 as i64).abs() <= 3);
        let (g0, g1) = (dev_start as i64, (dev_start + DEV_FRAMES - 1) as i64);
        let best = a
            .report
            .deviations
            .iter()
            .map(|d| {
                let inter = (d.end.min(g1) - d.start.max(g0) + 1).max(0) as f64;
                let uni = (d.end.max(g1) - d.start.min(g0) + 1) as f64;
                (inter / uni, d)
            })
            .max_by(|x, y| x.0.total_cmp(&y.0));
        let clean = coach(&plain.a, &plain.b, None, &aligner, 30.0)?;
        out.push(EvalCase {
            seed,
            pause_found,
            deviation_iou: best.map_or(0.0, |b| b.0),
            peak_level: a.deviation_level[g0 as usize..=g1 as usize]
                .iter()
                .copied()
                .fold(0.0, f64::max),
            point_first: best.is_some_and(|b| b.1.points.first().is_some_and(|p| p == point)),
            false_deviations: clean.report.deviations.len(),
            pause: (
                (p0 as i64, p1 as i64),
                a.report.pauses.iter().map(|p| (p.start, p.end)).collect(),
            ),
            deviation: (
                (g0, g1),
                a.report
                    .deviations
                    .iter()
                    .map(|d| (d.start, d.end, d.points.first().cloned().unwrap_or_default()))
                    .collect(),
            ),
        });
    }
    Ok(out)
}

/// The figures `coach --evaluate` prints (percentages of cases).
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Injected pause found within ±3 frames.
    pub pause_found_pct: f64,
    /// Best deviation with IoU ≥ 0.5.
    pub deviation_found_pct: f64,
    /// Median IoU.
    pub median_iou: f64,
    /// Altered point ranked first.
    pub point_first_pct: f64,
    /// Unaltered trainees with a deviation reported.
    pub false_alarm_pct: f64,
}

/// Summarises [`evaluate`]'s cases.
pub fn summarize(cases: &[EvalCase]) -> Summary {
    let n = cases.len().max(1) as f64;
    let pct = |f: &dyn Fn(&EvalCase) -> bool| 100.0 * cases.iter().filter(|c| f(c)).count() as f64 / n;
    let ious: Vec<f64> = cases.iter().map(|c| c.deviation_iou).collect();
    Summary {
        pause_found_pct: pct(&|c| c.pause_found),
        deviation_found_pct: pct(&|c| c.deviation_iou >= 0.5),
        median_iou: viewsync_core::stats::upper_median(&ious).unwrap_or(f64::NAN),
        point_first_pct: pct(&|c| c.point_first),
        false_alarm_pct: pct(&|c| c.false_deviations > 0),
    }
}
