//! Solves the 2-D Poisson problem −Δu = f on the unit square (u = 0 on the boundary, five-point
//! stencil) with every method and preconditioner of `tripsph-sparse`, and prints the iteration
//! count, the relative residual, the error against the exact solution and the wall time of each.
//!
//! ```text
//! cargo run -p tripsph-sparse --example poisson -- 200
//! ```
//!
//! The grid size (unknowns per side) is the optional argument; 100 by default. The exact solution
//! is u = p(x) p(y) with p(s) = s (1 − s) eˢ (not an eigenvector of the stencil, so every method
//! has to iterate), and the error falls as h² while the solvers' tolerance is below it.

use std::time::Instant;

use tripsph_sparse::{CsMat, LinearSolver, Method, Preconditioner, SolverParams, gallery};

/// The five-point h²(−Δ_h) on an `m` × `m` interior grid of spacing h = 1/(m + 1), the
/// right-hand side h² f = −h² Δu and the exact u at its nodes.
fn poisson(m: usize) -> (CsMat<f64>, Vec<f64>, Vec<f64>) {
    let h = 1.0 / (m + 1) as f64;
    let (mut f, mut exact) = (Vec::new(), Vec::new());
    for k in 0..m * m {
        let (i, j) = (k % m, k / m);
        let (x, y) = ((i + 1) as f64 * h, (j + 1) as f64 * h);
        // p(s) = s (1 − s) eˢ, p''(s) = −(s² + 3s) eˢ.
        let p = |s: f64| s * (1.0 - s) * s.exp();
        let minus_p2 = |s: f64| (s * s + 3.0 * s) * s.exp();
        exact.push(p(x) * p(y));
        f.push(h * h * (minus_p2(x) * p(y) + p(x) * minus_p2(y)));
    }
    (gallery::poisson_2d(m), f, exact)
}

fn main() {
    let m = match std::env::args().nth(1).map(|a| a.parse::<usize>()) {
        None => 100,
        Some(Ok(m)) if m >= 2 => m,
        Some(_) => {
            eprintln!("usage: poisson [unknowns per side, at least 2]");
            std::process::exit(2);
        }
    };
    let (a, f, exact) = poisson(m);
    println!("−Δu = f on {m} × {m} unknowns ({} nonzeros)", a.nnz());
    println!("{:<36} {:>10} {:>10} {:>11} {:>9}", "solver", "iterations", "residual", "max error", "ms");
    let choices = [
        (Method::ConjugateGradient, Preconditioner::Amg),
        (Method::ConjugateGradient, Preconditioner::Ilu0),
        (Method::ConjugateGradient, Preconditioner::Jacobi),
        (Method::BiCgStab, Preconditioner::Amg),
        (Method::BiCgStab, Preconditioner::Ilu0),
        (Method::Direct, Preconditioner::None),
    ];
    for (method, preconditioner) in choices {
        let params =
            SolverParams { method, preconditioner, rel_tol: 1e-10, max_iter: 10_000, ..Default::default() };
        let mut solver = LinearSolver::new(params);
        let mut u = vec![0.0; f.len()];
        let start = Instant::now();
        let outcome = solver.solve(&a, &f, &mut u);
        let ms = start.elapsed().as_secs_f64() * 1e3;
        let name = if method == Method::Direct {
            method.to_string()
        } else {
            format!("{method} + {preconditioner}")
        };
        match outcome {
            Ok(info) => {
                let error = u.iter().zip(&exact).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
                println!(
                    "{name:<36} {:>10} {:>10.2e} {error:>11.3e} {ms:>9.1}",
                    info.iterations, info.residual
                );
            }
            Err(e) => println!("{name:<36} failed: {e}"),
        }
    }
}
