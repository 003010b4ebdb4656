//! Plain CDR (XCDR1, little-endian), the payload encoding ROS 2 uses and
//! MCAP calls `cdr`, with a `ros2msg` schema: what Foxglove and Python's
//! `mcap-ros2-support` decode without generated code.
//!
//! Only what the recording's payloads hold: `uint32`, `uint64`, `float64`,
//! `float64[3]` and `string`. Each value is aligned to its own size
//! (8 at most), counted from the end of the 4-byte encapsulation header; a
//! string is a `uint32` length that counts its terminating NUL, its bytes,
//! then the NUL; a fixed array has no length.

/// Encapsulation header: representation `CDR_LE` (0x0001), options 0.
const HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Appends one payload to a buffer.
pub(crate) struct CdrOut<'a> {
    buf: &'a mut Vec<u8>,
    /// Where the aligned body starts in `buf`.
    start: usize,
}

impl<'a> CdrOut<'a> {
    /// Starts a payload at the end of `buf` (writes the header).
    pub fn new(buf: &'a mut Vec<u8>) -> CdrOut<'a> {
        buf.extend_from_slice(&HEADER);
        let start = buf.len();
        CdrOut { buf, start }
    }

    fn align(&mut self, n: usize) {
        let pad = (n - (self.buf.len() - self.start) % n) % n;
        self.buf.extend(std::iter::repeat_n(0u8, pad));
    }

    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn u64(&mut self, v: u64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// The bits as they are: NaN and infinities survive.
    pub fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }

    pub fn string(&mut self, s: &str) {
        let len = u32::try_from(s.len() + 1).expect("recorded strings are short");
        self.u32(len);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }
}

/// Reads one payload; every read says what was wrong.
pub(crate) struct CdrIn<'a> {
    body: &'a [u8],
    pos: usize,
}

impl<'a> CdrIn<'a> {
    /// The payload's body after a little-endian CDR header.
    pub fn new(bytes: &'a [u8]) -> Result<CdrIn<'a>, String> {
        match bytes {
            [0x00, 0x01, _, _, body @ ..] => Ok(CdrIn { body, pos: 0 }),
            [a, b, _, _, ..] => Err(format!(
                "its CDR header says representation 0x{a:02x}{b:02x}, not 0x0001 (little-endian CDR)"
            )),
            _ => Err(format!(
                "{} bytes, shorter than a CDR header",
                bytes.len()
            )),
        }
    }

    fn take<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let at = self.pos.next_multiple_of(N.min(8));
        let bytes = self.body.get(at..at + N).ok_or_else(|| {
            format!(
                "ends at byte {} of {N} it needs",
                self.body.len() - at.min(self.body.len())
            )
        })?;
        self.pos = at + N;
        Ok(bytes.try_into().expect("N bytes"))
    }

    pub fn u32(&mut self) -> Result<u32, String> {
        self.take::<4>().map(u32::from_le_bytes)
    }

    pub fn u64(&mut self) -> Result<u64, String> {
        self.take::<8>().map(u64::from_le_bytes)
    }

    pub fn f64(&mut self) -> Result<f64, String> {
        self.u64().map(f64::from_bits)
    }

    pub fn string(&mut self) -> Result<&'a str, String> {
        let len = self.u32()? as usize;
        let bytes = self
            .body
            .get(self.pos..self.pos.saturating_add(len))
            .ok_or_else(|| format!("a string of {len} bytes runs past the end"))?;
        let Some((&0, text)) = bytes.split_last() else {
            return Err("a string without its terminating NUL".into());
        };
        self.pos += len;
        std::str::from_utf8(text).map_err(|e| format!("a string that is not UTF-8: {e}"))
    }

    /// Every byte was read.
    pub fn end(&self) -> Result<(), String> {
        match self.body.len() - self.pos.min(self.body.len()) {
            0 => Ok(()),
            n => Err(format!("{n} bytes after the last field")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_are_aligned_to_their_size_after_the_header() {
        let mut buf = vec![0xee]; // a payload may start anywhere in a buffer
        let mut o = CdrOut::new(&mut buf);
        o.u32(7);
        o.f64(-0.0);
        o.string("ab");
        o.u64(9);
        assert_eq!(
            &buf[1..],
            [
                0, 1, 0, 0, // header
                7, 0, 0, 0, 0, 0, 0, 0, // u32, padding to 8
                0, 0, 0, 0, 0, 0, 0, 0x80, // -0.0
                3, 0, 0, 0, b'a', b'b', 0, 0, // length with NUL, "ab", NUL, pad
                9, 0, 0, 0, 0, 0, 0, 0,
            ]
        );
        let mut i = CdrIn::new(&buf[1..]).unwrap();
        assert_eq!(i.u32(), Ok(7));
        assert_eq!(i.f64().unwrap().to_bits(), (-0.0f64).to_bits());
        assert_eq!(i.string(), Ok("ab"));
        assert_eq!(i.u64(), Ok(9));
        assert_eq!(i.end(), Ok(()));
    }

    #[test]
    fn damaged_payloads_are_errors_not_panics() {
        assert!(CdrIn::new(&[0, 1]).is_err());
        assert!(CdrIn::new(&[0, 0, 0, 0, 1, 0, 0, 0]).is_err()); // big-endian
        let mut i = CdrIn::new(&[0, 1, 0, 0, 1, 2, 3]).unwrap();
        assert!(i.u32().is_err());
        let mut i = CdrIn::new(&[0, 1, 0, 0, 200, 0, 0, 0, b'a', 0]).unwrap();
        assert!(i.string().is_err());
        let mut i = CdrIn::new(&[0, 1, 0, 0, 2, 0, 0, 0, b'a', b'b']).unwrap();
        assert!(i.string().is_err());
        let mut i = CdrIn::new(&[0, 1, 0, 0, 2, 0, 0, 0, 0xff, 0]).unwrap();
        assert!(i.string().is_err());
        let mut i = CdrIn::new(&[0, 1, 0, 0, 1, 0, 0, 0, 5]).unwrap();
        i.u32().unwrap();
        assert!(i.end().is_err());
    }
}
