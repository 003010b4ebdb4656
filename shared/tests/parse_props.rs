//! Config and scenario parsing never panics, whatever the bytes, and every
//! refusal names the file (and the line or the field).
//!
//! Inputs: arbitrary bytes; the repository's valid files (the paper's
//! config and every scenario) mutated by replacing a number with an extreme
//! one (huge, NaN, infinite, negative, subnormal, out of f64 range),
//! deleting, duplicating or truncating lines, splicing in bytes or odd
//! UTF-8; and deeply nested tables and arrays. Case counts are bounded so
//! each property takes about a second in a release build.

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use surfvib_shared::config::{Config, ConfigError};

const ORIGIN: &str = "fuzzed.toml";

fn repo_file(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(rel)
}

/// The paper config and every scenario, as (file name, text).
fn valid_files() -> Vec<(String, String)> {
    let mut files = vec![(
        "configs/paper.toml".to_string(),
        std::fs::read_to_string(repo_file("configs/paper.toml")).unwrap(),
    )];
    let dir = repo_file("configs/scenarios");
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    names.sort();
    for p in names {
        files.push((
            p.display().to_string(),
            std::fs::read_to_string(&p).unwrap(),
        ));
    }
    assert!(files.len() > 5, "the scenario library is found");
    files
}

/// A refusal must say where: the origin, and a line (`origin:N`) or a field.
fn check_message(e: &ConfigError, origin: &str) -> Result<(), TestCaseError> {
    let msg = e.to_string();
    prop_assert!(!msg.trim().is_empty());
    prop_assert!(msg.contains(origin), "names the file: {msg}");
    prop_assert!(
        !msg.contains('\n') || msg.lines().count() < 40,
        "short: {msg}"
    );
    match e {
        ConfigError::Parse { line, .. } => {
            if let Some(l) = line {
                let at_line = format!("{origin}:{l}");
                prop_assert!(msg.contains(&at_line), "names the line: {msg}");
            }
        }
        ConfigError::Invalid { field, .. } => {
            prop_assert!(
                !field.is_empty() && msg.contains(field.as_str()),
                "names the field: {msg}"
            );
        }
        ConfigError::NotUtf8 { line, .. } => {
            let at_line = format!("{origin}:{line}");
            prop_assert!(msg.contains(&at_line), "names the line: {msg}");
        }
        ConfigError::Io { .. } => {}
    }
    Ok(())
}

/// Parses `text` as if read from `origin`; refusals must name the place.
fn parse(bytes: &[u8], origin: &str) -> Result<Option<Config>, TestCaseError> {
    match Config::from_toml_bytes(bytes, origin) {
        Ok(c) => {
            // A config that parses must also validate and serialize back.
            prop_assert!(c.validate().is_ok());
            let again = Config::from_toml_str(&c.to_toml(), origin);
            prop_assert!(again.is_ok(), "round trip: {:?}", again.err());
            Ok(Some(c))
        }
        Err(e) => {
            check_message(&e, origin)?;
            Ok(None)
        }
    }
}

/// Numbers a user (or a broken tool) might write.
fn extreme_number() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("nan".to_string()),
        Just("-nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("0".to_string()),
        Just("-0.0".to_string()),
        Just("1e308".to_string()),
        Just("-1e308".to_string()),
        Just("1e400".to_string()),
        Just("4.9e-324".to_string()),
        Just("2.2e-308".to_string()),
        Just("99999999999999999999999".to_string()),
        Just("-9223372036854775808".to_string()),
        Just("0x7fffffffffffffff".to_string()),
        Just("1_000_000".to_string()),
        Just("\"12\"".to_string()),
        Just("true".to_string()),
        Just("[]".to_string()),
        Just("{}".to_string()),
        any::<f64>().prop_map(|x| format!("{x:e}")),
        any::<i64>().prop_map(|x| x.to_string()),
        (-1e6..1e6f64).prop_map(|x| format!("{x}")),
    ]
}

/// Odd but valid UTF-8: BOM, zero-width and bidi controls, combining
/// marks, astral characters, NUL, CR, a lone quote.
fn odd_text() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("\u{feff}".to_string()),
        Just("\u{200b}".to_string()),
        Just("\u{202e}".to_string()),
        Just("e\u{301}".to_string()),
        Just("\u{1f525}".to_string()),
        Just("\0".to_string()),
        Just("\r".to_string()),
        Just("\r\n".to_string()),
        Just("\"".to_string()),
        Just("'''".to_string()),
        Just("[".to_string()),
        Just("=".to_string()),
        Just("\u{10ffff}".to_string()),
        any::<String>(),
    ]
}

/// The byte offsets of every number token in `text` (naive, which is the
/// point: some "numbers" sit in strings or keys).
fn number_spans(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() || (b[i] == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit)) {
            let start = i;
            i += 1;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b"._-+".contains(&b[i])) {
                i += 1;
            }
            spans.push((start, i));
        } else {
            i += 1;
        }
    }
    spans
}

#[derive(Debug, Clone)]
enum Mutation {
    ReplaceNumber(usize, String),
    DeleteLine(usize),
    DuplicateLine(usize),
    Truncate(usize),
    Insert(usize, Vec<u8>),
    InsertText(usize, String),
    FlipByte(usize, u8),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        4 => (any::<usize>(), extreme_number()).prop_map(|(i, n)| Mutation::ReplaceNumber(i, n)),
        1 => any::<usize>().prop_map(Mutation::DeleteLine),
        1 => any::<usize>().prop_map(Mutation::DuplicateLine),
        1 => any::<usize>().prop_map(Mutation::Truncate),
        1 => (any::<usize>(), prop::collection::vec(any::<u8>(), 1..8)).prop_map(|(i, b)| Mutation::Insert(i, b)),
        1 => (any::<usize>(), odd_text()).prop_map(|(i, t)| Mutation::InsertText(i, t)),
        1 => (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::FlipByte(i, b)),
    ]
}

fn apply(text: &str, m: &Mutation) -> Vec<u8> {
    let bytes = text.as_bytes();
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    let at = |i: usize, n: usize| if n == 0 { 0 } else { i % n };
    match m {
        Mutation::ReplaceNumber(i, n) => {
            let spans = number_spans(text);
            if spans.is_empty() {
                return bytes.to_vec();
            }
            let (a, b) = spans[at(*i, spans.len())];
            [&bytes[..a], n.as_bytes(), &bytes[b..]].concat()
        }
        Mutation::DeleteLine(i) => {
            let k = at(*i, lines.len());
            lines
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != k)
                .flat_map(|(_, l)| l.bytes())
                .collect()
        }
        Mutation::DuplicateLine(i) => {
            let k = at(*i, lines.len());
            let mut out = Vec::new();
            for (j, l) in lines.iter().enumerate() {
                out.extend_from_slice(l.as_bytes());
                if j == k {
                    out.extend_from_slice(l.as_bytes());
                }
            }
            out
        }
        Mutation::Truncate(i) => bytes[..at(*i, bytes.len() + 1)].to_vec(),
        Mutation::Insert(i, ins) => {
            let k = at(*i, bytes.len() + 1);
            [&bytes[..k], ins, &bytes[k..]].concat()
        }
        Mutation::InsertText(i, t) => {
            let mut k = at(*i, bytes.len() + 1);
            while !text.is_char_boundary(k) {
                k -= 1;
            }
            [&bytes[..k], t.as_bytes(), &bytes[k..]].concat()
        }
        Mutation::FlipByte(i, b) => {
            let mut out = bytes.to_vec();
            if !out.is_empty() {
                let k = at(*i, out.len());
                out[k] ^= b | 1;
            }
            out
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        parse(&bytes, ORIGIN)?;
    }

    #[test]
    fn toml_shaped_noise_never_panics(
        bytes in prop::collection::vec(prop::sample::select(b"[]{}=.,\"'#\n \t-+_0123456789eEaxnifrtu".to_vec()), 0..256)
    ) {
        parse(&bytes, ORIGIN)?;
    }

    #[test]
    fn arbitrary_text_never_panics(text in any::<String>()) {
        parse(text.as_bytes(), ORIGIN)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 384, ..ProptestConfig::default() })]

    #[test]
    fn mutated_valid_files_never_panic_and_refusals_say_where(
        file in any::<usize>(),
        mutations in prop::collection::vec(mutation(), 1..4),
    ) {
        let files = valid_files();
        let (name, text) = &files[file % files.len()];
        // Scenario bases are resolved next to the origin: keep the real path.
        let mut bytes = text.clone().into_bytes();
        for m in &mutations {
            let t = String::from_utf8_lossy(&bytes).into_owned();
            bytes = if String::from_utf8(bytes.clone()).is_ok() { apply(&t, m) } else { bytes };
        }
        parse(&bytes, name)?;
    }

    #[test]
    fn an_extreme_number_anywhere_is_refused_by_field_or_accepted(
        file in any::<usize>(),
        at in any::<usize>(),
        n in extreme_number(),
    ) {
        let files = valid_files();
        let (name, text) = &files[file % files.len()];
        let bytes = apply(text, &Mutation::ReplaceNumber(at, n));
        parse(&bytes, name)?;
    }
}

#[test]
fn deep_nesting_is_refused_not_a_stack_overflow() {
    for depth in [64, 1_000, 100_000] {
        let cases = [
            format!("a = {}{}", "[".repeat(depth), "]".repeat(depth)),
            format!("a = {}1{}", "{b = ".repeat(depth), "}".repeat(depth)),
            format!("[{}]\nx = 1\n", vec!["t"; depth.min(5_000)].join(".")),
            format!("[well]\nsurvey = {}", "[".repeat(depth)),
        ];
        for text in cases {
            let e = Config::from_toml_str(&text, ORIGIN).expect_err("not a config");
            assert!(e.to_string().contains(ORIGIN), "{e}");
        }
    }
}

#[test]
fn binary_garbage_names_the_file_and_the_line() {
    // The acceptance check's garbage file.
    let e = Config::from_toml_bytes(b"\x00\xff\xfe garbage [[[", "garbage.toml").unwrap_err();
    let msg = e.to_string();
    assert!(msg.starts_with("garbage.toml:1"), "{msg}");
    assert!(msg.contains("UTF-8"), "{msg}");
}
