//! Behaviour of the operators on square lattices, regular and randomly perturbed by 10 % and
//! 25 % of Δx: exactness of the corrected gradient for linear fields, convergence of the
//! Laplacians under refinement (tables kept as insta snapshots), the pressure Laplacian, boundary
//! particles, and bit-identical results for 1, 2 and 4 threads.

use std::f64::consts::PI;
use std::fmt::Write;
use tripsph_operators::*;
use tripsph_validation::lattice::{Setup, orders, sig3};

const PERTURBATIONS: [f64; 3] = [0.0, 0.10, 0.25];
const RESOLUTIONS: [usize; 4] = [25, 50, 100, 200];

#[test]
fn corrected_gradient_is_exact_for_linear_fields() {
    for eps in PERTURBATIONS {
        let s = Setup::lattice(40, eps, false, 7);
        let disc = Discretisation::new(&s.lists, &s.pairs, &s.volumes);
        let corr = GradientCorrection::new(&disc);
        assert_eq!(corr.singular, 0);
        let exact = Vec2::new(3.0, -2.0);
        let f: Vec<f64> = s.positions.iter().map(|p| 1.5 + exact.dot(p)).collect();
        let g = corrected_gradient(&disc, &corr, &f);
        let worst = g.iter().map(|g| (g - exact).norm()).fold(0.0, f64::max);
        assert!(worst < 1e-10 * exact.norm(), "ε = {eps}: max error {worst:e}");

        // The same for a linear vector field: gradient tensor and divergence.
        let m = Mat2::new(0.3, -1.1, 0.7, 2.0);
        let v: Vec<Vec2> = s.positions.iter().map(|p| m * p + Vec2::new(0.2, -0.4)).collect();
        let gv = corrected_vector_gradient(&disc, &corr, &v);
        let div = corrected_divergence(&disc, &corr, &v);
        for i in 0..v.len() {
            assert!((gv[i] - m).norm() < 1e-10 * m.norm(), "ε = {eps}, particle {i}: {}", gv[i]);
            assert!((div[i] - m.trace()).abs() < 1e-10 * m.norm());
        }

        // Without the correction the gradient is wrong where the support is cut off, which is
        // why the solver uses the corrected form: at a corner it is off by order one.
        let plain = gradient(&disc, &f);
        let corner =
            (0..f.len()).min_by(|&a, &b| s.positions[a].norm().total_cmp(&s.positions[b].norm())).unwrap();
        assert!((plain[corner] - exact).norm() > 0.1 * exact.norm());
    }
}

#[test]
fn interpolation_reproduces_constants() {
    for eps in PERTURBATIONS {
        let s = Setup::lattice(40, eps, false, 11);
        let disc = Discretisation::new(&s.lists, &s.pairs, &s.volumes);
        let ones = vec![1.0; s.positions.len()];
        let shepard = interpolate_shepard(&disc, &ones);
        assert!(shepard.iter().all(|v| (v - 1.0).abs() < 1e-14));
        if eps == 0.0 {
            // On a regular lattice ψ_j = ψ_i when neither support is cut, so Σ_j W_ij/ψ_j = 1.
            let plain = interpolate(&disc, &ones);
            for i in s.interior(2.0) {
                assert!((plain[i] - 1.0).abs() < 1e-13, "particle {i}: {}", plain[i]);
            }
        }
    }
}

/// Relative RMS error of a Laplacian stencil against the exact values, over `rows`.
fn relative_rms(approx: &[f64], exact: &[f64], rows: &[usize]) -> f64 {
    let num: f64 = rows.iter().map(|&i| (approx[i] - exact[i]).powi(2)).sum();
    let den: f64 = rows.iter().map(|&i| exact[i].powi(2)).sum();
    (num / den).sqrt()
}

/// Errors of every Laplacian form for one test field, per perturbation and resolution.
/// `periodic` fields are checked on all particles; the others on particles with a full support.
fn laplacian_errors(
    periodic: bool,
    field: impl Fn(Vec2) -> f64,
    laplacian: impl Fn(Vec2) -> f64,
) -> Vec<(LaplacianForm, f64, Vec<f64>)> {
    let mut table = Vec::new();
    for eps in PERTURBATIONS {
        let mut per_form: Vec<Vec<f64>> = vec![Vec::new(); ALL_LAPLACIAN_FORMS.len()];
        for n in RESOLUTIONS {
            let s = Setup::lattice(n, eps, periodic, 3);
            let disc = Discretisation::new(&s.lists, &s.pairs, &s.volumes);
            let f: Vec<f64> = s.positions.iter().map(|&p| field(p)).collect();
            let exact: Vec<f64> = s.positions.iter().map(|&p| laplacian(p)).collect();
            // Two supports in: there neither the particle's nor its neighbours' supports are cut.
            let rows = if periodic { (0..f.len()).collect() } else { s.interior(2.0) };
            for (k, form) in ALL_LAPLACIAN_FORMS.into_iter().enumerate() {
                let stencil = laplacian_stencil(&disc, form, s.kernel.h());
                assert_eq!(stencil.fallbacks, 0);
                per_form[k].push(relative_rms(&stencil.apply(&disc, &f), &exact, &rows));
            }
        }
        for (k, form) in ALL_LAPLACIAN_FORMS.into_iter().enumerate() {
            table.push((form, eps, per_form[k].clone()));
        }
    }
    table
}

fn format_table(title: &str, rows: &[(LaplacianForm, f64, Vec<f64>)]) -> String {
    let mut out = format!(
        "{title}\nquintic spline, h = 1.3Δx; relative RMS error of ∇²f at Δx = 1/25, 1/50, 1/100, 1/200 | observed orders\n"
    );
    for (form, eps, e) in rows {
        let o = if e[0] < 1e-11 { vec![] } else { orders(e) };
        let _ = writeln!(
            out,
            "{:<16} ε={:<4} {}  | {}",
            form.name(),
            eps,
            e.iter().map(|x| sig3(*x)).collect::<Vec<_>>().join(" "),
            o.iter().map(|x| format!("{x:+.2}")).collect::<Vec<_>>().join(" ")
        );
    }
    out
}

#[test]
fn laplacian_of_sin_cos_converges() {
    // f = sin 2πx cos 2πy is periodic on the unit square, so every particle has a full support.
    let k = 2.0 * PI;
    let table = laplacian_errors(
        true,
        |p| (k * p.x).sin() * (k * p.y).cos(),
        |p| -2.0 * k * k * (k * p.x).sin() * (k * p.y).cos(),
    );
    insta::assert_snapshot!("laplacian_sin_cos", format_table("f = sin 2πx cos 2πy (periodic)", &table));
    for (form, eps, e) in &table {
        let o = orders(e);
        match (form, *eps == 0.0) {
            // Regular lattice: every form is second order until it meets the lattice-sum error
            // of the kernel (which is fixed at fixed h/Δx); the first refinements must show it.
            (_, true) => assert!(o[0] > 1.8, "{form:?} on the lattice: orders {o:?}"),
            // Perturbed: only the consistent form converges; it is first order because the
            // cubic Taylor moments no longer cancel.
            (LaplacianForm::Consistent, false) => {
                assert!(o.iter().all(|&x| x > 0.8), "consistent, ε = {eps}: orders {o:?}");
                assert!(e[3] < 0.01, "consistent, ε = {eps}: error at 1/200 {}", e[3]);
            }
            _ => {}
        }
    }
}

#[test]
fn laplacian_of_quadratic_is_exact_for_the_consistent_form() {
    // f = x² + 2y² − xy has ∇²f = 6 everywhere; checked where the support is complete.
    let table = laplacian_errors(false, |p| p.x * p.x + 2.0 * p.y * p.y - p.x * p.y, |_| 6.0);
    insta::assert_snapshot!(
        "laplacian_quadratic",
        format_table("f = x² + 2y² − xy (particles two supports from the edges)", &table)
    );
    for (form, eps, e) in &table {
        if *form == LaplacianForm::Consistent {
            // Exact up to round-off: the moment solve loses about cond(Q) ≈ 1e3 of 1e-16.
            assert!(e.iter().all(|&x| x < 1e-9), "consistent, ε = {eps}: {e:?}");
        }
    }
}

#[test]
fn pressure_laplacian_reduces_to_the_standard_form_for_uniform_density() {
    let s = Setup::lattice(30, 0.1, true, 5);
    let disc = Discretisation::new(&s.lists, &s.pairs, &s.volumes);
    let rho = vec![2.5; s.positions.len()];
    let standard = laplacian_stencil(&disc, LaplacianForm::Standard, s.kernel.h());
    for form in [PressureLaplacianForm::MassWeighted, PressureLaplacianForm::NumberDensity] {
        let p = pressure_laplacian_stencil(&disc, &rho, form, 0.0);
        for (a, b) in p.weights.iter().zip(&standard.weights) {
            assert!((a - b / 2.5).abs() <= 1e-14 * b.abs(), "{form:?}");
        }
    }
}

#[test]
fn number_density_pressure_stencil_is_symmetric_when_scaled_by_volume() {
    let s = Setup::lattice(30, 0.25, false, 9);
    let disc = Discretisation::new(&s.lists, &s.pairs, &s.volumes);
    let rho: Vec<f64> = s.positions.iter().map(|p| if p.y > 0.5 { 1000.0 } else { 1.0 }).collect();
    let st =
        pressure_laplacian_stencil(&disc, &rho, PressureLaplacianForm::NumberDensity, 1e-4 * s.dx * s.dx);
    for i in 0..s.positions.len() {
        for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
            let j = j as usize;
            let kj = disc.row(j).start + disc.neighbors_of(j).binary_search(&(i as u32)).unwrap();
            let (a, b) = (s.volumes[i] * st.weights[k], s.volumes[j] * st.weights[kj]);
            assert!((a - b).abs() <= 1e-14 * a.abs().max(b.abs()), "pair ({i}, {j}): {a} vs {b}");
        }
    }
}

#[test]
fn pressure_laplacian_converges_for_smooth_variable_density() {
    // ∇·(∇p/ρ) with p = sin 2πx sin 2πy and ρ = 2 + cos 2πx on the periodic regular lattice.
    let k = 2.0 * PI;
    let mut errors = Vec::new();
    for n in [25, 50, 100] {
        let s = Setup::lattice(n, 0.0, true, 1);
        let disc = Discretisation::new(&s.lists, &s.pairs, &s.volumes);
        let rho: Vec<f64> = s.positions.iter().map(|q| 2.0 + (k * q.x).cos()).collect();
        let p: Vec<f64> = s.positions.iter().map(|q| (k * q.x).sin() * (k * q.y).sin()).collect();
        let exact: Vec<f64> = s
            .positions
            .iter()
            .map(|q| {
                let (sx, cx, sy) = ((k * q.x).sin(), (k * q.x).cos(), (k * q.y).sin());
                let r = 2.0 + cx;
                // ∂x(p_x/ρ) + ∂y(p_y/ρ) = ∇²p/ρ − p_x ρ_x/ρ²
                -2.0 * k * k * sx * sy / r + (k * cx * sy) * (k * sx) / (r * r)
            })
            .collect();
        let st = pressure_laplacian_stencil(&disc, &rho, PressureLaplacianForm::NumberDensity, 0.0);
        let rows: Vec<usize> = (0..p.len()).collect();
        errors.push(relative_rms(&st.apply(&disc, &p), &exact, &rows));
    }
    let o = orders(&errors);
    // The two-point density average 2/(ρ_i + ρ_j) is a second-order midpoint rule.
    assert!(o[0] > 1.8, "errors {errors:?}, orders {o:?}");
}

#[test]
fn boundary_particles_contribute_but_get_no_rows() {
    let s = Setup::lattice(30, 0.1, false, 2);
    let all = Discretisation::new(&s.lists, &s.pairs, &s.volumes);
    let n_fluid = 600;
    let part = Discretisation::with_boundary(&s.lists, &s.pairs, &s.volumes, n_fluid);
    let f: Vec<f64> = s.positions.iter().map(|p| p.x * p.y).collect();
    let (ca, cp) = (GradientCorrection::new(&all), GradientCorrection::new(&part));
    let (ga, gp) = (corrected_gradient(&all, &ca, &f), corrected_gradient(&part, &cp, &f));
    assert_eq!(gp.len(), n_fluid);
    assert_eq!(&ga[..n_fluid], &gp[..]);
    let la = laplacian_stencil(&all, LaplacianForm::Consistent, s.kernel.h()).apply(&all, &f);
    let lp = laplacian_stencil(&part, LaplacianForm::Consistent, s.kernel.h()).apply(&part, &f);
    assert_eq!(&la[..n_fluid], &lp[..]);
}

#[test]
fn results_are_bit_identical_for_one_two_and_four_threads() {
    let s = Setup::lattice(60, 0.25, true, 13);
    let f: Vec<f64> = s.positions.iter().map(|p| (3.0 * p.x).sin() + p.y * p.y).collect();
    let v: Vec<Vec2> = s.positions.iter().map(|p| Vec2::new(p.y.cos(), p.x * p.y)).collect();
    let run = || {
        let pairs = PairTable::new(&s.positions, &s.domain, &s.lists, &s.kernel);
        let vol = volumes(&number_density(&s.lists, &pairs));
        let disc = Discretisation::new(&s.lists, &pairs, &vol);
        let corr = GradientCorrection::new(&disc);
        let mut bits: Vec<u64> = vol.iter().map(|x| x.to_bits()).collect();
        bits.extend(corrected_gradient(&disc, &corr, &f).iter().flat_map(|g| [g.x.to_bits(), g.y.to_bits()]));
        bits.extend(corrected_divergence(&disc, &corr, &v).iter().map(|x| x.to_bits()));
        for form in ALL_LAPLACIAN_FORMS {
            let st = laplacian_stencil(&disc, form, s.kernel.h());
            bits.extend(st.apply(&disc, &f).iter().map(|x| x.to_bits()));
        }
        bits.extend(interpolate(&disc, &v).iter().flat_map(|g| [g.x.to_bits(), g.y.to_bits()]));
        bits
    };
    let results: Vec<Vec<u64>> = [1, 2, 4]
        .into_iter()
        .map(|t| rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap().install(run))
        .collect();
    assert_eq!(results[0], results[1]);
    assert_eq!(results[0], results[2]);
}
