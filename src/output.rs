//! Output files that appear under their final name only once complete: written to a hidden `.NAME.partial`
//! beside the target, then renamed. Creating one checks that the location is writable, so commands can
//! report an unwritable output before they simulate anything.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

/// The hidden name a file is written under before it is renamed to `target`.
pub fn partial_path(target: &Path) -> PathBuf {
    let name = target.file_name().map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    target.with_file_name(format!(".{name}.partial"))
}

/// A file being written; renamed to its target by [`AtomicFile::commit`], removed if dropped uncommitted.
pub struct AtomicFile {
    target: PathBuf,
    temp: PathBuf,
    file: Option<std::io::BufWriter<std::fs::File>>,
}

impl AtomicFile {
    /// Creates the temporary file for `target`.
    pub fn create(target: &Path) -> Result<Self> {
        let temp = partial_path(target);
        let file = std::fs::File::create(&temp).with_context(|| format!("cannot write {}", target.display()))?;
        Ok(Self { target: target.to_path_buf(), temp, file: Some(std::io::BufWriter::new(file)) })
    }

    /// The path the file will have.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Writes all of `bytes`, flushes and renames the file to its target.
    pub fn commit(mut self, bytes: &[u8]) -> Result<PathBuf> {
        let mut file = self.file.take().expect("an uncommitted file is open");
        file.write_all(bytes)
            .and_then(|()| file.flush())
            .with_context(|| format!("cannot write {}", self.target.display()))?;
        drop(file);
        std::fs::rename(&self.temp, &self.target)
            .with_context(|| format!("cannot move the finished file to {}", self.target.display()))?;
        Ok(self.target.clone())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.file.is_some() {
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}
