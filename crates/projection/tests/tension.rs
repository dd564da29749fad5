//! Surface tension through the projection step: Laplace's law on a coarse static drop, the lens
//! opening towards its Neumann shape, a spreading phase that stays stable, an ill-posed triple
//! refused, and bit-identical results for 1 and 2 threads.

use std::f64::consts::PI;
use tripsph_operators::Vec2;
use tripsph_projection::cases;
use tripsph_projection::multiphase_tension::diagnostics::{self, Circle};
use tripsph_projection::multiphase_tension::{CsfParams, TensionError, TensionTable};
use tripsph_projection::*;

fn run(case: &cases::CapillaryCase, t_end: f64) -> Simulation {
    let mut sim = Simulation::new(case.physics.clone(), case.numerics.clone(), case.state.clone()).unwrap();
    let mut force = case.surface_tension();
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
    // 32², R = 0.25 (R/Δx = 8), t = 0.1. Measured: Δp error +7.8 %, max|v| 1.9e-2. The static
    // drop of `cargo xtask validate` gives +4.9 % at R/Δx = 10 after t = 0.05 and +3 % at 20;
    // the bound 12 % is the R/Δx = 8 error with room for the start-up transient, far below
    // what a missing factor (2 for two phases, ±) would give.
    let sim = run(&cases::static_drop(32, 0.25), 0.1);
    let e = laplace_error(&sim);
    assert!(e.abs() < 0.12, "Laplace error {:.2} %", e * 100.0);
    let (vmax, _) = diagnostics::speed_stats(&sim.state().velocity[..sim.state().n_fluid]);
    assert!(vmax < 0.1, "spurious currents {vmax:e}");
}

#[test]
fn lens_opens_symmetrically_towards_its_neumann_shape() {
    // 40², equal tensions, from the crude circle (D = 0.3) to t = 0.4: the transverse diameter
    // grows from 0.3 towards the theory (0.41) and the two junctions mirror each other.
    // Measured: d = 0.341, angles (107.0°, 107.0°, 145.9°) at both junctions.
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
            )
        })
        .unwrap()
        .expect("a lens with two junctions");
    assert!(m.diameter > 0.32 && m.diameter < 0.42, "diameter {}", m.diameter);
    for k in 0..3 {
        let (a, b) = (m.angles[0][k].to_degrees(), m.angles[1][k].to_degrees());
        assert!((a - b).abs() < 1.0, "junction angles differ: {:?} {:?}", m.angles[0], m.angles[1]);
    }
    // The lens angle has closed from 180° (a circle) towards 120°.
    assert!(m.angles[0][2].to_degrees() < 170.0, "{:?}", m.angles[0]);
}

#[test]
fn spreading_phase_with_negative_specific_tension_stays_stable() {
    // γ_12 = 1, γ_13 = γ_23 = 0.45: γ^3 = −0.05 < 0 (a spreading lens), Σγ^aγ^b > 0.
    let case = cases::lens(30, [1.0, 0.45, 0.45]);
    let st = case.surface_tension();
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
            let mut force = case.surface_tension();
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
