//! One energy + gradient evaluation (and the Hessian) of random networks in 3D, and the cost of
//! each energy term alone (the kernels over every bond / triplet of the network).
//! Run: `cargo bench --bench energy` (or `just bench-energy`).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::hint::black_box;
use wrinkling::model::kernels::{self, Bond, V3};
use wrinkling::model::{Dims, Material, Model};
use wrinkling::network::random;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("energy");
    group.sample_size(30);
    for eta in [47.0, 54.0] {
        let net = random::generate(eta, 1.5, 1.5, 1).expect("network");
        let mut model = Model::new(&net, Material::from_lb(2.5e-3), Dims::Spatial);
        model.gamma = 0.05;
        let x: Vec<f64> = (0..model.dim())
            .map(|k| 1e-4 * ((k as f64) * 0.7).sin())
            .collect();
        let mut g = vec![0.0; x.len()];
        let id = format!("eta{eta}");
        group.bench_with_input(BenchmarkId::new("energy+gradient", &id), &x, |b, x| {
            b.iter(|| black_box(model.gradient(x, &mut g)))
        });
        group.bench_with_input(BenchmarkId::new("energy", &id), &x, |b, x| {
            b.iter(|| black_box(model.energy(x)))
        });
        group.bench_with_input(BenchmarkId::new("hessian", &id), &x, |b, x| {
            b.iter(|| black_box(model.hessian(x).values[0]))
        });
        // Per term: the kernels over the deformed bonds of this state.
        let pos = model.positions(&net, &x);
        let vec_of = |i: usize, j: usize| {
            let mut d = V3::new(
                pos[j][0] - pos[i][0],
                pos[j][1] - pos[i][1],
                pos[j][2] - pos[i][2],
            );
            d[0] -= net.lx * (d[0] / net.lx).round();
            d
        };
        let bonds: Vec<(Bond, f64)> = net
            .bonds
            .iter()
            .map(|b| {
                let v = vec_of(b.i, b.j);
                (Bond::new(v, v.norm() - b.l0), b.l0)
            })
            .collect();
        group.bench_function(BenchmarkId::new("stretch-term", &id), |b| {
            b.iter(|| {
                let mut s = 0.0;
                for (bond, l) in &bonds {
                    let (e, gr) = kernels::stretch(1.0, 6.25e-6, *l, bond);
                    s += e + gr[0];
                }
                black_box(s)
            })
        });
        group.bench_function(BenchmarkId::new("bend-term", &id), |b| {
            b.iter(|| {
                let mut s = 0.0;
                for t in &net.bends {
                    let (ba, bb) = (&bonds[t.a], &bonds[t.b]);
                    let (e, g1, _) = kernels::bend(6.25e-6, ba.1, bb.1, &ba.0, &bb.0);
                    s += e + g1[0];
                }
                black_box(s)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
