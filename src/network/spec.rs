//! The description of a network realisation from which it is built (docs/model.md, "Networks"):
//! what a task names its network by.

use super::{random, triangular, Network, NetworkKind};
use crate::error::Error;
use serde::{Deserialize, Serialize};

/// A network realisation: a pure function of these fields (docs/model.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NetworkSpec {
    pub kind: NetworkKind,
    /// Random: `eta`; triangular: `eta'` (an integer).
    pub eta: f64,
    pub lx: f64,
    pub ly: f64,
    /// Seed of a random network (0 for triangular ones, which have none).
    pub seed: u64,
}

impl NetworkSpec {
    pub fn random(eta: f64, lx: f64, ly: f64, seed: u64) -> Self {
        NetworkSpec {
            kind: NetworkKind::Random,
            eta,
            lx,
            ly,
            seed,
        }
    }

    pub fn triangular(eta_prime: u32, lx: f64, ly: f64) -> Self {
        NetworkSpec {
            kind: NetworkKind::Triangular,
            eta: eta_prime as f64,
            lx,
            ly,
            seed: 0,
        }
    }

    pub fn build(&self) -> Result<Network, Error> {
        match self.kind {
            NetworkKind::Random => random::generate(self.eta, self.lx, self.ly, self.seed),
            NetworkKind::Triangular => {
                if self.eta.fract() != 0.0 || self.eta < 3.0 || self.eta > 1e6 {
                    return Err(Error::invalid("eta'", self.eta, "must be an integer >= 3"));
                }
                triangular::generate(self.eta as u32, self.lx, self.ly)
            }
        }
    }

    /// A short label: `random eta=47 seed 3`, `triangular eta'=30`.
    pub fn label(&self) -> String {
        match self.kind {
            NetworkKind::Random => format!("random eta={} seed {}", self.eta, self.seed),
            NetworkKind::Triangular => format!("triangular eta'={}", self.eta),
        }
    }
}
