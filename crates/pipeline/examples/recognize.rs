//! An action recognised by view-invariant matching against a small library of motion-capture
//! clips filmed by virtual cameras (run from the repository root):
//!
//! ```text
//! cargo run --release -p viewsync-pipeline --example recognize
//! ```
use std::error::Error;
use viewsync_pipeline::recognize::{rank, recognition_options, Entry};
use viewsync_pipeline::{Aligner, Silent};
use viewsync_synth::{synthesize, Source, SynthOptions};

fn main() -> Result<(), Box<dyn Error>> {
    let motions = std::path::Path::new("data/motions");
    // Each clip filmed from one viewpoint for the library, and from another for the queries.
    let view = |clip: &str, seed: u64| -> Result<viewsync_types::Track, Box<dyn Error>> {
        let motion = viewsync_io::motion::load_motion(&motions.join(format!("{clip}.csv")))?;
        let source = Source::Motion {
            motion,
            points: Vec::new(),
        };
        // Seeds place the cameras: view A of two seeds is two viewpoints of the clip.
        Ok(synthesize(&SynthOptions::new(source, seed, 1.0))?.a)
    };
    let clips = ["dance_a", "cartwheel", "getup_faceup"];
    let mut library = Vec::new();
    for clip in clips {
        library.push(Entry {
            label: clip.to_string(),
            name: format!("{clip} (seed 1)"),
            track: view(clip, 1)?,
        });
    }
    // Recognition's defaults: a free warp and DTW's path (the performances differ in tempo).
    let aligner = Aligner::new(recognition_options());
    for clip in clips {
        let query = view(clip, 7)?;
        let ranking = rank(&query, &library, &aligner, &Silent)?;
        let (best, distance) = ranking.ranked[0];
        println!("{clip}: recognised as {} (distance {distance:.4})", library[best].label);
    }
    Ok(())
}
