//! The geometry search: cross-entropy over anchor offsets, scored by the alignment's own energy.
#[allow(unused_imports)]
use super::*;

/// Starting spread of the search, in units of the measured tracker noise: anchors are taken to
/// be about as noisy as the tracks, and the search should reach a little beyond.
pub(crate) const SEARCH_SIGMA_SCALES: f64 = 1.5;

/// A small deterministic generator (SplitMix64) for the search: the core has no `rand`
/// dependency, and results must be reproducible.
pub(super) struct SplitMix(u64);

impl SplitMix {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    /// Standard normal (Box–Muller).
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// The joint objective of a geometry: the best DTW total under the truncated Sampson cost
/// (with the temporal prior) plus the anchors' truncated squared Sampson distances — the
/// trajectory and the anchors both measure F.
pub(super) fn joint_objective(
    a: &Sequence,
    b: &Sequence,
    anchors: &[([f64; 2], [f64; 2])],
    f: &Matrix3<f64>,
    dopts: &DtwOptions,
    tau: f64,
    par: Par,
) -> Result<(f64, Alignment), CoreError> {
    let al = dtw(&SegmentEpipolar::new(a, b, f, tau)?, dopts, par)?;
    let t2 = tau * tau;
    let an: f64 = anchors.iter().map(|&(p, q)| sampson(f, p, q).powi(2).min(t2)).sum();
    Ok((al.total + an, al))
}

/// Rounds of the cross-entropy search.
pub(crate) const SEARCH_ROUNDS: usize = 20;
/// Hypotheses per round.
pub(crate) const SEARCH_POPULATION: usize = 48;
/// Hypotheses kept to refit the sampling distribution each round.
pub const SEARCH_ELITE: usize = 8;

/// Searches F near the anchors' estimate by the cross-entropy method over anchor positions:
/// each hypothesis is the eight-point F of the anchors moved by Gaussian noise (per-coordinate
/// mean and spread), the best [`SEARCH_ELITE`] of each round by `joint_objective` refit the
/// distribution. Starting spread `sigma0` (px) should be about the anchors' noise. With one point
/// per frame this is what moves F towards the trajectory's evidence: alternating path and fit
/// stalls there, since each path is chosen to fit the current F; a population copes with the
/// many local minima of the objective where a single local search does not.
// The arguments are the problem (sequences, anchors, start) and the objective's settings; a
// struct for them would be used once.
#[allow(clippy::too_many_arguments)]
pub fn search_geometry(
    a: &Sequence,
    b: &Sequence,
    anchors: &[([f64; 2], [f64; 2])],
    f0: Matrix3<f64>,
    dopts: &DtwOptions,
    tau: f64,
    sigma0: f64,
    model: CameraModel,
    par: Par,
) -> Result<Matrix3<f64>, CoreError> {
    let ones = vec![1.0; anchors.len()];
    let k = anchors.len();
    let flat: Vec<f64> = anchors.iter().flat_map(|&(p, q)| [p[0], p[1], q[0], q[1]]).collect();
    let start = (joint_objective(a, b, anchors, &f0, dopts, tau, par)?.0, f0);
    let settings = CrossEntropy {
        rounds: SEARCH_ROUNDS,
        population: SEARCH_POPULATION,
        elite: SEARCH_ELITE,
        spread: sigma0,
        seed: 0x5EED_F00D,
    };
    settings.minimise(flat, start, |v| {
        let moved: Vec<Pair> = (0..k)
            .map(|i| ([v[4 * i], v[4 * i + 1]], [v[4 * i + 2], v[4 * i + 3]]))
            .collect();
        let f = model.fit(&moved, &ones);
        Ok((joint_objective(a, b, anchors, &f, dopts, tau, par)?.0, f))
    })
}

/// The cross-entropy method both geometry searches use: each round samples `population`
/// hypotheses from independent Gaussians (per-coordinate mean and spread), and the best `elite`
/// refit them; the best hypothesis over all rounds, the start included, wins.
pub(super) struct CrossEntropy {
    pub(super) rounds: usize,
    pub(super) population: usize,
    pub(super) elite: usize,
    /// Starting spread of every coordinate.
    pub(super) spread: f64,
    pub(super) seed: u64,
}

impl CrossEntropy {
    /// Minimises `eval` (a vector to its objective and geometry) from `mean`; `start` is the
    /// incumbent.
    pub(super) fn minimise(
        &self,
        mut mean: Vec<f64>,
        start: (f64, Matrix3<f64>),
        mut eval: impl FnMut(&[f64]) -> Result<(f64, Matrix3<f64>), CoreError>,
    ) -> Result<Matrix3<f64>, CoreError> {
        let mut rng = SplitMix(self.seed);
        let mut spread = vec![self.spread; mean.len()];
        let mut best = start;
        for _ in 0..self.rounds {
            let mut pop: Vec<(f64, Vec<f64>, Matrix3<f64>)> = Vec::with_capacity(self.population);
            for _ in 0..self.population {
                let v: Vec<f64> = mean.iter().zip(&spread).map(|(m, s)| m + s * rng.normal()).collect();
                let (j, f) = eval(&v)?;
                pop.push((j, v, f));
            }
            pop.sort_by(|x, y| x.0.total_cmp(&y.0));
            if pop.first().is_some_and(|p| p.0 < best.0) {
                best = (pop[0].0, pop[0].2);
            }
            let elite = &pop[..self.elite.min(pop.len())];
            if elite.is_empty() {
                break;
            }
            for d in 0..mean.len() {
                let mu = elite.iter().map(|e| e.1[d]).sum::<f64>() / elite.len() as f64;
                let var = elite.iter().map(|e| (e.1[d] - mu).powi(2)).sum::<f64>() / elite.len() as f64;
                mean[d] = mu;
                // A floor keeps the search alive; 5% of the start is below any useful resolution.
                spread[d] = var.sqrt().max(0.05 * self.spread);
            }
        }
        Ok(best.1)
    }
}
