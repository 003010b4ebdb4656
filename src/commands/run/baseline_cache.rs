//! No-vibration baselines kept across runs.
//!
//! A baseline is a pure function of the executable, the resolved config,
//! the survey, the duration and the settle time: the same inputs give the
//! same numbers to the bit. A run whose inputs match an earlier one reads
//! that run's result instead of spending a second solver run on it (on a
//! small machine beside a lockstep run, CPU the plant and the controller
//! want).
//!
//! The key holds the executable's identity (path, size, modification time,
//! inode: any rebuild is a new key), the baseline's own inputs and the bits
//! of the duration and settle time. Its own inputs: the model spec of the
//! config without vibration ([`report::still`]: the whole SI input of the
//! model, the well path included) and the scenario's physical events, each
//! as Rust's `Debug` text (an f64 prints as the shortest text that reads
//! back to the same bits, so two different inputs never share a text). So
//! runs that differ only in what the baseline does not see (the controller
//! law, the vibration amplitude, a controller event, the outputs) share
//! one entry: a sweep of laws or amplitudes computes its baseline once. An entry is
//! `DIR/<FNV-1a of the key>.json` with the whole key inside, compared on
//! read (a hash collision is a miss), and the numbers as f64 bits (JSON
//! text would not give every f64 back). DIR is `$SURFVIB_CACHE_DIR`, else
//! `$XDG_CACHE_HOME/surfvib/baselines`, else `~/.cache/surfvib/baselines`;
//! `SURFVIB_CACHE_DIR=off` (or empty) turns the cache off. The cache only
//! saves time: a missing, unreadable or unwritable entry is computed as
//! before.

use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::digest::fnv1a;
use crate::input::Loaded;
use crate::run::report::{self, Baseline};
use surfvib_plant::model::timeline::Physical;

/// The environment variable that moves (or, set to `off`, disables) it.
pub const ENV: &str = "SURFVIB_CACHE_DIR";

/// Where entries live (`None`: the cache is off).
pub fn dir() -> Option<PathBuf> {
    match std::env::var_os(ENV) {
        Some(v) if v.is_empty() || v == "off" => None,
        Some(v) => Some(PathBuf::from(v)),
        None => std::env::var_os("XDG_CACHE_HOME")
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
            .or_else(|| std::env::var_os("HOME").map(|h| Path::new(&h).join(".cache")))
            .map(|c| c.join("surfvib").join("baselines")),
    }
}

/// One baseline's inputs, as text.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Key(String);

impl Key {
    /// `None` when this executable cannot be identified or the config
    /// gives no model (no caching then; the run reports the error).
    pub fn new(loaded: &Loaded, duration_s: f64, settle_s: f64) -> Option<Key> {
        let exe = std::env::current_exe().ok()?;
        let m = std::fs::metadata(&exe).ok()?;
        let spec = report::still(loaded).spec().ok()?;
        let physical: Vec<_> = report::scenario_events(loaded)
            .into_iter()
            .filter(|e| Physical::of(&e.action).is_some())
            .collect();
        Some(Key(format!(
            "surfvib baseline v3\nexe {} {} {}.{:09} {} {}\nduration {:016x} settle {:016x}\n\
             physical events {physical:?}\nmodel spec {spec:?}",
            exe.display(),
            m.len(),
            m.mtime(),
            m.mtime_nsec(),
            m.dev(),
            m.ino(),
            duration_s.to_bits(),
            settle_s.to_bits(),
        )))
    }

    fn file(&self, dir: &Path) -> PathBuf {
        dir.join(format!("{:016x}.json", fnv1a(self.0.as_bytes())))
    }
}

/// An entry on disk.
#[derive(Serialize, Deserialize)]
struct Entry {
    key: String,
    wob_mean_kn: u64,
    wob_std_kn: u64,
    rop_mean_m_per_h: u64,
    rms_max_g: u64,
    applied: Vec<String>,
}

/// The baseline of `key` and the scenario event kinds it applied, if an
/// earlier run stored them.
pub fn read(dir: &Path, key: &Key) -> Option<(Baseline, Vec<String>)> {
    let bytes = std::fs::read(key.file(dir)).ok()?;
    let e: Entry = serde_json::from_slice(&bytes).ok()?;
    if e.key != key.0 {
        return None;
    }
    Some((
        Baseline {
            wob_mean_kn: f64::from_bits(e.wob_mean_kn),
            wob_std_kn: f64::from_bits(e.wob_std_kn),
            rop_mean_m_per_h: f64::from_bits(e.rop_mean_m_per_h),
            rms_max_g: f64::from_bits(e.rms_max_g),
        },
        e.applied,
    ))
}

/// Stores a baseline: a file of its own written whole, then renamed over
/// the entry, so a concurrent reader sees the old entry or the new one.
pub fn write(dir: &Path, key: &Key, b: &Baseline, applied: &[String]) -> std::io::Result<()> {
    let e = Entry {
        key: key.0.clone(),
        wob_mean_kn: b.wob_mean_kn.to_bits(),
        wob_std_kn: b.wob_std_kn.to_bits(),
        rop_mean_m_per_h: b.rop_mean_m_per_h.to_bits(),
        rms_max_g: b.rms_max_g.to_bits(),
        applied: applied.to_vec(),
    };
    surfvib_shared::private_fs::create_dir_all(dir)?;
    let file = key.file(dir);
    let tmp = file.with_extension(format!("{}.tmp", std::process::id()));
    let json = serde_json::to_vec(&e).map_err(std::io::Error::other)?;
    surfvib_shared::private_fs::write(&tmp, json)?;
    std::fs::rename(&tmp, &file).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn baseline() -> Baseline {
        Baseline {
            wob_mean_kn: 59.994_610_696_411_975,
            wob_std_kn: 0.1 + 0.2,
            rop_mean_m_per_h: 7.199_029_925_354_162,
            rms_max_g: f64::MIN_POSITIVE,
        }
    }

    #[test]
    fn an_entry_comes_back_to_the_bit_under_its_key_only() {
        let dir = std::env::temp_dir().join(format!("surfvib-cache-test-{}", std::process::id()));
        let loaded = surfvib_plant::setup::load(None, None).unwrap();
        let key = Key::new(&loaded, 60.0, 2.0).unwrap();
        assert!(read(&dir, &key).is_none(), "an empty cache has nothing");
        let b = baseline();
        write(&dir, &key, &b, &["wob_step".into()]).unwrap();
        let (got, applied) = read(&dir, &key).unwrap();
        for (x, y) in [
            (got.wob_mean_kn, b.wob_mean_kn),
            (got.wob_std_kn, b.wob_std_kn),
            (got.rop_mean_m_per_h, b.rop_mean_m_per_h),
            (got.rms_max_g, b.rms_max_g),
        ] {
            assert_eq!(x.to_bits(), y.to_bits());
        }
        assert_eq!(applied, ["wob_step"]);
        // Another duration, settle time or config is another key.
        let longer = Key::new(&loaded, 60.000_000_000_1, 2.0).unwrap();
        assert_ne!(longer, key);
        assert!(read(&dir, &longer).is_none());
        let mut other = loaded.clone();
        other.config.operation.nominal_wob_kn += 1.0;
        assert!(read(&dir, &Key::new(&other, 60.0, 2.0).unwrap()).is_none());
        // What the baseline does not see is not in the key: the vibration.
        let mut louder = loaded.clone();
        louder.config.operation.amplitude_kn += 5.0;
        assert_eq!(Key::new(&louder, 60.0, 2.0).unwrap(), key);
        // An entry whose key differs (a hash collision) is a miss.
        let forged = Key(String::from("another key"));
        std::fs::copy(key.file(&dir), forged.file(&dir)).unwrap();
        assert!(read(&dir, &forged).is_none());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
