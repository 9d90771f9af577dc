//! What a task produced ([`Output`]) and how it is stored in the task cache: the rows of a
//! sweep as Parquet (with the task's description in the table's metadata), its end state in an
//! exact binary form, a threshold search as JSON, a kick loop as its tables and the rest as
//! JSON, a failure as its message.

use crate::error::Error;
use crate::model::{Dims, Material};
use crate::protocol::kick::KickLoop;
use crate::protocol::relax::State;
use crate::protocol::sweep::SweepRow;
use crate::protocol::threshold::HessianThreshold;

/// What a task produced.
#[derive(Clone, Debug)]
pub enum Output {
    Sweep {
        rows: Vec<SweepRow>,
        end: State,
    },
    Hessian(HessianThreshold),
    Kick {
        result: Box<KickLoop>,
        end: State,
    },
    /// The task failed with this error (deterministically: a failure is a result too, cached
    /// like any other so a rerun does not repeat it; figures report it).
    Failed(String),
}

impl Output {
    pub fn rows(&self) -> Result<&[SweepRow], Error> {
        match self {
            Output::Sweep { rows, .. } => Ok(rows),
            Output::Failed(e) => Err(Error::TaskFailed(e.clone())),
            Output::Hessian(_) => Err(Error::WrongOutput {
                task: "threshold",
                what: "sweep rows",
            }),
            Output::Kick { .. } => Err(Error::WrongOutput {
                task: "kick loop",
                what: "sweep rows",
            }),
        }
    }

    pub fn end(&self) -> Result<&State, Error> {
        match self {
            Output::Sweep { end, .. } | Output::Kick { end, .. } => Ok(end),
            Output::Failed(e) => Err(Error::TaskFailed(e.clone())),
            Output::Hessian(_) => Err(Error::WrongOutput {
                task: "threshold",
                what: "end state",
            }),
        }
    }

    pub fn threshold(&self) -> Result<&HessianThreshold, Error> {
        match self {
            Output::Hessian(t) => Ok(t),
            Output::Failed(e) => Err(Error::TaskFailed(e.clone())),
            Output::Sweep { .. } => Err(Error::WrongOutput {
                task: "sweep",
                what: "Hessian threshold",
            }),
            Output::Kick { .. } => Err(Error::WrongOutput {
                task: "kick loop",
                what: "Hessian threshold",
            }),
        }
    }

    pub fn kick_loop(&self) -> Result<&KickLoop, Error> {
        match self {
            Output::Kick { result, .. } => Ok(result.as_ref()),
            Output::Failed(e) => Err(Error::TaskFailed(e.clone())),
            Output::Sweep { .. } | Output::Hessian(_) => Err(Error::WrongOutput {
                task: "sweep or threshold",
                what: "kick loop",
            }),
        }
    }
}

/// Payload file names in a cache entry.
pub const ROWS_FILE: &str = "rows.parquet";
pub const STATE_FILE: &str = "state.bin";
pub const THRESHOLD_FILE: &str = "threshold.json";
pub const FAILED_FILE: &str = "failed.txt";
/// A kick loop: its tables (up, planar reference, reverse sweep; absent where empty) and the
/// rest of [`KickLoop`].
pub const KICK_UP_FILE: &str = "up.parquet";
pub const KICK_PLANAR_FILE: &str = "planar.parquet";
pub const KICK_DOWN_FILE: &str = "down.parquet";
pub const KICK_FILE: &str = "kick.json";

/// [`KickLoop`] but its tables.
#[derive(serde::Serialize, serde::Deserialize)]
struct KickRest {
    onset: Option<usize>,
    escape: Option<SweepRow>,
    kick_amplitude: Vec<f64>,
}

const STATE_MAGIC: &[u8; 8] = b"WRKSTAT1";

/// The cache payload of an output; `params` (the task description) goes into the Parquet
/// metadata so a table found on disk says how it was made.
pub fn encode(out: &Output, params: &serde_json::Value) -> Result<Vec<(String, Vec<u8>)>, Error> {
    Ok(match out {
        Output::Sweep { rows, end } => vec![
            (
                ROWS_FILE.into(),
                crate::io::parquet::to_bytes(rows, params)?,
            ),
            (STATE_FILE.into(), encode_state(end)),
        ],
        Output::Hessian(t) => {
            let mut b =
                serde_json::to_vec_pretty(t).map_err(|e| Error::payload(THRESHOLD_FILE, e))?;
            b.push(b'\n');
            vec![(THRESHOLD_FILE.into(), b)]
        }
        Output::Kick { result, end } => {
            let mut files = Vec::new();
            for (name, rows) in [
                (KICK_UP_FILE, &result.up),
                (KICK_PLANAR_FILE, &result.planar),
                (KICK_DOWN_FILE, &result.down),
            ] {
                if !rows.is_empty() {
                    files.push((name.into(), crate::io::parquet::to_bytes(rows, params)?));
                }
            }
            let rest = KickRest {
                onset: result.onset,
                escape: result.escape.clone(),
                kick_amplitude: result.kick_amplitude.clone(),
            };
            let mut b =
                serde_json::to_vec_pretty(&rest).map_err(|e| Error::payload(KICK_FILE, e))?;
            b.push(b'\n');
            files.push((KICK_FILE.into(), b));
            files.push((STATE_FILE.into(), encode_state(end)));
            files
        }
        Output::Failed(e) => vec![(FAILED_FILE.into(), e.as_bytes().to_vec())],
    })
}

/// Decodes a payload written by [`encode`]; any mismatch is an error naming the file.
pub fn decode(entry: &crate::io::cache::Entry) -> Result<Output, Error> {
    if let Some(b) = entry.file(FAILED_FILE) {
        return Ok(Output::Failed(String::from_utf8_lossy(b).into_owned()));
    }
    if let Some(b) = entry.file(THRESHOLD_FILE) {
        let t = serde_json::from_slice(b).map_err(|e| Error::payload(THRESHOLD_FILE, e))?;
        return Ok(Output::Hessian(t));
    }
    if let Some(b) = entry.file(KICK_FILE) {
        let rest: KickRest = serde_json::from_slice(b).map_err(|e| Error::payload(KICK_FILE, e))?;
        let table = |name: &str| -> Result<Vec<SweepRow>, Error> {
            match entry.file(name) {
                Some(b) => crate::io::parquet::rows(&crate::io::parquet::from_bytes(b)?.frame),
                None => Ok(Vec::new()),
            }
        };
        let state = entry
            .file(STATE_FILE)
            .ok_or_else(|| Error::payload(STATE_FILE, "missing from the cache entry"))?;
        return Ok(Output::Kick {
            result: Box::new(KickLoop {
                up: table(KICK_UP_FILE)?,
                planar: table(KICK_PLANAR_FILE)?,
                onset: rest.onset,
                escape: rest.escape,
                down: table(KICK_DOWN_FILE)?,
                kick_amplitude: rest.kick_amplitude,
            }),
            end: decode_state(state)?,
        });
    }
    let rows = entry
        .file(ROWS_FILE)
        .ok_or_else(|| Error::payload(ROWS_FILE, "missing from the cache entry"))?;
    let table = crate::io::parquet::from_bytes(rows)?;
    let rows = crate::io::parquet::rows(&table.frame)?;
    let state = entry
        .file(STATE_FILE)
        .ok_or_else(|| Error::payload(STATE_FILE, "missing from the cache entry"))?;
    Ok(Output::Sweep {
        rows,
        end: decode_state(state)?,
    })
}

/// Exact binary form of a state: magic, dims, `gamma`, `mu`, `kappa`, `n`, then `n` floats,
/// all little-endian.
fn encode_state(s: &State) -> Vec<u8> {
    let mut b = Vec::with_capacity(8 + 1 + 32 + 8 * s.x.len());
    b.extend_from_slice(STATE_MAGIC);
    b.push(s.dims.per_node() as u8);
    for v in [s.gamma, s.material.mu, s.material.kappa] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(&(s.x.len() as u64).to_le_bytes());
    for v in &s.x {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b
}

/// Decodes [`STATE_FILE`] as written by [`encode`]; a malformed file is an error naming it.
pub fn decode_state(b: &[u8]) -> Result<State, Error> {
    let bad = |why: &str| Error::payload(STATE_FILE, why);
    if b.len() < 41 || &b[..8] != STATE_MAGIC {
        return Err(bad("not a state (magic or length)"));
    }
    let dims = match b[8] {
        2 => Dims::Planar,
        3 => Dims::Spatial,
        _ => return Err(bad("unknown dimension")),
    };
    let f = |i: usize| f64::from_le_bytes(b[i..i + 8].try_into().expect("8 bytes"));
    let n = u64::from_le_bytes(b[33..41].try_into().expect("8 bytes")) as usize;
    if b.len() != 41 + 8 * n {
        return Err(bad("length does not match its count"));
    }
    Ok(State {
        dims,
        gamma: f(9),
        material: Material {
            mu: f(17),
            kappa: f(25),
        },
        x: (0..n).map(|k| f(41 + 8 * k)).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::cache::Entry;
    use crate::protocol::threshold::HzzPoint;

    /// A cached threshold must decode to the bits that were computed (JSON parsing is exact
    /// only with serde_json's `float_roundtrip`; without it this value came back 1 ulp off).
    #[test]
    fn cached_outputs_decode_to_the_computed_bits() {
        // Thresholds the quick fig2a computed (gamma_c, lambda_below, bracket start), and
        // extremes.
        let awkward = [
            0.00028536183876885654,
            1.1148119910530292e-17,
            0.00028536181995066664,
            0.0010215423510091942,
            1.8506304553187382e-16,
            0.0010215420499224289,
            8.09426128715991e-05,
            1.6323487909531617e-16,
            8.094258269002257e-05,
            0.000341782466813885,
            4.964329359689834e-16,
            0.00034178240277138564,
            3.114554607958957e-05,
            5.9973814960153766e-12,
            3.114553725349193e-05,
            0.00012459212833654674,
            5.3503055651734295e-12,
            0.00012459209683731662,
            9.956630183087614e-05,
            1.7000840139680057e-16,
            9.95662774741246e-05,
            3.132016361515666e-05,
            2.0285178628923085e-16,
            3.1320163615097604e-05,
            0.0004985277575847293,
            3.130360004307253e-12,
            0.0004985276838295091,
            0.0001252907603764507,
            1.0599194256558951e-10,
            0.00012529063693655261,
            0.0005013248796127959,
            2.446812378399636e-16,
            0.0005013248796116556,
            0.0012532551086812795,
            1.448895069970763e-16,
            0.0012532545108807128,
            1.0 / 3.0,
            -7.1e-300,
        ];
        let t = HessianThreshold {
            gamma_c: awkward[0],
            bracket: (awkward[1], awkward[2]),
            lambda_below: awkward[3],
            lambda_above: f64::MIN_POSITIVE,
            points: awkward
                .iter()
                .map(|&v| HzzPoint {
                    gamma: v,
                    lambda_min: -v,
                    lambda_error: v * 1e-3,
                    negative: 3,
                    energy: v,
                    converged: true,
                })
                .collect(),
            seconds: 0.1,
            factorizations: 17,
        };
        let files = encode(&Output::Hessian(t.clone()), &serde_json::json!({})).unwrap();
        let Output::Hessian(back) = decode(&Entry { files }).unwrap() else {
            panic!("not a threshold")
        };
        let bits = |h: &HessianThreshold| {
            let mut b = vec![
                h.gamma_c,
                h.bracket.0,
                h.bracket.1,
                h.lambda_below,
                h.lambda_above,
            ];
            for p in &h.points {
                b.extend([p.gamma, p.lambda_min, p.lambda_error, p.energy]);
            }
            b.into_iter().map(f64::to_bits).collect::<Vec<_>>()
        };
        assert_eq!(bits(&back), bits(&t));
        assert_eq!(back.factorizations, 17);
        // An entry recorded before the count decodes with none.
        let mut old = serde_json::to_value(&t).unwrap();
        old.as_object_mut().unwrap().remove("factorizations");
        let old: HessianThreshold = serde_json::from_value(old).unwrap();
        assert_eq!((old.factorizations, old.gamma_c), (0, t.gamma_c));

        let end = State {
            dims: Dims::Spatial,
            gamma: awkward[0],
            material: Material::from_lb(2.5e-3),
            x: awkward.to_vec(),
        };
        let back = decode_state(&encode_state(&end)).unwrap();
        assert_eq!(
            back.x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            end.x.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        assert_eq!(back.gamma.to_bits(), end.gamma.to_bits());
        assert!(
            decode_state(&encode_state(&end)[..40]).is_err(),
            "truncated state refused"
        );
    }
}
