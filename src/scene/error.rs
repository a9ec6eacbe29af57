//! The scene's one error type: every message is one line naming the file, the line when known,
//! the full dotted key (`physics.viscosity`, `fluid[1].max`) and what was expected.

use std::fmt;
use std::path::PathBuf;

use crate::cli::{Classify, ExitKind};

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The scene file could not be read.
    #[error("reading {}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A syntax error, an unknown key, a wrong type or a value out of range.
    #[error("{}", Located { file, line: *line, key: key.as_deref(), message })]
    Invalid {
        file: PathBuf,
        /// 1-based line of the offending key, when it is in the file.
        line: Option<usize>,
        /// Full dotted key, when the problem has one.
        key: Option<String>,
        message: String,
    },
    /// Scene JSON (from a frame's metadata) that does not describe a scene.
    #[error("scene JSON is not a floodsph scene")]
    Json(#[source] serde_json::Error),
}

impl SceneError {
    /// The dotted key the error is about, if any.
    pub fn key(&self) -> Option<&str> {
        match self {
            SceneError::Invalid { key, .. } => key.as_deref(),
            _ => None,
        }
    }
}

struct Located<'a> {
    file: &'a PathBuf,
    line: Option<usize>,
    key: Option<&'a str>,
    message: &'a str,
}

impl fmt::Display for Located<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if let Some(key) = self.key {
            write!(f, ": {key}")?;
        }
        // toml's messages may span lines (the parser's excerpt); the contract is one line.
        let message = self
            .message
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ");
        write!(f, ": {message}")
    }
}

impl Classify for SceneError {
    fn exit_kind(&self) -> ExitKind {
        match self {
            SceneError::Read { source, .. } => source.exit_kind(),
            SceneError::Invalid { .. } | SceneError::Json(_) => ExitKind::BadInput,
        }
    }
}
