//! The bytes of the MCAP records surfvib writes (the MCAP spec's layout:
//! an opcode, a u64 length, then the fields in little-endian; strings and
//! byte arrays with a u32 length in front, maps with a u32 byte length).
//!
//! Shared by the recorder's writer ([`super::writer`]) and by
//! [`super::append`], which adds a closing attachment to a finished file.

/// Record opcodes.
pub mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const MESSAGE_INDEX: u8 = 0x07;
    pub const CHUNK_INDEX: u8 = 0x08;
    pub const ATTACHMENT: u8 = 0x09;
    pub const ATTACHMENT_INDEX: u8 = 0x0A;
    pub const STATISTICS: u8 = 0x0B;
    pub const METADATA: u8 = 0x0C;
    pub const METADATA_INDEX: u8 = 0x0D;
    pub const SUMMARY_OFFSET: u8 = 0x0E;
    pub const DATA_END: u8 = 0x0F;
}

/// The file's first and last eight bytes.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// A message record's fields before its payload: channel id, sequence,
/// log time, publish time.
pub const MESSAGE_HEADER_LEN: usize = 2 + 4 + 8 + 8;

/// Appends `v` as a u64.
pub fn put_u64(b: &mut Vec<u8>, v: u64) {
    b.extend_from_slice(&v.to_le_bytes());
}

/// Appends `v` as a u32.
pub fn put_u32(b: &mut Vec<u8>, v: u32) {
    b.extend_from_slice(&v.to_le_bytes());
}

/// Appends `v` as a u16.
pub fn put_u16(b: &mut Vec<u8>, v: u16) {
    b.extend_from_slice(&v.to_le_bytes());
}

/// Appends a string: its length as a u32, then its bytes.
pub fn put_str(b: &mut Vec<u8>, s: &str) {
    put_u32(b, s.len() as u32);
    b.extend_from_slice(s.as_bytes());
}

/// Appends a map of strings: its entries' byte length as a u32, then each
/// key and value as strings, in the map's order.
pub fn put_str_map<'a>(b: &mut Vec<u8>, entries: impl IntoIterator<Item = (&'a str, &'a str)>) {
    let at = b.len();
    put_u32(b, 0);
    for (k, v) in entries {
        put_str(b, k);
        put_str(b, v);
    }
    set_u32_len(b, at);
}

/// Writes the byte length of what follows the u32 at `at` into it.
pub fn set_u32_len(b: &mut [u8], at: usize) {
    let n = (b.len() - at - 4) as u32;
    b[at..at + 4].copy_from_slice(&n.to_le_bytes());
}

/// Appends the record `op` with `body`.
pub fn put_record(b: &mut Vec<u8>, op: u8, body: &[u8]) {
    b.push(op);
    put_u64(b, body.len() as u64);
    b.extend_from_slice(body);
}

/// The record `op` with `body`.
pub fn record(op: u8, body: &[u8]) -> Vec<u8> {
    let mut r = Vec::with_capacity(body.len() + 9);
    put_record(&mut r, op, body);
    r
}

/// An attachment record: the times, name, media type, data and the CRC of
/// all of them.
pub fn attachment(log_time: u64, name: &str, media_type: &str, data: &[u8]) -> Vec<u8> {
    let mut body = Vec::with_capacity(data.len() + name.len() + media_type.len() + 40);
    put_u64(&mut body, log_time);
    // create_time: the same (surfvib makes an attachment when it writes it).
    put_u64(&mut body, log_time);
    put_str(&mut body, name);
    put_str(&mut body, media_type);
    put_u64(&mut body, data.len() as u64);
    body.extend_from_slice(data);
    let crc = crc32fast::hash(&body);
    put_u32(&mut body, crc);
    record(op::ATTACHMENT, &body)
}

/// The attachment index of an attachment record written at `offset`, `len`
/// bytes long, made by [`attachment`] from these arguments.
pub fn attachment_index(
    offset: u64,
    len: u64,
    log_time: u64,
    name: &str,
    media_type: &str,
    data_len: u64,
) -> Vec<u8> {
    let mut b = Vec::with_capacity(name.len() + media_type.len() + 48);
    put_u64(&mut b, offset);
    put_u64(&mut b, len);
    put_u64(&mut b, log_time);
    put_u64(&mut b, log_time);
    put_u64(&mut b, data_len);
    put_str(&mut b, name);
    put_str(&mut b, media_type);
    record(op::ATTACHMENT_INDEX, &b)
}

/// A summary offset record: where the group of `group_op` records starts
/// and how long it is.
pub fn summary_offset(group_op: u8, start: u64, len: u64) -> Vec<u8> {
    let mut b = Vec::with_capacity(17);
    b.push(group_op);
    put_u64(&mut b, start);
    put_u64(&mut b, len);
    record(op::SUMMARY_OFFSET, &b)
}

/// Ends `summary` (the file's bytes from the summary's start on) with the
/// footer and the closing magic; the footer's CRC covers the summary and
/// the footer up to the CRC.
pub fn end_summary(summary: &mut Vec<u8>, summary_start: u64, offsets_start: u64) {
    summary.push(op::FOOTER);
    put_u64(summary, 20);
    put_u64(summary, summary_start);
    put_u64(summary, offsets_start);
    let crc = crc32fast::hash(summary);
    put_u32(summary, crc);
    summary.extend_from_slice(MAGIC);
}

/// The u64 at `at` of `b`.
pub fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes"))
}
