//! Operator accuracy study for `cargo xtask validate`: the corrected gradient on linear fields,
//! and the Laplacian of sin 2πx cos 2πy for every form, kernel and h/Δx, on regular and
//! perturbed lattices from Δx = 1/25 to 1/400, with observed orders. Exits non-zero when a goal
//! is missed (gradient exact to 1e-10; consistent Laplacian convergent on every lattice).

use std::f64::consts::PI;
use tripsph_operators::*;
use tripsph_sph_kernels::{ALL_KERNELS, Kernel};
use tripsph_validation::lattice::{Setup, orders, sig3};

fn main() {
    let mut ok = true;
    println!("corrected gradient of f = 1.5 + 3x − 2y, max |error|/|∇f| over all particles (goal 1e-10):");
    for eps in [0.0, 0.1, 0.25] {
        let s = Setup::lattice(100, eps, false, 7);
        let disc = Discretisation::new(&s.lists, &s.pairs, &s.volumes);
        let corr = GradientCorrection::new(&disc);
        let exact = Vec2::new(3.0, -2.0);
        let f: Vec<f64> = s.positions.iter().map(|p| 1.5 + exact.dot(p)).collect();
        let worst =
            corrected_gradient(&disc, &corr, &f).iter().map(|g| (g - exact).norm()).fold(0.0, f64::max)
                / exact.norm();
        let pass = worst < 1e-10;
        ok &= pass;
        println!("  ε = {eps:<4} Δx = 1/100: {worst:.2e}  {}", if pass { "pass" } else { "FAIL" });
    }

    let k = 2.0 * PI;
    let field = |p: Vec2| (k * p.x).sin() * (k * p.y).cos();
    let lap = |p: Vec2| -2.0 * k * k * field(p);
    let resolutions = [25, 50, 100, 200, 400];
    println!("\nLaplacian of sin 2πx cos 2πy on the periodic unit square, relative RMS error");
    println!("at Δx = 1/25 … 1/400 and observed orders; goal: the consistent form converges everywhere");
    for kind in ALL_KERNELS {
        for h_over_dx in [1.0, 1.3, 1.6] {
            for eps in [0.0, 0.1, 0.25] {
                let mut errors = vec![Vec::new(); ALL_LAPLACIAN_FORMS.len()];
                for n in resolutions {
                    let mut s = Setup::lattice(n, eps, true, 3);
                    s.rebuild_with_kernel(Kernel::new(kind, h_over_dx * s.dx).expect("h > 0"));
                    let disc = Discretisation::new(&s.lists, &s.pairs, &s.volumes);
                    let f: Vec<f64> = s.positions.iter().map(|&p| field(p)).collect();
                    let exact: Vec<f64> = s.positions.iter().map(|&p| lap(p)).collect();
                    for (e, form) in errors.iter_mut().zip(ALL_LAPLACIAN_FORMS) {
                        let approx = laplacian_stencil(&disc, form, s.kernel.h()).apply(&disc, &f);
                        let num: f64 = approx.iter().zip(&exact).map(|(a, b)| (a - b).powi(2)).sum();
                        let den: f64 = exact.iter().map(|b| b * b).sum();
                        e.push((num / den).sqrt());
                    }
                }
                for (e, form) in errors.iter().zip(ALL_LAPLACIAN_FORMS) {
                    let o = orders(e);
                    let verdict = if form == LaplacianForm::Consistent {
                        let pass = e.last().copied().unwrap_or(1.0) < e[0] && o.iter().all(|&x| x > 0.0);
                        ok &= pass;
                        if pass { "pass" } else { "FAIL" }
                    } else {
                        ""
                    };
                    println!(
                        "  {:<15} h/Δx={h_over_dx:<3} ε={eps:<4} {:<16} {}  | {} {verdict}",
                        kind.name(),
                        form.name(),
                        e.iter().map(|x| sig3(*x)).collect::<Vec<_>>().join(" "),
                        o.iter().map(|x| format!("{x:+.2}")).collect::<Vec<_>>().join(" "),
                    );
                }
            }
        }
    }
    if !ok {
        std::process::exit(1);
    }
}
