//! A minimal ZIP writer (entries stored, not compressed) for the FMU
//! archive: FMI asks for a ZIP file, any ZIP reader opens stored entries,
//! and the archive's largest part, the shared library, is read once per
//! import.

use std::io::Write;

/// One file of the archive: its path inside (with `/`) and its bytes.
pub struct Entry {
    pub name: String,
    pub data: Vec<u8>,
}

/// The archive's bytes.
pub fn archive(entries: &[Entry]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut central = Vec::new();
    for e in entries {
        let crc = crc32fast::hash(&e.data);
        let size = u32::try_from(e.data.len()).expect("an FMU entry under 4 GiB");
        let offset = u32::try_from(out.len()).expect("an FMU under 4 GiB");
        let name = e.name.as_bytes();
        let name_len = u16::try_from(name.len()).expect("a short entry name");
        // Local file header: version 2.0, no flags, stored, DOS time 0.
        let mut local = Vec::new();
        local.extend_from_slice(&0x0403_4b50u32.to_le_bytes());
        local.extend_from_slice(&20u16.to_le_bytes());
        local.extend_from_slice(&0u16.to_le_bytes());
        local.extend_from_slice(&0u16.to_le_bytes());
        local.extend_from_slice(&0u16.to_le_bytes());
        local.extend_from_slice(&0x0021u16.to_le_bytes()); // 1980-01-01
        local.extend_from_slice(&crc.to_le_bytes());
        local.extend_from_slice(&size.to_le_bytes());
        local.extend_from_slice(&size.to_le_bytes());
        local.extend_from_slice(&name_len.to_le_bytes());
        local.extend_from_slice(&0u16.to_le_bytes());
        out.extend_from_slice(&local);
        out.extend_from_slice(name);
        out.extend_from_slice(&e.data);
        // Central directory entry: made by Unix (3) version 2.0.
        central.extend_from_slice(&0x0201_4b50u32.to_le_bytes());
        central.extend_from_slice(&0x031Eu16.to_le_bytes());
        central.extend_from_slice(&local[4..30]);
        central.extend_from_slice(&0u16.to_le_bytes()); // comment length
        central.extend_from_slice(&0u16.to_le_bytes()); // disk
        central.extend_from_slice(&0u16.to_le_bytes()); // internal attributes
                                                        // External attributes: a regular file, rw-r--r-- (rwxr-xr-x for .so).
        let mode: u32 = if e.name.ends_with(".so") {
            0o100755
        } else {
            0o100644
        };
        central.extend_from_slice(&(mode << 16).to_le_bytes());
        central.extend_from_slice(&offset.to_le_bytes());
        central.extend_from_slice(name);
    }
    let cd_offset = u32::try_from(out.len()).expect("an FMU under 4 GiB");
    let cd_size = u32::try_from(central.len()).expect("a small directory");
    let count = u16::try_from(entries.len()).expect("a few entries");
    out.extend_from_slice(&central);
    let mut end = Vec::new();
    end.extend_from_slice(&0x0605_4b50u32.to_le_bytes());
    end.extend_from_slice(&0u16.to_le_bytes());
    end.extend_from_slice(&0u16.to_le_bytes());
    end.extend_from_slice(&count.to_le_bytes());
    end.extend_from_slice(&count.to_le_bytes());
    end.extend_from_slice(&cd_size.to_le_bytes());
    end.extend_from_slice(&cd_offset.to_le_bytes());
    end.extend_from_slice(&0u16.to_le_bytes());
    let _ = out.write_all(&end);
    out
}
