//! The surface-tension validation for `cargo xtask validate`: the paper's diamond and liquid lens
//! (crude and relaxed starts) at 100², and the static drop (Laplace's law) at R/Δx = 10 and 20,
//! each printed as measured against its analytic value and goal, with pass or fail; exits
//! non-zero if a goal is missed. `--fast` runs everything at half the resolution (a smoke run,
//! goals reported but not enforced). The lens diameter histories (the paper's figure 4) go to
//! `target/validation/lens_{relaxed,crude}.csv`.
//!
//! Measurement methods (tripsph_multiphase_tension::diagnostics): interface points where the
//! smoothed colour crosses ½ along close pairs; the lens diameter is the distance between the
//! intersections of circles fitted to the two caps away from the flat interface (margin 3h);
//! circularity is max/min of a Fourier fit (modes 0, 2..6) of the interface radius; Δp is the
//! mean pressure deeper than 3h inside the drop minus the mean farther than 3h outside.

use std::f64::consts::PI;
use std::fmt::Write as _;
use std::time::Instant;
use tripsph_operators::Vec2;
use tripsph_projection::cases::{self, CapillaryCase};
use tripsph_projection::multiphase_tension::diagnostics::{self, Circle};
use tripsph_projection::multiphase_tension::theory::{LensTheory, laplace_jump};
use tripsph_projection::*;

struct Report {
    rows: Vec<(String, String, String, bool)>,
    enforce: bool,
}

impl Report {
    fn check(&mut self, what: &str, measured: String, goal: String, pass: bool) {
        println!("{what:<58} {measured:<28} goal {goal:<14} {}", if pass { "pass" } else { "FAIL" });
        self.rows.push((what.into(), measured, goal, pass));
    }
}

fn simulation(case: &CapillaryCase) -> Simulation {
    let sim = Simulation::new(case.physics.clone(), case.numerics.clone(), case.state.clone())
        .unwrap_or_else(|e| fail(&e.to_string()));
    for w in sim.warnings() {
        eprintln!("warning: {w}");
    }
    sim
}

fn fail(msg: &str) -> ! {
    eprintln!("{msg}");
    std::process::exit(1)
}

/// Steps to `t_end`, calling `each` every `every` of simulated time (and at the end).
fn run(
    sim: &mut Simulation,
    force: &mut SurfaceTension,
    t_end: f64,
    every: f64,
    mut each: impl FnMut(&Simulation),
) -> f64 {
    let start = Instant::now();
    let mut next = every;
    each(sim);
    let mut last_dt = f64::INFINITY;
    while sim.state().time < t_end - 1e-12 {
        // Land on the next output time with equal steps rather than one sliver: an abrupt drop
        // of Δt amplifies the divergence the approximate projection leaves behind, and the
        // pressure of that step with it (∝ Δt_old/Δt_new).
        let remaining = (t_end.min(next) - sim.state().time).max(1e-12);
        let cap = remaining / (remaining / (last_dt * 1.000_001)).ceil().max(1.0);
        let info = sim.step_capped(Some(force), cap).unwrap_or_else(|e| fail(&e.to_string()));
        last_dt = info.dt;
        if sim.state().time >= next - 1e-12 {
            next += every;
            each(sim);
        }
    }
    start.elapsed().as_secs_f64()
}

fn fluid_points(sim: &Simulation, a: usize, b: usize) -> Vec<Vec2> {
    let s = sim.state();
    sim.with_discretisation(|disc| {
        let c = diagnostics::smoothed_colour(disc, &s.phase, a);
        diagnostics::interface_points(disc, &s.position, &s.phase, &c, a, b, sim.numerics().dx)
    })
    .unwrap_or_else(|e| fail(&e.to_string()))
}

fn drop_area_and_shape(sim: &Simulation) -> (f64, Option<(f64, Circle)>) {
    let s = sim.state();
    let nf = s.n_fluid;
    let area = diagnostics::phase_areas(&s.phase[..nf], &s.reference_volume[..nf], 3)[2];
    let mut pts = fluid_points(sim, 2, 0);
    pts.extend(fluid_points(sim, 2, 1));
    (area, diagnostics::circularity(&pts, 6))
}

fn lens_measure(sim: &Simulation) -> Option<diagnostics::LensMeasurement> {
    let s = sim.state();
    let margin = 3.0 * sim.kernel().h();
    sim.with_discretisation(|disc| {
        diagnostics::measure_lens(disc, &s.position, &s.phase, 0, 1, 2, sim.numerics().dx, margin)
    })
    .ok()
    .flatten()
}

fn write_csv(name: &str, text: &str) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/validation");
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join(name);
    let tmp = dir.join(format!(".{name}.tmp"));
    if std::fs::write(&tmp, text).and_then(|_| std::fs::rename(&tmp, &path)).is_ok() {
        println!("  history written to {}", path.display());
    }
}

fn lens_study(report: &mut Report, label: &str, case: CapillaryCase, t_end: f64, goal: f64, file: &str) {
    let nf = case.state.n_fluid;
    let area = diagnostics::phase_areas(&case.state.phase, &case.state.reference_volume[..nf], 3)[2];
    let theory = LensTheory::new(area, 1.0, 1.0, 1.0).expect("equal tensions form a lens");
    let mut sim = simulation(&case);
    let mut force = case.surface_tension();
    let mut csv = String::from("time,diameter,theory,phi_top,phi_bottom,phi_lens,max_speed\n");
    let mut last = None;
    let wall = run(&mut sim, &mut force, t_end, 0.05, |sim| {
        let m = lens_measure(sim);
        let (vmax, _) = diagnostics::speed_stats(&sim.state().velocity[..sim.state().n_fluid]);
        if let Some(m) = &m {
            let _ = writeln!(
                csv,
                "{:.5},{:.6},{:.6},{:.3},{:.3},{:.3},{:.4e}",
                sim.state().time,
                m.diameter,
                theory.diameter,
                m.angles[0][0].to_degrees(),
                m.angles[0][1].to_degrees(),
                m.angles[0][2].to_degrees(),
                vmax
            );
        }
        last = m;
    });
    write_csv(file, &csv);
    println!("  {label}: {} steps, {wall:.0} s wall", sim.state().step);
    let Some(m) = last else {
        report.check(
            &format!("{label}: lens diameter"),
            "no lens found".into(),
            format!("≤ {goal} %"),
            false,
        );
        return;
    };
    let err = (m.diameter / theory.diameter - 1.0) * 100.0;
    report.check(
        &format!("{label}: diameter at t = {t_end} (A = {area:.5})"),
        format!("{:.4} vs {:.4} ({err:+.2} %)", m.diameter, theory.diameter),
        format!("≤ {goal} %"),
        err.abs() <= goal,
    );
    let worst = m.angles.iter().flatten().map(|a| (a.to_degrees() - 120.0).abs()).fold(0.0, f64::max);
    report.check(
        &format!("{label}: junction angles"),
        format!("{:.1?}°", m.angles[0].map(|a| a.to_degrees())),
        "within 2° of 120".into(),
        worst <= 2.0,
    );
}

fn main() {
    let fast = std::env::args().any(|a| a == "--fast");
    let mut report = Report { rows: Vec::new(), enforce: !fast };
    let n = if fast { 50 } else { 100 };

    println!("Static drop, Laplace's law (γ = ρ = μ = 1, R = 0.2, no-slip box, p = 0 on walls)");
    let mut errors = Vec::new();
    for &m in if fast { &[25usize, 50][..] } else { &[50usize, 100][..] } {
        let case = cases::static_drop(m, 0.2);
        let mut sim = simulation(&case);
        let mut force = case.surface_tension();
        let wall = run(&mut sim, &mut force, 0.5, 0.5, |_| {});
        let s = sim.state();
        let nf = s.n_fluid;
        let area = diagnostics::phase_areas(&s.phase, &s.reference_volume[..nf], 2)[1];
        let radius = (area / PI).sqrt();
        let circle = Circle { centre: Vec2::new(0.5, 0.5), radius };
        let band = 3.0 * sim.kernel().h();
        let dp = diagnostics::pressure_jump(&s.position[..nf], &s.pressure[..nf], &circle, band)
            .unwrap_or(f64::NAN);
        let err = (dp / laplace_jump(1.0, radius) - 1.0) * 100.0;
        let (vmax, vrms) = diagnostics::speed_stats(&s.velocity[..nf]);
        println!("  R/Δx = {:.0}: {} steps, {wall:.0} s; Ca rms {vrms:.2e}", radius * m as f64, s.step);
        let tag = format!("drop R/Δx = {:.0}: Δp at t = 0.5", 0.2 * m as f64);
        let goal_applies = (0.2 * m as f64 - 20.0).abs() < 1e-9;
        report.check(
            &tag,
            format!("{dp:.4} vs {:.4} ({err:+.2} %)", 1.0 / radius),
            if goal_applies { "≤ 1 %".into() } else { "(order)".into() },
            !goal_applies || err.abs() <= 1.0,
        );
        report.check(
            &format!("drop R/Δx = {:.0}: spurious Ca = μ max|v|/γ", 0.2 * m as f64),
            format!("{vmax:.2e}"),
            if goal_applies { "≤ 1e-4".into() } else { "(order)".into() },
            !goal_applies || vmax <= 1e-4,
        );
        errors.push(err.abs());
    }
    if errors.len() == 2 {
        println!("  observed order of the Δp error: {:.2}", (errors[0] / errors[1]).log2());
    }

    println!("\nDiamond relaxing to a circle ({n}², γ_12 = 0, γ_13 = γ_23 = 1, t = 1)");
    let case = cases::diamond(n);
    let mut sim = simulation(&case);
    let mut force = case.surface_tension();
    let (a0, _) = drop_area_and_shape(&sim);
    let wall = run(&mut sim, &mut force, 1.0, 1.0, |_| {});
    println!("  {} steps, {wall:.0} s", sim.state().step);
    let (_, shape) = drop_area_and_shape(&sim);
    match shape {
        Some((circularity, circle)) => {
            let area_fit = PI * circle.radius.powi(2);
            let err = (area_fit / a0 - 1.0) * 100.0;
            report.check(
                "diamond: area of the fitted circle vs the diamond's",
                format!("{area_fit:.5} vs {a0:.5} ({err:+.2} %)"),
                "≤ 0.5 %".into(),
                err.abs() <= 0.5,
            );
            report.check(
                "diamond: circularity max r / min r",
                format!("{circularity:.4}"),
                "≤ 1.01".into(),
                circularity <= 1.01,
            );
        }
        None => report.check("diamond: final shape", "no closed interface".into(), "circle".into(), false),
    }
    let relaxed = sim.state().clone();

    let t_lens = if fast { 1.0 } else { 2.0 };
    println!("\nLiquid lens, equal tensions, {n}², t = {t_lens} (relaxed start: the diamond's end state)");
    lens_study(
        &mut report,
        "lens, relaxed start",
        cases::lens_from(&relaxed, n, [1.0; 3]),
        t_lens,
        0.5,
        "lens_relaxed.csv",
    );
    lens_study(&mut report, "lens, crude start", cases::lens(n, [1.0; 3]), t_lens, 2.0, "lens_crude.csv");

    let failed: Vec<&str> = report.rows.iter().filter(|r| !r.3).map(|r| r.0.as_str()).collect();
    if failed.is_empty() {
        println!("\ncapillary validation: all goals met");
    } else {
        println!("\ncapillary validation: {} goal(s) missed", failed.len());
        if report.enforce {
            std::process::exit(1);
        }
    }
}
