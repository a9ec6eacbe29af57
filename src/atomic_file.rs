//! Writing an artifact so that its target name only ever holds a complete file.
//!
//! Why it exists: outputs are consumed by Make, which trusts a target's existence and timestamp.
//! A run that is killed, panics or fails half-way must not leave half a grid, frame or mesh under
//! the target name. [`AtomicFile`] writes into a temporary file in the same directory (so the
//! final `rename` is atomic on POSIX file systems), and only [`AtomicFile::commit`] renames it
//! into place; dropping it uncommitted removes the temporary file.
//!
//! `-` as a path means standard output (for shell pipes); it is written directly.

use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// True when `path` is the conventional `-` for standard input or output.
pub fn is_stdio(path: &Path) -> bool {
    path.as_os_str() == "-"
}

enum Sink {
    File {
        writer: BufWriter<File>,
        temporary: PathBuf,
        target: PathBuf,
    },
    Stdout(BufWriter<io::Stdout>),
    Done,
}

/// A file being written under a temporary name, renamed into place by [`AtomicFile::commit`].
pub struct AtomicFile {
    sink: Sink,
}

impl AtomicFile {
    /// Starts writing `target` (or standard output for `-`). The parent directory must exist.
    pub fn create(target: impl AsRef<Path>) -> io::Result<Self> {
        let target = target.as_ref();
        if is_stdio(target) {
            return Ok(AtomicFile {
                sink: Sink::Stdout(BufWriter::with_capacity(1 << 20, io::stdout())),
            });
        }
        let name = target
            .file_name()
            .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "not a file name"))?;
        let mut temporary_name = std::ffi::OsString::from(".");
        temporary_name.push(name);
        temporary_name.push(format!(".{}.tmp", std::process::id()));
        let temporary = target.with_file_name(temporary_name);
        let file = File::create(&temporary)?;
        Ok(AtomicFile {
            sink: Sink::File {
                writer: BufWriter::with_capacity(1 << 20, file),
                temporary,
                target: target.to_path_buf(),
            },
        })
    }

    /// Flushes, syncs and renames the temporary file onto the target.
    pub fn commit(mut self) -> io::Result<()> {
        match std::mem::replace(&mut self.sink, Sink::Done) {
            Sink::File {
                writer,
                temporary,
                target,
            } => {
                let result = (|| {
                    let file = writer.into_inner().map_err(|e| e.into_error())?;
                    file.sync_all()?;
                    fs::rename(&temporary, &target)
                })();
                if result.is_err() {
                    let _ = fs::remove_file(&temporary);
                }
                result
            }
            Sink::Stdout(mut writer) => writer.flush(),
            Sink::Done => Ok(()),
        }
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match &mut self.sink {
            Sink::File { writer, .. } => writer.write(buf),
            Sink::Stdout(writer) => writer.write(buf),
            Sink::Done => Err(io::Error::other("file already committed")),
        }
    }
    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        match &mut self.sink {
            Sink::File { writer, .. } => writer.write_all(buf),
            Sink::Stdout(writer) => writer.write_all(buf),
            Sink::Done => Err(io::Error::other("file already committed")),
        }
    }
    fn flush(&mut self) -> io::Result<()> {
        match &mut self.sink {
            Sink::File { writer, .. } => writer.flush(),
            Sink::Stdout(writer) => writer.flush(),
            Sink::Done => Ok(()),
        }
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if let Sink::File { temporary, .. } = &self.sink {
            let _ = fs::remove_file(temporary);
        }
    }
}

/// Writes a whole artifact atomically: `write` fills it, and it is renamed into place only if
/// `write` succeeds.
pub fn write_atomically<E: From<io::Error>>(
    target: impl AsRef<Path>,
    write: impl FnOnce(&mut AtomicFile) -> Result<(), E>,
) -> Result<(), E> {
    let mut file = AtomicFile::create(target)?;
    write(&mut file)?;
    file.commit()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uncommitted_file_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("grid.bin");
        {
            let mut file = AtomicFile::create(&target).unwrap();
            file.write_all(b"half").unwrap();
        }
        assert!(!target.exists());
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn committed_file_appears_whole() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("grid.bin");
        let result: Result<(), io::Error> =
            write_atomically(&target, |file| file.write_all(b"whole"));
        result.unwrap();
        assert_eq!(fs::read(&target).unwrap(), b"whole");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
