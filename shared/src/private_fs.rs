//! Files and directories only the running user can read: what every run
//! writes (recordings, reports, configs, CSV) goes through here.
//!
//! The modes are set explicitly after creation (`fchmod`/`chmod`), so they
//! do not depend on the umask: files 0600, directories this code creates
//! 0700. Directories that already existed keep their mode (a `--out .` must
//! not change the user's working directory); the files in them are still
//! 0600.

use std::fs::{self, File, OpenOptions, Permissions};
use std::io::{self, Write};
use std::os::unix::fs::{DirBuilderExt, OpenOptionsExt, PermissionsExt};
use std::path::Path;

/// Mode of every file written.
pub const FILE_MODE: u32 = 0o600;
/// Mode of every directory created.
pub const DIR_MODE: u32 = 0o700;

/// Creates `dir` and any missing parents, each created one with mode 0700.
pub fn create_dir_all(dir: &Path) -> io::Result<()> {
    if dir.as_os_str().is_empty() || dir.is_dir() {
        return Ok(());
    }
    if let Some(parent) = dir.parent() {
        create_dir_all(parent)?;
    }
    match fs::DirBuilder::new().mode(DIR_MODE).create(dir) {
        Ok(()) => fs::set_permissions(dir, Permissions::from_mode(DIR_MODE)),
        // Made meanwhile by someone else (e.g. the other process of the run).
        Err(e) if e.kind() == io::ErrorKind::AlreadyExists && dir.is_dir() => Ok(()),
        Err(e) => Err(e),
    }
}

/// Creates (or truncates) `path` for writing with mode 0600, whatever mode
/// an existing file had.
pub fn create_file(path: &Path) -> io::Result<File> {
    let file = OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .mode(FILE_MODE)
        .open(path)?;
    file.set_permissions(Permissions::from_mode(FILE_MODE))?;
    Ok(file)
}

/// `std::fs::write`, with mode 0600.
pub fn write(path: &Path, data: impl AsRef<[u8]>) -> io::Result<()> {
    let mut f = create_file(path)?;
    f.write_all(data.as_ref())?;
    f.flush()
}

/// Takes a file written by a library that opens it itself (e.g. the
/// plotters backends) to mode 0600.
pub fn restrict(path: &Path) -> io::Result<()> {
    fs::set_permissions(path, Permissions::from_mode(FILE_MODE))
}

/// Copies `from` to `to` (mode 0600, not the source's mode).
pub fn copy(from: &Path, to: &Path) -> io::Result<u64> {
    let mut src = File::open(from)?;
    let mut dst = create_file(to)?;
    io::copy(&mut src, &mut dst)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mode(p: &Path) -> u32 {
        fs::metadata(p).unwrap().permissions().mode() & 0o777
    }

    #[test]
    fn modes_are_owner_only_whatever_the_umask() {
        let base = std::env::temp_dir().join(format!("surfvib-private-{}", std::process::id()));
        let _ = fs::remove_dir_all(&base);
        // A permissive umask: the modes must still be owner-only.
        // SAFETY: umask only changes this process's file-creation mask.
        let old = unsafe { libc_umask(0) };
        let dir = base.join("a/b");
        create_dir_all(&dir).unwrap();
        let file = dir.join("f.txt");
        fs::write(&file, "old").unwrap();
        fs::set_permissions(&file, Permissions::from_mode(0o666)).unwrap();
        write(&file, "new").unwrap();
        let copied = dir.join("g.txt");
        copy(&file, &copied).unwrap();
        unsafe { libc_umask(old) };
        for d in [&base, &base.join("a"), &dir] {
            assert_eq!(mode(d), DIR_MODE, "{}", d.display());
        }
        assert_eq!(mode(&file), FILE_MODE);
        assert_eq!(mode(&copied), FILE_MODE);
        assert_eq!(fs::read_to_string(&copied).unwrap(), "new");
        fs::remove_dir_all(&base).unwrap();
    }

    extern "C" {
        #[link_name = "umask"]
        fn libc_umask(mask: u32) -> u32;
    }
}
