//! Plumbing shared by the four binaries: documented exit codes, the one-line error chain, and the
//! context that a binary adds at a file boundary.
//!
//! Why it exists: every binary must fail the same way: `error: reading city.obj: line 12: expected
//! 3 vertex indices` on one line of stderr and exit code 2 for bad input or usage, 1 for a runtime
//! failure. Library errors are `thiserror` enums that say what went wrong; a binary says *where*
//! (which file, which stage) by wrapping them with [`Context`].
//!
//! Convention for library errors: a `Display` message never repeats its `#[source]`; the chain
//! printer here joins the messages of the whole `source()` chain with `": "`.
//!
//! Exit codes (the same for every binary, see README "Exit codes"):
//! - 0: success.
//! - 1: runtime failure (I/O error while writing, the simulation blew up, ...).
//! - 2: bad input or usage (malformed or missing input file, stale artifact, bad option).
//!   clap's own usage errors also exit with 2.

use std::error::Error;
use std::fmt::{self, Display};
use std::path::Path;
use std::process::ExitCode;

/// How a failure is reported to the shell.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum ExitKind {
    /// Exit code 2: the input, the options or an artifact is wrong; fix it and run again.
    BadInput,
    /// Exit code 1: the input was fine but the run failed (I/O, numerical blow-up, ...).
    Runtime,
}

impl ExitKind {
    pub fn code(self) -> u8 {
        match self {
            ExitKind::BadInput => 2,
            ExitKind::Runtime => 1,
        }
    }
}

/// Implemented by every library error enum: whether the user can fix it by changing the input.
pub trait Classify {
    fn exit_kind(&self) -> ExitKind;
}

impl Classify for std::io::Error {
    fn exit_kind(&self) -> ExitKind {
        use std::io::ErrorKind::*;
        match self.kind() {
            NotFound | PermissionDenied | InvalidData | InvalidInput | UnexpectedEof => {
                ExitKind::BadInput
            }
            _ => ExitKind::Runtime,
        }
    }
}

/// A failure as a binary reports it: the context it was in and the full message chain.
#[derive(Debug)]
pub struct CliError {
    pub kind: ExitKind,
    message: String,
}

impl CliError {
    /// A bad-input error with a plain message (for checks done in the binary itself).
    pub fn bad_input(message: impl Into<String>) -> Self {
        CliError {
            kind: ExitKind::BadInput,
            message: message.into(),
        }
    }

    /// A runtime error with a plain message.
    pub fn runtime(message: impl Into<String>) -> Self {
        CliError {
            kind: ExitKind::Runtime,
            message: message.into(),
        }
    }

    /// The one-line message, without the `error: ` prefix.
    pub fn message(&self) -> &str {
        &self.message
    }

    fn from_error<E: Error + Classify + ?Sized>(error: &E) -> Self {
        CliError {
            kind: error.exit_kind(),
            message: chain(error),
        }
    }

    fn prefixed(mut self, what: impl Display) -> Self {
        self.message = format!("{what}: {}", self.message);
        self
    }

    /// Prefixed with `{doing} {path}` unless the message already names `path`.
    fn about_file(self, doing: &str, path: &Path) -> Self {
        let name = path.display().to_string();
        if names_path(&self.message, &name) {
            self
        } else {
            self.prefixed(format_args!("{doing} {name}"))
        }
    }
}

/// Whether `message` names the file `path` (or a file in the directory `path`): `path` as a
/// word of its own, at the start or after a space, quote or bracket, and followed by the end,
/// `:` (`city.toml:18: ...`, `frames: no frames in 7..=9`), `/` (`frames/frame_000007.parquet`),
/// a quote, comma or bracket. Not followed by a space, so that a directory named `frames` is not
/// taken for named by "several frames need a directory".
fn names_path(message: &str, path: &str) -> bool {
    !path.is_empty()
        && message.match_indices(path).any(|(at, _)| {
            let before = message[..at].chars().next_back();
            let after = message[at + path.len()..].chars().next();
            before.is_none_or(|c| " `'\"(".contains(c))
                && after.is_none_or(|c| ":/`'\",)".contains(c))
        })
}

impl Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl<E: Error + Classify> From<E> for CliError {
    fn from(error: E) -> Self {
        CliError::from_error(&error)
    }
}

/// Joins the messages of an error and all its sources with `": "`, on one line.
pub fn chain(error: &(impl Error + ?Sized)) -> String {
    let mut message = error.to_string();
    let mut source = error.source();
    while let Some(cause) = source {
        let text = cause.to_string();
        // Tolerate errors (often foreign ones) whose message already embeds their source.
        if !message.ends_with(&text) {
            message.push_str(": ");
            message.push_str(&text);
        }
        source = cause.source();
    }
    message.replace('\n', " ")
}

/// Adds the binary's context (`reading scenes/city/city.obj`) in front of a library error.
///
/// [`Context::file_context`] is for a stage run on one input file (`reading city.toml`,
/// `reconstructing out/frames`): library errors often name the file themselves (a scene error
/// its line, a frames error the directory), and a path must be named once.
pub trait Context<T> {
    fn context(self, what: impl Display) -> Result<T, CliError>;
    fn with_context<D: Display>(self, what: impl FnOnce() -> D) -> Result<T, CliError>;
    /// Prefixes `{doing} {path}: ` unless the message already names `path`.
    fn file_context(self, doing: &str, path: &Path) -> Result<T, CliError>;
}

impl<T, E: Error + Classify> Context<T> for Result<T, E> {
    fn context(self, what: impl Display) -> Result<T, CliError> {
        self.map_err(|e| CliError::from_error(&e).prefixed(what))
    }
    fn with_context<D: Display>(self, what: impl FnOnce() -> D) -> Result<T, CliError> {
        self.map_err(|e| CliError::from_error(&e).prefixed(what()))
    }
    fn file_context(self, doing: &str, path: &Path) -> Result<T, CliError> {
        self.map_err(|e| CliError::from_error(&e).about_file(doing, path))
    }
}

impl<T> Context<T> for Result<T, CliError> {
    fn context(self, what: impl Display) -> Result<T, CliError> {
        self.map_err(|e| e.prefixed(what))
    }
    fn with_context<D: Display>(self, what: impl FnOnce() -> D) -> Result<T, CliError> {
        self.map_err(|e| e.prefixed(what()))
    }
    fn file_context(self, doing: &str, path: &Path) -> Result<T, CliError> {
        self.map_err(|e| e.about_file(doing, path))
    }
}

/// The body of every binary's `main`: runs it, prints a failure as one `error: ...` line on
/// stderr, and maps it to the documented exit code.
pub fn run(body: impl FnOnce() -> Result<(), CliError>) -> ExitCode {
    match body() {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error}");
            ExitCode::from(error.kind.code())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    enum Inner {
        #[error("line {0}: expected 3 vertex indices")]
        Parse(usize),
    }
    impl Classify for Inner {
        fn exit_kind(&self) -> ExitKind {
            ExitKind::BadInput
        }
    }

    #[derive(Debug, thiserror::Error)]
    enum Outer {
        #[error("loading mesh")]
        Mesh(#[source] Inner),
    }
    impl Classify for Outer {
        fn exit_kind(&self) -> ExitKind {
            match self {
                Outer::Mesh(inner) => inner.exit_kind(),
            }
        }
    }

    #[test]
    fn chain_is_one_line_with_context() {
        let result: Result<(), Outer> = Err(Outer::Mesh(Inner::Parse(12)));
        let error = result.context("reading city.obj").unwrap_err();
        assert_eq!(
            error.message(),
            "reading city.obj: loading mesh: line 12: expected 3 vertex indices"
        );
        assert_eq!(error.kind.code(), 2);
    }

    #[test]
    fn a_file_is_named_once() {
        let named = |message: &str, path: &str| {
            let result: Result<(), CliError> = Err(CliError::bad_input(message));
            result
                .file_context("reading", Path::new(path))
                .unwrap_err()
                .message()
                .to_string()
        };
        for (message, path) in [
            ("reading nope.toml: No such file", "nope.toml"),
            ("city.toml:18: physics.viscosty: unknown field", "city.toml"),
            ("out/frames: no frames in 7..=9", "out/frames"),
            ("reading frames/frame_000001.parquet: bad", "frames"),
        ] {
            assert_eq!(named(message, path), message);
        }
        // Not named: a longer path, a word of the message, another file.
        assert_eq!(
            named("out2: bad", "out"),
            "reading out: out2: bad",
            "a path is a whole word"
        );
        assert_eq!(
            named("x.ply: several frames need a directory", "frames"),
            "reading frames: x.ply: several frames need a directory"
        );
    }
}
