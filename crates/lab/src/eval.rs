//! `viewsync eval`: methods × noise levels × seeds over synthetic and mocap-derived cases.
//!
//! Each cell of the table is the median over seeds of the per-case scores, so one lucky or
//! unlucky camera pair does not move it.
use crate::score::{score_spanning_path, Score};
use crate::LabError as AppError;
use rayon::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};
use viewsync_io::motion::load_motion;
use viewsync_pipeline::{AlignOptions, Aligner, Par};
use viewsync_synth::{synthesize, NoiseUnits, Source, SynthOptions, CURVE_FRAMES, DEFAULT_ANCHORS};
use viewsync_types::Motion;

/// Clips used for single-joint mocap cases: every clip long enough for a 3-level pyramid even
/// when B is 1.5× shorter (≥ 60 frames).
pub const MOCAP_CLIPS: [&str; 6] = ["jump", "dance_a", "punch", "cartwheel", "crawl", "getup_faceup"];
/// Joints used for single-joint cases (the extremities move the most).
pub const MOCAP_JOINTS: [&str; 4] = ["right_wrist", "left_ankle", "left_wrist", "right_ankle"];

/// A family of cases.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Suite {
    /// The paper's 3-D sinusoidal curve, one point.
    Curve,
    /// One joint of a motion-capture clip.
    MocapJoint,
    /// Five joints (head, wrists, ankles) of a clip, with anchors.
    Joints5,
    /// All 18 joints of a clip, without anchors.
    Joints18NoAnchors,
    /// B shows a 40 % excerpt of A (five joints, anchors), aligned with `--subsequence`.
    Excerpt,
    /// All 18 joints without anchors, with tracker failures: 5 % of values missing, 3 % gross
    /// errors.
    Glitches,
    /// All 18 joints without anchors, cameras filming one event: B's frames an affine function
    /// of A's (random rate and offset), the recordings overlapping partially
    /// ([`viewsync_synth::SynthOptions::affine`]).
    Affine,
    /// The `affine` suite's cameras, one view not observing the subject for a while: the
    /// whole body or the legs for 10–60 frames, a late start or an early loss
    /// ([`crate::occlusion`]); scored on the frames both views observe.
    Occlusion,
    /// Cameras of one event (as `affine`) whose rate is drawn continuously in 0.8–1.25 on even
    /// seeds (a phone's average rate, a slowed clip), a ratio of common frame rates on odd ones.
    Rates,
}

/// Missing and gross-error fractions of the `glitches` suite.
pub const GLITCHES: (f64, f64) = (0.05, 0.03);

/// Length of the `excerpt` suite's excerpt, as a fraction of A.
pub const EXCERPT_FRACTION: f64 = 0.4;
/// An excerpt counts as located when both ends are within this many frames of A.
pub const EXCERPT_TOLERANCE: f64 = 2.0;

impl Suite {
    /// Name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Suite::Curve => "curve",
            Suite::MocapJoint => "mocap-joint",
            Suite::Joints5 => "joints5",
            Suite::Joints18NoAnchors => "joints18-noanchors",
            Suite::Excerpt => "excerpt",
            Suite::Glitches => "glitches",
            Suite::Affine => "affine",
            Suite::Occlusion => "occlusion",
            Suite::Rates => "rates",
        }
    }

    /// Parses a suite name.
    pub fn parse(s: &str) -> Option<Self> {
        [
            Suite::Curve,
            Suite::MocapJoint,
            Suite::Joints5,
            Suite::Joints18NoAnchors,
            Suite::Excerpt,
            Suite::Glitches,
            Suite::Affine,
            Suite::Occlusion,
            Suite::Rates,
        ]
        .into_iter()
        .find(|x| x.name() == s)
    }

    /// Cameras filming one event (an affine time model, a partial overlap).
    pub fn is_one_event(self) -> bool {
        matches!(self, Suite::Affine | Suite::Occlusion | Suite::Rates)
    }

    /// Whether the aligner is given the anchors.
    pub fn uses_anchors(self) -> bool {
        !matches!(
            self,
            Suite::Joints18NoAnchors | Suite::Glitches | Suite::Affine | Suite::Occlusion | Suite::Rates
        )
    }
}

/// The five joints of the `joints5` suite: what a coach would mark.
pub const FIVE_JOINTS: [&str; 5] = ["head", "left_wrist", "right_wrist", "left_ankle", "right_ankle"];

/// Parses a method label as printed in tables (the pipeline's label grammar).
pub fn parse_label(label: &str) -> Option<AlignOptions> {
    label.parse().ok()
}

/// The methods `viewsync eval` compares by default: the baselines, the paper's variants, and the
/// normalised default, and the default with the DTW path in place of the smooth warp.
pub const DEFAULT_METHODS: [&str; 10] = [
    "euclidean",
    "fmatrix",
    "linear",
    "rank+raw",
    "rank",
    "rank+eq6",
    "rank+pyr3",
    "rank+eq6+pyr3seed",
    "epipolar+dtw",
    "epipolar",
];

/// What to evaluate.
#[derive(Debug, Clone)]
pub struct EvalConfig {
    /// Case families.
    pub suites: Vec<Suite>,
    /// Noise levels.
    pub noises: Vec<f64>,
    /// Units of the noise levels.
    pub noise_units: NoiseUnits,
    /// Seeds per cell (0..seeds).
    pub seeds: u64,
    /// Method labels (see [`parse_label`]).
    pub methods: Vec<String>,
    /// Folder of `*.csv` motion clips.
    pub motions_dir: PathBuf,
    /// Give the aligners noise-free anchors (tracks stay noisy): the ceiling with exact geometry.
    pub exact_anchors: bool,
    /// Every coordinate of both views and of the anchors becomes `scale · x + shift` before
    /// the aligners see it (`(1, 0)`: as generated): other units, for the invariance to them.
    pub coordinates: (f64, f64),
}

/// The score of one method on one case.
#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    /// Case family.
    pub suite: &'static str,
    /// Noise σ.
    pub noise: f64,
    /// Seed.
    pub seed: u64,
    /// Case description (clip and joint).
    pub case: String,
    /// Method label.
    pub method: String,
    /// Scores of the path, or the error message when the method failed.
    pub score: Result<Score, String>,
    /// Scores of the sub-frame mapping (`--mapping`).
    pub mapping_score: Option<Score>,
    /// For an excerpt: whether both ends were located within tolerance.
    pub located: Option<bool>,
    /// For an excerpt: the true and the estimated A-times of B's ends.
    pub excerpt_ends: Option<[(f64, f64); 2]>,
    /// The result's confidence, for methods that estimate one (`None` when it failed).
    pub confidence: Option<f64>,
    /// The time model the default method used (`affine` or `warp`; `None` for other methods or
    /// when it failed).
    pub time_model: Option<&'static str>,
    /// Affine cases: `|offset − true offset|` (frames) and `|rate / true rate − 1|`.
    pub affine_error: Option<(f64, f64)>,
    /// Per-frame absolute errors.
    #[serde(skip)]
    pub errors: Vec<f64>,
}

/// One row of the summary table.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// Case family.
    pub suite: &'static str,
    /// Noise σ.
    pub noise: f64,
    /// Method label.
    pub method: String,
    /// Cases that ran.
    pub cases: usize,
    /// Cases where the method failed.
    pub failed: usize,
    /// Median over seeds of % frames within 1 frame.
    pub within_1_median: f64,
    /// Mean over seeds of % within 1 frame.
    pub within_1_mean: f64,
    /// Median over seeds of % within 2 frames.
    pub within_2_median: f64,
    /// Median over seeds of the mean absolute error.
    pub mae_median: f64,
    /// Median over seeds of the mapping's % within 1 frame.
    pub mapping_within_1_median: f64,
    /// Median over seeds of the mapping's mean absolute error.
    pub mapping_mae_median: f64,
    /// For excerpts: % of cases with both ends located within tolerance.
    pub located_pct: Option<f64>,
}

fn median(v: &mut [f64]) -> f64 {
    viewsync_core::stats::median(v).unwrap_or(f64::NAN)
}

/// Loads the clips a mocap suite needs.
pub fn load_clips(dir: &Path) -> Result<Vec<(String, Motion)>, AppError> {
    MOCAP_CLIPS
        .iter()
        .map(|c| {
            let p = dir.join(format!("{c}.csv"));
            if !p.exists() {
                return Err(AppError::options(
                    "motions",
                    format!(
                        "{}: motion clip not found (the folder must hold the clips of shared/data/motions)",
                        p.display()
                    ),
                ));
            }
            Ok((c.to_string(), load_motion(&p)?))
        })
        .collect()
}

/// The synthetic case of a suite and seed.
pub fn case_options(
    suite: Suite,
    seed: u64,
    noise: f64,
    units: NoiseUnits,
    clips: &[(String, Motion)],
) -> (String, SynthOptions) {
    // Odd seeds get a near-pause: both kinds of warp appear in every cell (not the affine
    // suite's cameras).
    let pause = seed % 2 == 1 && !suite.is_one_event();
    let (name, source) = match suite {
        Suite::Curve => ("curve".to_string(), Source::Curve { frames: CURVE_FRAMES }),
        Suite::Joints5
        | Suite::Joints18NoAnchors
        | Suite::Excerpt
        | Suite::Glitches
        | Suite::Affine
        | Suite::Occlusion
        | Suite::Rates => {
            let (clip, motion) = &clips[(seed as usize) % clips.len()];
            let points = if suite.uses_anchors() {
                FIVE_JOINTS.map(String::from).to_vec()
            } else {
                Vec::new()
            };
            (
                format!("{clip}/{}", suite.name()),
                Source::Motion {
                    motion: motion.clone(),
                    points,
                },
            )
        }
        Suite::MocapJoint => {
            let (clip, motion) = &clips[(seed as usize) % clips.len()];
            let joint = MOCAP_JOINTS[(seed as usize / clips.len()) % MOCAP_JOINTS.len()];
            (
                format!("{clip}/{joint}"),
                Source::Motion {
                    motion: motion.clone(),
                    points: vec![joint.to_string()],
                },
            )
        }
    };
    (
        name,
        SynthOptions {
            source,
            seed: seed.wrapping_mul(1_000_003).wrapping_add((noise * 1e6) as u64 % 7919),
            noise,
            noise_units: units,
            anchors: DEFAULT_ANCHORS,
            pause,
            excerpt: (suite == Suite::Excerpt).then_some(EXCERPT_FRACTION),
            glitches: if suite == Suite::Glitches { GLITCHES } else { (0.0, 0.0) },
            focal_scale: 1.0,
            deviation: None,
            affine: suite.is_one_event(),
            continuous_rate: suite == Suite::Rates && seed.is_multiple_of(2),
            rate: None,
            timing: Default::default(),
        },
    )
}

/// Runs every case and method (cases in parallel on `par`'s threads, each alignment on one).
pub fn run(cfg: &EvalConfig, par: Par, progress: &(dyn Fn(usize, usize) + Sync)) -> Result<Vec<CaseResult>, AppError> {
    if cfg.seeds == 0 {
        return Err(AppError::options("seeds", "must be at least 1"));
    }
    if cfg.methods.is_empty() || cfg.suites.is_empty() || cfg.noises.is_empty() {
        return Err(AppError::options(
            "methods",
            "nothing to evaluate: no method, suite or noise level",
        ));
    }
    let methods: Vec<(String, AlignOptions)> = cfg
        .methods
        .iter()
        .map(|m| {
            m.parse::<AlignOptions>()
                .map(|o| (m.clone(), o))
                .map_err(|e| AppError::options("methods", format!("'{m}': {e}")))
        })
        .collect::<Result<_, _>>()?;
    let clips = if cfg.suites.iter().any(|&s| s != Suite::Curve) {
        load_clips(&cfg.motions_dir)?
    } else {
        Vec::new()
    };
    let jobs: Vec<(Suite, f64, u64)> = cfg
        .suites
        .iter()
        .flat_map(|&s| {
            cfg.noises
                .iter()
                .flat_map(move |&n| (0..cfg.seeds).map(move |seed| (s, n, seed)))
        })
        .collect();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let total = jobs.len();
    let results: Result<Vec<Vec<CaseResult>>, AppError> = par.install(|| {
        jobs.par_iter()
            .map(|&(suite, noise, seed)| {
                let (name, opts) = case_options(suite, seed, noise, cfg.noise_units, &clips);
                let mut case = synthesize(&opts)?;
                let name = if suite == Suite::Occlusion {
                    let (cut, what) = crate::occlusion::occlude(case, seed);
                    case = cut;
                    format!("{name} ({what})")
                } else {
                    name
                };
                if cfg.exact_anchors {
                    let clean = synthesize(&SynthOptions {
                        noise: 0.0,
                        ..opts.clone()
                    })?;
                    case.anchors = clean.anchors;
                }
                if cfg.coordinates != (1.0, 0.0) {
                    case = in_other_units(case, cfg.coordinates)?;
                }
                let out = methods
                    .iter()
                    .map(|(label, o)| {
                        let anchors = suite.uses_anchors().then_some(&case.anchors);
                        let mut o = o.clone();
                        o.subsequence = suite == Suite::Excerpt;
                        let mut timing = (None, None);
                        let r = Aligner::new(o)
                            .align(&case.a, &case.b, anchors)
                            .map_err(AppError::from)
                            .and_then(|al| {
                                if al.geometry.is_some() {
                                    timing.0 = Some(al.time_model().name());
                                }
                                if let (Some((o, r)), Some((eo, er))) = (case.affine, al.line) {
                                    timing.1 = Some(((eo - o).abs(), (er / r - 1.0).abs()));
                                }
                                if let Some((s0, s1)) = case.excerpt {
                                    let located = al.excerpt.is_some_and(|e| {
                                        (e.start - s0).abs() <= EXCERPT_TOLERANCE
                                            && (e.end - s1).abs() <= EXCERPT_TOLERANCE
                                    });
                                    let s = crate::score::score_excerpt(&al.mapping, &case.truth);
                                    let ends = al.excerpt.map(|e| [(s0, s1), (e.start, e.end)]);
                                    let c = al.geometry.as_ref().map(|g| g.confidence);
                                    return Ok((s.clone(), s, Vec::new(), Some(located), ends, c));
                                }
                                // A partial overlap's path covers only the overlap.
                                let s = if suite.is_one_event() {
                                    crate::score::score_path(&al.rows, &case.truth)?
                                } else {
                                    score_spanning_path(&al.rows, &case.truth)?
                                };
                                let ms = crate::score::score_mapping(&al.mapping, &case.truth)?;
                                let e = crate::score::errors(&al.mapping, &case.truth)?;
                                Ok((s, ms, e, None, None, al.geometry.as_ref().map(|g| g.confidence)))
                            })
                            .map_err(|e| e.to_string());
                        let (score, mapping_score, errors, located, excerpt_ends, confidence) = match r {
                            Ok((s, ms, e, l, x, c)) => (Ok(s), Some(ms), e, l, x, c),
                            Err(e) => (Err(e), None, Vec::new(), None, None, None),
                        };
                        CaseResult {
                            suite: suite.name(),
                            noise,
                            seed,
                            case: name.clone(),
                            method: label.clone(),
                            score,
                            mapping_score,
                            located,
                            excerpt_ends,
                            confidence,
                            time_model: timing.0,
                            affine_error: timing.1,
                            errors,
                        }
                    })
                    .collect();
                let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                progress(k, total);
                Ok(out)
            })
            .collect()
    });
    Ok(results?.into_iter().flatten().collect())
}

/// Summarises case results into table rows (in suite, noise, method order).
pub fn summarize(cfg: &EvalConfig, results: &[CaseResult]) -> Vec<Row> {
    let mut rows = Vec::new();
    for suite in &cfg.suites {
        for &noise in &cfg.noises {
            for method in &cfg.methods {
                let cell: Vec<&CaseResult> = results
                    .iter()
                    .filter(|r| r.suite == suite.name() && r.noise == noise && &r.method == method)
                    .collect();
                let ok: Vec<&Score> = cell.iter().filter_map(|r| r.score.as_ref().ok()).collect();
                let mut w1: Vec<f64> = ok.iter().map(|s| s.within_1).collect();
                let mut w2: Vec<f64> = ok.iter().map(|s| s.within_2).collect();
                let mut mae: Vec<f64> = ok.iter().map(|s| s.mean_abs_error).collect();
                let mut mw1: Vec<f64> = cell
                    .iter()
                    .filter_map(|r| r.mapping_score.as_ref())
                    .map(|s| s.within_1)
                    .collect();
                let mut mmae: Vec<f64> = cell
                    .iter()
                    .filter_map(|r| r.mapping_score.as_ref())
                    .map(|s| s.mean_abs_error)
                    .collect();
                let mean1 = if w1.is_empty() {
                    f64::NAN
                } else {
                    w1.iter().sum::<f64>() / w1.len() as f64
                };
                rows.push(Row {
                    suite: suite.name(),
                    noise,
                    method: method.clone(),
                    cases: cell.len(),
                    failed: cell.len() - ok.len(),
                    within_1_median: median(&mut w1),
                    within_1_mean: mean1,
                    within_2_median: median(&mut w2),
                    mae_median: median(&mut mae),
                    mapping_within_1_median: median(&mut mw1),
                    mapping_mae_median: median(&mut mmae),
                    located_pct: {
                        let l: Vec<bool> = cell.iter().filter_map(|r| r.located).collect();
                        (!l.is_empty()).then(|| 100.0 * l.iter().filter(|&&x| x).count() as f64 / l.len() as f64)
                    },
                });
            }
        }
    }
    rows
}

/// A case with every coordinate (both views, the anchors) as `k · x + t`; the truth is timing
/// and stays.
fn in_other_units(
    mut case: viewsync_synth::SynthCase,
    (k, t): (f64, f64),
) -> Result<viewsync_synth::SynthCase, AppError> {
    let f = |p: &[f64; 2]| [k * p[0] + t, k * p[1] + t];
    for c in case.a.coords.iter_mut().chain(case.b.coords.iter_mut()) {
        *c = f(c);
    }
    case.anchors = viewsync_types::Anchors::new(
        case.anchors.a.iter().map(f).collect(),
        case.anchors.b.iter().map(f).collect(),
    )?;
    Ok(case)
}

/// The time models the default method chose, per suite and noise: how often `affine`, and on
/// affine cases the median offset and rate errors. `None` without such results.
pub fn time_model_table(results: &[CaseResult]) -> Option<String> {
    let mut cells: Vec<(&str, f64, &str)> = Vec::new();
    for r in results.iter().filter(|r| r.time_model.is_some()) {
        if !cells
            .iter()
            .any(|c| (c.0, c.1, c.2) == (r.suite, r.noise, r.method.as_str()))
        {
            cells.push((r.suite, r.noise, &r.method));
        }
    }
    if cells.is_empty() {
        return None;
    }
    let mut s = String::from(
        "| suite | σ (px) | method | cases | affine chosen | offset error, median (frames) | rate error, median % |\n|---|---|---|---|---|---|---|\n",
    );
    for (suite, noise, method) in cells {
        let cell: Vec<&CaseResult> = results
            .iter()
            .filter(|r| r.suite == suite && r.noise == noise && r.method == method)
            .collect();
        let chosen = cell.iter().filter(|r| r.time_model == Some("affine")).count();
        let offsets: Vec<f64> = cell.iter().filter_map(|r| r.affine_error.map(|e| e.0)).collect();
        let rates: Vec<f64> = cell
            .iter()
            .filter_map(|r| r.affine_error.map(|e| 100.0 * e.1))
            .collect();
        let med = |v: &[f64], digits: usize| {
            viewsync_core::stats::median(v).map_or("–".to_string(), |m| format!("{m:.digits$}"))
        };
        s.push_str(&format!(
            "| {suite} | {noise} | {method} | {} | {chosen} | {} | {} |\n",
            cell.len(),
            med(&offsets, 3),
            med(&rates, 3)
        ));
    }
    Some(s)
}

/// The reliability table of the methods that estimate a confidence: their cases binned by
/// confidence, the mean % of A's frames within 1 frame (sub-frame mapping) per bin. A failed
/// case counts as 0 % at confidence 0.
pub fn reliability_table(results: &[CaseResult]) -> Option<String> {
    let cases: Vec<(f64, f64)> = results
        .iter()
        .filter(|r| r.confidence.is_some() || (r.score.is_err() && r.method.starts_with("epipolar")))
        .map(|r| {
            (
                r.confidence.unwrap_or(0.0),
                r.mapping_score.as_ref().map_or(0.0, |s| s.within_1),
            )
        })
        .collect();
    (!cases.is_empty()).then(|| crate::real_eval::reliability(cases.into_iter()))
}

/// The table as Markdown.
pub fn table(rows: &[Row], units: NoiseUnits) -> String {
    let unit = match units {
        NoiseUnits::Pixels => "px",
        NoiseUnits::Normalized => "norm",
    };
    let mut s = format!(
        "| suite | σ ({unit}) | method | cases | ≤1 frame, median % | ≤1 frame, mean % | ≤2 frames, median % | MAE median (frames) | mapping ≤1 frame, median % | mapping MAE median | excerpt ends ±2, % of cases |\n|---|---|---|---|---|---|---|---|---|---|---|\n"
    );
    for r in rows {
        let failed = if r.failed > 0 {
            format!(" ({} failed)", r.failed)
        } else {
            String::new()
        };
        s.push_str(&format!(
            "| {} | {} | {} | {}{} | {:.1} | {:.1} | {:.1} | {:.2} | {:.1} | {:.3} | {} |\n",
            r.suite,
            r.noise,
            r.method,
            r.cases,
            failed,
            r.within_1_median,
            r.within_1_mean,
            r.within_2_median,
            r.mae_median,
            r.mapping_within_1_median,
            r.mapping_mae_median,
            r.located_pct.map_or("–".to_string(), |v| format!("{v:.0}"))
        ));
    }
    s
}

/// The paper's Fig. 2 as text: per method and noise, how many frames have each integer error.
pub fn error_histograms(cfg: &EvalConfig, results: &[CaseResult]) -> String {
    let mut s = String::from("| σ | method | error 0 | 1 | 2 | 3 | 4 | ≥5 |\n|---|---|---|---|---|---|---|---|\n");
    for &noise in &cfg.noises {
        for method in &cfg.methods {
            let mut bins = [0usize; 6];
            for r in results.iter().filter(|r| r.noise == noise && &r.method == method) {
                for e in &r.errors {
                    bins[(e.round() as usize).min(5)] += 1;
                }
            }
            s.push_str(&format!(
                "| {noise} | {method} | {} | {} | {} | {} | {} | {} |\n",
                bins[0], bins[1], bins[2], bins[3], bins[4], bins[5]
            ));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_round_trip() {
        for l in DEFAULT_METHODS {
            let o = parse_label(l).unwrap();
            assert_eq!(o.label(), l);
        }
        assert!(parse_label("rank+bogus").is_none());
        assert_eq!(parse_label("rank+band5").unwrap().method.band(), Some(5.0));
    }
}
