//! Content-addressed task cache.
//!
//! A task's result is stored under the blake3 hash of a canonical JSON description of
//! everything that determines it (parameters, seeds, solver and tolerance) together with
//! [`MODEL_VERSION`]. Canonical means: object keys sorted, no whitespace, numbers in
//! serde_json's shortest round-trip form (so `1.0` and `1` differ, as their types do). The
//! description is hashed with blake3, never `std::hash`, so keys are stable across runs, builds
//! and machines; a test pins one.
//!
//! Layout: `DIR/<64 hex>/` holds the payload files and `MANIFEST.json` (key, description, and
//! size and blake3 of every payload file). Crash safety:
//! - [`Cache::put`] writes into `DIR/.tmp.<pid>@<host>.<n>.<hex>/`, fsyncs every file and the
//!   directory, then renames the directory into place. A rename within one directory is
//!   atomic (also on NFS, where it is one server operation), so a reader sees either no entry
//!   or a complete one; a killed put leaves only a temporary directory, which lookups never see
//!   and [`Cache::open`] on the same host removes once its process is gone (a host cannot tell
//!   whether another host's process is alive, so it leaves theirs alone).
//! - No lock is taken, on one machine or across nodes: two processes computing the same key
//!   write identical bytes (results are deterministic) into temporary directories of their own,
//!   and the first rename wins; the other finds a verified entry there and discards its copy.
//! - [`Cache::get`] verifies every checksum; a damaged entry is [`Lookup::Corrupt`] (with the
//!   reason), and [`Cache::get_or_compute`] recomputes it, replaces it and counts it.
//!
//! Limitation: the description goes through `serde_json::Value`, which turns every non-finite
//! float into `null`; `+inf`, `-inf` and NaN in a parameter therefore give the same key.

use crate::error::Error;
use serde::{Deserialize, Serialize};
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// Version of the model and of everything else that shapes a cached result. Bump it when a
/// change to the code changes results: every key changes, so nothing stale is reused. The
/// versions and why each changed are listed in docs/history/runs.md.
pub const MODEL_VERSION: &str = "wrinkling-14";

/// Name of the manifest inside an entry.
pub const MANIFEST: &str = "MANIFEST.json";

const TMP_PREFIX: &str = ".tmp.";
const TRASH_PREFIX: &str = ".trash.";

/// Distinguishes concurrent puts from one process.
static COUNTER: AtomicU64 = AtomicU64::new(0);

/// `value` as canonical JSON: keys sorted at every level, no whitespace, serde_json's number
/// formatting. Independent of serde_json's `preserve_order` feature.
pub fn canonical_json(value: &serde_json::Value) -> String {
    let mut out = String::new();
    write_canonical(value, &mut out);
    out
}

fn write_canonical(v: &serde_json::Value, out: &mut String) {
    use serde_json::Value;
    match v {
        Value::Null | Value::Bool(_) | Value::Number(_) | Value::String(_) => {
            out.push_str(&v.to_string())
        }
        Value::Array(a) => {
            out.push('[');
            for (i, x) in a.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                write_canonical(x, out);
            }
            out.push(']');
        }
        Value::Object(m) => {
            let mut keys: Vec<&String> = m.keys().collect();
            keys.sort();
            out.push('{');
            for (i, k) in keys.into_iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                out.push_str(&Value::String(k.clone()).to_string());
                out.push(':');
                write_canonical(&m[k], out);
            }
            out.push('}');
        }
    }
}

/// A cache key: the blake3 hash of the canonical description.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Key {
    hash: blake3::Hash,
    /// `{"model_version":...,"task":...}` in canonical JSON, as hashed.
    pub canonical: String,
}

impl Key {
    /// Key of a task described by `task` (any serializable value), under [`MODEL_VERSION`].
    pub fn of<T: Serialize + ?Sized>(task: &T) -> Result<Key, Error> {
        let task = serde_json::to_value(task)
            .map_err(|e| Error::Other(format!("cache key: cannot describe task: {e}")))?;
        let desc = serde_json::json!({ "model_version": MODEL_VERSION, "task": task });
        let canonical = canonical_json(&desc);
        Ok(Key {
            hash: blake3::hash(canonical.as_bytes()),
            canonical,
        })
    }

    /// The 64 lower-case hex digits naming the entry.
    pub fn hex(&self) -> String {
        self.hash.to_hex().to_string()
    }
}

/// A verified cache entry: payload files by name, in the order they were put.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Entry {
    pub files: Vec<(String, Vec<u8>)>,
}

impl Entry {
    /// The bytes of payload file `name`.
    pub fn file(&self, name: &str) -> Option<&[u8]> {
        self.files
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, b)| b.as_slice())
    }
}

/// Result of a lookup.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Lookup {
    Hit(Entry),
    Miss,
    /// The entry exists but failed verification; the reason says how.
    Corrupt(String),
}

/// How [`Cache::get_or_compute`] obtained its payload.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Outcome {
    Hit,
    Computed,
    /// A damaged entry was found (reason), recomputed and replaced.
    Recomputed(String),
}

/// Counters for a figure's cost report.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Stats {
    pub hits: u64,
    pub misses: u64,
    /// Damaged entries recomputed, as `(key hex, reason)`.
    pub corrupt: Vec<(String, String)>,
}

/// One entry of [`Cache::list`].
#[derive(Clone, Debug)]
pub struct Listed {
    pub key: String,
    pub model_version: String,
    /// `{"model_version": ..., "task": ...}`, as hashed.
    pub description: serde_json::Value,
    /// Payload file names and sizes.
    pub files: Vec<(String, u64)>,
}

#[derive(Serialize, Deserialize)]
struct Manifest {
    key: String,
    model_version: String,
    /// The description the key hashes (parsed back from the canonical JSON).
    task: serde_json::Value,
    files: Vec<ManifestFile>,
}

#[derive(Serialize, Deserialize)]
struct ManifestFile {
    name: String,
    bytes: u64,
    blake3: String,
}

/// A cache rooted at a directory.
#[derive(Debug)]
pub struct Cache {
    dir: PathBuf,
    stats: Mutex<Stats>,
}

impl Cache {
    /// Opens (creating it if needed) the cache at `dir`, and removes temporary directories
    /// left by puts whose process no longer runs.
    pub fn open(dir: impl Into<PathBuf>) -> Result<Cache, Error> {
        let dir = dir.into();
        fs::create_dir_all(&dir).map_err(|e| Error::write(&dir, e))?;
        let cache = Cache {
            dir,
            stats: Mutex::new(Stats::default()),
        };
        cache.clean_leftovers();
        Ok(cache)
    }

    /// The cache directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Key of `task`; see [`Key::of`].
    pub fn key<T: Serialize + ?Sized>(&self, task: &T) -> Result<Key, Error> {
        Key::of(task)
    }

    /// Directory of the entry for `key` (which may not exist).
    pub fn entry_dir(&self, key: &Key) -> PathBuf {
        self.dir.join(key.hex())
    }

    /// Looks `key` up and verifies the entry. I/O failures other than a missing entry or a
    /// damaged file are errors.
    pub fn get(&self, key: &Key) -> Result<Lookup, Error> {
        let dir = self.entry_dir(key);
        let mpath = dir.join(MANIFEST);
        let manifest = match fs::read(&mpath) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Ok(if dir.exists() {
                    Lookup::Corrupt(format!("{MANIFEST} missing"))
                } else {
                    Lookup::Miss
                });
            }
            Err(e) => return Err(Error::read(&mpath, e)),
        };
        let m: Manifest = match serde_json::from_slice(&manifest) {
            Ok(m) => m,
            Err(e) => return Ok(Lookup::Corrupt(format!("{MANIFEST} unreadable: {e}"))),
        };
        if m.key != key.hex() {
            return Ok(Lookup::Corrupt(format!("{MANIFEST} names key {}", m.key)));
        }
        let mut files = Vec::with_capacity(m.files.len());
        for f in &m.files {
            if !valid_name(&f.name) {
                return Ok(Lookup::Corrupt(format!(
                    "{MANIFEST} lists invalid file name {:?}",
                    f.name
                )));
            }
            let p = dir.join(&f.name);
            let bytes = match fs::read(&p) {
                Ok(b) => b,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                    return Ok(Lookup::Corrupt(format!("{} missing", f.name)))
                }
                Err(e) => return Err(Error::read(&p, e)),
            };
            if bytes.len() as u64 != f.bytes {
                return Ok(Lookup::Corrupt(format!(
                    "{} has {} bytes, manifest says {}",
                    f.name,
                    bytes.len(),
                    f.bytes
                )));
            }
            let h = blake3::hash(&bytes).to_hex().to_string();
            if h != f.blake3 {
                return Ok(Lookup::Corrupt(format!("{} checksum mismatch", f.name)));
            }
            files.push((f.name.clone(), bytes));
        }
        Ok(Lookup::Hit(Entry { files }))
    }

    /// Stores `files` under `key`, atomically; replaces a damaged entry. If a valid entry
    /// appeared meanwhile (a concurrent put of the same task), it is kept.
    pub fn put(&self, key: &Key, files: &[(String, Vec<u8>)]) -> Result<(), Error> {
        self.put_iter(key, files.iter().map(|(n, b)| Ok((n.clone(), b.clone()))))
    }

    /// Like [`Cache::put`], with payload files produced one at a time (so large payloads need
    /// not all be in memory). An error from `files` abandons the put and leaves no entry.
    pub fn put_iter<I>(&self, key: &Key, files: I) -> Result<(), Error>
    where
        I: IntoIterator<Item = Result<(String, Vec<u8>), Error>>,
    {
        let hex = key.hex();
        let tmp = self.dir.join(format!(
            "{TMP_PREFIX}{}.{}.{hex}",
            owner(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let result = self.fill_and_publish(key, &tmp, files);
        if result.is_err() {
            let _ = fs::remove_dir_all(&tmp);
        }
        result
    }

    fn fill_and_publish<I>(&self, key: &Key, tmp: &Path, files: I) -> Result<(), Error>
    where
        I: IntoIterator<Item = Result<(String, Vec<u8>), Error>>,
    {
        fs::create_dir(tmp).map_err(|e| Error::write(tmp, e))?;
        let mut listed: Vec<ManifestFile> = Vec::new();
        for item in files {
            let (name, bytes) = item?;
            if !valid_name(&name) || listed.iter().any(|f| f.name == name) {
                return Err(Error::invalid(
                    "cache file name",
                    format!("{name:?}"),
                    &format!(
                        "must be unique, non-empty, without '/' or a leading '.', not {MANIFEST}"
                    ),
                ));
            }
            write_synced(&tmp.join(&name), &bytes)?;
            listed.push(ManifestFile {
                name,
                bytes: bytes.len() as u64,
                blake3: blake3::hash(&bytes).to_hex().to_string(),
            });
        }
        let manifest = Manifest {
            key: key.hex(),
            model_version: MODEL_VERSION.to_string(),
            task: serde_json::from_str(&key.canonical)
                .map_err(|e| Error::Other(format!("cache key description: {e}")))?,
            files: listed,
        };
        let mut mbytes = serde_json::to_vec_pretty(&manifest)
            .map_err(|e| Error::write(tmp.join(MANIFEST), e))?;
        mbytes.push(b'\n');
        write_synced(&tmp.join(MANIFEST), &mbytes)?;
        sync_dir(tmp);

        let target = self.entry_dir(key);
        match fs::rename(tmp, &target) {
            Ok(()) => {}
            Err(_) if target.exists() => {
                if let Lookup::Hit(_) = self.get(key)? {
                    // Another put of the same task won; results are deterministic, keep it.
                    fs::remove_dir_all(tmp).map_err(|e| Error::write(tmp, e))?;
                    return Ok(());
                }
                // Move the damaged entry aside (an instant with no entry is a miss, never a
                // half entry), publish ours, then delete it.
                let trash = self.dir.join(format!(
                    "{TRASH_PREFIX}{}.{}.{}",
                    owner(),
                    COUNTER.fetch_add(1, Ordering::Relaxed),
                    key.hex()
                ));
                fs::rename(&target, &trash).map_err(|e| Error::write(&target, e))?;
                fs::rename(tmp, &target).map_err(|e| Error::write(&target, e))?;
                let _ = fs::remove_dir_all(&trash);
            }
            Err(e) => return Err(Error::write(&target, e)),
        }
        sync_dir(&self.dir);
        Ok(())
    }

    /// The verified payload for `key`, computing and storing it with `compute` on a miss or a
    /// damaged entry.
    pub fn get_or_compute<F>(&self, key: &Key, compute: F) -> Result<(Entry, Outcome), Error>
    where
        F: FnOnce() -> Result<Vec<(String, Vec<u8>)>, Error>,
    {
        let outcome = match self.get(key)? {
            Lookup::Hit(e) => {
                self.stats.lock().unwrap().hits += 1;
                return Ok((e, Outcome::Hit));
            }
            Lookup::Miss => Outcome::Computed,
            Lookup::Corrupt(reason) => Outcome::Recomputed(reason),
        };
        let files = compute()?;
        self.put(key, &files)?;
        let mut s = self.stats.lock().unwrap();
        match &outcome {
            Outcome::Recomputed(reason) => s.corrupt.push((key.hex(), reason.clone())),
            _ => s.misses += 1,
        }
        Ok((Entry { files }, outcome))
    }

    /// Counters since [`Cache::open`].
    pub fn stats(&self) -> Stats {
        self.stats.lock().unwrap().clone()
    }

    /// Removes `.tmp.<pid>@<host>.*` / `.trash.<pid>@<host>.*` directories of this host whose
    /// process is gone (best effort: where liveness cannot be told, on another host or another
    /// platform, they stay, and are ignored by lookups anyway).
    fn clean_leftovers(&self) {
        let Ok(rd) = fs::read_dir(&self.dir) else {
            return;
        };
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let rest = name
                .strip_prefix(TMP_PREFIX)
                .or_else(|| name.strip_prefix(TRASH_PREFIX));
            let Some(rest) = rest else { continue };
            let Some((pid, rest)) = rest.split_once('@') else {
                continue;
            };
            // `<host>.<n>.<hex>`: host names may hold dots, the counter and key do not.
            let host = rest.rsplitn(3, '.').nth(2);
            let Ok(pid) = pid.parse::<u32>() else {
                continue;
            };
            if host == Some(hostname().as_str()) && pid != std::process::id() && !process_alive(pid)
            {
                let _ = fs::remove_dir_all(e.path());
            }
        }
    }
}

/// Every entry of the cache at `dir`: key, description and payload files from its manifest, in
/// key order. Read only (no [`Cache::open`], which cleans up): a listing, not a lookup, so
/// entries are not verified, and directories without a readable manifest are left out.
pub fn list(dir: &Path) -> Result<Vec<Listed>, Error> {
    let rd = fs::read_dir(dir).map_err(|e| Error::read(dir, e))?;
    let mut out = Vec::new();
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.len() != 64 || !name.bytes().all(|b| b.is_ascii_hexdigit()) {
            continue;
        }
        let Ok(bytes) = fs::read(e.path().join(MANIFEST)) else {
            continue;
        };
        let Ok(m) = serde_json::from_slice::<Manifest>(&bytes) else {
            continue;
        };
        out.push(Listed {
            key: m.key,
            model_version: m.model_version,
            description: m.task,
            files: m.files.into_iter().map(|f| (f.name, f.bytes)).collect(),
        });
    }
    out.sort_by(|a, b| a.key.cmp(&b.key));
    Ok(out)
}

/// `<pid>@<host>`: names the process owning a temporary directory, unique across the nodes
/// sharing a cache.
fn owner() -> String {
    format!("{}@{}", std::process::id(), hostname())
}

/// This machine's host name (Linux: the kernel's; elsewhere `$HOSTNAME` or `localhost`), without
/// characters that do not belong in a file name.
fn hostname() -> String {
    let name = fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_default();
    let name: String = name
        .trim()
        .chars()
        .filter(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
        .collect();
    if name.is_empty() {
        "localhost".into()
    } else {
        name
    }
}

/// Whether process `pid` may still be running.
fn process_alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        Path::new(&format!("/proc/{pid}")).exists()
    } else {
        true
    }
}

fn valid_name(name: &str) -> bool {
    !name.is_empty()
        && name != MANIFEST
        && !name.starts_with('.')
        && !name.contains(['/', '\\'])
        && name != ".."
}

fn write_synced(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    let mut f = fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
        .map_err(|e| Error::write(path, e))?;
    f.write_all(bytes).map_err(|e| Error::write(path, e))?;
    f.sync_all().map_err(|e| Error::write(path, e))
}

/// Makes directory entries durable; not every platform can open a directory, so best effort.
fn sync_dir(dir: &Path) {
    if let Ok(d) = fs::File::open(dir) {
        let _ = d.sync_all();
    }
}
