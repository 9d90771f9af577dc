//! One relaxation: a [`Model`] at fixed strain as a [`Problem`] for the minimisers.

use crate::model::Model;
use crate::solve::Problem;
use crate::sparse::SymCsc;

impl Problem for Model {
    fn dim(&self) -> usize {
        Model::dim(self)
    }
    fn energy(&mut self, x: &[f64]) -> f64 {
        Model::energy(self, x)
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        Model::gradient(self, x, g)
    }
    fn hessian(&mut self, x: &[f64]) -> Option<&SymCsc> {
        Some(Model::hessian(self, x))
    }
}
