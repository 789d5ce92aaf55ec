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
//! Every output ends with [`INDEX`] (`files.json`): each file ridemap wrote into it, with
//! its size and FNV-1a 64 checksum. A directory is an *untouched ridemap output* when it
//! holds its index and nothing the index does not list, each listed file unchanged (a
//! listed file deleted is no loss); only such a directory is ever replaced.
//!
//! The target is checked before any work, and again just before the exchange: it must not
//! be a file, a symbolic link, the current directory or one containing it, nor a non-empty
//! directory that is not an untouched ridemap output (the refusal names what in it ridemap
//! did not write, or changed); an existing output needs `--force`. A staging directory
//! whose lock is free belongs to a process that died or failed: it is cleaned (its
//! checkpoints kept for `--resume`). A run that fails keeps its checkpoints too (a full
//! disk, say: `--resume` continues once there is space); one that succeeds removes its
//! staging directory. Of concurrent runs into one target, the first to lock wins; the
//! others refuse, naming it, and leave nothing behind.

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
/// The list of the files an output consists of, written last into every output.
pub const INDEX: &str = "files.json";

/// A validated output target with its staging directory, locked for this process.
#[derive(Debug)]
pub struct Target {
    path: PathBuf,
    /// The target as given, for messages.
    shown: PathBuf,
    staging: PathBuf,
    /// Whether an existing output may be replaced.
    force: bool,
    /// Set once the new output is in place: from then on nothing is kept.
    committed: bool,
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

/// FNV-1a 64 of `bytes`, continuing from `hash` (start from [`FNV_START`]): stable across
/// runs and platforms.
pub fn fnv1a(hash: u64, bytes: &[u8]) -> u64 {
    bytes.iter().fold(hash, |h, &b| (h ^ b as u64).wrapping_mul(0x1000_0000_01b3))
}

/// FNV-1a 64's offset basis.
pub const FNV_START: u64 = 0xcbf2_9ce4_8422_2325;

/// The size and FNV-1a 64 of the file at `path`.
fn file_sum(path: &Path) -> std::io::Result<(u64, u64)> {
    let mut f = File::open(path)?;
    let (mut len, mut hash) = (0u64, FNV_START);
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            return Ok((len, hash));
        }
        len += n as u64;
        hash = fnv1a(hash, &buf[..n]);
    }
}

/// Every entry below `dir` (not following links), as paths relative to it with `/`
/// between components, sorted, each with its type.
fn entries(dir: &Path) -> std::io::Result<Vec<(String, fs::FileType)>> {
    fn walk(
        dir: &Path,
        prefix: &str,
        out: &mut Vec<(String, fs::FileType)>,
    ) -> std::io::Result<()> {
        let mut here: Vec<_> = fs::read_dir(dir)?.collect::<Result<_, _>>()?;
        here.sort_by_key(|e| e.file_name());
        for e in here {
            let rel = format!("{prefix}{}", e.file_name().to_string_lossy());
            let kind = e.file_type()?;
            out.push((rel.clone(), kind));
            if kind.is_dir() {
                walk(&e.path(), &format!("{rel}/"), out)?;
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    walk(dir, "", &mut out)?;
    Ok(out)
}

/// Writes `dir/files.json`: every file below `dir` with its size and checksum.
fn write_index(dir: &Path) -> Result<(), SimError> {
    let mut files = serde_json::Map::new();
    for (rel, kind) in entries(dir).map_err(|e| io_failure("could not list", dir, e))? {
        if kind.is_file() && rel != INDEX {
            let (bytes, hash) =
                file_sum(&dir.join(&rel)).map_err(|e| io_failure("could not read", dir, e))?;
            files.insert(
                rel,
                serde_json::json!({"bytes": bytes, "fnv1a64": format!("{hash:016x}")}),
            );
        }
    }
    let index = serde_json::json!({
        "ridemap_version": env!("CARGO_PKG_VERSION"),
        "about": "The files ridemap wrote here, with their sizes and FNV-1a 64 checksums. \
                  `--force` replaces this directory only while it holds these, unchanged, \
                  and nothing else.",
        "files": files,
    });
    let path = dir.join(INDEX);
    fs::write(&path, serde_json::to_string_pretty(&index).expect("JSON of plain data"))
        .map_err(|e| io_failure("could not write", &path, e))
}

/// Why the non-empty directory `dir` is not an untouched ridemap output (as the end of a
/// sentence "it must be … (this one …)"), or nothing when it is one.
fn untouched(dir: &Path) -> Option<String> {
    let not_output = "holds other files: it is not a ridemap output, having no files.json, the \
                      list of its files every ridemap output has; an output of an earlier \
                      version, without one, is to be removed by hand";
    let index: serde_json::Value = match fs::read_to_string(dir.join(INDEX)) {
        Ok(text) => match serde_json::from_str(&text) {
            Ok(v) => v,
            Err(_) => return Some(not_output.into()),
        },
        Err(_) => return Some(not_output.into()),
    };
    let Some(listed) = index["files"].as_object() else { return Some(not_output.into()) };
    let all = match entries(dir) {
        Ok(all) => all,
        Err(e) => return Some(format!("cannot be read ({e})")),
    };
    let (mut foreign, mut changed) = (Vec::new(), Vec::new());
    // Below an unexpected directory, only the directory is named.
    let mut skip: Option<String> = None;
    for (rel, kind) in all {
        if skip.as_ref().is_some_and(|s| rel.starts_with(s.as_str())) {
            continue;
        }
        if rel == INDEX && kind.is_file() {
            continue;
        }
        if kind.is_dir() {
            let below = format!("{rel}/");
            if !listed.keys().any(|k| k.starts_with(&below)) {
                foreign.push(below.clone());
                skip = Some(below);
            }
            continue;
        }
        let Some(want) = listed.get(&rel).filter(|_| kind.is_file()) else {
            foreign.push(rel);
            continue;
        };
        let sum = file_sum(&dir.join(&rel)).ok();
        let same = sum.is_some_and(|(bytes, hash)| {
            want["bytes"].as_u64() == Some(bytes)
                && want["fnv1a64"].as_str() == Some(format!("{hash:016x}").as_str())
        });
        if !same {
            changed.push(rel);
        }
    }
    let list = |v: &[String]| {
        let shown: Vec<&str> = v.iter().take(5).map(String::as_str).collect();
        let more = v.len().saturating_sub(5);
        if more > 0 { format!("{} and {more} more", shown.join(", ")) } else { shown.join(", ") }
    };
    let mut why = Vec::new();
    if !foreign.is_empty() {
        why.push(format!("{}, which ridemap did not write", list(&foreign)));
    }
    if !changed.is_empty() {
        why.push(format!("{}, changed since ridemap wrote it", list(&changed)));
    }
    (!why.is_empty()).then(|| {
        format!(
            "holds other files: {}; move what is yours out of it, or choose another --out",
            why.join("; ")
        )
    })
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
    let hash = fnv1a(FNV_START, name.as_encoded_bytes());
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
        let target = Target {
            path,
            shown: out.to_path_buf(),
            staging,
            force,
            committed: false,
            _lock: lock,
        };
        // A run that died mid-swap is undone before the target is judged.
        target.recover()?;
        if let Err(e) = target.check_existing() {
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
    fn check_existing(&self) -> Result<(), SimError> {
        let out = &self.shown;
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
        if !empty && let Some(why) = untouched(&self.path) {
            return Err(bad(
                out,
                format!(
                    "a new directory, an empty one, or an earlier ridemap output, untouched \
                     (this one {why})"
                ),
            ));
        }
        if !empty && !self.force {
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

    /// Lists the finished products in their [`INDEX`], checks the target again (the user
    /// may have put files into it during the run), puts the products in place of the
    /// target and removes the staging directory (the old output last but one, the lock
    /// last).
    ///
    /// # Errors
    /// [`SimError::Io`] when the index cannot be written or a rename or removal fails (the
    /// target then still holds a complete output, old or new);
    /// [`SimError::Unusable`] when the target no longer is one to replace. On an error the
    /// checkpoints are kept, for `--resume`.
    pub fn commit(mut self) -> Result<(), SimError> {
        let product = self.product();
        write_index(&product)?;
        if self.path.exists() {
            self.check_existing()?;
            if exchange(&product, &self.path) {
                self.committed = true;
                // The old output now sits where the product was: it goes last.
                fs::remove_dir_all(&product)
                    .map_err(|e| io_failure("could not remove", &product, e))?;
            } else {
                let old = self.staging.join(OLD);
                fs::rename(&self.path, &old)
                    .map_err(|e| io_failure("could not move aside", &self.path, e))?;
                fs::rename(&product, &self.path)
                    .map_err(|e| io_failure("could not rename into", &self.path, e))?;
                self.committed = true;
                fs::remove_dir_all(&old).map_err(|e| io_failure("could not remove", &old, e))?;
            }
        } else {
            fs::rename(&product, &self.path)
                .map_err(|e| io_failure("could not rename into", &self.path, e))?;
            self.committed = true;
        }
        Ok(())
    }
}

impl Drop for Target {
    /// Removes the staging directory — after a commit its remains; after a failure all of
    /// it but the checkpoints, if there are any (a run that failed for want of space, say,
    /// continues from them with `--resume`; a run without it removes them; a shard's,
    /// moved into its product, are moved back). An old output
    /// moved aside goes back if nothing took its place. A killed process runs no
    /// destructor: its staging directory stays, with its checkpoints, for `--resume`, and
    /// the next run into the target cleans it.
    fn drop(&mut self) {
        let units = self.units();
        // A shard's checkpoints, moved into its product, come back.
        if !self.committed && !units.exists() {
            let _ = fs::rename(self.product().join(UNITS), &units);
        }
        let keep = !self.committed
            && fs::read_dir(&units).is_ok_and(|mut d| {
                d.any(|e| e.is_ok_and(|e| e.path().extension().is_some_and(|x| x == "json")))
            });
        if !keep {
            let _ = fs::remove_dir_all(&units);
        }
        let _ = fs::remove_dir_all(self.product());
        let old = self.staging.join(OLD);
        if !self.committed && old.exists() && !self.path.exists() {
            let _ = fs::rename(&old, &self.path);
        }
        let _ = fs::remove_dir_all(old);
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
