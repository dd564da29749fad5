//! Cost of each operator per particle on a 10 % perturbed lattice (quintic spline, h = 1.3Δx,
//! about 47 neighbours): pair table, number density, gradient correction, corrected gradient,
//! each Laplacian stencil and one stencil application.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use tripsph_operators::*;
use tripsph_validation::lattice::Setup;

fn bench_operators(c: &mut Criterion) {
    let mut group = c.benchmark_group("operators");
    group.sample_size(20);
    for n in [100, 316] {
        let s = Setup::lattice(n, 0.1, true, 1);
        let np = s.positions.len();
        group.throughput(Throughput::Elements(np as u64));
        let disc = Discretisation::new(&s.lists, &s.pairs, &s.volumes);
        let corr = GradientCorrection::new(&disc);
        let f: Vec<f64> = s.positions.iter().map(|p| p.x.sin() * p.y).collect();
        let mut pairs = s.pairs.clone();
        group.bench_function(BenchmarkId::new("pair_table", np), |b| {
            b.iter(|| pairs.update(&s.positions, &s.domain, &s.lists, &s.kernel))
        });
        group.bench_function(BenchmarkId::new("number_density", np), |b| {
            b.iter(|| black_box(number_density(&s.lists, &s.pairs)))
        });
        group.bench_function(BenchmarkId::new("gradient_correction", np), |b| {
            b.iter(|| black_box(GradientCorrection::new(&disc)))
        });
        group.bench_function(BenchmarkId::new("corrected_gradient", np), |b| {
            b.iter(|| black_box(corrected_gradient(&disc, &corr, &f)))
        });
        for form in ALL_LAPLACIAN_FORMS {
            group.bench_function(BenchmarkId::new(format!("stencil_{}", form.name()), np), |b| {
                b.iter(|| black_box(laplacian_stencil(&disc, form, s.kernel.h())))
            });
        }
        let st = laplacian_stencil(&disc, LaplacianForm::Standard, s.kernel.h());
        group.bench_function(BenchmarkId::new("stencil_apply", np), |b| {
            b.iter(|| black_box(st.apply(&disc, &f)))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_operators);
criterion_main!(benches);
