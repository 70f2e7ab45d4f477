//! # viewsync-lab
//!
//! The laboratory (`publish = false`): everything that measures viewsync against known truth,
//! kept out of the product so that the pipelines never depend on the test generator.
//!
//! * [`score`]: accuracy of a path or mapping against ground truth (`viewsync score`), Kendall's τ;
//! * [`eval`]: methods × noise × seeds tables on the generated suites (`viewsync eval`);
//! * [`mod@bench`]: kernels timed beside their naive references (`viewsync bench`);
//! * [`video_eval`]: the video pipeline end to end (render, track, align, score);
//! * [`real_eval`]: the real-footage suite (four synchronous cameras, cuts, 50 fps);
//! * [`time_eval`]: cameras at variable frame rates or dropping frames, aligned in time;
//! * [`sync_eval`], [`coach_eval`], [`recognize_eval`]: the `--evaluate` modes of `sync`,
//!   `coach` and `recognize`;
//! * [`error`]: the typed [`LabError`].
//!
//! ```no_run
//! use viewsync_lab::eval::{run, summarize, table, EvalConfig, Suite};
//! use viewsync_pipeline::Par;
//! use viewsync_synth::NoiseUnits;
//! let cfg = EvalConfig {
//!     suites: vec![Suite::Curve],
//!     noises: vec![1.0],
//!     noise_units: NoiseUnits::Pixels,
//!     seeds: 3,
//!     methods: vec!["epipolar".into(), "rank".into()],
//!     motions_dir: "data/motions".into(),
//!     exact_anchors: false,
//!     coordinates: (1.0, 0.0),
//! };
//! let results = run(&cfg, Par::rayon(0), &|_, _| {}).unwrap();
//! println!("{}", table(&summarize(&cfg, &results), cfg.noise_units));
//! ```
#![deny(missing_docs)]
// Index loops over several parallel arrays read better than zipped iterators in numeric code.
#![allow(clippy::needless_range_loop)]

pub mod bench;
pub mod coach_eval;
pub mod error;
pub mod eval;
pub mod occlusion;
pub mod people_eval;
pub mod people_real;
pub mod real_eval;
pub mod recognize_eval;
pub mod score;
pub mod sync_eval;
pub mod time_eval;
pub mod video_eval;

pub use error::LabError;
