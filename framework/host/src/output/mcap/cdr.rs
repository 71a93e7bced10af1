//! OMG CDR (XCDR1, little endian), the encoding ROS 2 messages travel and are recorded in:
//! a four-byte encapsulation header (`00 01 00 00`), then the fields in order, each
//! primitive aligned to its size counted from after the header; strings as a `uint32`
//! length that includes the terminating NUL, then the bytes and the NUL; sequences as a
//! `uint32` element count, then the elements.

/// One message being encoded.
#[derive(Debug)]
pub(crate) struct Cdr {
    bytes: Vec<u8>,
}

/// The encapsulation header: CDR, little endian, no options.
const HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

impl Cdr {
    pub(crate) fn new() -> Self {
        Self { bytes: HEADER.to_vec() }
    }

    fn align(&mut self, size: usize) {
        while !(self.bytes.len() - HEADER.len()).is_multiple_of(size) {
            self.bytes.push(0);
        }
    }

    pub(crate) fn u8(&mut self, value: u8) {
        self.bytes.push(value);
    }

    pub(crate) fn bool(&mut self, value: bool) {
        self.u8(u8::from(value));
    }

    pub(crate) fn i32(&mut self, value: i32) {
        self.align(4);
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }

    pub(crate) fn u32(&mut self, value: u32) {
        self.align(4);
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }

    pub(crate) fn f32(&mut self, value: f32) {
        self.align(4);
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }

    pub(crate) fn f64(&mut self, value: f64) {
        self.align(8);
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }

    /// A sequence's element count (the elements follow). Counts past `u32::MAX` cannot be
    /// encoded; no message humotion writes comes near (the memory budget stops them first).
    pub(crate) fn length(&mut self, count: usize) {
        self.u32(u32::try_from(count).unwrap_or(u32::MAX));
    }

    pub(crate) fn string(&mut self, text: &str) {
        self.length(text.len() + 1);
        self.bytes.extend_from_slice(text.as_bytes());
        self.bytes.push(0);
    }

    pub(crate) fn f64s(&mut self, values: &[f64]) {
        self.length(values.len());
        for v in values {
            self.f64(*v);
        }
    }

    pub(crate) fn finish(self) -> Vec<u8> {
        self.bytes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_are_aligned_from_after_the_header() {
        let mut cdr = Cdr::new();
        cdr.u8(7);
        cdr.f64(1.5);
        cdr.string("ab");
        cdr.i32(-2);
        let bytes = cdr.finish();
        let mut expected = vec![0, 1, 0, 0, 7, 0, 0, 0, 0, 0, 0, 0];
        expected.extend_from_slice(&1.5f64.to_le_bytes());
        expected.extend_from_slice(&[3, 0, 0, 0, b'a', b'b', 0, 0]);
        expected.extend_from_slice(&(-2i32).to_le_bytes());
        assert_eq!(bytes, expected);
    }
}
