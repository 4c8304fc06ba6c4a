//! Recording files written whole or not at all: the bytes go to `NAME.partial.rrd` beside
//! the final name, which appears (by a rename in the same folder) only once the file has its
//! footer and every byte is written (not synced to the device: as `bikeloop`'s other files,
//! it is whole for every process, not across a power cut). A run that breaks off leaves `NAME.partial.rrd`, never a truncated
//! `NAME.rrd`; a write error (a full disk) names the file.
//!
//! The streaming file sink (`file_sink.rs`), the merge of the parts (`merge.rs`) and
//! `bikeloop compare` (`compare.rs`) all finish their files here.

use std::fs::File;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};

/// A recording file that could not be written, naming it: the launcher and the CLI map it to
/// their "own failure" exit code.
#[derive(Debug, thiserror::Error)]
#[error("cannot write the recording {}", path.display())]
pub struct WriteError {
    /// The file being written (the partial name while it is written).
    pub path: PathBuf,
    /// What went wrong.
    #[source]
    pub source: std::io::Error,
}

impl WriteError {
    /// The error `source` while writing `path`.
    pub fn new(path: &Path, source: std::io::Error) -> Self {
        Self {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Where `path` is written until it is whole: `recording.rrd` → `recording.partial.rrd`
/// (another extension, or none: `.partial` appended).
pub fn partial_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let partial = match name.strip_suffix(".rrd") {
        Some(stem) => format!("{stem}.partial.rrd"),
        None => format!("{name}.partial"),
    };
    path.with_file_name(partial)
}

/// A file being written under its partial name.
#[derive(Debug)]
pub struct PartialFile {
    final_path: PathBuf,
    partial_path: PathBuf,
    writer: Option<BufWriter<File>>,
}

impl PartialFile {
    /// Starts `path`'s partial file (a leftover partial file of an earlier attempt is
    /// replaced).
    pub fn create(path: &Path) -> Result<Self, WriteError> {
        let partial_path = partial_path(path);
        let file = File::create(&partial_path).map_err(|e| WriteError::new(&partial_path, e))?;
        Ok(Self {
            final_path: path.to_path_buf(),
            partial_path,
            writer: Some(BufWriter::new(file)),
        })
    }

    /// Writes all of `bytes`.
    pub fn write_all(&mut self, bytes: &[u8]) -> Result<(), WriteError> {
        let writer = self.writer()?;
        writer
            .write_all(bytes)
            .map_err(|e| WriteError::new(&self.partial_path, e))
    }

    /// The buffered writer, for an encoder that writes into it.
    pub fn writer(&mut self) -> Result<&mut BufWriter<File>, WriteError> {
        let path = &self.partial_path;
        self.writer.as_mut().ok_or_else(|| {
            WriteError::new(
                path,
                std::io::Error::other("the file was already finished (internal)"),
            )
        })
    }

    /// Hands the file itself to a writer of its own (then [`Self::commit`] only renames: the
    /// writer flushes and syncs it first).
    pub fn take_file(&mut self) -> std::io::Result<File> {
        match self.writer.take() {
            Some(writer) => writer
                .into_inner()
                .map_err(std::io::IntoInnerError::into_error),
            None => Err(std::io::Error::other(
                "the file was already taken (internal)",
            )),
        }
    }

    /// Flushes the buffer and renames the file to its final name.
    pub fn commit(mut self) -> Result<PathBuf, WriteError> {
        let writer = self.writer.take();
        let partial = self.partial_path.clone();
        let done = writer.map_or(Ok(()), |writer| {
            writer
                .into_inner()
                .map(drop)
                .map_err(std::io::IntoInnerError::into_error)
        });
        done.map_err(|e| WriteError::new(&partial, e))?;
        std::fs::rename(&partial, &self.final_path)
            .map_err(|e| WriteError::new(&self.final_path, e))?;
        Ok(self.final_path.clone())
    }

    /// Gives up: removes the partial file (nothing is left under either name).
    pub fn abandon(mut self) {
        drop(self.writer.take());
        let _ = std::fs::remove_file(&self.partial_path);
    }
}

/// Writes `bytes` to `path` whole or not at all.
pub fn write_whole(path: &Path, bytes: &[u8]) -> Result<PathBuf, WriteError> {
    let mut file = PartialFile::create(path)?;
    match file.write_all(bytes) {
        Ok(()) => file.commit(),
        Err(err) => {
            file.abandon();
            Err(err)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_partial_name_keeps_the_extension_last() {
        assert_eq!(
            partial_path(Path::new("/r/recording.rrd")),
            Path::new("/r/recording.partial.rrd")
        );
        assert_eq!(
            partial_path(Path::new("parts/controller.rrd")),
            Path::new("parts/controller.partial.rrd")
        );
        assert_eq!(
            partial_path(Path::new("out.bin")),
            Path::new("out.bin.partial")
        );
    }

    #[test]
    fn the_final_name_appears_only_once_the_file_is_whole() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("recording.rrd");
        let mut file = PartialFile::create(&path).expect("create");
        file.write_all(b"half").expect("write");
        assert!(!path.exists(), "nothing under the final name while writing");
        assert!(partial_path(&path).is_file());
        file.commit().expect("commit");
        assert_eq!(std::fs::read(&path).expect("read"), b"half");
        assert!(!partial_path(&path).exists());

        let other = dir.path().join("other.rrd");
        let file = PartialFile::create(&other).expect("create");
        file.abandon();
        assert!(!other.exists() && !partial_path(&other).exists());
    }

    /// `/dev/full` fails every write with ENOSPC: the error names the file and the cause.
    #[test]
    fn a_full_disk_is_an_error_naming_the_file() {
        let mut file = PartialFile {
            final_path: PathBuf::from("/dev/null"),
            partial_path: PathBuf::from("/dev/full"),
            writer: Some(BufWriter::new(
                File::options()
                    .write(true)
                    .open("/dev/full")
                    .expect("/dev/full"),
            )),
        };
        file.write_all(&[0; 100]).expect("buffered");
        let err = file.commit().expect_err("ENOSPC");
        let text = format!("{:#}", anyhow::Error::new(err));
        assert!(
            text.contains("/dev/full: No space left on device"),
            "{text}"
        );
    }
}
