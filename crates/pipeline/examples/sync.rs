//! Four real cameras of one take on one timeline (run from the repository root):
//!
//! ```text
//! cargo run --release -p viewsync-pipeline --example sync
//! ```
use std::collections::HashMap;
use std::error::Error;
use std::path::Path;
use viewsync_io::track::{load_track, TrackOptions};
use viewsync_pipeline::sync::sync;
use viewsync_pipeline::{AlignOptions, Aligner, Par, Silent};

fn main() -> Result<(), Box<dyn Error>> {
    let dir = Path::new("data/real/pose2sim_demo/keypoints");
    let mut tracks = Vec::new();
    for k in 1..=4 {
        let name = format!("cam0{k}");
        let t = load_track(&dir.join(format!("{name}.csv")), &TrackOptions::default())?.track;
        tracks.push((name, t.with_fps(60.0)?));
    }
    // Every pair in parallel on every core (Par::rayon(0)); no anchors; no progress shown.
    let aligner = Aligner::builder()
        .options(AlignOptions::default())
        .par(Par::rayon(0))
        .build()?;
    let r = sync(&tracks, 0, &HashMap::new(), &aligner, &Silent)?;
    println!(
        "{} pairs, median triple consistency {:.3} frames",
        r.pairs.len(),
        r.median_consistency()
    );
    if let Some(o) = &r.offsets {
        for (name, s) in r.names.iter().zip(&o.sequences) {
            println!("{name}: offset {:+.2} frames, rate {:.4}", s.offset, s.rate);
        }
    }
    Ok(())
}
