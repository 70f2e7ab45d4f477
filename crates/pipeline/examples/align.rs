//! Two real cameras of one take aligned with the default method (run from the repository root):
//!
//! ```text
//! cargo run --release -p viewsync-pipeline --example align
//! ```
use std::error::Error;
use std::path::Path;
use viewsync_io::track::{load_track, TrackOptions};
use viewsync_pipeline::{AlignOptions, Aligner};

fn main() -> Result<(), Box<dyn Error>> {
    let dir = Path::new("data/real/pose2sim_demo/keypoints");
    // MediaPipe keypoints of two of the demo's 60 fps cameras (synchronous: the offset is 0).
    let a = load_track(&dir.join("cam01.csv"), &TrackOptions::default())?
        .track
        .with_fps(60.0)?;
    let b = load_track(&dir.join("cam02.csv"), &TrackOptions::default())?
        .track
        .with_fps(60.0)?;
    // The default method: epipolar, the time model chosen by the evidence, no anchors needed.
    let out = Aligner::new(AlignOptions::default()).align(&a, &b, None)?;
    println!("{}", out.summary());
    let report = out.report();
    println!(
        "time model {:?}, offset {:?} frames, rate {:?}, confidence {:?}",
        report.time_model, report.offset_frames, report.rate, report.confidence
    );
    // The path in the tracks' frame numbers, and B's sub-frame time for each frame of A.
    let first = &out.rows[0];
    println!(
        "path starts at ({}, {}), {} steps",
        first.frame_a,
        first.frame_b,
        out.rows.len()
    );
    Ok(())
}
