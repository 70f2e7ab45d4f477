//! The one-line summary and the alignment report of a result.
use super::AlignOutput;

impl AlignOutput {
    /// The one-line summary printed by `viewsync align`.
    pub fn summary(&self) -> String {
        let al = &self.alignment;
        let mean = al.costs.iter().sum::<f64>() / al.costs.len().max(1) as f64;
        let mut s = format!(
            "method={} frames_a={} frames_b={} points={} path_length={} total_cost={:.6e} mean_step_cost={:.6e}",
            self.options.label(),
            self.shape.0,
            self.shape.1,
            self.points.len(),
            al.path.len(),
            al.total,
            mean
        );
        if let Some(w) = self.linear {
            s.push_str(&format!(" slope={:.4} offset={:.2}", w.a, w.b));
        }
        if let Some(e) = &self.excerpt {
            let (which, other) = if e.b_in_a { ("B", "A") } else { ("A", "B") };
            s.push_str(&format!(
                " excerpt={which} starts_at_{other}_frame={:.2} ends_at_{other}_frame={:.2}",
                e.start, e.end
            ));
        }
        if let Some(t) = self.geometry.as_ref().and_then(|g| g.time.as_ref()) {
            let (o, r) = self.line.unwrap_or((f64::NAN, f64::NAN));
            let secs = self.seconds.map_or(String::new(), |(os, rs)| {
                format!(" offset_seconds={os:.4} rate_seconds={rs:.6}")
            });
            s.push_str(&format!(
                " time={} offset={o:.3} rate={r:.5}{secs} overlap_a={}..{} overlap_b={}..{} frames_repaired={}",
                t.model.name(),
                self.overlap.0 .0,
                self.overlap.0 .1,
                self.overlap.1 .0,
                self.overlap.1 .1,
                self.geometry.as_ref().map_or(0, |g| g.repaired)
            ));
        }
        let unseen = |runs: &[(i64, i64)]| runs.iter().map(|(f0, f1)| f1 - f0 + 1).sum::<i64>();
        let [ua, ub] = [unseen(&self.unobserved[0]), unseen(&self.unobserved[1])];
        if ua + ub > 0 {
            // Said only when there are some: their timing is the time model's, not observed.
            s.push_str(&format!(" frames_unobserved_a={ua} frames_unobserved_b={ub}"));
        }
        if let Some(g) = &self.geometry {
            let f: Vec<String> = g.f.transpose().iter().map(|v| format!("{v:.6e}")).collect();
            s.push_str(&format!(
                " inlier_ratio={:.3} noise_scale_px={:.3} iterations={} confidence={:.3} F=[{}]",
                g.inlier_ratio,
                g.scale_px,
                g.iterations,
                g.confidence,
                f.join(",")
            ));
            if g.coarse_levels > 0 {
                // Long inputs: said, since the path then comes from a pyramid.
                s.push_str(&format!(" coarse_to_fine_levels={}", g.coarse_levels));
            }
        }
        s
    }
}

/// The alignment report (`FORMATS.md`, "Alignment report"): what a script needs without
/// parsing the summary. Every field is present; `None` is written as `null`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct AlignReport {
    /// The method's label.
    pub method: String,
    /// `"affine"` or `"warp"`: what was used.
    pub time_model: String,
    /// Why that time model (auto's evidence), when one was chosen.
    pub time_model_reason: Option<String>,
    /// `frame_b = offset_frames + rate · frame_a` (the affine fit, or the least-squares line
    /// through a warp's mapping).
    pub offset_frames: Option<f64>,
    /// See `offset_frames`.
    pub rate: Option<f64>,
    /// B's clock, seconds, at the instant A's reads 0, where both tracks have frame times or
    /// frame rates: `time_b = offset_seconds + rate_seconds · time_a`.
    pub offset_seconds: Option<f64>,
    /// B's seconds per second of A (`rate` times A's frame rate over B's; 1 up to a clock drift).
    pub rate_seconds: Option<f64>,
    /// Standard error of the affine offset, frames.
    pub offset_se_frames: Option<f64>,
    /// First and last frame of A inside the overlap.
    pub overlap_a: [i64; 2],
    /// First and last frame of B inside the overlap.
    pub overlap_b: [i64; 2],
    /// Confidence in 0..1.
    pub confidence: Option<f64>,
    /// F with `x_bᵀ F x_a = 0` in the tracks' coordinates (pixels for tracks in pixels),
    /// row-major.
    pub fundamental_matrix: Option<[[f64; 3]; 3]>,
    /// Fraction of point pairs within 3 noise scales of their epipolar lines.
    pub inlier_ratio: Option<f64>,
    /// The residual noise scale in the tracks' units (px for tracks in pixels).
    pub noise_px: Option<f64>,
    /// Frames where left/right label swaps were undone.
    pub frames_repaired: usize,
    /// Why the result may be untrustworthy.
    pub warnings: Vec<String>,
    /// Levels of halved tracks the first path came from (0: the whole grid was aligned).
    pub coarse_to_fine_levels: usize,
    /// A's frame rate (frames per second), where known (a video's, or given).
    pub fps_a: Option<f64>,
    /// B's frame rate, where known. With both known, `rate` is timed from their ratio.
    pub fps_b: Option<f64>,
    /// Per view (`a`, `b`), the runs of frames `[first, last]` inside the aligned span where
    /// no point used was observed.
    pub frames_unobserved: FramesUnobserved,
}

/// Per view, runs of frames `[first, last]` that were not observed (see
/// [`AlignReport::frames_unobserved`]).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct FramesUnobserved {
    /// A's runs.
    pub a: Vec<[i64; 2]>,
    /// B's runs.
    pub b: Vec<[i64; 2]>,
}

impl AlignOutput {
    /// The report.
    pub fn report(&self) -> AlignReport {
        let g = self.geometry.as_ref();
        let t = g.and_then(|g| g.time.as_ref());
        let finite = |v: f64| v.is_finite().then_some(v);
        AlignReport {
            method: self.options.label(),
            time_model: self.time_model().name().to_string(),
            time_model_reason: t.map(|t| t.choice.to_string()),
            offset_frames: self.line.map(|l| l.0).and_then(finite),
            rate: self.line.map(|l| l.1).and_then(finite),
            offset_seconds: self.seconds.map(|l| l.0).and_then(finite),
            rate_seconds: self.seconds.map(|l| l.1).and_then(finite),
            offset_se_frames: t.map(|t| t.offset_se).and_then(finite),
            overlap_a: [self.overlap.0 .0, self.overlap.0 .1],
            overlap_b: [self.overlap.1 .0, self.overlap.1 .1],
            confidence: g.map(|g| g.confidence),
            fundamental_matrix: g.map(|g| {
                // Ours is ãᵀ F b̃ = 0; the report's is x_bᵀ F x_a = 0: the transpose.
                let f = g.f.transpose();
                [
                    [f[(0, 0)], f[(0, 1)], f[(0, 2)]],
                    [f[(1, 0)], f[(1, 1)], f[(1, 2)]],
                    [f[(2, 0)], f[(2, 1)], f[(2, 2)]],
                ]
            }),
            inlier_ratio: g.map(|g| g.inlier_ratio),
            noise_px: g.map(|g| g.scale_px),
            frames_repaired: g.map_or(0, |g| g.repaired),
            warnings: self.warnings().iter().map(ToString::to_string).collect(),
            coarse_to_fine_levels: g.map_or(0, |g| g.coarse_levels),
            fps_a: self.fps[0],
            fps_b: self.fps[1],
            frames_unobserved: FramesUnobserved {
                a: self.unobserved[0].iter().map(|&(f0, f1)| [f0, f1]).collect(),
                b: self.unobserved[1].iter().map(|&(f0, f1)| [f0, f1]).collect(),
            },
        }
    }
}
