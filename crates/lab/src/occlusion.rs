//! The `occlusion` suite's cuts (`viewsync eval --suite occlusion`): cameras of one event
//! (the `affine` suite's cases) where one view does not observe the subject for a while — the
//! whole body or the legs unobserved for 10–60 frames, or a camera that sees the subject late
//! or loses it early. The truth keeps only the frames both views observe: what is scored is
//! what could be timed from observations.
use viewsync_synth::SynthCase;
use viewsync_types::{Mapping, Track};

/// The shortest and longest cut, frames.
pub const OCCLUSION_FRAMES: (usize, usize) = (10, 60);
/// A cut leaves at least this fraction of the view's frames observed: a view that shows the
/// subject for a moment only is another problem (too little motion), not an occlusion.
pub const OCCLUSION_MAX_FRACTION: f64 = 0.4;

/// What a cut removes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Cut {
    /// Every point, for a run of frames inside the recording.
    Body,
    /// The legs (hips, knees, ankles, feet), for a run of frames.
    Legs,
    /// Every point for the first frames: the camera sees the subject late.
    Late,
    /// Every point for the last frames: the camera loses the subject early.
    Early,
}

impl Cut {
    /// The cut's name in case names.
    pub fn name(self) -> &'static str {
        match self {
            Cut::Body => "body",
            Cut::Legs => "legs",
            Cut::Late => "late",
            Cut::Early => "early",
        }
    }
}

/// A small deterministic generator (the cut's place and length from the seed).
fn mix(seed: u64, k: u64) -> u64 {
    let mut z = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(k.wrapping_mul(0xBF58_476D_1CE4_E5B9));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// True for the points a legs cut removes (hips, knees, ankles, feet).
pub fn is_leg(name: &str) -> bool {
    ["hip", "knee", "ankle", "foot", "heel", "toe"]
        .iter()
        .any(|p| name.contains(p))
}

/// The cut of `seed`: its kind (the seed's rest by 4), its view (A or B, alternating every 4
/// seeds), its first frame index and length.
pub fn cut_of(seed: u64, len: usize) -> (Cut, bool, usize, usize) {
    let cut = [Cut::Body, Cut::Legs, Cut::Late, Cut::Early][(seed % 4) as usize];
    let in_b = (seed / 4).is_multiple_of(2);
    let (lo, hi) = OCCLUSION_FRAMES;
    let cap = ((OCCLUSION_MAX_FRACTION * len as f64) as usize).max(1);
    let frames = (lo + (mix(seed, 1) % (hi - lo + 1) as u64) as usize).min(cap);
    let start = match cut {
        Cut::Late => 0,
        Cut::Early => len - frames,
        Cut::Body | Cut::Legs => {
            let (first, last) = (len / 6, len.saturating_sub(len / 6 + frames));
            first + (mix(seed, 2) % (last.saturating_sub(first) + 1) as u64) as usize
        }
    };
    (cut, in_b, start, frames)
}

/// `t` with the points `pick` selects missing at frame indices `lo..=hi` (clamped to the track).
pub fn blanked(t: &Track, (lo, hi): (usize, usize), pick: impl Fn(&str) -> bool) -> Track {
    let mut t = t.clone();
    let np = t.points.len();
    for f in lo..=hi.min(t.len().saturating_sub(1)) {
        for p in 0..np {
            if pick(&t.points[p]) {
                t.coords[f * np + p] = [f64::NAN; 2];
            }
        }
    }
    t
}

/// `track` with the cut applied at frame indices `start..start + frames`.
fn apply(track: &Track, cut: Cut, start: usize, frames: usize) -> Track {
    blanked(track, (start, start + frames - 1), |p| cut != Cut::Legs || is_leg(p))
}

/// True where a frame (index) of `track` has some value.
fn observed(track: &Track) -> Vec<bool> {
    let np = track.points.len();
    (0..track.len())
        .map(|f| (0..np).any(|p| track.coords[f * np + p][0].is_finite()))
        .collect()
}

/// The case with the cut of `seed` applied, its truth restricted to the frames of A that A
/// observes and whose true time in B falls on a frame B observes; and the cut's description
/// (`"B body 31 frames from 40"`).
pub fn occlude(mut case: SynthCase, seed: u64) -> (SynthCase, String) {
    let len = if (seed / 4).is_multiple_of(2) {
        case.b.len()
    } else {
        case.a.len()
    };
    let (cut, in_b, start, frames) = cut_of(seed, len);
    let view = if in_b { &mut case.b } else { &mut case.a };
    *view = apply(view, cut, start, frames);
    let (oa, ob) = (observed(&case.a), observed(&case.b));
    let index = |t: &Track, f: i64| t.frames.binary_search(&f).ok();
    let keep: Vec<usize> = (0..case.truth.frame_a.len())
        .filter(|&k| {
            let ia = index(&case.a, case.truth.frame_a[k]);
            let tb = case.truth.frame_b[k].round() as i64;
            let ib = index(&case.b, tb);
            ia.is_some_and(|i| oa[i]) && ib.is_some_and(|j| ob[j])
        })
        .collect();
    case.truth = Mapping {
        frame_a: keep.iter().map(|&k| case.truth.frame_a[k]).collect(),
        frame_b: keep.iter().map(|&k| case.truth.frame_b[k]).collect(),
    };
    let what = format!(
        "{} {} {frames} frames from {start}",
        if in_b { "B" } else { "A" },
        cut.name()
    );
    (case, what)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cuts_stay_inside_the_view_and_cover_every_kind() {
        let mut kinds = std::collections::HashSet::new();
        for seed in 0..64 {
            for len in [40, 97, 300] {
                let (cut, _, start, frames) = cut_of(seed, len);
                kinds.insert(cut);
                assert!(frames >= 1 && start + frames <= len, "{seed} {len}: {start}+{frames}");
                assert!(frames as f64 <= OCCLUSION_MAX_FRACTION * len as f64 + 1.0);
                if len == 300 {
                    assert!((OCCLUSION_FRAMES.0..=OCCLUSION_FRAMES.1).contains(&frames));
                }
            }
        }
        assert_eq!(kinds.len(), 4);
    }
}
