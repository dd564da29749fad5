//! Cost of one kernel evaluation (W and ∇W) per kind, over distances spread through the support.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use tripsph_sph_kernels::{ALL_KERNELS, Kernel};

fn bench_kernels(c: &mut Criterion) {
    let mut group = c.benchmark_group("kernel_eval");
    let n = 10_000;
    group.throughput(Throughput::Elements(n as u64));
    for kind in ALL_KERNELS {
        let k = Kernel::new(kind, 1.0).unwrap();
        let rs: Vec<[f64; 2]> = (0..n)
            .map(|i| {
                let t = i as f64 / n as f64;
                let r = t * k.support_radius();
                [r * (7.0 * t).cos(), r * (7.0 * t).sin()]
            })
            .collect();
        group.bench_function(format!("{kind}/w+grad"), |b| {
            b.iter(|| {
                let mut acc = 0.0;
                for x in &rs {
                    let g = k.grad_w(*x);
                    acc += k.w(x[0].hypot(x[1])) + g[0] + g[1];
                }
                black_box(acc)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_kernels);
criterion_main!(benches);
