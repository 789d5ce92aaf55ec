//! Output directories that never lose data.
//!
//! A run writes into a staging directory **beside** its target (never inside it), named
//! after the target (`.NAME.ridemap`, or `.ridemap-HASH` for a name too long for that),
//! and holds an exclusive lock on a file in it (`lock`, naming its process) for as long as
//! it runs. Its products go to `staging/product`; when they are all written, the product
//! and the target are exchanged in one atomic rename (`renameat2(RENAME_EXCHANGE)` on
//! Linux; elsewhere, or where the file system refuses it, the old output is moved aside
//! into the staging directory first), and the old output, now inside the staging
//! directory, is removed last. So the target path holds a complete old output or a
//! complete new one at every instant, whatever kills the process.
//!
//! The target is checked before any work: it must not be a file, a symbolic link, the
//! current directory or one containing it, nor a non-empty directory that is not a ridemap
//! output; an existing output needs `--force`. A staging directory whose lock is free
//! belongs to a process that died: it is cleaned (its checkpoints kept for `--resume`).
//! Of concurrent runs into one target, the first to lock wins; the others refuse, naming
//! it, and leave nothing behind.

use std::ffi::OsString;
use std::fs::{self, File, OpenOptions};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

use ridemap_engine::SimError;

/// The staging directory's subdirectory for the finished products.
const PRODUCT: &str = "product";
/// Where a product displaced by the swap (the old output) waits for removal.
const OLD: &str = "old";
/// Checkpoints of completed work units, kept across a kill for `--resume`.
pub const UNITS: &str = "units";

/// A validated output target with its staging directory, locked for this process.
#[derive(Debug)]
pub struct Target {
    path: PathBuf,
    staging: PathBuf,
    /// Held for the whole run: the lock is the kernel's, so it dies with the process.
    _lock: File,
}

fn bad(out: &Path, need: impl Into<String>) -> SimError {
    SimError::Unusable {
        field: "out".into(),
        value: out.display().to_string(),
        reason: format!("it must be {}", need.into()),
    }
}

fn io_failure(what: &str, path: &Path, e: std::io::Error) -> SimError {
    SimError::Io(format!("{what} {}: {e}", path.display()))
}

/// Whether `dir` holds a ridemap output (its manifest names ridemap).
fn is_output(dir: &Path) -> bool {
    fs::read_to_string(dir.join("manifest.json")).is_ok_and(|m| m.contains("\"ridemap_version\""))
}

/// The staging directory's name for a target called `name`: `.NAME.ridemap`, or
/// `.ridemap-<hash>` where that would exceed a file name's 255 bytes.
fn staging_name(name: &std::ffi::OsStr) -> OsString {
    let mut long = OsString::from(".");
    long.push(name);
    long.push(".ridemap");
    if long.len() <= 255 {
        return long;
    }
    // FNV-1a of the name's bytes: stable across runs and platforms.
    let hash = name
        .as_encoded_bytes()
        .iter()
        .fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x1000_0000_01b3));
    OsString::from(format!(".ridemap-{hash:016x}"))
}

impl Target {
    /// Checks `out` and takes its staging directory, before any work.
    ///
    /// `force` allows replacing an existing ridemap output; `resume` keeps the checkpoints
    /// of an earlier run that died (see [`UNITS`]).
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming `out` for a target that is refused, or when
    /// another process is writing it. Nothing is left behind.
    pub fn prepare(out: &Path, force: bool, resume: bool) -> Result<Target, SimError> {
        if out.as_os_str().is_empty() {
            return Err(bad(out, "a directory name (it is empty)"));
        }
        if out.ends_with("..")
            || out.ends_with(".")
            || out.as_os_str().to_string_lossy().ends_with("/.")
        {
            return Err(bad(out, "a directory named by its last component (not `.` or `..`)"));
        }
        let path =
            std::path::absolute(out).map_err(|e| bad(out, format!("a usable path ({e})")))?;
        let (Some(parent), Some(name)) = (path.parent(), path.file_name()) else {
            return Err(bad(out, "a directory below the root, not the root itself"));
        };
        let parent = parent.to_path_buf();
        match fs::symlink_metadata(&path) {
            Ok(m) if m.file_type().is_symlink() => {
                return Err(bad(
                    out,
                    "a directory, not a symbolic link (name the directory itself)",
                ));
            }
            Ok(m) if !m.is_dir() => return Err(bad(out, "a directory, not an existing file")),
            _ => {}
        }
        let made_parent = !parent.exists();
        fs::create_dir_all(&parent)
            .map_err(|e| bad(out, format!("a directory that can be made ({e})")))?;
        let staging = parent.join(staging_name(name));
        let fresh = !staging.exists();
        fs::create_dir_all(&staging)
            .map_err(|e| bad(out, format!("a writable directory ({e})")))?;
        let lock = match take_lock(&staging) {
            Ok(lock) => lock,
            Err(e) => {
                if fresh {
                    let _ = fs::remove_dir_all(&staging);
                }
                return Err(bad(out, e));
            }
        };
        let target = Target { path, staging, _lock: lock };
        // A run that died mid-swap is undone before the target is judged.
        target.recover()?;
        if let Err(e) = target.check_existing(out, force) {
            if !target.units().exists() {
                drop(target);
                if made_parent {
                    let _ = fs::remove_dir(&parent);
                }
            }
            return Err(e);
        }
        target.clean(resume)?;
        Ok(target)
    }

    /// The checks on an existing target directory.
    fn check_existing(&self, out: &Path, force: bool) -> Result<(), SimError> {
        if !self.path.is_dir() {
            return Ok(());
        }
        let here = std::env::current_dir().ok().and_then(|d| d.canonicalize().ok());
        if let (Some(here), Ok(real)) = (here, self.path.canonicalize())
            && here.starts_with(&real)
        {
            return Err(bad(out, "a directory other than the current one or one containing it"));
        }
        let empty = fs::read_dir(&self.path).map(|mut d| d.next().is_none()).unwrap_or(false);
        if !empty && !is_output(&self.path) {
            return Err(bad(
                out,
                "a new directory, an empty one, or an earlier ridemap output (this one holds other files)",
            ));
        }
        if !empty && !force {
            return Err(bad(
                out,
                "a directory that does not exist yet (or pass --force to replace it)",
            ));
        }
        Ok(())
    }

    /// The target directory (absolute).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The directory the products are written into.
    pub fn product(&self) -> PathBuf {
        self.staging.join(PRODUCT)
    }

    /// The directory of checkpoints.
    pub fn units(&self) -> PathBuf {
        self.staging.join(UNITS)
    }

    /// A run that died between moving the old output aside and renaming the new one in
    /// (possible only where the exchange is not): the old output goes back.
    fn recover(&self) -> Result<(), SimError> {
        let old = self.staging.join(OLD);
        if old.exists() && !self.path.exists() {
            fs::rename(&old, &self.path)
                .map_err(|e| io_failure("could not restore", &self.path, e))?;
        }
        Ok(())
    }

    /// Removes what a dead run left in the staging directory (a stale product, a displaced
    /// old output) and, unless resuming, its checkpoints.
    fn clean(&self, resume: bool) -> Result<(), SimError> {
        let mut gone = vec![self.staging.join(PRODUCT), self.staging.join(OLD)];
        if !resume {
            gone.push(self.units());
        }
        for dir in gone {
            if dir.exists() {
                fs::remove_dir_all(&dir).map_err(|e| io_failure("could not clean", &dir, e))?;
            }
        }
        fs::create_dir_all(self.product())
            .map_err(|e| io_failure("could not create", &self.product(), e))
    }

    /// Puts the finished products in place of the target and removes the staging
    /// directory (the old output last but one, the lock last).
    ///
    /// # Errors
    /// [`SimError::Io`] when a rename or removal fails (the target then still holds a
    /// complete output, old or new).
    pub fn commit(self) -> Result<(), SimError> {
        let product = self.product();
        if self.path.exists() {
            if exchange(&product, &self.path) {
                // The old output now sits where the product was: it goes last.
                fs::remove_dir_all(&product)
                    .map_err(|e| io_failure("could not remove", &product, e))?;
            } else {
                let old = self.staging.join(OLD);
                fs::rename(&self.path, &old)
                    .map_err(|e| io_failure("could not move aside", &self.path, e))?;
                fs::rename(&product, &self.path)
                    .map_err(|e| io_failure("could not rename into", &self.path, e))?;
                fs::remove_dir_all(&old).map_err(|e| io_failure("could not remove", &old, e))?;
            }
        } else {
            fs::rename(&product, &self.path)
                .map_err(|e| io_failure("could not rename into", &self.path, e))?;
        }
        Ok(())
    }
}

impl Drop for Target {
    /// Removes the staging directory — after a commit its remains, after a failure all of
    /// it (a run that ends with an error has nothing to resume). A killed process runs no
    /// destructor: its staging directory stays, with its checkpoints, for `--resume`, and
    /// the next run into the target cleans it.
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(self.units());
        let _ = fs::remove_dir_all(self.product());
        let _ = fs::remove_dir_all(self.staging.join(OLD));
        // The lock file last, while still holding it; then the (empty) directory.
        let _ = fs::remove_file(self.staging.join("lock"));
        let _ = fs::remove_dir(&self.staging);
    }
}

/// Opens and locks `staging/lock`, writing this process into it; or says who holds it.
fn take_lock(staging: &Path) -> Result<File, String> {
    let path = staging.join("lock");
    let mut lock = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .map_err(|e| format!("a writable directory ({e})"))?;
    if lock.try_lock().is_err() {
        let mut owner = String::new();
        let _ = lock.read_to_string(&mut owner);
        return Err(format!(
            "a target no other run is writing (ridemap {} holds {})",
            owner.trim(),
            staging.display()
        ));
    }
    let me = format!("pid {} on {}", std::process::id(), hostname());
    let _ =
        lock.set_len(0).and_then(|()| lock.rewind()).and_then(|()| lock.write_all(me.as_bytes()));
    Ok(lock)
}

/// Swaps two existing paths atomically, where the system can.
fn exchange(a: &Path, b: &Path) -> bool {
    #[cfg(any(target_os = "linux", target_os = "android"))]
    {
        use rustix::fs::{CWD, RenameFlags, renameat_with};
        renameat_with(CWD, a, CWD, b, RenameFlags::EXCHANGE).is_ok()
    }
    #[cfg(not(any(target_os = "linux", target_os = "android")))]
    {
        let _ = (a, b);
        false
    }
}

fn hostname() -> String {
    fs::read_to_string("/etc/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_else(|_| "this host".into())
}
