//! Library errors in the command line's words: the libraries name options by their field
//! (`stabilize`, `max_gap`, …) and never a flag; this is where they become `--stabilize`,
//! `--max-gap`, `--anchors ANCHORS.csv`.
use viewsync_core::CoreError;
use viewsync_io::IoError;
use viewsync_lab::LabError;
use viewsync_pipeline::Error as PipelineError;
use viewsync_synth::SynthError;
use viewsync_vision::VisionError;

/// The flag that sets a library option.
fn flag(option: &str) -> &'static str {
    match option {
        "accumulate" => "--accumulate",
        "band" => "--band",
        "pyramid" => "--pyramid",
        "prior" => "--prior",
        "min_overlap" => "--min-overlap",
        "subsequence" => "--subsequence",
        "stabilize" => "--stabilize",
        "reference" => "--reference",
        "fps" => "--fps",
        "max_gap" => "--max-gap",
        "focal_scale" => "--telephoto",
        "anchors" => "--anchors-count",
        "noise" => "--noise",
        "excerpt" => "--excerpt",
        "deviation" => "--deviation",
        "glitches" => "--dropout and --outliers",
        "points" => "--points",
        "radius" => "--radius",
        "lost_below" => "--lost-below",
        "point" => "--point",
        "start" => "--start",
        "strip" => "--strip",
        "keyframes" => "--keyframes",
        "videos" => "--video",
        "output" => "-o and --strip",
        "seeds" => "--seeds",
        "views" => "--views",
        "queries" => "--queries",
        "motions" => "--motions",
        "methods" => "--methods",
        "person" => "--person",
        "every" => "--every",
        "min_visibility" => "--min-visibility",
        _ => "an option",
    }
}

/// A pipeline error as the command line says it.
pub fn pipeline_message(e: &PipelineError) -> String {
    pipeline(e)
}

fn pipeline(e: &PipelineError) -> String {
    match e {
        PipelineError::NeedsAnchors { method, min_points: None, .. } => {
            format!("method {method} estimates F from the anchors: give --anchors ANCHORS.csv")
        }
        PipelineError::NeedsAnchors { method, min_points: Some(p), shared } => format!(
            "method {method} needs --anchors ANCHORS.csv, or at least {p} points per frame shared by both tracks (they share {shared})"
        ),
        PipelineError::Core(CoreError::TooFewPoints { needed, shared }) => format!(
            "method epipolar without --anchors needs at least {needed} points per frame shared by both tracks (they share {shared})"
        ),
        PipelineError::Point { option, point, track, problem } => format!("{} {point}: track {track} {problem}", flag(option)),
        PipelineError::Options { option, message } => format!("{} {message}", flag(option)),
        PipelineError::Pair { a, b, source } => format!("{a} vs {b}: {}", pipeline(source)),
        other => other.to_string(),
    }
}

fn vision(e: &VisionError) -> String {
    match e {
        VisionError::Options { option: "output", .. } => {
            "nothing to write: give -o SYNCED.mp4 and/or --strip OUT.png".into()
        }
        VisionError::Options { option: "videos", .. } => "give at least one --video VIDEO:PATH.csv".into(),
        VisionError::Options {
            option: "point",
            message,
        } if message.starts_with("at least") => "give at least one --point NAME=X,Y".into(),
        VisionError::Options { option, message } => format!("{} {message}", flag(option)),
        VisionError::Point { name, source } => format!("--point {name}: {}", vision(source)),
        VisionError::Video { file, source } => format!("{file}: {}", vision(source)),
        VisionError::Pipeline(p) => pipeline(p),
        other => other.to_string(),
    }
}

/// One error (and what it wraps) as the command line says it.
fn one(e: &(dyn std::error::Error + 'static)) -> Option<String> {
    if let Some(p) = e.downcast_ref::<PipelineError>() {
        return Some(pipeline(p));
    }
    if let Some(v) = e.downcast_ref::<VisionError>() {
        return Some(vision(v));
    }
    if let Some(s) = e.downcast_ref::<SynthError>() {
        return Some(match s {
            SynthError::Options { option, message } => format!("{} {message}", flag(option)),
            other => other.to_string(),
        });
    }
    if let Some(l) = e.downcast_ref::<LabError>() {
        return Some(match l {
            LabError::Options { option, message } => format!("{} {message}", flag(option)),
            LabError::Pipeline(p) => pipeline(p),
            LabError::Vision(v) => vision(v),
            LabError::Synth(s) => one(s).unwrap_or_else(|| s.to_string()),
            other => other.to_string(),
        });
    }
    if let Some(IoError::Limit { file, option, message }) = e.downcast_ref::<IoError>() {
        return Some(format!("{file}: {message} ({})", flag(option)));
    }
    None
}

/// The whole error chain on one line: context first, each library error translated once (its
/// own message already says what it wraps).
pub fn render(e: &anyhow::Error) -> String {
    let mut parts = Vec::new();
    for cause in e.chain() {
        if let Some(s) = one(cause) {
            parts.push(s);
            break;
        }
        parts.push(cause.to_string());
        if cause.source().is_some()
            && cause
                .to_string()
                .contains(&cause.source().map(|s| s.to_string()).unwrap_or_default())
        {
            break;
        }
    }
    parts.join(": ").replace('\n', " ")
}

/// True when the error is a pose runtime that is not installed.
pub fn is_pose_runtime_missing(e: &anyhow::Error) -> bool {
    fn missing(v: &VisionError) -> bool {
        match v {
            VisionError::PoseRuntimeMissing(_) => true,
            VisionError::Video { source, .. } => missing(source),
            _ => false,
        }
    }
    e.chain().any(|c| c.downcast_ref::<VisionError>().is_some_and(missing))
}

/// True when the error is a missing program (ffmpeg), whichever library reported it.
pub fn is_tool_missing(e: &anyhow::Error) -> bool {
    let missing = |io: &IoError| matches!(io, IoError::ToolMissing { .. });
    e.chain().any(|c| {
        c.downcast_ref::<IoError>().is_some_and(missing)
            || matches!(c.downcast_ref::<LabError>(), Some(LabError::Io(io)) if missing(io))
            || matches!(c.downcast_ref::<LabError>(), Some(LabError::Vision(VisionError::Io(io))) if missing(io))
            || matches!(c.downcast_ref::<VisionError>(), Some(VisionError::Io(io)) if missing(io))
    })
}
