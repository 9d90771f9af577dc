//! Continuum predictions for a realised network (MODEL.md, "CET predictions"), with the
//! realised density and aspect ratio, as every figure compares against them.

use super::task::NetworkSpec;
use crate::error::Error;
use crate::network::NetworkKind;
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
        let g = match spec.kind {
            NetworkKind::Random => theory::shear_modulus_random(1.0, 1.0, st.eta)?,
            NetworkKind::Triangular => theory::shear_modulus_triangular(1.0, st.l_c)?,
        };
        let b = theory::bending_stiffness(g, lb * lb, 1.0)?;
        Ok(Continuum {
            eta: st.eta,
            l_c: st.l_c,
            lx: net.lx,
            ly: net.ly,
            g,
            y: theory::young_modulus(g),
            b,
            gamma_c_eq1: theory::gamma_c_eq1(b, g, net.ly, net.ly / net.lx)?,
            gamma_c_plate: theory::gamma_c_plate(b, g, net.lx, net.ly)?,
        })
    }
}
