//! Task cache and Parquet tables: keys, verification, crash safety.

mod common;

use serde::Serialize;
use std::fs;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use wrinkling::io::cache::{Cache, Key, Lookup, Outcome, MANIFEST, MODEL_VERSION};
use wrinkling::io::parquet;
use wrinkling::protocol::sweep::SweepRow;

/// A fresh directory per test (tests run in parallel in one process).
fn scratch(name: &str) -> PathBuf {
    common::scratch_dir("cache", name)
}

#[derive(Clone, Serialize)]
struct Params {
    kind: String,
    eta: f64,
    lb: f64,
    seed: u64,
    solver: String,
    tolerance: f64,
    path: Vec<f64>,
}

fn params() -> Params {
    Params {
        kind: "triangular".into(),
        eta: 20.0,
        lb: 1e-3,
        seed: 7,
        solver: "newton".into(),
        tolerance: 1e-10,
        path: vec![0.0, 0.05, 0.1],
    }
}

fn payload() -> Vec<(String, Vec<u8>)> {
    vec![
        ("result.json".into(), br#"{"gamma_c":0.0123}"#.to_vec()),
        (
            "rows.bin".into(),
            (0..4096u32).map(|i| (i % 251) as u8).collect(),
        ),
    ]
}

#[test]
fn round_trip_and_hit_statistics() {
    let dir = scratch("roundtrip");
    let cache = Cache::open(&dir).unwrap();
    let key = cache.key(&params()).unwrap();
    assert_eq!(cache.get(&key).unwrap(), Lookup::Miss);
    let mut calls = 0;
    let (e, o) = cache
        .get_or_compute(&key, || {
            calls += 1;
            Ok(payload())
        })
        .unwrap();
    assert_eq!((o, e.files.clone()), (Outcome::Computed, payload()));
    let (e2, o2) = cache
        .get_or_compute(&key, || {
            calls += 1;
            Ok(payload())
        })
        .unwrap();
    assert_eq!((o2, &e2), (Outcome::Hit, &e));
    assert_eq!(calls, 1);
    assert_eq!(e2.file("result.json").unwrap(), br#"{"gamma_c":0.0123}"#);
    let s = cache.stats();
    assert_eq!((s.hits, s.misses, s.corrupt.len()), (1, 1, 0));
    // The entry is the key's directory, nothing else is left in the cache directory.
    let names: Vec<String> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec![key.hex()]);
    // Bad payload names are refused and leave no entry.
    let k2 = Key::of(&"other").unwrap();
    for bad in ["", MANIFEST, ".hidden", "a/b"] {
        assert!(
            cache.put(&k2, &[(bad.to_string(), vec![1])]).is_err(),
            "{bad:?}"
        );
    }
    assert_eq!(cache.get(&k2).unwrap(), Lookup::Miss);
    fs::remove_dir_all(&dir).unwrap();
}

/// A pinned key: any change to the canonical form, the hash or MODEL_VERSION shows up here.
/// If the change is intended (e.g. a MODEL_VERSION bump), update the pins.
#[test]
fn key_is_pinned() {
    let key = Key::of(&params()).unwrap();
    assert_eq!(MODEL_VERSION, "wrinkling-14");
    assert_eq!(
        key.canonical,
        r#"{"model_version":"wrinkling-14","task":{"eta":20.0,"kind":"triangular","lb":0.001,"path":[0.0,0.05,0.1],"seed":7,"solver":"newton","tolerance":1e-10}}"#
    );
    assert_eq!(key.hex(), PINNED_HEX);
}

const PINNED_HEX: &str = "6cf75e1eac0807b91c5c8efe5d6bc7d19534c03b5779d9d5cf41f5ee32973c07";

#[test]
fn key_changes_with_every_parameter_and_not_with_field_order() {
    let base = Key::of(&params()).unwrap();
    let variants: Vec<(&str, Params)> = vec![
        (
            "kind",
            Params {
                kind: "random".into(),
                ..params()
            },
        ),
        (
            "eta",
            Params {
                eta: 20.000000000000004,
                ..params()
            },
        ),
        (
            "lb",
            Params {
                lb: 1.0000000000000002e-3,
                ..params()
            },
        ),
        (
            "seed",
            Params {
                seed: 8,
                ..params()
            },
        ),
        (
            "solver",
            Params {
                solver: "fire".into(),
                ..params()
            },
        ),
        (
            "tolerance",
            Params {
                tolerance: 1e-9,
                ..params()
            },
        ),
        (
            "path",
            Params {
                path: vec![0.0, 0.05],
                ..params()
            },
        ),
    ];
    let mut seen = vec![base.hex()];
    for (name, p) in variants {
        let k = Key::of(&p).unwrap();
        assert!(
            !seen.contains(&k.hex()),
            "changing {name} must change the key"
        );
        seen.push(k.hex());
    }
    // The same description with its keys in another order (at two levels) gives the same key.
    let a: serde_json::Value =
        serde_json::from_str(r#"{"a":1,"b":{"x":1.5,"y":[1,2]},"c":"s"}"#).unwrap();
    let b: serde_json::Value =
        serde_json::from_str(r#"{"c":"s","b":{"y":[1,2],"x":1.5},"a":1}"#).unwrap();
    assert_eq!(Key::of(&a).unwrap(), Key::of(&b).unwrap());
    // A struct and the equivalent JSON document agree; an integer and a float do not.
    let v = serde_json::to_value(params()).unwrap();
    assert_eq!(Key::of(&v).unwrap(), base);
    assert_ne!(
        Key::of(&serde_json::json!({"eta": 20})).unwrap(),
        Key::of(&serde_json::json!({"eta": 20.0})).unwrap()
    );
}

#[test]
fn corrupted_payload_is_detected_reported_and_recomputed() {
    let dir = scratch("corrupt");
    let cache = Cache::open(&dir).unwrap();
    let key = cache.key(&params()).unwrap();
    cache.put(&key, &payload()).unwrap();
    let f = cache.entry_dir(&key).join("rows.bin");
    let mut bytes = fs::read(&f).unwrap();
    bytes[1000] ^= 0x01;
    fs::write(&f, &bytes).unwrap();
    match cache.get(&key).unwrap() {
        Lookup::Corrupt(reason) => assert!(reason.contains("rows.bin"), "{reason}"),
        other => panic!("expected a corrupt entry, got {other:?}"),
    }
    let mut calls = 0;
    let (e, o) = cache
        .get_or_compute(&key, || {
            calls += 1;
            Ok(payload())
        })
        .unwrap();
    assert!(
        matches!(&o, Outcome::Recomputed(r) if r.contains("checksum")),
        "{o:?}"
    );
    assert_eq!((calls, e.files), (1, payload()));
    assert_eq!(
        cache.get(&key).unwrap(),
        Lookup::Hit(wrinkling::io::cache::Entry { files: payload() })
    );
    let s = cache.stats();
    assert_eq!((s.hits, s.misses), (0, 0));
    assert_eq!(s.corrupt.len(), 1);
    assert_eq!(s.corrupt[0].0, key.hex());
    // A deleted payload file and a truncated one are caught as well.
    fs::remove_file(cache.entry_dir(&key).join("result.json")).unwrap();
    assert!(matches!(cache.get(&key).unwrap(), Lookup::Corrupt(r) if r.contains("missing")));
    cache.put(&key, &payload()).unwrap();
    fs::write(cache.entry_dir(&key).join("rows.bin"), &bytes[..100]).unwrap();
    assert!(matches!(cache.get(&key).unwrap(), Lookup::Corrupt(r) if r.contains("bytes")));
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn truncated_or_missing_manifest_is_corrupt_and_recomputed() {
    let dir = scratch("manifest");
    let cache = Cache::open(&dir).unwrap();
    let key = cache.key(&params()).unwrap();
    cache.put(&key, &payload()).unwrap();
    let m = cache.entry_dir(&key).join(MANIFEST);
    let full = fs::read(&m).unwrap();
    fs::write(&m, &full[..full.len() / 2]).unwrap();
    assert!(matches!(cache.get(&key).unwrap(), Lookup::Corrupt(r) if r.contains("unreadable")));
    let (_, o) = cache.get_or_compute(&key, || Ok(payload())).unwrap();
    assert!(matches!(o, Outcome::Recomputed(_)));
    assert_eq!(
        fs::read(&m).unwrap(),
        full,
        "the replaced entry is the original one"
    );
    fs::remove_file(&m).unwrap();
    assert!(matches!(cache.get(&key).unwrap(), Lookup::Corrupt(r) if r.contains("missing")));
    // A manifest of another key (an entry copied by hand) is not trusted.
    let other = Key::of(&"other").unwrap();
    cache.put(&other, &payload()).unwrap();
    fs::copy(cache.entry_dir(&other).join(MANIFEST), &m).unwrap();
    assert!(matches!(cache.get(&key).unwrap(), Lookup::Corrupt(r) if r.contains("names key")));
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn leftover_temp_dirs_are_ignored_and_cleaned() {
    let dir = scratch("leftover");
    let key = Key::of(&params()).unwrap();
    let host = fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_default();
    // A put killed half-way: a temporary directory named for its process, host and key, no
    // manifest. Pid 4000000000 is above Linux's pid_max, so no such process runs here; our
    // own pid is alive; another node's process cannot be checked from here (a shared cache).
    let dead = dir.join(format!(".tmp.4000000000@{host}.0.{}", key.hex()));
    let alive = dir.join(format!(
        ".tmp.{}@{host}.999.{}",
        std::process::id(),
        key.hex()
    ));
    let elsewhere = dir.join(format!(
        ".tmp.4000000000@other-node.cluster.0.{}",
        key.hex()
    ));
    for d in [&dead, &alive, &elsewhere] {
        fs::create_dir_all(d).unwrap();
        fs::write(d.join("rows.bin"), b"half").unwrap();
    }
    let cache = Cache::open(&dir).unwrap();
    if cfg!(target_os = "linux") && !host.is_empty() {
        assert!(!dead.exists(), "a dead process's temp dir is removed");
    }
    assert!(alive.exists(), "a live process's temp dir is left alone");
    assert!(elsewhere.exists(), "another host's temp dir is left alone");
    assert_eq!(cache.get(&key).unwrap(), Lookup::Miss);
    cache.put(&key, &payload()).unwrap();
    assert!(matches!(cache.get(&key).unwrap(), Lookup::Hit(_)));
    fs::remove_dir_all(&dir).unwrap();
}

/// Jobs sharing a cache directory compute the same task at once: each writes the same bytes
/// into a temporary directory of its own, one rename wins, every put succeeds, and the entry
/// is the one a sole put makes, with nothing left behind.
#[test]
fn concurrent_puts_of_one_key_leave_one_entry() {
    let dir = scratch("race");
    let key = Key::of(&params()).unwrap();
    let files = payload();
    std::thread::scope(|s| {
        for _ in 0..8 {
            s.spawn(|| {
                let cache = Cache::open(&dir).unwrap();
                for _ in 0..5 {
                    cache.put(&key, &files).unwrap();
                    assert!(matches!(cache.get(&key).unwrap(), Lookup::Hit(_)));
                }
            });
        }
    });
    let names: Vec<String> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec![key.hex()], "one entry, no temporary directory");
    let sole = scratch("race-sole");
    Cache::open(&sole).unwrap().put(&key, &files).unwrap();
    let list = |d: &Path| {
        let mut v: Vec<_> = fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        v.sort();
        v
    };
    let (a, b) = (dir.join(key.hex()), sole.join(key.hex()));
    assert_eq!(list(&a), list(&b));
    for n in list(&a) {
        assert!(
            fs::read(a.join(&n)).unwrap() == fs::read(b.join(&n)).unwrap(),
            "{n:?}"
        );
    }
    fs::remove_dir_all(&dir).unwrap();
    fs::remove_dir_all(&sole).unwrap();
}

fn sweep_rows(n: usize) -> Vec<SweepRow> {
    (0..n)
        .map(|i| {
            let g = 1e-3 * i as f64;
            SweepRow {
                gamma: g,
                e_stretch: 0.5 * g * g,
                e_bend: (g * 7.0).sin().abs() * 1e-4,
                e_total: 0.5 * g * g + (g * 7.0).sin().abs() * 1e-4,
                amplitude: (g - 0.01).max(0.0).sqrt(),
                mode_n: 1 + (i % 3) as u32,
                wavelength: 1.0 / (1.0 + (i % 3) as f64),
                r2: if i == 0 {
                    f64::NAN
                } else {
                    1.0 - 1.0 / i as f64
                },
                r2_plus: 1.0 / (1.0 + i as f64),
                max_z: g.sqrt(),
                steps: i % 4 + 1,
                iterations: 10 * i,
                evaluations: 13 * i,
                factorizations: 3 * i,
                seconds: 0.0,
                converged: i % 17 != 0,
                stop_reason: if i % 17 == 0 {
                    "max_iterations"
                } else {
                    "gradient"
                }
                .into(),
                max_force: if i == 5 {
                    f64::INFINITY
                } else {
                    1e-11 * i as f64
                },
                gradient_floor: 1e-14,
            }
        })
        .collect()
}

#[test]
fn parquet_round_trip_with_metadata_is_exact_and_deterministic() {
    let dir = scratch("parquet");
    let rows = sweep_rows(1000);
    let meta = serde_json::json!({"network": {"kind": "triangular", "eta": 20.0},
        "lb": 1e-3, "seed": 7, "solver": {"kind": "newton", "tol": 1e-10}});
    let t0 = Instant::now();
    let bytes = parquet::to_bytes(&rows, &meta).unwrap();
    let t_encode = t0.elapsed();
    assert_eq!(
        parquet::to_bytes(&rows, &meta).unwrap(),
        bytes,
        "same input, same bytes"
    );
    let path = dir.join("sweep.parquet");
    let t0 = Instant::now();
    parquet::write_rows(&path, &rows, &meta).unwrap();
    let t_write = t0.elapsed();
    assert_eq!(fs::read(&path).unwrap(), bytes);
    let t0 = Instant::now();
    let table = parquet::read(&path).unwrap();
    let t_read = t0.elapsed();
    println!(
        "parquet, 1000 SweepRows x 19 columns: {} bytes; encode {:.2} ms, write (atomic, \
         fsync) {:.2} ms, read {:.2} ms",
        bytes.len(),
        t_encode.as_secs_f64() * 1e3,
        t_write.as_secs_f64() * 1e3,
        t_read.as_secs_f64() * 1e3
    );

    assert_eq!(table.params().unwrap(), meta);
    assert_eq!(table.model_version(), Some(MODEL_VERSION));
    let df = &table.frame;
    assert_eq!(df.shape(), (1000, 19));
    let names: Vec<String> = df
        .get_column_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    assert_eq!(&names[..4], ["gamma", "e_stretch", "e_bend", "e_total"]);
    assert_eq!(names[18], "gradient_floor");
    assert!(df.equals_missing(&parquet::frame(&rows).unwrap()));
    // Bits, NaN and infinity survive.
    let col = |n: &str| df.column(n).unwrap().f64().unwrap().clone();
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(col("e_bend").get(i).unwrap().to_bits(), r.e_bend.to_bits());
        assert_eq!(col("r2").get(i).unwrap().to_bits(), r.r2.to_bits());
        assert_eq!(
            col("max_force").get(i).unwrap().to_bits(),
            r.max_force.to_bits()
        );
    }
    let conv = df.column("converged").unwrap().bool().unwrap().clone();
    assert_eq!(conv.get(17), Some(false));
    let reason = df.column("stop_reason").unwrap().str().unwrap().clone();
    assert_eq!(reason.get(34), Some("max_iterations"));
    let steps = df.column("steps").unwrap().u64().unwrap().clone();
    assert_eq!(steps.get(6), Some(3));
    // Nested values are refused with the field's name.
    #[derive(Serialize)]
    struct Nested {
        a: f64,
        v: Vec<f64>,
    }
    let err = parquet::frame(&[Nested { a: 1.0, v: vec![] }])
        .unwrap_err()
        .to_string();
    assert!(err.contains("field v"), "{err}");
    // A truncated file is an error naming the file.
    fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    let err = parquet::read(&path).unwrap_err().to_string();
    assert!(err.contains("sweep.parquet"), "{err}");
    fs::remove_dir_all(&dir).unwrap();
}

/// Environment variable that turns the kill test's child into the slow writer.
const CHILD_ENV: &str = "WRINKLING_CACHE_KILL_CHILD";
const CHILD_FILES: usize = 40;

fn child_file(k: usize) -> (String, Vec<u8>) {
    let bytes = (0..65536usize)
        .map(|i| ((i * 31 + k * 7) % 251) as u8)
        .collect();
    (format!("part{k:02}.bin"), bytes)
}

fn child_key() -> Key {
    Key::of(&serde_json::json!({"task": "kill-test", "files": CHILD_FILES})).unwrap()
}

/// Kills a process in the middle of a put (SIGKILL); the cache then has no visible entry,
/// the leftover is cleaned, and a rerun gives the entry an uninterrupted put gives.
#[test]
fn killed_put_leaves_no_half_entry() {
    if let Ok(spec) = std::env::var(CHILD_ENV) {
        // Child: put slowly, reporting progress, until killed.
        let (dir, progress) = spec.split_once('|').unwrap();
        let cache = Cache::open(dir).unwrap();
        let progress = PathBuf::from(progress);
        let files = (0..CHILD_FILES).map(|k| {
            fs::write(&progress, k.to_string()).unwrap();
            std::thread::sleep(Duration::from_millis(50));
            Ok(child_file(k))
        });
        cache.put_iter(&child_key(), files).unwrap();
        // Not reached when the parent kills in time; the parent then fails.
        return;
    }
    let root = scratch("kill");
    let dir = root.join("data");
    let progress = root.join("progress");
    let mut child = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "killed_put_leaves_no_half_entry",
            "--exact",
            "--test-threads=1",
        ])
        .env(
            CHILD_ENV,
            format!("{}|{}", dir.display(), progress.display()),
        )
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    loop {
        let k: usize = fs::read_to_string(&progress)
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(0);
        if k >= 5 {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "child made no progress"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL on Unix
    let status = child.wait().unwrap();
    assert!(!status.success());

    let key = child_key();
    let leftovers: Vec<PathBuf> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with(".tmp.")
        })
        .collect();
    assert_eq!(leftovers.len(), 1, "the kill happened mid-put");
    let written = fs::read_dir(&leftovers[0]).unwrap().count();
    assert!(
        (4..CHILD_FILES).contains(&written),
        "part of the payload was on disk: {written}"
    );
    assert!(!leftovers[0].join(MANIFEST).exists());
    assert!(!dir.join(key.hex()).exists(), "no entry is visible");

    let cache = Cache::open(&dir).unwrap();
    assert!(!leftovers[0].exists(), "the dead put's temp dir is cleaned");
    assert_eq!(cache.get(&key).unwrap(), Lookup::Miss);
    let all: Vec<_> = (0..CHILD_FILES).map(child_file).collect();
    let (_, o) = cache.get_or_compute(&key, || Ok(all.clone())).unwrap();
    assert_eq!(o, Outcome::Computed);

    // An uninterrupted put elsewhere gives the same entry, byte for byte (manifest included).
    let clean = Cache::open(root.join("clean")).unwrap();
    clean.put(&key, &all).unwrap();
    assert_same_dir(&cache.entry_dir(&key), &clean.entry_dir(&key));
    fs::remove_dir_all(&root).unwrap();
}

fn assert_same_dir(a: &Path, b: &Path) {
    let list = |d: &Path| {
        let mut v: Vec<_> = fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        v.sort();
        v
    };
    let (la, lb) = (list(a), list(b));
    assert_eq!(la, lb);
    assert_eq!(la.len(), CHILD_FILES + 1);
    for n in la {
        assert!(
            fs::read(a.join(&n)).unwrap() == fs::read(b.join(&n)).unwrap(),
            "{n:?}"
        );
    }
}

/// A table's parameters are in its Arrow schema's metadata too (what pyarrow shows as
/// `schema.metadata` and pandas as `DataFrame.attrs`), the same as in the file's key-value
/// metadata, read back from the file.
#[test]
fn a_tables_parameters_are_in_its_arrow_schema_metadata() {
    let dir = scratch("arrow-md");
    let path = dir.join("rows.parquet");
    let params = serde_json::json!({"lb": 2.5e-3, "spec": {"solver": "cg", "ftol": 1e-2}});
    parquet::write_rows(&path, &sweep_rows(4), &params).unwrap();
    let t = parquet::read(&path).unwrap();
    let schema = &t.schema_metadata;
    assert_eq!(
        schema.get(parquet::PARAMS_KEY),
        t.metadata.get(parquet::PARAMS_KEY)
    );
    assert_eq!(
        schema.get(parquet::MODEL_VERSION_KEY).map(String::as_str),
        Some(MODEL_VERSION)
    );
    let attrs: serde_json::Value =
        serde_json::from_str(&schema[parquet::PANDAS_ATTRS_KEY]).unwrap();
    assert_eq!(attrs[parquet::PARAMS_KEY], params);
    assert_eq!(attrs[parquet::MODEL_VERSION_KEY], MODEL_VERSION);
    assert_eq!(t.params().unwrap(), params);
    assert_eq!(t.frame.height(), 4);
    fs::remove_dir_all(&dir).unwrap();
}
