//! [`FileSink`]: the recording stream's file, whose write errors are errors of the run.
//!
//! The SDK's own file sink writes on a thread of its own and, when a write fails (a full
//! disk), only logs it and stops: the next flush then reports "file-writer thread shut down
//! prematurely" and the footer is silently missing. This sink encodes each message where
//! the stream hands it over, keeps the first write error with the file's name, and returns
//! it from every flush after it, so the recorder's next flush fails the run naming the file
//! and the reason. [`FileHandle::finish`] writes the footer and, for a run's recording,
//! renames `NAME.partial.rrd` to `NAME.rrd` (`whole_file.rs`); a part file is written in
//! place (the merge reads what it holds, also when its node was killed).

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use rerun::external::re_log_encoding::Encoder;
use rerun::log::LogMsg;
use rerun::sink::{LogSink, SinkFlushError};

use super::whole_file::{PartialFile, WriteError};

/// How the file gets its final name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Naming {
    /// Written as `NAME.partial.rrd`, renamed to its name once whole.
    WholeOrAbsent,
    /// Written under its name (a part file of a multi-process run).
    InPlace,
}

/// The file behind a recording stream.
pub struct FileSink {
    writer: Arc<Mutex<Writer>>,
}

/// The recorder's hold on the same file, to finish it.
pub struct FileHandle {
    writer: Arc<Mutex<Writer>>,
}

struct Writer {
    /// Where the bytes go.
    path: PathBuf,
    /// `Some` until finished.
    encoder: Option<Encoder<Guarded>>,
    /// The partial file to commit when whole (`None`: in place).
    partial: Option<PartialFile>,
    /// The first write error.
    error: Option<String>,
}

/// The file under the encoder: after its first write error it takes (and drops) every
/// byte, so that the encoder's own clean-up does not fail a second time; the first error is
/// the one that counts.
struct Guarded {
    file: BufWriter<File>,
    failed: bool,
}

impl std::io::Write for Guarded {
    fn write(&mut self, bytes: &[u8]) -> std::io::Result<usize> {
        if self.failed {
            return Ok(bytes.len());
        }
        self.file.write(bytes).inspect_err(|_| self.failed = true)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        if self.failed {
            return Ok(());
        }
        self.file.flush().inspect_err(|_| self.failed = true)
    }
}

/// Opens the file for `path`: the sink for the stream and the handle for the recorder.
pub fn create(path: &Path, naming: Naming) -> Result<(FileSink, FileHandle), WriteError> {
    let (written, partial, file) = match naming {
        Naming::WholeOrAbsent => {
            let mut partial = PartialFile::create(path)?;
            let written = super::whole_file::partial_path(path);
            let file = partial
                .take_file()
                .map_err(|e| WriteError::new(&written, e))?;
            (written, Some(partial), file)
        }
        Naming::InPlace => {
            let file = File::create(path).map_err(|e| WriteError::new(path, e))?;
            (path.to_path_buf(), None, file)
        }
    };
    over(file, written, partial)
}

/// The sink and handle writing to `file`, which is `written` on disk.
fn over(
    file: File,
    written: PathBuf,
    partial: Option<PartialFile>,
) -> Result<(FileSink, FileHandle), WriteError> {
    let encoder = Encoder::new_eager(
        rerun::external::re_build_info::CrateVersion::LOCAL,
        rerun::external::re_log_encoding::EncodingOptions::PROTOBUF_COMPRESSED,
        Guarded {
            file: BufWriter::new(file),
            failed: false,
        },
    )
    .map_err(|e| WriteError::new(&written, std::io::Error::other(e)))?;
    let writer = Arc::new(Mutex::new(Writer {
        path: written,
        encoder: Some(encoder),
        partial,
        error: None,
    }));
    Ok((
        FileSink {
            writer: Arc::clone(&writer),
        },
        FileHandle { writer },
    ))
}

fn lock(writer: &Mutex<Writer>) -> MutexGuard<'_, Writer> {
    writer
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl Writer {
    /// Runs `step` on the encoder unless an earlier step failed; keeps the first error.
    fn try_step(&mut self, step: impl FnOnce(&mut Encoder<Guarded>) -> Result<(), String>) {
        if self.error.is_some() {
            return;
        }
        let result = match self.encoder.as_mut() {
            Some(encoder) => step(encoder),
            None => Err("written after the file was finished (internal)".to_owned()),
        };
        self.error = result.err();
    }
}

impl LogSink for FileSink {
    fn send(&self, msg: LogMsg) {
        lock(&self.writer)
            .try_step(|encoder| encoder.append(&msg).map(|_| ()).map_err(|e| io_reason(&e)));
    }

    fn flush_blocking(&self, _timeout: Duration) -> Result<(), SinkFlushError> {
        let mut writer = lock(&self.writer);
        writer.try_step(|encoder| encoder.flush_blocking().map_err(|e| io_reason(&e)));
        match &writer.error {
            Some(why) => Err(SinkFlushError::failed(format!(
                "cannot write the recording {}: {why}",
                writer.path.display()
            ))),
            None => Ok(()),
        }
    }
}

impl FileHandle {
    /// Writes the footer, flushes the file and gives it its final name. The first
    /// write error of the run, if any, instead: it names the file.
    pub fn finish(self) -> Result<(), WriteError> {
        let mut writer = lock(&self.writer);
        let path = writer.path.clone();
        if let Some(error) = writer.error.take() {
            return Err(WriteError::new(&path, std::io::Error::other(error)));
        }
        let Some(mut encoder) = writer.encoder.take() else {
            return Ok(());
        };
        let io = |e: rerun::external::re_log_encoding::EncodeError| {
            WriteError::new(&path, std::io::Error::other(io_reason(&e)))
        };
        encoder.finish().map_err(io)?;
        let guarded = encoder.into_inner().map_err(io)?;
        let file = guarded
            .file
            .into_inner()
            .map_err(|e| WriteError::new(&path, e.into_error()))?;
        drop(file);
        if let Some(partial) = writer.partial.take() {
            partial.commit()?;
        }
        Ok(())
    }
}

/// What an encoder error says, down to the OS error (e.g. "No space left on device").
fn io_reason(err: &rerun::external::re_log_encoding::EncodeError) -> String {
    let mut text = err.to_string();
    let mut source = std::error::Error::source(err);
    while let Some(cause) = source {
        let cause_text = cause.to_string();
        if !text.contains(&cause_text) {
            text = format!("{text}: {cause_text}");
        }
        source = cause.source();
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Some messages of a recording, to write.
    fn messages() -> Vec<LogMsg> {
        let (rec, storage) = rerun::RecordingStreamBuilder::new("test")
            .memory()
            .expect("memory stream");
        for k in 0..100 {
            rec.set_time_sequence("tick", k);
            rec.log("plots/x", &rerun::Scalars::single(k as f64))
                .expect("log");
        }
        storage.take()
    }

    /// `/dev/full` fails every write with ENOSPC, as a full disk does: the flush after it
    /// fails naming the file and the cause, and so does finishing it.
    #[test]
    fn a_full_disk_fails_the_flush_and_the_finish_naming_the_file() {
        let full = File::options()
            .write(true)
            .open("/dev/full")
            .expect("/dev/full");
        let (sink, handle) =
            over(full, PathBuf::from("runs/x/recording.partial.rrd"), None).expect("sink");
        for message in messages() {
            sink.send(message);
        }
        let err = sink
            .flush_blocking(Duration::from_secs(1))
            .expect_err("ENOSPC");
        let text = err.to_string();
        assert!(
            text.contains("cannot write the recording runs/x/recording.partial.rrd")
                && text.contains("No space left on device"),
            "{text}"
        );
        let err = anyhow::Error::new(handle.finish().expect_err("ENOSPC"));
        assert_eq!(
            format!("{err:#}"),
            "cannot write the recording runs/x/recording.partial.rrd: Failed to write: No space \
             left on device (os error 28)"
        );
    }

    #[test]
    fn a_whole_file_gets_its_name_only_when_finished() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("recording.rrd");
        let (sink, handle) = create(&path, Naming::WholeOrAbsent).expect("create");
        for message in messages() {
            sink.send(message);
        }
        sink.flush_blocking(Duration::from_secs(1)).expect("flush");
        assert!(!path.exists());
        handle.finish().expect("finish");
        assert!(path.is_file());
        assert!(!super::super::whole_file::partial_path(&path).exists());
    }
}
