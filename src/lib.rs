//! # wrinkling
//!
//! Reference reproduction of Müller & Kierfeld, *Wrinkling of random and regular semiflexible
//! polymer networks*: random (Mikado) and triangular networks of semiflexible rods in a shear
//! cell, embedded in 3D, sheared quasi-statically and relaxed by energy minimisation.
//!
//! Data flows one way through the modules (see `DESIGN.md` in the shared spec):
//! [`network`] (generation) -> [`model`] (energy, gradient, sparse Hessian) -> [`solve`]
//! (minimisers over any [`solve::Problem`]) -> protocol and analysis -> figures, which write
//! typed [`headlines`] -> [`report`], which measures the paper's claims on them.
//! The model, its units and every choice the paper leaves open are fixed in `docs/model.md`.

pub mod analysis;
pub mod error;
pub mod figures;
pub mod headlines;
pub mod io;
pub mod model;
pub mod network;
pub mod numerics;
pub mod protocol;
pub mod report;
pub mod scene;
pub mod solve;
pub mod sparse;
pub mod theory;

pub use error::Error;
