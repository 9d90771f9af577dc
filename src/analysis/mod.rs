//! Observables and fits of docs/model.md section "Observables": wrinkle-mode fits
//! ([`wrinkle_fit`]), linear/power-law fits and the paper's `gamma_c` extrapolation ([`fits`]),
//! and the amplitude collapse ([`collapse`]). Pure functions of positions, heights and
//! tabulated results; nothing here runs a model.

pub mod collapse;
pub mod fits;
pub mod wrinkle_fit;
