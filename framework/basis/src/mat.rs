//! The MAT-file v5 container, read only as far as needed to bound it: its zlib-compressed
//! elements are inflated here, under a cap, into an uncompressed MAT-file for the parser.
//! A few kilobytes of zlib can claim gigabytes (a "zip bomb"); the cap refuses that before
//! the memory is taken.

use std::io::Read;

/// Most bytes the compressed elements of one MAT-file may inflate to: 64 MiB, some
/// hundred times the published basis.
pub const INFLATED_LIMIT: u64 = 64 << 20;

const HEADER: usize = 128;
const MI_COMPRESSED: u32 = 15;

/// The MAT-file `bytes` with every compressed top-level element replaced by its inflated
/// content, refusing more than `limit` inflated bytes in all.
pub fn inflate_bounded(bytes: &[u8], limit: u64) -> Result<Vec<u8>, String> {
    if bytes.len() < HEADER {
        return Err(format!("{} bytes: too short for a MAT-file header", bytes.len()));
    }
    let little = match &bytes[126..128] {
        b"IM" => true,
        b"MI" => false,
        other => return Err(format!("unknown byte-order mark {other:?} in the MAT-file header")),
    };
    let word = |at: usize| {
        let b = [bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]];
        if little { u32::from_le_bytes(b) } else { u32::from_be_bytes(b) }
    };
    let mut out = Vec::with_capacity(bytes.len());
    out.extend_from_slice(&bytes[..HEADER]);
    let mut budget = limit;
    let mut at = HEADER;
    while at < bytes.len() {
        if bytes.len() - at < 8 {
            return Err(format!("a truncated element tag at byte {at}"));
        }
        let (kind, first) = (word(at), word(at + 4));
        // Small data element: type and size share the first word, data the second.
        if kind >> 16 != 0 {
            out.extend_from_slice(&bytes[at..at + 8]);
            at += 8;
            continue;
        }
        let size = first as usize;
        let end = at.checked_add(8 + size).filter(|&e| e <= bytes.len()).ok_or_else(|| {
            format!(
                "the element at byte {at} claims {size} bytes; the file ends {} bytes after its tag",
                bytes.len() - at - 8
            )
        })?;
        if kind == MI_COMPRESSED {
            let mut inflated = Vec::new();
            let read = flate2::read::ZlibDecoder::new(&bytes[at + 8..end])
                .take(budget + 1)
                .read_to_end(&mut inflated)
                .map_err(|e| format!("the compressed element at byte {at} is corrupt ({e})"))?;
            if read as u64 > budget {
                return Err(format!(
                    "its compressed data inflates to more than {limit} bytes (a corrupt or malicious file)"
                ));
            }
            budget -= read as u64;
            out.extend_from_slice(&inflated);
            at = end;
        } else {
            // Uncompressed elements are padded to 8 bytes.
            let padded = (end + 7) & !7;
            out.extend_from_slice(&bytes[at..end.max(padded.min(bytes.len()))]);
            out.resize(out.len() + padded.saturating_sub(bytes.len()).min(7), 0);
            at = padded;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use std::io::Write;

    fn header() -> Vec<u8> {
        let mut h = vec![b' '; HEADER];
        h[124..126].copy_from_slice(&0x0100u16.to_le_bytes());
        h[126..128].copy_from_slice(b"IM");
        h
    }

    #[test]
    fn a_zlib_bomb_is_refused_before_it_inflates_and_a_cut_file_is_an_error() {
        // 64 MiB + 1 of zeros compresses to about 64 KiB.
        let mut encoder = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::best());
        encoder.write_all(&vec![0u8; (INFLATED_LIMIT + 1) as usize]).unwrap();
        let compressed = encoder.finish().unwrap();
        let mut file = header();
        file.extend_from_slice(&MI_COMPRESSED.to_le_bytes());
        file.extend_from_slice(&(compressed.len() as u32).to_le_bytes());
        file.extend_from_slice(&compressed);
        let e = inflate_bounded(&file, INFLATED_LIMIT).unwrap_err();
        assert!(e.contains("inflates to more than 67108864 bytes"), "{e}");
        assert!(inflate_bounded(&file[..file.len() - 10], INFLATED_LIMIT).unwrap_err().contains("claims"));
        assert!(inflate_bounded(&file[..100], INFLATED_LIMIT).unwrap_err().contains("too short"));
    }
}
