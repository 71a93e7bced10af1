//! A look at a plugin file before `dlopen` maps it: is it a complete shared object for this
//! machine? The dynamic loader maps a file's segments as they are declared; a file cut
//! short (an interrupted copy, a full disk) maps pages past its end, and touching them is
//! SIGBUS, not an error. So the header and every loadable segment are checked against the
//! file's real size first.

use std::io::Read;
use std::path::Path;

const ET_DYN: u16 = 3;
const PT_LOAD: u32 = 1;
#[cfg(target_arch = "x86_64")]
const HOST_MACHINE: Option<(u16, &str)> = Some((62, "x86-64"));
#[cfg(target_arch = "aarch64")]
const HOST_MACHINE: Option<(u16, &str)> = Some((183, "AArch64"));
#[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
const HOST_MACHINE: Option<(u16, &str)> = None;

fn u16_at(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}
fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}
fn u64_at(b: &[u8], at: usize) -> u64 {
    let mut bytes = [0; 8];
    bytes.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(bytes)
}

/// Checks that `path` is a regular file holding a complete 64-bit little-endian ELF shared
/// object for this machine; the error says what it is instead.
pub fn check_shared_object(path: &Path) -> Result<(), String> {
    if !cfg!(all(target_endian = "little", target_pointer_width = "64", target_os = "linux")) {
        return Ok(());
    }
    let metadata = std::fs::metadata(path).map_err(|e| e.to_string())?;
    if !metadata.is_file() {
        return Err("not a regular file".into());
    }
    let size = metadata.len();
    let mut file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mut header = [0u8; 64];
    file.read_exact(&mut header)
        .map_err(|_| format!("only {size} bytes: too short to be a shared library"))?;
    if &header[..4] != b"\x7fELF" {
        return Err("not an ELF file (no \\x7fELF magic): not a shared library".into());
    }
    if header[4] != 2 || header[5] != 1 {
        return Err(format!(
            "an ELF file for another kind of machine ({}-bit, {} endian); this host is 64-bit little endian",
            if header[4] == 1 { 32 } else { 64 },
            if header[5] == 2 { "big" } else { "little" }
        ));
    }
    let kind = u16_at(&header, 16);
    if kind != ET_DYN {
        let what = match kind {
            1 => "a relocatable object (.o)",
            2 => "an executable",
            4 => "a core dump",
            _ => "not a shared library",
        };
        return Err(format!("an ELF file of type {kind}, {what}; a plugin is a shared library (cdylib)"));
    }
    let machine = u16_at(&header, 18);
    if let Some((expected, name)) = HOST_MACHINE
        && machine != expected
    {
        return Err(format!(
            "a shared library for ELF machine {machine}, not this host's {name} ({expected})"
        ));
    }
    let (phoff, phentsize, phnum) =
        (u64_at(&header, 32), u64::from(u16_at(&header, 54)), u64::from(u16_at(&header, 56)));
    let (shoff, shentsize, shnum) =
        (u64_at(&header, 40), u64::from(u16_at(&header, 58)), u64::from(u16_at(&header, 60)));
    let truncated = |needed: u64| format!("truncated: {size} bytes, but its headers describe {needed}");
    let program_end = phoff.saturating_add(phentsize.saturating_mul(phnum));
    let section_end = shoff.saturating_add(shentsize.saturating_mul(shnum));
    if program_end > size {
        return Err(truncated(program_end));
    }
    if section_end > size {
        return Err(truncated(section_end));
    }
    if phentsize < 56 || phnum == 0 || phnum > 4096 {
        return Err(format!("malformed program headers ({phnum} of {phentsize} bytes)"));
    }
    let mut program = vec![0u8; (phentsize * phnum) as usize];
    std::io::Seek::seek(&mut file, std::io::SeekFrom::Start(phoff)).map_err(|e| e.to_string())?;
    file.read_exact(&mut program).map_err(|e| e.to_string())?;
    for entry in program.chunks_exact(phentsize as usize) {
        if u32_at(entry, 0) == PT_LOAD {
            let end = u64_at(entry, 8).saturating_add(u64_at(entry, 32));
            if end > size {
                return Err(truncated(end));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn the_running_binary_is_complete_and_a_cut_copy_or_another_file_is_not() {
        let dir = std::env::temp_dir().join(format!("humotion-elf-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // The test binary is an ELF executable (PIE executables are ET_DYN too), of this
        // machine, and complete.
        let exe = std::fs::read(std::env::current_exe().unwrap()).unwrap();
        let whole = dir.join("whole");
        std::fs::write(&whole, &exe).unwrap();
        assert_eq!(check_shared_object(&whole), Ok(()));
        let cut = dir.join("cut");
        std::fs::write(&cut, &exe[..exe.len() / 2]).unwrap();
        assert!(check_shared_object(&cut).unwrap_err().starts_with("truncated"));
        let text = dir.join("text");
        std::fs::write(&text, "not a library at all, but long enough to hold an ELF header of 64 bytes")
            .unwrap();
        assert!(check_shared_object(&text).unwrap_err().contains("not an ELF file"));
        std::fs::write(&text, "short").unwrap();
        assert!(check_shared_object(&text).unwrap_err().contains("too short"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
