//! The projection step's validation for `cargo xtask validate`: each case printed as measured
//! against its analytic value and goal, with pass or fail; exits non-zero if a goal is missed.
//! Cases (docs/theory.md §3), each the scene of `cases/` with overrides: Taylor–Green decay at
//! Re = 100 (`taylor-green.ron` at 25², 50², 100², and the time-step factor table), Poiseuille
//! flow at 40 across (`poiseuille.ron`: steady profile and transient), fluids at rest under
//! gravity (`stratified.ron`: one fluid, and densities 1 and 1000), and the speed–accuracy table
//! of the numerical knobs. Name parts to run only those: taylor-green, poiseuille, rest,
//! trade-offs.

use std::f64::consts::PI;
use std::time::Instant;
use tripsph_projection::cases::{poiseuille_velocity, stratified_pressure};
use tripsph_projection::*;
use tripsph_validation::scenes;

/// The simulation of scene `file` with the overrides; a scene that does not build ends the
/// validation.
fn scene(file: &str, overrides: &[String]) -> Simulation {
    scenes::build(file, overrides)
        .unwrap_or_else(|e| {
            eprintln!("{file}: {e}");
            std::process::exit(1)
        })
        .simulation
}

fn try_run_to(
    sim: &mut Simulation,
    t_end: f64,
    mut each: impl FnMut(&Simulation, &StepInfo),
) -> Result<usize, StepError> {
    let mut steps = 0;
    while sim.state().time < t_end - 1e-12 {
        let cap = t_end - sim.state().time;
        let info = sim.step_capped(None, cap)?;
        each(sim, &info);
        steps += 1;
    }
    Ok(steps)
}

/// Like [`try_run_to`], for the cases with goals: a failure there ends the validation.
fn run_to(sim: &mut Simulation, t_end: f64, each: impl FnMut(&Simulation, &StepInfo)) -> usize {
    try_run_to(sim, t_end, each).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    })
}

fn taylor_green_error(n: usize, advection: f64) -> (f64, usize, f64) {
    let (e, steps, wall, _) = taylor_green_run(n, advection, &[]).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    });
    (e, steps, wall)
}

/// `cases/taylor-green.ron` (Re = 100) at n² with advection factor `advection` and the further
/// overrides, to t = 0.2: (signed decay-rate error, steps, wall seconds, mean PPE iterations).
fn taylor_green_run(n: usize, advection: f64, overrides: &[&str]) -> Result<(f64, usize, f64, f64), String> {
    let mut all =
        vec![format!("resolution={n}"), format!("solver.time_step=adaptive(advection: {advection})")];
    all.extend(overrides.iter().map(|o| o.to_string()));
    let mut sim = scenes::build("taylor-green.ron", &all)?.simulation;
    let nu = sim.physics().phases[0].viscosity / sim.physics().phases[0].density;
    let mut series = vec![(0.0, sim.integrals().kinetic_energy)];
    let mut iterations = 0usize;
    let t0 = Instant::now();
    let steps = try_run_to(&mut sim, 0.2, |s, info| {
        series.push((s.state().time, s.integrals().kinetic_energy));
        iterations += info.pressure.iterations;
    })
    .map_err(|e| e.to_string())?;
    let wall = t0.elapsed().as_secs_f64();
    let m = series.len() as f64;
    let (mt, ml) = series.iter().fold((0.0, 0.0), |(a, b), &(t, e)| (a + t / m, b + e.ln() / m));
    let (num, den) = series
        .iter()
        .fold((0.0, 0.0), |(a, b), &(t, e)| (a + (t - mt) * (e.ln() - ml), b + (t - mt).powi(2)));
    let exact = 16.0 * PI * PI * nu;
    Ok(((-num / den - exact) / exact, steps, wall, iterations as f64 / steps.max(1) as f64))
}

/// The speed–accuracy table: each knob changed alone from the scene's settings, Taylor–Green
/// 50², advection factor 0.1.
fn trade_offs() {
    println!(
        "\nSpeed–accuracy trade-offs, Taylor–Green 50², Re = 100, t = 0 … 0.2, C_adv = 0.1, one knob at a time"
    );
    println!("  {:<40} {:>11} {:>6} {:>8} {:>9}", "setting", "rate error", "steps", "wall s", "PPE it.");
    let mut rows: Vec<(String, Vec<String>)> =
        vec![("defaults (quintic, h=1.3Δx, CG+AMG 1e-8)".into(), vec![])];
    for tol in [1e-4, 1e-6, 1e-10] {
        rows.push((format!("PPE rel_tol {tol:e}"), vec![format!("solver.tolerance={tol:e}")]));
    }
    for (name, solver) in [
        ("PPE CG + ILU(0)", "cg_ilu0"),
        ("PPE CG + Jacobi", "cg_jacobi"),
        ("PPE BiCGSTAB + AMG", "bicgstab_amg"),
        ("PPE BiCGSTAB + ILU(0)", "bicgstab_ilu0"),
    ] {
        rows.push((name.into(), vec![format!("experimental.pressure_solver={solver}")]));
    }
    for (name, kernel) in
        [("cubic spline", "cubic_spline"), ("Wendland C2", "wendland_c2"), ("Wendland C4", "wendland_c4")]
    {
        rows.push((format!("kernel {name}"), vec![format!("kernel={kernel}")]));
    }
    for r in [1.0, 1.6] {
        rows.push((format!("h/Δx {r}"), vec![format!("h_over_dx={r}")]));
    }
    rows.push(("explicit viscosity".into(), vec!["solver.viscosity=explicit".into()]));
    rows.push(("incremental projection".into(), vec!["solver.incremental_pressure=true".into()]));
    rows.push(("no shifting".into(), vec!["solver.shifting=off".into()]));
    rows.push(("Fickian shifting (A = 2)".into(), vec!["solver.shifting=fickian(coefficient: 2.0)".into()]));
    for (name, overrides) in rows {
        let overrides: Vec<&str> = overrides.iter().map(String::as_str).collect();
        match taylor_green_run(50, 0.1, &overrides) {
            Ok((e, steps, wall, it)) => println!("  {name:<40} {e:>+11.3e} {steps:>6} {wall:>8.2} {it:>9.1}"),
            Err(e) => println!("  {name:<40} unstable: {e}"),
        }
    }
}

fn verdict(ok: bool) -> &'static str {
    if ok { "pass" } else { "FAIL" }
}

fn main() {
    // Parts to run (all without arguments), e.g. `cargo xtask validate projection -- trade-offs`.
    const PARTS: [&str; 4] = ["taylor-green", "poiseuille", "rest", "trade-offs"];
    let only: Vec<String> = std::env::args().skip(1).collect();
    if let Some(unknown) = only.iter().find(|a| !PARTS.contains(&a.as_str())) {
        eprintln!("unknown projection study `{unknown}`; the parts are {}", PARTS.join(", "));
        std::process::exit(2);
    }
    let wants = |part: &str| only.is_empty() || only.iter().any(|o| o == part);
    let mut all_ok = true;
    if wants("taylor-green") {
        all_ok &= taylor_green_study();
    }
    if wants("poiseuille") {
        all_ok &= poiseuille_study();
    }
    if wants("rest") {
        all_ok &= rest_study();
    }
    if wants("trade-offs") {
        trade_offs();
    }
    if !all_ok {
        std::process::exit(1);
    }
}

/// Taylor–Green decay over three resolutions and three time-step factors; the goal at 100².
fn taylor_green_study() -> bool {
    let mut all_ok = true;
    println!("Taylor–Green vortex, Re = 100, periodic unit box: kinetic-energy decay rate against 16π²ν");
    println!(
        "  (quintic, h = 1.3Δx, implicit viscosity, Xu shifting; signed relative error of the fitted rate)"
    );
    println!("  {:>5} {:>6} {:>11} {:>6} {:>8}", "n²", "C_adv", "rate error", "steps", "wall s");
    let mut errs = Vec::new();
    for n in [25, 50, 100] {
        for c in [0.25, 0.1, 0.05] {
            let (e, steps, wall) = taylor_green_error(n, c);
            println!("  {:>5} {c:>6} {e:>+11.3e} {steps:>6} {wall:>8.2}", format!("{n}²"));
            if c == 0.1 {
                errs.push(e.abs());
            }
        }
    }
    let orders: Vec<String> = errs.windows(2).map(|w| format!("{:.2}", (w[0] / w[1]).log2())).collect();
    let ok = errs[2] <= 0.01;
    all_ok &= ok;
    println!(
        "  goal: |error| ≤ 1 % at 100² (C_adv = 0.1): {:.3e} {}; observed orders 25²→50²→100²: {}",
        errs[2],
        verdict(ok),
        orders.join(", ")
    );
    all_ok
}

/// Poiseuille flow: the transient against the series solution and the steady profile.
fn poiseuille_study() -> bool {
    let mut all_ok = true;
    println!(
        "\nPoiseuille flow (cases/poiseuille.ron), 40 particles across, u_max = 1, Re = 1, Δt = 0.0025 (implicit viscosity)"
    );
    let mut sim = scene("poiseuille.ron", &[]);
    let l2 = |sim: &Simulation, t: f64| {
        let s = sim.state();
        let (mut num, mut den) = (0.0, 0.0);
        for i in 0..s.n_fluid {
            let e = poiseuille_velocity(s.position[i].y, t);
            num += (s.velocity[i].x - e).powi(2);
            den += e * e;
        }
        (num / den).sqrt()
    };
    for t in [0.05, 0.1, 0.2] {
        run_to(&mut sim, t, |_, _| {});
        println!("  transient t = {t:<4}: L2 error against the series solution {:.3e}", l2(&sim, t));
    }
    run_to(&mut sim, 1.5, |_, _| {});
    let steady = l2(&sim, 1.5);
    let ok = steady <= 0.01;
    all_ok &= ok;
    println!("  steady (t = 1.5): L2 error {steady:.3e}; goal ≤ 1 %: {}", verdict(ok));
    all_ok
}

/// Fluids at rest under gravity: one fluid, and densities 1 and 1000.
fn rest_study() -> bool {
    let mut all_ok = true;
    println!(
        "\nFluids at rest in a closed box under gravity (0, −1), Neumann walls (cases/stratified.ron, ν = 0.05 in both), 40², to t = 1"
    );
    for heavy in [1.0, 1000.0] {
        let mut sim = scene(
            "stratified.ron",
            &[
                "resolution=40".into(),
                "phases.0.viscosity=0.05".into(),
                format!("phases.1.density={heavy}"),
                format!("phases.1.viscosity={}", heavy * 0.05),
                "solver.time_step=adaptive(max: 0.02)".into(),
            ],
        );
        let mut vmax: f64 = 0.0;
        run_to(&mut sim, 1.0, |_, info| vmax = vmax.max(info.max_speed));
        let s = sim.state();
        let top = (0..s.n_fluid).max_by(|&a, &b| s.position[a].y.total_cmp(&s.position[b].y)).unwrap_or(0);
        let p_ref = s.pressure[top] - stratified_pressure(s.position[top].y, heavy);
        let scale = stratified_pressure(0.0, heavy);
        let perr = (0..s.n_fluid)
            .map(|i| (s.pressure[i] - p_ref - stratified_pressure(s.position[i].y, heavy)).abs() / scale)
            .fold(0.0, f64::max);
        let (okv, okp) = (vmax <= 1e-6, perr <= 0.01);
        all_ok &= okv && okp;
        println!(
            "  densities {heavy} | 1: max|v|/√(gH) over every step {vmax:.3e} (goal 1e-6: {}), max hydrostatic pressure error {perr:.3e} (goal 1 %: {})",
            verdict(okv),
            verdict(okp)
        );
    }
    all_ok
}
