//! The kernels' validation for `cargo xtask validate kernels`: normalisation and gradient
//! moments of every kernel by quadrature, in 1, 2 and 3 dimensions, printed as a table. Exits
//! non-zero if any error exceeds 1e-8.

use std::f64::consts::PI;
use tripsph_sph_kernels::quadrature::{area_integral, radial_integral};
use tripsph_sph_kernels::{ALL_KERNELS, Dimension, Kernel};

fn main() {
    let goal = 1e-8;
    let mut worst: f64 = 0.0;
    println!(
        "{:<15} {:>11} {:>11} {:>11} {:>11} {:>11}",
        "kernel", "|∫W−1| 1-D", "2-D", "3-D", "|∫∇W|·h", "|∫x∂xW+1|"
    );
    for kind in ALL_KERNELS {
        let h = 0.01;
        let k = |d| Kernel::with_dimension(kind, h, d).expect("h > 0");
        let (k1, k2, k3) = (k(Dimension::One), k(Dimension::Two), k(Dimension::Three));
        let e1 = (2.0 * radial_integral(&k1, |r| k1.w(r)) - 1.0).abs();
        let e2 = (2.0 * PI * radial_integral(&k2, |r| k2.w(r) * r) - 1.0).abs();
        let e3 = (4.0 * PI * radial_integral(&k3, |r| k3.w(r) * r * r) - 1.0).abs();
        let [gx, gy] = area_integral(&k2, |x| k2.grad_w(x));
        let [m] = area_integral(&k2, |x| [x[0] * k2.grad_w(x)[0]]);
        let eg = gx.hypot(gy) * h;
        let em = (m + 1.0).abs();
        worst = worst.max(e1).max(e2).max(e3).max(eg).max(em);
        println!("{:<15} {e1:>11.2e} {e2:>11.2e} {e3:>11.2e} {eg:>11.2e} {em:>11.2e}", kind.name());
    }
    let verdict = if worst <= goal { "pass" } else { "FAIL" };
    println!("worst error {worst:.2e} against the goal {goal:.0e}: {verdict}");
    if worst > goal {
        std::process::exit(1);
    }
}
