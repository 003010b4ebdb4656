//! Damaged recordings: a real lockstep recording with a flipped byte in a
//! chunk, length fields set to absurd values, cut short at several
//! offsets, and (property test) mutated at random. The reader skips what is
//! damaged and reads the rest; `surfvib export` and `surfvib replay` keep
//! everything intact and exit 1 naming the file, the damaged chunks and the
//! lost messages; nothing panics and no length makes anything allocate
//! more than the file could hold (checked by a counting allocator here, and
//! by running the binary under `ulimit -v`).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use proptest::prelude::*;
use surfvib_plant::recording::read_recording;
use surfvib_plant::rt::recorder::Record;
use surfvib_testkit::largest_allocation;

use crate::support::*;

// ---- the largest single allocation of a thread (support's counting allocator) ----

/// The allocation bound asserted on the largest single allocation
/// ([`largest_allocation`]) reading a file: 8 times the file's size (the messages
/// read back as structs take more room than their compressed JSON), plus
/// 1 MiB.
fn bound(file_size: u64) -> usize {
    8 * file_size as usize + (1 << 20)
}

// ---- harness ----

fn scratch(name: &str) -> PathBuf {
    fresh_dir(&format!("damaged-{name}"))
}

/// One real recording for every test: `surfvib run --lockstep` of 5 s with
/// the fixed law (11 chunks of 0.5 s), made once.
fn recording() -> &'static Path {
    static REC: OnceLock<PathBuf> = OnceLock::new();
    REC.get_or_init(|| {
        let out = scratch("source");
        record(
            &out,
            &[
                "--lockstep",
                "--duration",
                "5",
                "--controller",
                "fixed",
                "--amplitude",
                "20",
                "--frequency",
                "10",
            ],
        )
    })
}

/// A chunk of the recording: where it is and what it holds.
#[derive(Debug, Clone, Copy)]
struct Chunk {
    offset: u64,
    length: u64,
    messages: usize,
}

fn chunks(bytes: &[u8]) -> Vec<Chunk> {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    summary
        .chunk_indexes
        .iter()
        .map(|c| Chunk {
            offset: c.chunk_start_offset,
            length: c.chunk_length,
            messages: summary.stream_chunk(bytes, c).unwrap().count(),
        })
        .collect()
}

/// Offset in a chunk record of its uncompressed-size field, its records'
/// length field and its compressed records (compression "zstd").
const CHUNK_UNCOMPRESSED_SIZE: u64 = 9 + 16;
const CHUNK_RECORDS_LEN: u64 = 9 + 32 + 4;
const CHUNK_RECORDS: u64 = CHUNK_RECORDS_LEN + 8;

struct Out {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

/// `surfvib ARGS` under `ulimit -v` of 2 GB: an allocation of what a fake
/// length says (1 TB, 8 GB) fails and aborts instead of going unnoticed.
fn surfvib_limited(args: &[&str]) -> Out {
    let o = Command::new("bash")
        .arg("-c")
        .arg("ulimit -v 2000000 && exec \"$0\" \"$@\"")
        .arg(surfvib())
        .args(args)
        .output()
        .unwrap();
    Out {
        code: o.status.code(),
        stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
    }
}

fn export(mcap: &Path, csv: &Path) -> Out {
    surfvib_limited(&[
        "export",
        mcap.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ])
}

fn csv_lines(dir: &Path, file: &str) -> Vec<String> {
    std::fs::read_to_string(dir.join(file))
        .unwrap()
        .lines()
        .map(String::from)
        .collect()
}

const CSVS: [&str; 4] = [
    "samples.csv",
    "commands.csv",
    "ground_truth.csv",
    "events.csv",
];

/// Every row of each CSV of `damaged` is a row of `full`, in order: the
/// export holds intact messages only. Returns the rows missing.
fn rows_missing(full: &Path, damaged: &Path) -> usize {
    let mut missing = 0;
    for f in CSVS {
        let a = csv_lines(full, f);
        let b = csv_lines(damaged, f);
        let mut it = a.iter();
        for row in &b {
            assert!(
                it.any(|r| r == row),
                "{f}: row not in the intact export: {row}"
            );
        }
        missing += a.len() - b.len();
    }
    missing
}

fn assert_no_panic(o: &Out) {
    assert!(
        !o.stderr.contains("panicked") && !o.stderr.contains("memory allocation"),
        "{}",
        o.stderr
    );
}

fn write_mutated(dir: &Path, name: &str, f: impl FnOnce(&mut Vec<u8>)) -> PathBuf {
    let mut bytes = std::fs::read(recording()).unwrap();
    f(&mut bytes);
    let p = dir.join(name);
    std::fs::write(&p, &bytes).unwrap();
    p
}

fn put_u64(bytes: &mut [u8], at: u64, v: u64) {
    bytes[at as usize..at as usize + 8].copy_from_slice(&v.to_le_bytes());
}

// ---- (a) a flipped byte in a middle chunk ----

#[test]
fn a_flipped_byte_in_a_middle_chunk_loses_that_chunk_only() {
    let d = scratch("flip");
    let bytes = std::fs::read(recording()).unwrap();
    let cs = chunks(&bytes);
    assert!(cs.len() >= 8, "{} chunks", cs.len());
    let mid = cs[cs.len() / 2];
    let damaged = write_mutated(&d, "flipped.mcap", |b| {
        let at = (mid.offset + CHUNK_RECORDS + (mid.length - CHUNK_RECORDS) / 2) as usize;
        b[at] ^= 0x5a;
    });

    // The library: every message but the chunk's, the damage located.
    let (full, intact_largest) = largest_allocation(|| read_recording(recording()).unwrap());
    eprintln!(
        "file {} bytes, largest allocation reading it {intact_largest} bytes",
        bytes.len()
    );
    let rec = read_recording(&damaged).unwrap();
    assert_eq!(rec.messages.len(), full.messages.len() - mid.messages);
    assert_eq!(rec.damaged.len(), 1, "{:?}", rec.damaged);
    let dmg = &rec.damaged[0];
    assert_eq!(dmg.offset, mid.offset);
    assert_eq!(dmg.chunk, Some(cs.len() as u64 / 2 + 1));
    assert_eq!(dmg.lost_messages, Some(mid.messages as u64));
    assert!(dmg.time_range_ns.is_some());
    assert_eq!(rec.lost_messages(), (mid.messages as u64, true));

    // export: every other chunk's messages, exit 1 naming the loss.
    let intact = d.join("csv-intact");
    let o = export(recording(), &intact);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let csv = d.join("csv");
    let o = export(&damaged, &csv);
    assert_no_panic(&o);
    assert_eq!(o.code, Some(1), "{}", o.stderr);
    let want = format!("1 damaged chunk, {} messages lost", mid.messages);
    assert!(
        o.stderr.contains("flipped.mcap") && o.stderr.contains(&want),
        "{}",
        o.stderr
    );
    assert!(
        o.stderr.contains(&format!("at byte {}", mid.offset)),
        "{}",
        o.stderr
    );
    eprintln!("export: {}", o.stderr.trim());
    assert_eq!(rows_missing(&intact, &csv), mid.messages);

    // replay: compares the intact samples, says what it skipped, exit 1.
    let o = surfvib_limited(&["replay", damaged.to_str().unwrap()]);
    assert_no_panic(&o);
    assert_eq!(o.code, Some(1), "{}\n{}", o.stdout, o.stderr);
    assert!(
        o.stdout.starts_with("identical up to the loss: "),
        "{}",
        o.stdout
    );
    assert!(
        o.stderr.contains("flipped.mcap") && o.stderr.contains(&want),
        "{}",
        o.stderr
    );
    eprintln!("replay: {}{}", o.stdout, o.stderr.trim());
    let n = |key: &str| -> u64 {
        let (before, _) = o
            .stdout
            .split_once(key)
            .unwrap_or_else(|| panic!("{key}: {}", o.stdout));
        before.split_whitespace().last().unwrap().parse().unwrap()
    };
    let compared = n(" samples compared");
    let lost = n(" ticks skipped");
    let lost_samples = full.samples().count() - rec.samples().count();
    assert_eq!(lost, lost_samples as u64, "the ticks of the lost samples");
    let t0 = dmg.time_range_ns.unwrap().0;
    let before = rec
        .messages
        .iter()
        .filter(|m| m.log_time_ns < t0 && matches!(m.record, Record::Sample(_)))
        .count();
    assert!(
        before > 1000 && compared >= before as u64,
        "every sample before the loss compared"
    );
    assert_eq!(
        compared + lost + n(" samples from tick"),
        full.samples().count() as u64
    );
    let _ = std::fs::remove_dir_all(&d);
}

// ---- (b) absurd length fields ----

#[test]
fn absurd_length_fields_are_damage_not_aborts() {
    let d = scratch("lengths");
    let bytes = std::fs::read(recording()).unwrap();
    let size = bytes.len() as u64;
    let cs = chunks(&bytes);
    let mid = cs[cs.len() / 2];
    let full = read_recording(recording()).unwrap();
    for (field, at) in [
        ("chunk record length", mid.offset + 1),
        (
            "chunk uncompressed size",
            mid.offset + CHUNK_UNCOMPRESSED_SIZE,
        ),
        ("chunk records length", mid.offset + CHUNK_RECORDS_LEN),
    ] {
        for v in [u64::MAX, size + 1, 1 << 40, 8 << 30] {
            let name = format!("len-{}-{v}.mcap", at - mid.offset);
            let p = write_mutated(&d, &name, |b| put_u64(b, at, v));
            let (rec, largest) = largest_allocation(|| read_recording(&p).unwrap());
            eprintln!("{field} = {v}: largest allocation {largest} bytes ({size}-byte file)");
            assert!(
                largest <= bound(size),
                "{field} = {v}: an allocation of {largest} bytes for a {size}-byte file"
            );
            assert_eq!(
                rec.messages.len(),
                full.messages.len() - mid.messages,
                "{field} = {v}: {:?}",
                rec.damaged
            );
            assert_eq!(rec.damaged_chunks(), 1, "{field} = {v}: {:?}", rec.damaged);
            assert_eq!(rec.lost_messages(), (mid.messages as u64, true));
            let o = export(&p, &d.join("csv"));
            assert_no_panic(&o);
            assert_eq!(o.code, Some(1), "{field} = {v}: {}", o.stderr);
            assert!(
                o.stderr.contains(&name) && o.stderr.contains("1 damaged chunk"),
                "{field} = {v}: {}",
                o.stderr
            );
            let o = surfvib_limited(&["replay", p.to_str().unwrap()]);
            assert_no_panic(&o);
            assert_eq!(o.code, Some(1), "{field} = {v}: {}", o.stderr);
        }
    }
    // The length of a record outside the chunks (the first one after the
    // header: the file's schemas and channels come before any chunk).
    let header_len = u64::from_le_bytes(bytes[9..17].try_into().unwrap());
    let second = 8 + 9 + header_len;
    for v in [u64::MAX, size + 1, 1 << 40] {
        let p = write_mutated(&d, &format!("rec-len-{v}.mcap"), |b| {
            put_u64(b, second + 1, v)
        });
        let (r, largest) = largest_allocation(|| read_recording(&p));
        assert!(largest <= bound(size), "record length {v}: {largest} bytes");
        let rec = r.unwrap();
        assert!(!rec.damaged.is_empty());
        let o = export(&p, &d.join("csv"));
        assert_no_panic(&o);
        assert_eq!(o.code, Some(1), "record length {v}: {}", o.stderr);
    }
    let _ = std::fs::remove_dir_all(&d);
}

// ---- (c) cut short ----

#[test]
fn a_file_cut_short_exports_what_precedes_and_says_so() {
    let d = scratch("cut");
    let bytes = std::fs::read(recording()).unwrap();
    let cs = chunks(&bytes);
    for (i, c) in cs.iter().enumerate().step_by(3) {
        for cut in [
            c.offset + 5,
            c.offset + CHUNK_RECORDS + 10,
            c.offset + c.length - 1,
        ] {
            let p = d.join("cut.mcap");
            std::fs::write(&p, &bytes[..cut as usize]).unwrap();
            let before: usize = cs[..i].iter().map(|c| c.messages).sum();
            let rec = read_recording(&p).unwrap();
            assert_eq!(rec.messages.len(), before, "cut at {cut}");
            assert!(rec.incomplete.is_some() && !rec.complete);
            let csv = d.join(format!("csv-{cut}"));
            let o = export(&p, &csv);
            assert_no_panic(&o);
            assert_eq!(o.code, Some(1), "cut at {cut}: {}", o.stderr);
            assert!(o.stderr.contains("cut.mcap"), "{}", o.stderr);
            let rows: usize = CSVS.iter().map(|f| csv_lines(&csv, f).len() - 1).sum();
            assert_eq!(rows, before, "cut at {cut}");
        }
    }
    // Only the magic: nothing to read, exit 1. Shorter: not MCAP, exit 2.
    let p = d.join("magic.mcap");
    std::fs::write(&p, &bytes[..8]).unwrap();
    let o = export(&p, &d.join("csv-magic"));
    assert_eq!(o.code, Some(1), "{}", o.stderr);
    assert!(o.stderr.contains("no message"), "{}", o.stderr);
    let o = surfvib_limited(&["replay", p.to_str().unwrap()]);
    assert_eq!(o.code, Some(1), "{}", o.stderr);
    std::fs::write(&p, &bytes[..5]).unwrap();
    let o = export(&p, &d.join("csv-5"));
    assert_eq!(o.code, Some(2), "{}", o.stderr);
    let _ = std::fs::remove_dir_all(&d);
}

// ---- (d) mutations at random ----

/// Offsets of the top-level records of an intact file.
fn record_offsets(bytes: &[u8]) -> Vec<u64> {
    let mut v = Vec::new();
    let mut pos = 8usize;
    while pos + 9 <= bytes.len() {
        v.push(pos as u64);
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
        pos += 9 + len;
    }
    v
}

#[derive(Debug, Clone)]
enum Mutation {
    Flip {
        at: usize,
        mask: u8,
    },
    /// A u64 at a record's start + `field` (1: its length; 9 + 16, 9 + 36:
    /// a chunk's uncompressed size and records length).
    Length {
        record: usize,
        field: u64,
        value: u64,
    },
    Truncate {
        at: usize,
    },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let value = prop_oneof![
        Just(u64::MAX),
        Just(1u64 << 40),
        Just(8u64 << 30),
        Just(0u64),
        any::<u64>(),
        0u64..1 << 20,
    ];
    prop_oneof![
        (any::<prop::sample::Index>(), 1u8..=255).prop_map(|(i, mask)| Mutation::Flip {
            at: i.index(usize::MAX),
            mask
        }),
        (
            any::<prop::sample::Index>(),
            prop::sample::select(vec![1u64, CHUNK_UNCOMPRESSED_SIZE, CHUNK_RECORDS_LEN]),
            value
        )
            .prop_map(|(i, field, value)| Mutation::Length {
                record: i.index(usize::MAX),
                field,
                value
            }),
        any::<prop::sample::Index>().prop_map(|i| Mutation::Truncate {
            at: i.index(usize::MAX)
        }),
    ]
}

fn apply(bytes: &mut Vec<u8>, offsets: &[u64], m: &Mutation) {
    match *m {
        Mutation::Flip { at, mask } => {
            let n = bytes.len();
            bytes[at % n] ^= mask;
        }
        Mutation::Length {
            record,
            field,
            value,
        } => {
            let at = offsets[record % offsets.len()] + field;
            if at as usize + 8 <= bytes.len() {
                put_u64(bytes, at, value);
            }
        }
        Mutation::Truncate { at } => {
            let n = bytes.len();
            bytes.truncate(at % n);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Up to three mutations of a real recording: the reader returns (Ok or
    /// Err), never panics, never makes one allocation larger than the file,
    /// and reads no more messages than the intact file holds.
    #[test]
    fn mutated_recordings_never_panic_or_allocate_beyond_the_file(
        ms in prop::collection::vec(mutation(), 1..=3)
    ) {
        let bytes = std::fs::read(recording()).unwrap();
        let offsets = record_offsets(&bytes);
        let full = read_recording(recording()).unwrap().messages.len();
        let mut b = bytes.clone();
        for m in &ms {
            apply(&mut b, &offsets, m);
        }
        let p = std::env::temp_dir().join(format!("surfvib-damaged-prop-{}.mcap", std::process::id()));
        std::fs::write(&p, &b).unwrap();
        let (r, largest) = largest_allocation(|| read_recording(&p));
        prop_assert!(largest <= bound(bytes.len() as u64), "{ms:?}: an allocation of {largest} bytes");
        if let Ok(rec) = r {
            prop_assert!(rec.messages.len() <= full, "{ms:?}");
            if b == bytes {
                prop_assert!(rec.damaged.is_empty());
            }
        }
        let _ = std::fs::remove_file(&p);
    }
}
