//! `viewsync eval --suite people-real`: the demo's real footage with a second person pasted in.
//!
//! The Pose2Sim demo's four synchronous cameras (raw MediaPipe keypoints of the performer; true
//! offset 0 within ±1 frame) with a decoy added to one camera: another camera's
//! performer, scaled to this camera's performer and standing beside them
//! ([`DECOY_SIDE`] body widths), doing the movement [`SHIFTS`] frames later (0: in step, the
//! hardest, since to one camera pair a second person in step anywhere is the performer seen
//! by another camera). One camera gets the decoy (two copies of one camera's image in two
//! others would be one image twice, not a person), listed first or second. Scored:
//! whether every camera follows the real performer, then `sync`'s frames within 1 frame of the
//! truth (as `viewsync sync` times them: [`tracks_to_time`]).
use crate::LabError;
use serde::Serialize;
use std::collections::HashMap;
use std::path::Path;
use viewsync_pipeline::people::{identify, tracks_to_time, Candidates};
use viewsync_pipeline::sync::sync;
use viewsync_pipeline::{Aligner, Silent};
use viewsync_types::Track;

/// The decoy does the source camera's movement this many frames later.
pub const SHIFTS: [usize; 3] = [0, 10, 25];
/// The decoy's centre stands this many of the performer's body widths beside the performer's.
pub const DECOY_SIDE: f64 = 1.5;

/// One case's figures.
#[derive(Debug, Clone, Serialize)]
pub struct PeopleRealCase {
    /// `decoy in cam02 from cam03 +10`.
    pub case: String,
    /// Every camera followed the real performer.
    pub performer_everywhere: bool,
    /// Per camera: the real performer followed.
    pub followed_performer: Vec<bool>,
    /// Per camera but the reference: % of its frames within 1 frame of the truth (offset 0).
    pub within_1: Vec<f64>,
    /// Cameras whose choice was close.
    pub close: usize,
    /// Cameras none of whose people matched the performer.
    pub unmatched: usize,
    /// Cameras `sync` found inconsistent.
    pub misfits: usize,
    /// The identities the timing used (1: the performer alone).
    pub timing_people: usize,
}

/// The median over frames of the performer's centre, height and width (the extent of the
/// frame's points).
fn body(t: &Track) -> ([f64; 2], f64, f64) {
    let np = t.points.len();
    let (mut cx, mut cy, mut h, mut w) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for f in 0..t.len() {
        let pts: Vec<[f64; 2]> = t.coords[f * np..(f + 1) * np]
            .iter()
            .copied()
            .filter(|p| p[0].is_finite() && p[1].is_finite())
            .collect();
        if pts.len() < 3 {
            continue;
        }
        let (lo, hi) = pts
            .iter()
            .fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), p| {
                ([lo[0].min(p[0]), lo[1].min(p[1])], [hi[0].max(p[0]), hi[1].max(p[1])])
            });
        cx.push(0.5 * (lo[0] + hi[0]));
        cy.push(0.5 * (lo[1] + hi[1]));
        w.push(hi[0] - lo[0]);
        h.push(hi[1] - lo[1]);
    }
    let med = |v: &[f64]| viewsync_core::stats::median(v).unwrap_or(f64::NAN);
    ([med(&cx), med(&cy)], med(&h), med(&w))
}

/// `source`'s performer pasted into `target`'s view: scaled to the target performer's height,
/// `side` (±1) [`DECOY_SIDE`] widths beside them, `shift` frames later (missing past the end).
fn decoy(source: &Track, target: &Track, shift: usize, side: f64) -> Result<Track, LabError> {
    let (cs, hs, _) = body(source);
    let (ct, ht, wt) = body(target);
    let s = ht / hs;
    let np = source.points.len();
    let n = target.len();
    let mut coords = vec![[f64::NAN; 2]; n * np];
    for f in 0..n {
        let g = f + shift;
        if g >= source.len() {
            continue;
        }
        for p in 0..np {
            let x = source.coords[g * np + p];
            coords[f * np + p] = [
                s * (x[0] - cs[0]) + ct[0] + side * DECOY_SIDE * wt,
                s * (x[1] - cs[1]) + ct[1],
            ];
        }
    }
    let mut t = Track::new(target.frames.clone(), source.points.clone(), coords, None)?;
    t.fps = target.fps;
    Ok(t)
}

/// Runs the suite on the camera tracks in `dir` (`cam01.csv` …, one performer each).
pub fn run(dir: &Path, aligner: &Aligner, progress: &dyn Fn(usize, usize)) -> Result<Vec<PeopleRealCase>, LabError> {
    let mut cams: Vec<(String, Track)> = Vec::new();
    for (name, p) in viewsync_io::library::csv_files(dir)? {
        cams.push((name, viewsync_io::track::load_track(&p, &Default::default())?.track));
    }
    if cams.len() < 3 {
        return Err(LabError::options(
            "real",
            format!(
                "{}: the people-real suite needs at least three camera tracks",
                dir.display()
            ),
        ));
    }
    let n = cams.iter().map(|(_, t)| t.len()).min().unwrap_or(0);
    let all: Vec<usize> = (0..n).collect();
    for (_, t) in cams.iter_mut() {
        *t = t.resample(&all)?;
    }
    // (cameras with the decoy, source camera, shift)
    let mut jobs: Vec<(Vec<usize>, usize, usize)> = Vec::new();
    let k = cams.len();
    for &shift in &SHIFTS {
        for c in 0..k {
            for d in (0..k).filter(|&d| d != c) {
                jobs.push((vec![c], d, shift));
            }
        }
    }
    let mut out = Vec::with_capacity(jobs.len());
    for (job, (with, source, shift)) in jobs.iter().enumerate() {
        out.push(run_case(&cams, with, *source, *shift, job, aligner)?);
        progress(job + 1, jobs.len());
    }
    Ok(out)
}

fn run_case(
    cams: &[(String, Track)],
    with: &[usize],
    source: usize,
    shift: usize,
    job: usize,
    aligner: &Aligner,
) -> Result<PeopleRealCase, LabError> {
    // Where the performer is listed in each camera.
    let mut performer_at = vec![0usize; cams.len()];
    let cameras: Vec<Candidates> = cams
        .iter()
        .enumerate()
        .map(|(c, (name, t))| {
            let mut people = vec![t.clone()];
            if with.contains(&c) {
                let side = if (job + c).is_multiple_of(2) { 1.0 } else { -1.0 };
                let d = decoy(&cams[source].1, t, shift, side)?;
                // Listed first in every other job and camera.
                if (job / 2 + c).is_multiple_of(2) {
                    people.insert(0, d);
                    performer_at[c] = 1;
                } else {
                    people.push(d);
                }
            }
            Ok(Candidates {
                name: name.clone(),
                people,
            })
        })
        .collect::<Result<_, LabError>>()?;
    let ids = identify(&cameras, &[], aligner, &Silent)?;
    let followed_performer: Vec<bool> = ids
        .cameras
        .iter()
        .zip(&performer_at)
        .map(|(ch, &p)| ch.chosen == Some(p))
        .collect();
    let (tracks, timing_people) = tracks_to_time(&cameras, &ids)?;
    let r = sync(&tracks, 0, &HashMap::new(), aligner, &Silent)?;
    let within_1: Vec<f64> = (1..tracks.len())
        .map(|s| {
            let rows: Vec<(i64, f64)> = r.to_reference.iter().filter(|x| x.0 == s).map(|x| (x.1, x.2)).collect();
            let ok = rows.iter().filter(|(f, t)| (*f as f64 - t).abs() <= 1.0).count();
            100.0 * ok as f64 / rows.len().max(1) as f64
        })
        .collect();
    let names: Vec<&str> = with.iter().map(|&c| cams[c].0.as_str()).collect();
    Ok(PeopleRealCase {
        case: format!("decoy in {} from {} +{shift}", names.join(","), cams[source].0),
        performer_everywhere: followed_performer.iter().all(|&b| b),
        followed_performer,
        within_1,
        close: ids.cameras.iter().filter(|c| c.is_close()).count(),
        unmatched: ids.cameras.iter().filter(|c| c.unmatched).count(),
        misfits: r.misfits.len(),
        timing_people,
    })
}

/// The suite's table and its summary line.
pub fn table(cases: &[PeopleRealCase]) -> String {
    let mut s = String::from(
        "| case | the performer in every camera | followed (per camera) | ≤1 frame % (per camera) | close | unmatched | inconsistent | timed on |\n|---|---|---|---|---|---|---|---|\n",
    );
    for c in cases {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} |\n",
            c.case,
            if c.performer_everywhere { "yes" } else { "NO" },
            c.followed_performer
                .iter()
                .map(|&b| if b { "P" } else { "d" })
                .collect::<Vec<_>>()
                .join(","),
            c.within_1
                .iter()
                .map(|w| format!("{w:.1}"))
                .collect::<Vec<_>>()
                .join(", "),
            c.close,
            c.unmatched,
            c.misfits,
            if c.timing_people > 1 {
                format!("{} people", c.timing_people)
            } else {
                "the performer".into()
            }
        ));
    }
    let ok = cases.iter().filter(|c| c.performer_everywhere).count();
    let mut w: Vec<f64> = cases
        .iter()
        .filter(|c| c.performer_everywhere)
        .flat_map(|c| c.within_1.clone())
        .collect();
    w.sort_by(f64::total_cmp);
    let med = viewsync_core::stats::median(&w).unwrap_or(f64::NAN);
    let good = w.iter().filter(|&&x| x >= 95.0).count();
    s.push_str(&format!(
        "\npeople-real (the demo's cameras, a decoy pasted into one): the performer in every camera in {ok} of {} cases ({:.1} %); then frames within 1 frame, median over cameras {med:.1} % ({good} of {} cameras ≥ 95 %); cases with a camera named inconsistent: {}\n",
        cases.len(),
        100.0 * ok as f64 / cases.len().max(1) as f64,
        w.len(),
        cases.iter().filter(|c| c.misfits > 0).count()
    ));
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_decoy_stands_beside_the_performer_at_their_size_and_later() {
        let names: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
        let mk = |scale: f64, dx: f64| {
            let coords = (0..10)
                .flat_map(|f| {
                    let f = f as f64;
                    [
                        [dx + scale * f, 0.0],
                        [dx + scale * (f + 10.0), 0.0],
                        [dx + scale * f, scale * 100.0],
                    ]
                })
                .collect();
            Track::new((0..10).collect(), names.clone(), coords, None).unwrap()
        };
        let (source, target) = (mk(2.0, 500.0), mk(1.0, 0.0));
        let d = decoy(&source, &target, 3, 1.0).unwrap();
        let (ct, ht, wt) = body(&target);
        let (cd, hd, _) = body(&d);
        assert!((hd - ht).abs() < 1e-9, "{hd} {ht}");
        // The source moves on: three frames later its centre is 1.5 px on (at half its size).
        assert!((cd[0] - ct[0] - DECOY_SIDE * wt - 1.5).abs() < 1e-9, "{cd:?} {ct:?}");
        // Three frames later: the last three frames are missing.
        assert!(d.at(7, 0)[0].is_nan() && d.at(6, 0)[0].is_finite());
    }
}
