//! Reading input files without trusting them: regular files only, and never more than a
//! stated number of bytes.
//!
//! A path a user types may name a FIFO (`/dev/stdin`, a named pipe: reading blocks or never
//! ends), a device (`/dev/zero`: reads until memory runs out), a directory, or a file far
//! larger than any configuration. Every file humotion reads goes through [`read`] or
//! [`read_to_string`] with one of the caps below, and plugins that read files should too.

use std::io::{self, Read};
use std::path::Path;

/// Largest configuration file (TOML): 8 MiB, a hundred times the largest shipped one (a
/// batch of some 14 000 scenarios). Parsed with the line of every key, a configuration
/// takes about 45 times its size in memory.
pub const CONFIG_LIMIT: u64 = 8 << 20;
/// Largest data file (a basis, a recording, a demonstration): 256 MiB.
pub const DATA_LIMIT: u64 = 256 << 20;
/// Largest robot description (URDF): 16 MiB, thousands of times a 7-joint arm's (an XML
/// parser holds several times the text).
pub const MODEL_LIMIT: u64 = 16 << 20;

/// Reads the regular file at `path`, refusing anything that is not one (named pipes,
/// devices, directories, sockets) and anything larger than `limit` bytes, with an
/// [`io::ErrorKind::InvalidInput`] error that says why. Symbolic links are followed.
pub fn read(path: &Path, limit: u64) -> io::Result<Vec<u8>> {
    // `metadata` does not open the file: it cannot block on a FIFO.
    let metadata = std::fs::metadata(path)?;
    let kind = metadata.file_type();
    if !kind.is_file() {
        let what =
            if kind.is_dir() { "a directory" } else { "not a regular file (a pipe, device or socket)" };
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("is {what}; expected a regular file"),
        ));
    }
    if metadata.len() > limit {
        return Err(too_large(metadata.len(), limit));
    }
    let file = std::fs::File::open(path)?;
    // The file may grow between the check and the read: read at most one byte past the cap.
    let mut bytes = Vec::with_capacity(metadata.len() as usize);
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(too_large(bytes.len() as u64, limit));
    }
    Ok(bytes)
}

/// [`read`] as UTF-8 text.
pub fn read_to_string(path: &Path, limit: u64) -> io::Result<String> {
    String::from_utf8(read(path, limit)?)
        .map_err(|e| io::Error::new(io::ErrorKind::InvalidData, format!("is not UTF-8 text ({e})")))
}

fn too_large(size: u64, limit: u64) -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidInput,
        format!("is {size} bytes or more, larger than the limit of {limit} bytes for this kind of file"),
    )
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn devices_directories_and_oversized_files_are_refused() {
        let e = read(Path::new("/dev/zero"), 1024).unwrap_err();
        assert!(e.to_string().contains("not a regular file"), "{e}");
        let e = read(Path::new("/"), 1024).unwrap_err();
        assert!(e.to_string().contains("is a directory"), "{e}");
        let path = std::env::temp_dir().join(format!("humotion-files-{}", std::process::id()));
        std::fs::write(&path, [b'x'; 2000]).unwrap();
        let e = read(&path, 1024).unwrap_err();
        assert!(e.to_string().contains("larger than the limit of 1024 bytes"), "{e}");
        assert_eq!(read(&path, 2000).unwrap().len(), 2000);
        std::fs::write(&path, [0xff, 0xfe]).unwrap();
        assert!(read_to_string(&path, 10).unwrap_err().to_string().contains("not UTF-8"));
        std::fs::remove_file(&path).unwrap();
    }
}
