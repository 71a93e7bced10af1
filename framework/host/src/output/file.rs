//! Creating output files without harming anything else.
//!
//! An output is written to a new temporary file beside its target and renamed over it only
//! when complete, so a failed or interrupted write never leaves half a file, and a library
//! the process has mapped is never truncated under it (which is SIGBUS, not an error).
//! Before that, the target is refused when it is
//! - an input of this run: a configuration, a URDF, a recording, or a file a plugin's
//!   parameters name ([`protect`] registers them), or any file the process has mapped
//!   (the host binary, every loaded plugin library);
//! - a symbolic link: it is neither followed out of the output directory nor replaced;
//! - a directory, device, pipe or socket.

use std::io::{self, BufWriter, Write};
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Inputs of this process, by device and inode (a path can be spelt many ways).
static INPUTS: Mutex<Vec<(u64, u64, PathBuf)>> = Mutex::new(Vec::new());

/// Registers `path` as an input of this run: no output may be written over it. Paths that
/// do not exist are ignored.
pub fn protect(path: &Path) {
    if let Ok(m) = std::fs::metadata(path) {
        let mut inputs = INPUTS.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if !inputs.iter().any(|(dev, ino, _)| (*dev, *ino) == (m.dev(), m.ino())) {
            inputs.push((m.dev(), m.ino(), path.to_path_buf()));
        }
    }
}

/// Why `target` must not be written, if it must not.
fn refusal(target: &Path) -> Option<String> {
    let link = std::fs::symlink_metadata(target).ok()?;
    if link.file_type().is_symlink() {
        return Some(
            "is a symbolic link; humotion neither follows nor replaces links at output paths".into(),
        );
    }
    if link.is_dir() {
        return Some("is a directory".into());
    }
    if !link.is_file() {
        // Renaming over a device or pipe would replace it with a file.
        return Some(
            "is not a regular file (a device, pipe or socket); humotion writes regular files".into(),
        );
    }
    let id = (link.dev(), link.ino());
    let inputs = INPUTS.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some((_, _, input)) = inputs.iter().find(|(dev, ino, _)| (*dev, *ino) == id) {
        return Some(format!("is an input of this run ({}); choose another output path", input.display()));
    }
    drop(inputs);
    mapped_files()
        .into_iter()
        .find(|path| std::fs::metadata(path).is_ok_and(|m| (m.dev(), m.ino()) == id))
        .map(|path| format!("is loaded by this process ({}); choose another output path", path.display()))
}

/// Files mapped into this process (its binary and shared libraries), from /proc/self/maps.
fn mapped_files() -> Vec<PathBuf> {
    let Ok(maps) = std::fs::read_to_string("/proc/self/maps") else { return Vec::new() };
    let mut files: Vec<PathBuf> = maps
        .lines()
        .filter_map(|line| line.split_whitespace().nth(5))
        .filter(|path| path.starts_with('/'))
        .map(PathBuf::from)
        .collect();
    files.dedup();
    files
}

/// An output file being written; [`OutputFile::commit`] puts it in place.
#[derive(Debug)]
pub struct OutputFile {
    target: PathBuf,
    temporary: PathBuf,
    writer: Option<BufWriter<std::fs::File>>,
}

impl OutputFile {
    /// Starts writing `target` (see the module docs for what is refused, with
    /// [`io::ErrorKind::InvalidInput`]).
    pub fn create(target: &Path) -> io::Result<Self> {
        if let Some(why) = refusal(target) {
            return Err(io::Error::new(io::ErrorKind::InvalidInput, format!("refusing to write: {why}")));
        }
        let name = target.file_name().ok_or_else(|| {
            io::Error::new(io::ErrorKind::InvalidInput, "refusing to write: the path names no file")
        })?;
        let directory = target.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let temporary =
            directory.join(format!(".{}.humotion-{}.tmp", name.to_string_lossy(), std::process::id()));
        // create_new is O_CREAT | O_EXCL: it fails on anything already there, links included.
        let _ = std::fs::remove_file(&temporary);
        let file = std::fs::OpenOptions::new().write(true).create_new(true).open(&temporary)?;
        Ok(Self { target: target.to_path_buf(), temporary, writer: Some(BufWriter::new(file)) })
    }

    /// Flushes the file and renames it over the target.
    pub fn commit(mut self) -> io::Result<()> {
        if let Some(writer) = self.writer.take() {
            writer.into_inner().map_err(io::IntoInnerError::into_error)?;
        }
        // The target may have become something else while we wrote.
        if let Some(why) = refusal(&self.target) {
            return Err(io::Error::new(io::ErrorKind::InvalidInput, format!("refusing to write: {why}")));
        }
        std::fs::rename(&self.temporary, &self.target)
    }

    /// Writes all of `bytes` to `target` (see [`OutputFile::create`]).
    pub fn write_all_to(target: &Path, bytes: &[u8]) -> io::Result<()> {
        let mut file = Self::create(target)?;
        file.write_all(bytes)?;
        file.commit()
    }
}

impl Write for OutputFile {
    fn write(&mut self, bytes: &[u8]) -> io::Result<usize> {
        self.writer.as_mut().map_or(Ok(0), |w| w.write(bytes))
    }

    fn flush(&mut self) -> io::Result<()> {
        self.writer.as_mut().map_or(Ok(()), BufWriter::flush)
    }
}

/// Seekable for writers that go back to fill in what they learn later (MCAP's summary).
impl io::Seek for OutputFile {
    fn seek(&mut self, position: io::SeekFrom) -> io::Result<u64> {
        match self.writer.as_mut() {
            Some(w) => w.seek(position),
            None => Err(io::Error::other("the file was committed")),
        }
    }
}

impl Drop for OutputFile {
    fn drop(&mut self) {
        // Not committed: nothing is left behind.
        if self.writer.take().is_some() || self.temporary.exists() {
            let _ = std::fs::remove_file(&self.temporary);
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn inputs_links_and_mapped_files_are_refused_and_an_abandoned_write_leaves_nothing() {
        let dir = std::env::temp_dir().join(format!("humotion-output-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let input = dir.join("input.toml");
        std::fs::write(&input, "x = 1").unwrap();
        protect(&input);
        let e = OutputFile::create(&dir.join("./input.toml")).unwrap_err();
        assert!(e.to_string().contains("is an input of this run"), "{e}");
        let link = dir.join("link.csv");
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink(&input, &link).unwrap();
        assert!(OutputFile::create(&link).unwrap_err().to_string().contains("symbolic link"));
        assert!(
            OutputFile::create(Path::new("/dev/null"))
                .unwrap_err()
                .to_string()
                .contains("not a regular file")
        );
        let binary = std::env::current_exe().unwrap();
        assert!(OutputFile::create(&binary).unwrap_err().to_string().contains("loaded by this process"));

        let out = dir.join("out.csv");
        let mut file = OutputFile::create(&out).unwrap();
        file.write_all(b"partial").unwrap();
        drop(file);
        assert!(!out.exists());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 2, "no temporary file left");
        OutputFile::write_all_to(&out, b"done").unwrap();
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "done");
        assert_eq!(std::fs::read_to_string(&input).unwrap(), "x = 1");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
