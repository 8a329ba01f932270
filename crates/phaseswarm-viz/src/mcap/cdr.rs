//! A little-endian CDR (XCDR1, the ROS 2 default) encoder: the 4-byte encapsulation header,
//! then every primitive aligned to its own size, counted from the end of the header.

/// A CDR message being written.
pub(crate) struct Cdr {
    buf: Vec<u8>,
}

impl Cdr {
    /// An empty little-endian message (encapsulation `CDR_LE`).
    pub fn new() -> Cdr {
        let mut buf = Vec::with_capacity(256);
        buf.extend_from_slice(&[0, 1, 0, 0]);
        Cdr { buf }
    }

    fn align(&mut self, n: usize) {
        while (self.buf.len() - 4) % n != 0 {
            self.buf.push(0);
        }
    }

    pub fn bool(&mut self, v: bool) {
        self.buf.push(u8::from(v));
    }

    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn f32(&mut self, v: f32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// A string: its length with the terminating NUL, the bytes, the NUL.
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }

    /// The length of a sequence whose elements follow.
    pub fn len(&mut self, n: usize) {
        self.u32(n as u32);
    }

    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primitives_align_to_their_size_after_the_header() {
        let mut c = Cdr::new();
        c.bool(true);
        c.f64(1.5);
        c.string("ab");
        c.f32(2.0);
        let b = c.into_bytes();
        assert_eq!(&b[..5], &[0, 1, 0, 0, 1]);
        // 7 bytes of padding, then the double at offset 8 of the body.
        assert_eq!(&b[5..12], &[0; 7]);
        assert_eq!(&b[12..20], &1.5f64.to_le_bytes());
        assert_eq!(&b[20..24], &3u32.to_le_bytes());
        assert_eq!(&b[24..27], b"ab\0");
        assert_eq!(&b[27..28], &[0]);
        assert_eq!(&b[28..32], &2.0f32.to_le_bytes());
        assert_eq!(b.len(), 32);
    }
}
