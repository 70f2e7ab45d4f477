//! Errors that name the file and line.
use std::fmt;
use std::path::PathBuf;
use thiserror::Error;

/// An input or output error, with its place.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum IoError {
    /// Malformed content.
    #[error("{}", Place(.file, *.line, .message))]
    Format {
        /// The file.
        file: String,
        /// The 1-based line, when the problem has one.
        line: Option<u64>,
        /// What is wrong.
        message: String,
    },
    /// Content beyond a reading limit (named by its option: `max_gap`, …): a front end can
    /// say which setting would accept it.
    #[error("{file}: {}", one_line(.message))]
    Limit {
        /// The file.
        file: String,
        /// The option that sets the limit.
        option: &'static str,
        /// What is wrong.
        message: String,
    },
    /// A program the file needs (ffmpeg, ffprobe) cannot be run.
    #[error(
        "{file}: cannot run '{program}': is ffmpeg installed? (Debian: apt-get install ffmpeg, or `bash scripts/setup.sh ffmpeg`); a folder of PNG/JPEG frames works without it"
    )]
    ToolMissing {
        /// The file being read or written.
        file: String,
        /// The program.
        program: String,
    },
    /// The file could not be read or written.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The system error.
        source: std::io::Error,
    },
}

struct Place<'a>(&'a str, Option<u64>, &'a str);

impl fmt::Display for Place<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // One line whatever the file held: a quoted field may carry line breaks into the
        // message (found by the fuzz tests), and are shown escaped.
        let message = one_line(self.2);
        match self.1 {
            Some(l) => write!(f, "{}:{}: {message}", self.0, l),
            None => write!(f, "{}: {message}", self.0),
        }
    }
}

/// `text` with its line breaks escaped and cut to [`MAX_MESSAGE_CHARS`] characters.
fn one_line(text: &str) -> String {
    let flat = text.replace('\n', "\\n").replace('\r', "\\r");
    if flat.chars().count() <= MAX_MESSAGE_CHARS {
        flat
    } else {
        let head: String = flat.chars().take(MAX_MESSAGE_CHARS).collect();
        format!("{head}… (cut)")
    }
}

/// The longest format message: whatever a file echoes into it stays readable.
pub const MAX_MESSAGE_CHARS: usize = 400;

impl IoError {
    /// A format error at a line.
    pub fn at(file: &str, line: Option<u64>, message: impl Into<String>) -> Self {
        Self::Format {
            file: file.to_string(),
            line,
            message: message.into(),
        }
    }

    /// A format error about the whole file.
    pub fn file(file: &str, message: impl Into<String>) -> Self {
        Self::at(file, None, message)
    }

    /// Content beyond the limit set by `option`.
    pub fn limit(file: &str, option: &'static str, message: impl Into<String>) -> Self {
        Self::Limit {
            file: file.to_string(),
            option,
            message: message.into(),
        }
    }

    /// A system error on a path.
    pub fn io(file: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            file: file.into().display().to_string(),
            source,
        }
    }
}

/// Maps a csv crate error to one with our file name and line.
pub(crate) fn csv_error(file: &str, e: csv::Error) -> IoError {
    let line = e.position().map(|p| p.line());
    let message = match e.kind() {
        csv::ErrorKind::UnequalLengths { expected_len, len, .. } => {
            format!("expected {expected_len} fields, found {len}")
        }
        csv::ErrorKind::Utf8 { .. } => "not valid UTF-8".to_string(),
        csv::ErrorKind::Io(err) => return IoError::io(file, std::io::Error::new(err.kind(), err.to_string())),
        _ => e.to_string(),
    };
    IoError::at(file, line, message)
}
