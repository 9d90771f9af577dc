//! # wrinkling
//!
//! Reference reproduction of Müller & Kierfeld, *Wrinkling of random and regular semiflexible
//! polymer networks*: random (Mikado) and triangular networks of semiflexible rods in a shear
//! cell, embedded in 3D, sheared quasi-statically and relaxed by energy minimisation.
//!
//! Data flows one way through the layers:
//! [`network`] (generation) -> [`model`] (energy, gradient, sparse Hessian) -> [`solve`]
//! (minimisers over any [`solve::Problem`]) -> [`protocol`] (relaxation, sweeps, thresholds),
//! which fits its states with [`analysis`] -> [`scene`] (tasks, the task cache, the figures'
//! harness) -> [`figures`] which write typed [`headlines`] -> [`report`], which measures the paper's claims on them. [`io`] (exports, Parquet
//! tables, the content-addressed cache) serves the layers from the model up.
//!
//! Four modules stand beside the layers, each used by several of them:
//! - [`error`]: the crate's one error type;
//! - [`numerics`]: order-fixed compensated sums, below everything that sums;
//! - [`sparse`]: the symmetric sparse matrix the model builds and the solvers factorise;
//! - [`theory`]: continuum elasticity, the closed forms the protocol, the analysis and the
//!   figures compare with.
//!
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
