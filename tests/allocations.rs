//! A step after the first allocates nothing: every buffer lives in the simulation's workspace,
//! the surface-tension model's and the linear solvers' own, and is reused. Checked with a
//! counting global allocator on the paper's three-phase lens in its walled box, with tension,
//! implicit viscosity, shifting and the default CG + AMG pressure solve, on two threads, over
//! enough steps to cover preconditioner rebuilds and a particle reorder.

use stats_alloc::{INSTRUMENTED_SYSTEM, Region, StatsAlloc};
use std::alloc::System;
use tripsph_io::SurfaceTension;
use tripsph_projection::cases;
use tripsph_projection::*;

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

#[test]
fn steps_after_the_first_allocate_nothing() {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    pool.install(|| {
        let case = cases::lens(40, [1.0; 3]);
        assert!(case.physics.walls.any() && case.physics.phases.len() == 3);
        let numerics = &case.numerics;
        let reorder = numerics.reorder_every.expect("the default numerics reorder");
        let steps = (reorder + 2).max(3 * numerics.preconditioner_every + 2);
        let mut sim =
            Simulation::new(case.physics.clone(), case.numerics.clone(), case.state.clone()).unwrap();
        let mut force = SurfaceTension::for_case(&case).expect("well-posed tensions");
        sim.step_with(Some(&mut force)).unwrap();
        let mut allocating = Vec::new();
        for _ in 1..steps {
            let region = Region::new(GLOBAL);
            let step = sim.state().step;
            sim.step_with(Some(&mut force)).unwrap();
            let change = region.change();
            if change.allocations + change.reallocations > 0 {
                allocating.push((step, change.allocations, change.reallocations, change.bytes_allocated));
            }
        }
        assert!(
            allocating.is_empty(),
            "steps that allocated (step, allocations, reallocations, bytes): {allocating:?}"
        );
    });
}
