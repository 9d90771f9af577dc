//! Continuum predictions for a realised network (docs/model.md, "Continuum theory"; computed by [`theory::Predictions`]), with the
//! realised density and aspect ratio, as every figure compares against them.

use crate::error::Error;
use crate::network::NetworkSpec;
use crate::theory;

#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct Continuum {
    pub eta: f64,
    pub l_c: f64,
    pub lx: f64,
    pub ly: f64,
    pub g: f64,
    pub y: f64,
    pub b: f64,
    pub gamma_c_eq1: f64,
    pub gamma_c_plate: f64,
}

impl Continuum {
    pub fn of(spec: &NetworkSpec, lb: f64) -> Result<Self, Error> {
        let net = spec.build()?;
        let st = net.stats();
        let p = theory::Predictions::of(&net, lb)?;
        Ok(Continuum {
            eta: st.eta,
            l_c: st.l_c,
            lx: net.lx,
            ly: net.ly,
            g: p.g,
            y: p.y,
            b: p.b,
            gamma_c_eq1: p.gamma_c_eq1,
            gamma_c_plate: p.gamma_c_plate,
        })
    }
}
