//! Out-of-plane perturbations that let a planar state find the wrinkled branch
//! (docs/model.md, "Shear protocol").
//!
//! - random: `z += eps N(0, 1)` on every free node, from a ChaCha8 stream of the given seed;
//! - sine: `z += eps sin(pi y / L_y) sin(2 pi n (x - y) / L_x)` with the node's current `x`
//!   (affinely sheared, without the periodic wrap: the sine is periodic in `x` anyway).

use crate::error::{check_finite, check_positive, Error};
use crate::model::{Dims, Model};
use crate::network::Network;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Perturbation {
    None,
    Random { eps: f64 },
    Sine { eps: f64, n: u32 },
}

impl Perturbation {
    /// Parses `none`, `random:EPS` or `sine:EPS[:N]` (`N = 1` by default).
    pub fn parse(s: &str) -> Result<Self, Error> {
        let bad = || {
            Error::invalid(
                "perturb",
                s,
                "must be none, random:EPS or sine:EPS[:N] with EPS >= 0 and N >= 1",
            )
        };
        let parts: Vec<&str> = s.split(':').collect();
        let eps = |t: &str| -> Result<f64, Error> {
            let v: f64 = t.parse().map_err(|_| bad())?;
            if v < 0.0 {
                return Err(bad());
            }
            check_finite("perturb eps", v)
        };
        match parts.as_slice() {
            ["none"] => Ok(Perturbation::None),
            ["random", e] => Ok(Perturbation::Random { eps: eps(e)? }),
            ["sine", e] => Ok(Perturbation::Sine { eps: eps(e)?, n: 1 }),
            ["sine", e, n] => {
                let n: u32 = n.parse().map_err(|_| bad())?;
                if n == 0 {
                    return Err(bad());
                }
                Ok(Perturbation::Sine { eps: eps(e)?, n })
            }
            _ => Err(bad()),
        }
    }

    /// Adds the perturbation to the `z` components of a spatial state. `seed` drives the random
    /// kind only.
    pub fn apply(
        &self,
        net: &Network,
        model: &Model,
        x: &mut [f64],
        seed: u64,
    ) -> Result<(), Error> {
        if matches!(self, Perturbation::None) {
            return Ok(());
        }
        if model.dims != Dims::Spatial {
            return Err(Error::invalid(
                "perturb",
                self.label(),
                "moves z; a planar run has no z",
            ));
        }
        match *self {
            Perturbation::None => {}
            Perturbation::Random { eps } => {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                for f in 0..model.free_nodes() {
                    let r: f64 = rng.sample(StandardNormal);
                    x[3 * f + 2] += eps * r;
                }
            }
            Perturbation::Sine { eps, n } => {
                check_positive("ly", net.ly)?;
                for f in 0..model.free_nodes() {
                    let p = net.nodes[model.node_of(f)].pos;
                    let (px, py) = (p[0] + model.gamma * p[1] + x[3 * f], p[1] + x[3 * f + 1]);
                    x[3 * f + 2] += eps
                        * libm::sin(PI * py / net.ly)
                        * libm::sin(2.0 * PI * n as f64 * (px - py) / net.lx);
                }
            }
        }
        Ok(())
    }

    /// A warning when this perturbation will fold segments: a random kick moves neighbouring
    /// nodes independently, so one above the shortest half-bond of `net` turns short segments
    /// out of plane (a kick of 1e-3 on random `eta = 47` starts 4000 times above the planar
    /// energy). A sine kick moves neighbours together and never does.
    pub fn fold_warning(&self, net: &Network) -> Option<String> {
        let Perturbation::Random { eps } = *self else {
            return None;
        };
        let shortest = net.bonds.iter().map(|b| b.l0).fold(f64::INFINITY, f64::min);
        (eps > shortest).then(|| {
            format!(
                "the random kick {eps:e} exceeds the shortest half-bond ({shortest:.2e}) {:.0}-fold: \
                 short segments will be folded out of plane before the minimiser starts",
                eps / shortest
            )
        })
    }

    /// The amplitude `eps` (0 for none).
    pub fn eps(&self) -> f64 {
        match *self {
            Perturbation::None => 0.0,
            Perturbation::Random { eps } | Perturbation::Sine { eps, .. } => eps,
        }
    }

    /// As the command line and the configurations write it: `random:1e-10`, `sine:1e-6:1`.
    pub fn label(&self) -> String {
        match self {
            Perturbation::None => "none".into(),
            Perturbation::Random { eps } => format!("random:{eps:?}"),
            Perturbation::Sine { eps, n } => format!("sine:{eps:?}:{n}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_random_kick_above_the_shortest_half_bond_is_warned_about() {
        let net = crate::network::random::generate(20.0, 1.0, 1.0, 3).unwrap();
        let shortest = net.bonds.iter().map(|b| b.l0).fold(f64::INFINITY, f64::min);
        let warn = Perturbation::Random {
            eps: 10.0 * shortest,
        }
        .fold_warning(&net);
        assert!(warn.is_some_and(|w| w.contains("10-fold")));
        let below = Perturbation::Random {
            eps: 0.5 * shortest,
        };
        assert_eq!(below.fold_warning(&net), None);
        let sine = Perturbation::Sine { eps: 1.0, n: 1 };
        assert_eq!(sine.fold_warning(&net), None);
    }

    #[test]
    fn parses_and_rejects() {
        assert_eq!(
            Perturbation::parse("random:1e-3").unwrap(),
            Perturbation::Random { eps: 1e-3 }
        );
        assert_eq!(
            Perturbation::parse("sine:0.01").unwrap(),
            Perturbation::Sine { eps: 0.01, n: 1 }
        );
        assert_eq!(
            Perturbation::parse("sine:0.01:3").unwrap(),
            Perturbation::Sine { eps: 0.01, n: 3 }
        );
        for bad in [
            "random",
            "random:-1",
            "sine:x",
            "sine:1:0",
            "gauss:1",
            "random:nan",
            "sine:1:2:3",
        ] {
            assert!(Perturbation::parse(bad).is_err(), "{bad}");
        }
    }
}
