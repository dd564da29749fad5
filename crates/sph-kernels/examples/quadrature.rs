//! A kernel evaluated and integrated: W, dW/dr and ∇W of the 2-D quintic spline at a few
//! distances, and its normalisation ∫W dA = 1 by the exact quadrature over the support.
//!
//! `cargo run -p tripsph-sph-kernels --example quadrature`

use std::f64::consts::PI;
use tripsph_sph_kernels::quadrature::radial_integral;
use tripsph_sph_kernels::{Kernel, KernelKind};

fn main() {
    let h = 0.013;
    let kernel = Kernel::new(KernelKind::QuinticSpline, h).expect("h > 0");
    println!("{} with h = {h}: support radius {}", KernelKind::QuinticSpline.name(), kernel.support_radius());
    println!("{:>8} {:>12} {:>12} {:>12}", "r/h", "W", "dW/dr", "|grad W|");
    for q in [0.0, 0.5, 1.0, 2.0, 2.9] {
        let r = q * h;
        let g = kernel.grad_w([r, 0.0]);
        println!("{q:>8.2} {:>12.4e} {:>12.4e} {:>12.4e}", kernel.w(r), kernel.dw_dr(r), g[0].hypot(g[1]));
    }
    // In 2-D, ∫W dA = 2π ∫ W(r) r dr.
    let integral = 2.0 * PI * radial_integral(&kernel, |r| kernel.w(r) * r);
    println!("∫W dA = {integral:.15} (exact quadrature of each polynomial piece)");
}
