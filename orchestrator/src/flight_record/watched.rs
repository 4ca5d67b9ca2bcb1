//! The MCAP sink's output, watched: the SDK's `log()` returns no write
//! error, so the first one is kept here for [`super::FlightRecord::finish`].

use std::fs::File;
use std::io::{self, BufWriter, Cursor, Seek, SeekFrom, Write};
use std::path::Path;
use std::sync::{Arc, Mutex};

use anyhow::{Context, Result};

/// The first write error of a recording, shared with its writer.
#[derive(Clone, Default)]
pub(super) struct WriteFailure(Arc<Mutex<Option<String>>>);

impl WriteFailure {
    pub(super) fn get(&self) -> Option<String> {
        self.0.lock().ok().and_then(|e| e.clone())
    }

    fn note(&self, e: &io::Error) {
        if let Ok(mut first) = self.0.lock() {
            first.get_or_insert_with(|| e.to_string());
        }
    }
}

enum Out {
    File(BufWriter<File>),
    Memory(Cursor<Vec<u8>>),
}

/// A file or an in-memory buffer that notes its first error.
pub(super) struct WatchedWriter {
    out: Out,
    failure: WriteFailure,
}

impl WatchedWriter {
    /// Creates (or truncates) `path`.
    pub(super) fn create(path: &Path, failure: WriteFailure) -> Result<Self> {
        let file = File::create(path).with_context(|| format!("creating {}", path.display()))?;
        Ok(Self {
            out: Out::File(BufWriter::new(file)),
            failure,
        })
    }

    pub(super) fn memory(failure: WriteFailure) -> Self {
        Self {
            out: Out::Memory(Cursor::new(Vec::new())),
            failure,
        }
    }

    /// What an in-memory writer holds (nothing for a file).
    pub(super) fn into_bytes(self) -> Vec<u8> {
        match self.out {
            Out::Memory(c) => c.into_inner(),
            Out::File(_) => Vec::new(),
        }
    }

    fn watch<T>(&self, r: io::Result<T>) -> io::Result<T> {
        if let Err(e) = &r {
            self.failure.note(e);
        }
        r
    }
}

impl Write for WatchedWriter {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let r = match &mut self.out {
            Out::File(f) => f.write(buf),
            Out::Memory(m) => m.write(buf),
        };
        self.watch(r)
    }

    fn flush(&mut self) -> io::Result<()> {
        let r = match &mut self.out {
            Out::File(f) => f.flush(),
            Out::Memory(m) => m.flush(),
        };
        self.watch(r)
    }
}

impl Seek for WatchedWriter {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        let r = match &mut self.out {
            Out::File(f) => f.seek(pos),
            Out::Memory(m) => m.seek(pos),
        };
        self.watch(r)
    }
}
