//! Surface tension through the projection step: Laplace's law on a coarse static drop, the lens
//! opening towards its Neumann shape, a spreading phase that stays stable, an ill-posed triple
//! refused, and bit-identical results for 1 and 2 threads.

use std::f64::consts::PI;
use tripsph_io::SurfaceTension;
use tripsph_multiphase_tension::diagnostics::{self, Circle};
use tripsph_multiphase_tension::{CsfParams, TensionError, TensionTable};
use tripsph_operators::Vec2;
use tripsph_projection::cases;
use tripsph_projection::*;
use tripsph_projection::{ForceContext, InterfaceForce};

fn run(case: &cases::CapillaryCase, t_end: f64) -> Simulation {
    let mut sim = Simulation::new(case.physics.clone(), case.numerics.clone(), case.state.clone()).unwrap();
    let mut force = SurfaceTension::for_case(case).expect("well-posed tensions");
    while sim.state().time < t_end {
        sim.step_with(Some(&mut force)).unwrap();
    }
    sim
}

fn laplace_error(sim: &Simulation) -> f64 {
    let s = sim.state();
    let nf = s.n_fluid;
    let area = diagnostics::phase_areas(&s.phase, &s.reference_volume[..nf], 2)[1];
    let circle = Circle { centre: Vec2::new(0.5, 0.5), radius: (area / PI).sqrt() };
    let dp =
        diagnostics::pressure_jump(&s.position[..nf], &s.pressure[..nf], &circle, 3.0 * sim.kernel().h())
            .unwrap();
    dp * circle.radius - 1.0
}

#[test]
fn static_drop_obeys_laplace_at_coarse_resolution() {
    // 32², R = 0.25 (R/Δx = 8), t = 0.1. Measured: Δp error +4.1 %, max|v| 9.5e-3 (+7.8 %, 1.9e-2 without the
    // density-invariance term the capillary cases use). The static
    // drop of `cargo xtask validate` gives +4.9 % at R/Δx = 10 after t = 0.05 and +3 % at 20;
    // the bound 8 % is twice the R/Δx = 8 error with room for the start-up transient, far below
    // what a missing factor (2 for two phases, ±) would give.
    let sim = run(&cases::static_drop(32, 0.25), 0.1);
    let e = laplace_error(&sim);
    assert!(e.abs() < 0.08, "Laplace error {:.2} %", e * 100.0);
    let (vmax, _) = diagnostics::speed_stats(&sim.state().velocity[..sim.state().n_fluid]);
    assert!(vmax < 0.1, "spurious currents {vmax:e}");
}

#[test]
fn lens_opens_symmetrically_towards_its_neumann_shape() {
    // 40², equal tensions, from the crude circle (D = 0.3) to t = 0.4: the transverse diameter
    // grows from 0.3 towards the theory (0.41) and the two junctions mirror each other.
    // Measured: d = 0.347, angles (106.1°, 106.1°, 147.9°) from the two caps' circles, and
    // (122.8°, 122.8°, 114.4°) at each junction on its own (the opening caps are not circles
    // yet: near the junctions they are already close to Neumann's 120°).
    let case = cases::lens(40, [1.0; 3]);
    let sim = run(&case, 0.4);
    let s = sim.state();
    let m = sim
        .with_discretisation(|disc| {
            diagnostics::measure_lens(
                disc,
                &s.position,
                &s.phase,
                0,
                1,
                2,
                sim.numerics().dx,
                3.0 * sim.kernel().h(),
                0.5 * tripsph_sph_kernels::quadrature::line_second_moment(sim.kernel()),
            )
        })
        .unwrap()
        .expect("a lens with two junctions");
    assert!(m.diameter > 0.32 && m.diameter < 0.42, "diameter {}", m.diameter);
    // Measured at each junction on its own (the global caps' angles are equal at both by
    // construction): the mirror image of the set-up gives mirror angles.
    for k in 0..3 {
        let (a, b) = (m.local_angles[0][k].to_degrees(), m.local_angles[1][k].to_degrees());
        assert!(
            (a - b).abs() < 1.0,
            "junction angles differ: {:?} {:?}",
            m.local_angles[0],
            m.local_angles[1]
        );
    }
    // The lens angle has closed from 180° (a circle) towards 120°.
    assert!(m.angles[0][2].to_degrees() < 170.0, "{:?}", m.angles[0]);
}

#[test]
fn spreading_phase_with_negative_specific_tension_stays_stable() {
    // γ_12 = 1, γ_13 = γ_23 = 0.45: γ^3 = −0.05 < 0 (a spreading lens), Σγ^aγ^b > 0.
    let case = cases::lens(30, [1.0, 0.45, 0.45]);
    let st = SurfaceTension::for_case(&case).expect("well-posed tensions");
    assert!(st.csf().phase_specific()[2] < 0.0);
    let sim = run(&case, 0.3);
    let (vmax, _) = diagnostics::speed_stats(&sim.state().velocity[..sim.state().n_fluid]);
    assert!(vmax.is_finite() && vmax < 1.0, "max|v| = {vmax}");
}

#[test]
fn ill_posed_triple_is_refused_before_the_run() {
    let table = TensionTable::from_pairs(3, &[(0, 1, 2.0), (0, 2, 0.1), (1, 2, 0.1)]).unwrap();
    let err = SurfaceTension::new(table, CsfParams::default(), &[1.0; 3], 0.01).unwrap_err();
    assert!(matches!(err, TensionError::IllPosed { .. }), "{err}");
}

#[test]
fn tension_run_is_bit_identical_for_one_and_two_threads() {
    let go = |threads: usize| {
        rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(|| {
            let case = cases::lens(24, [1.0; 3]);
            let mut sim =
                Simulation::new(case.physics.clone(), case.numerics.clone(), case.state.clone()).unwrap();
            let mut force = SurfaceTension::for_case(&case).expect("well-posed tensions");
            for _ in 0..15 {
                sim.step_with(Some(&mut force)).unwrap();
            }
            (sim.state().clone(), force.fields().force.clone())
        })
    };
    let (a, fa) = go(1);
    let (b, fb) = go(2);
    assert_eq!(a, b);
    assert_eq!(fa, fb);
}

/// The CSF force with the curvature replaced by the drop's exact 1/R: a pure discrete gradient,
/// which an exact projection absorbs completely.
struct ConstantCurvature {
    inner: SurfaceTension,
    kappa: f64,
}

impl InterfaceForce for ConstantCurvature {
    fn force(&mut self, ctx: &ForceContext<'_>, out: &mut [Vec2]) {
        self.inner.force(ctx, out);
        // Phase 0 (outside) carries the colour: its gradient points out of the drop.
        for (o, g) in out.iter_mut().zip(&self.inner.fields().gradient[0]) {
            *o = g * -self.kappa;
        }
    }
    fn capillary_time_scale(&self) -> f64 {
        self.inner.capillary_time_scale()
    }
}

/// max|v| after 30 steps of the 32² drop with exact constant curvature; `incremental` is the
/// incremental projection's β, or `None` for the plain projection.
fn spurious_speed(corrections: usize, incremental: Option<f64>) -> f64 {
    let case = cases::static_drop(32, 0.25);
    let mut numerics = case.numerics.clone();
    numerics.pressure.corrections = corrections;
    numerics.pressure.incremental = incremental.is_some();
    numerics.pressure.incremental_weight = incremental.unwrap_or(0.0);
    let mut sim = Simulation::new(case.physics.clone(), numerics, case.state.clone()).unwrap();
    let mut force = ConstantCurvature {
        inner: SurfaceTension::for_case(&case).expect("well-posed tensions"),
        kappa: 4.0,
    };
    for _ in 0..30 {
        sim.step_with(Some(&mut force)).unwrap();
    }
    diagnostics::speed_stats(&sim.state().velocity[..sim.state().n_fluid]).0
}

#[test]
fn defect_corrections_absorb_a_gradient_force() {
    // Measured at 50² (t = 0.5): max|v| 1.1e-2 without corrections, 2.3e-3 with 3, 6e-4 with 10.
    // The approximate projection leaves O(Δt) currents where a sharp gradient force sits; each
    // pass removes part of them. This test (32², 30 steps): 7.2e-3 → 2.3e-3. At least a factor
    // 2 with 3 passes, or the passes do nothing.
    let (plain, corrected) = (spurious_speed(0, None), spurious_speed(3, None));
    assert!(corrected < 0.5 * plain, "max|v| {plain:e} → {corrected:e}");
}

#[test]
fn incremental_projection_balances_a_gradient_force_at_rest() {
    // With constant curvature the CSF force is the discrete gradient of γκC̃, and rest with
    // p = γκC̃ is a fixed point of the pure incremental step (β = 1, the PPE sees only the
    // change): the currents are what the start leaves, decaying, instead of O(Δt) every step.
    // With β < 1 rest balances up to (1 − β) of the plain projection's error. Measured at 50²
    // (t = 0.5, β = 1): 6.6e-4 → 4.6e-5; this test (32², 30 steps): 7.2e-3 → 6.2e-4 with β = 1,
    // → 4.6e-4 with the default 0.95. At least a factor 5 for both, or the old pressure is not
    // carried.
    let plain = spurious_speed(0, None);
    for beta in [1.0, tripsph_projection::DEFAULT_INCREMENTAL_WEIGHT] {
        let incremental = spurious_speed(0, Some(beta));
        eprintln!("β = {beta}: max|v| {plain:e} → {incremental:e}");
        assert!(incremental < 0.2 * plain, "β = {beta}: max|v| {plain:e} → {incremental:e}");
    }
}

#[test]
fn incremental_projection_without_memory_is_the_plain_projection() {
    // β = 0 keeps none of the old pressure: v* and the PPE are the plain projection's, and only
    // the solver's start differs (zero instead of the old pressure), so the two agree to the
    // solver tolerance (rel 1e-8 on the PPE residual), far below the 7e-3 currents.
    let (plain, zero) = (spurious_speed(0, None), spurious_speed(0, Some(0.0)));
    assert!((plain - zero).abs() <= 1e-6 * plain, "max|v| {plain:e} against {zero:e}");
}

#[test]
fn an_incremental_weight_outside_the_unit_interval_is_refused() {
    let case = cases::static_drop(16, 0.25);
    let mut numerics = case.numerics.clone();
    numerics.pressure.incremental = true;
    numerics.pressure.incremental_weight = 1.2;
    let err = Simulation::new(case.physics.clone(), numerics, case.state.clone()).err().expect("refused");
    assert!(err.to_string().contains("β = 1.2"), "{err}");
}

/// The 30² lens with density invariance `alpha` to t = 0.5: the worst |1 − V₀/V| of a particle
/// and the worst phase dilatation at the end, or the error that stopped it.
fn worst_volume_drift(alpha: f64) -> Result<(f64, f64), String> {
    let case = cases::lens(30, [1.0; 3]);
    let mut numerics = case.numerics.clone();
    numerics.pressure.density_invariance = alpha;
    let mut sim = Simulation::new(case.physics.clone(), numerics, case.state.clone()).unwrap();
    let mut force = SurfaceTension::for_case(&case).expect("well-posed tensions");
    while sim.state().time < 0.5 {
        sim.step_with(Some(&mut force)).map_err(|e| e.to_string())?;
    }
    let s = sim.state();
    let worst = sim
        .with_discretisation(|disc| {
            (0..s.n_fluid).map(|i| (1.0 - s.reference_volume[i] / disc.volumes[i]).abs()).fold(0.0, f64::max)
        })
        .unwrap();
    Ok((worst, sim.integrals().worst_dilatation().expect("steps were taken").1))
}

#[test]
fn density_invariance_keeps_particle_volumes_at_their_reference() {
    // Without the source the particle volumes drift until a whole phase has lost its area: the
    // 30² lens is stopped at t = 0.26, its lens phase squeezed by 5 % (measured with the check off:
    // the worst |1 − V₀/V| 0.30 at t = 0.5). With α = 0.05 it runs on, every particle volume
    // within 0.1 of its reference (0.056) and each phase's area within 2 %.
    let free = worst_volume_drift(0.0);
    assert!(
        free.as_ref().is_err_and(|e| e.contains("less area than its particles carry")),
        "without density invariance: {free:?}"
    );
    let (worst, dilatation) = worst_volume_drift(0.05).unwrap();
    eprintln!("α = 0.05: worst volume drift {worst:.3e}, dilatation {dilatation:+.3e}");
    assert!(worst < 0.1, "worst volume drift {worst:.3e}");
    assert!(dilatation.abs() < 0.02, "dilatation {dilatation:+.3e}");
}

/// Laplace errors at t = 0.1 and 0.3 and the spurious speed at 0.3 of the 32² static drop of
/// `static_drop_obeys_laplace_at_coarse_resolution`, the drop's density `ratio` times the outer
/// one's.
fn density_ratio_drop(ratio: f64) -> (f64, f64, f64) {
    let mut case = cases::static_drop(32, 0.25);
    case.physics.phases[1].density = ratio;
    let mut sim = Simulation::new(case.physics.clone(), case.numerics.clone(), case.state.clone()).unwrap();
    let mut force = SurfaceTension::for_case(&case).expect("well-posed tensions");
    let mut errors = [0.0; 2];
    for (e, t_end) in errors.iter_mut().zip([0.1, 0.3]) {
        while sim.state().time < t_end {
            sim.step_with(Some(&mut force)).unwrap();
        }
        *e = laplace_error(&sim);
    }
    let (vmax, _) = diagnostics::speed_stats(&sim.state().velocity[..sim.state().n_fluid]);
    (errors[0], errors[1], vmax)
}

#[test]
fn laplace_holds_across_a_density_jump() {
    // The force's colour gradient is weighed pair by pair as the pressure gradient is, so the
    // jump γ/R balances it whatever the density ratio, and the error shrinks as the drop
    // settles. Measured (32², R/Δx = 8; t = 0.1, then 0.3): a bubble of density ratio 0.1
    // +4.6 %, then +2.5 %, max|v| 1.1e-2; a drop of ratio 10 +10.8 %, then +9.9 %, max|v|
    // 5.7e-3. The plain force f_i/ρ_i drifted away instead: +8.3 % then +10.8 % (3.2e-2), and
    // −3.2 % then −7.6 % (1.9e-2), −26 % at 50² by t = 0.5. The bounds are the
    // measured values with a margin of a quarter to a third, the currents' below half the plain
    // force's.
    for (ratio, bound, speed_bound) in [(0.1, 0.035, 1.4e-2), (10.0, 0.125, 8e-3)] {
        let (early, late, vmax) = density_ratio_drop(ratio);
        assert!(
            late.abs() < early.abs() && late.abs() < bound,
            "density ratio {ratio}: Laplace error {:+.2} % at t = 0.1, {:+.2} % at 0.3",
            early * 100.0,
            late * 100.0
        );
        assert!(vmax < speed_bound, "density ratio {ratio}: spurious currents {vmax:e}");
    }
}
