//! Behaviour of the CSF model on particle lattices: two-phase shortcut against the general
//! phase-specific sum, three phases reducing to two, flat interfaces without force, the
//! curvature of a circle converging with resolution, and where the interface diagnostics put a
//! painted circle.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tripsph_multiphase_tension::diagnostics as idiag;
use tripsph_multiphase_tension::{Csf, CsfParams, InterfaceFields, TensionTable};
use tripsph_neighbor_search::{Domain, NeighborList, NeighborSearch};
use tripsph_operators::{Discretisation, GradientCorrection, PairTable, Vec2, number_density, volumes};
use tripsph_sph_kernels::quadrature::line_second_moment;
use tripsph_sph_kernels::{Kernel, KernelKind};

/// Lists, pairs and volumes of an n × n lattice on the periodic unit square, optionally
/// perturbed by ±`eps`·Δx.
struct Lattice {
    positions: Vec<Vec2>,
    lists: NeighborList,
    pairs: PairTable,
    volumes: Vec<f64>,
    h: f64,
}

impl Lattice {
    fn new(n: usize, eps: f64) -> Self {
        let dx = 1.0 / n as f64;
        let h = 1.3 * dx;
        let kernel = Kernel::new(KernelKind::QuinticSpline, h).unwrap();
        let domain = Domain::new([0.0, 0.0], [1.0, 1.0]).with_periodic([true, true]);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let positions: Vec<Vec2> = (0..n * n)
            .map(|k| {
                let jitter = Vec2::new(rng.random_range(-eps..=eps), rng.random_range(-eps..=eps)) * dx;
                Vec2::new(((k % n) as f64 + 0.5) * dx, ((k / n) as f64 + 0.5) * dx) + jitter
            })
            .collect();
        let mut search = NeighborSearch::new(domain, kernel.support_radius()).unwrap();
        let lists = search.build(&positions).unwrap();
        let pairs = PairTable::new(&positions, &domain, &lists, &kernel);
        let volumes = volumes(&number_density(&lists, &pairs));
        Self { positions, lists, pairs, volumes, h }
    }

    fn force(&self, csf: &Csf, phase: &[u8]) -> InterfaceFields {
        let disc = Discretisation::new(&self.lists, &self.pairs, &self.volumes);
        let corr = GradientCorrection::new(&disc);
        let mut out = InterfaceFields::default();
        csf.compute(&disc, &corr, phase, self.h, &mut out);
        out
    }
}

fn drop_phases(l: &Lattice, radius: f64, inside: u8, outside: impl Fn(Vec2) -> u8) -> Vec<u8> {
    l.positions
        .iter()
        .map(|&p| if (p - Vec2::new(0.5, 0.5)).norm() < radius { inside } else { outside(p) })
        .collect()
}

/// Plain two-phase CSF with γ = 1 and the default settings.
fn unit_two_phase() -> Csf {
    Csf::new(TensionTable::from_pairs(2, &[(0, 1, 1.0)]).unwrap(), CsfParams::default()).unwrap()
}

fn max_norm(f: &[Vec2]) -> f64 {
    f.iter().map(|v| v.norm()).fold(0.0, f64::max)
}

#[test]
fn two_phase_shortcut_equals_the_phase_specific_sum_to_round_off() {
    let l = Lattice::new(40, 0.2);
    let phase = drop_phases(&l, 0.25, 1, |_| 0);
    let table = TensionTable::from_pairs(2, &[(0, 1, 0.7)]).unwrap();
    let fast = l.force(&Csf::new(table.clone(), CsfParams::default()).unwrap(), &phase);
    let general = l.force(&Csf::general(table, CsfParams::default()).unwrap(), &phase);
    assert_eq!(fast.phases, vec![0]);
    assert_eq!(general.phases, vec![0, 1]);
    let scale = max_norm(&fast.force);
    let diff = fast.force.iter().zip(&general.force).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
    // Both paths sum the same terms; C² = 1 − C¹ only up to the rounding of the Shepard sums.
    assert!(diff <= 1e-12 * scale, "max difference {diff:e} against max |f| {scale:e}");
}

#[test]
fn three_phases_with_two_acting_as_one_equal_plain_csf() {
    // The paper's diamond set-up: γ_12 = 0, γ_13 = γ_23 = 1, against a two-phase drop with γ = 1.
    let l = Lattice::new(40, 0.1);
    let three = drop_phases(&l, 0.25, 2, |p| u8::from(p.y < 0.5));
    let two: Vec<u8> = three.iter().map(|&p| u8::from(p == 2)).collect();
    let f3 = l.force(
        &Csf::new(TensionTable::from_pairs(3, &[(0, 2, 1.0), (1, 2, 1.0)]).unwrap(), CsfParams::default())
            .unwrap(),
        &three,
    );
    let f2 = l.force(&unit_two_phase(), &two);
    let scale = max_norm(&f2.force);
    let diff = f3.force.iter().zip(&f2.force).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
    assert!(diff <= 1e-12 * scale, "{diff:e} vs {scale:e}");
}

#[test]
fn a_flat_interface_feels_no_force() {
    // Two layers in the periodic box (interfaces at y = 0.25 and 0.75): κ = 0 exactly on a
    // lattice by symmetry, so the force is round-off.
    let l = Lattice::new(40, 0.0);
    let phase: Vec<u8> = l.positions.iter().map(|p| u8::from((0.25..0.75).contains(&p.y))).collect();
    let f = l.force(&unit_two_phase(), &phase);
    let grad = max_norm(&f.gradient[0]);
    assert!(grad > 1.0, "the interface is seen");
    assert!(max_norm(&f.force) < 1e-10 * grad, "{:e}", max_norm(&f.force));
}

/// |∇C̃|-weighted mean of R·|κ| over the band of a circle of radius R: 1 in the continuum.
fn mean_curvature(n: usize, radius: f64, eps: f64) -> f64 {
    let l = Lattice::new(n, eps);
    let phase = drop_phases(&l, radius, 1, |_| 0);
    let f = l.force(&unit_two_phase(), &phase);
    let (k, g) = (&f.curvature[0], &f.gradient[0]);
    let (mut sw, mut skw) = (0.0, 0.0);
    for (ki, gi) in k.iter().zip(g) {
        if *ki != 0.0 {
            sw += gi.norm();
            skw += -ki * gi.norm();
        }
    }
    // The painted drop holds count·Δx² of area, not πR²: compare with its equivalent radius.
    let area = phase.iter().filter(|&&p| p == 1).count() as f64 / (n * n) as f64;
    skw / sw * (area / std::f64::consts::PI).sqrt()
}

#[test]
fn curvature_of_a_circle_converges() {
    // Measured (this test's lattices, quintic h = 1.3Δx, ε = 0.01): R/Δx = 10, 20, 40 give
    // |R·κ̄ − 1| = 1.1 %, 0.22 %, 0.16 % on the regular lattice. The bound is the R/Δx = 10 error
    // with a factor 2 of room for platform rounding, and the error must fall with resolution.
    let e: Vec<f64> =
        [40usize, 80, 160].iter().map(|&n| (mean_curvature(n, 0.25, 0.0) - 1.0).abs()).collect();
    assert!(e[0] < 0.02, "{e:?}");
    assert!(e[1] < e[0] && e[2] < e[1], "not converging: {e:?}");
}

/// ∫ f·(−r̂) dA / (2πr) about the box's centre on an n² lattice of the unit box: the pressure
/// jump the force holds up across a circle there.
fn laplace_integral(l: &Lattice, f: &InterfaceFields) -> f64 {
    let dx2 = 1.0 / l.positions.len() as f64;
    let mut jump = 0.0;
    for (p, fi) in l.positions.iter().zip(&f.force) {
        let d = p - Vec2::new(0.5, 0.5);
        jump -= fi.dot(&(d / d.norm())) * dx2 / (2.0 * std::f64::consts::PI * d.norm());
    }
    jump
}

/// γ/R for γ = 1 and the radius √(A/π) of the phase-1 particles painted on the n² lattice.
fn painted_laplace(phase: &[u8], n: usize) -> f64 {
    let area = phase.iter().filter(|&&p| p == 1).count() as f64 / (n * n) as f64;
    1.0 / (area / std::f64::consts::PI).sqrt()
}

#[test]
fn force_points_into_the_drop_with_laplace_magnitude() {
    // ∫ f·(−r̂) dA / (2πR) ≈ γ/R: the force integrated across the band is the pressure jump.
    let l = Lattice::new(80, 0.0);
    let phase = drop_phases(&l, 0.25, 1, |_| 0);
    let f = l.force(&unit_two_phase(), &phase);
    let (jump, expected) = (laplace_integral(&l, &f), painted_laplace(&phase, 80));
    // Measured −0.42 % at R/Δx = 20 (the curvature error and the band's spread in 1/r); 3 %
    // is the R/Δx = 10 curvature error with room, a sign or factor error fails it by far.
    assert!((jump / expected - 1.0).abs() < 0.03, "{jump} vs {expected}");
}

/// Mean over five centre offsets of (radius of the circle fitted to the C̃ = ½ points) / √(A/π)
/// − 1 for a disc of R/Δx = `ratio` painted on the 100² lattice, raw and moved to the sharp
/// interface. The offsets average out the staircase of the painted boundary.
fn painted_disc_radius_error(l: &Lattice, ratio: f64) -> (f64, f64) {
    let n = 100;
    let dx = 1.0 / n as f64;
    let kernel = Kernel::new(KernelKind::QuinticSpline, l.h).unwrap();
    let shift = 0.5 * line_second_moment(&kernel);
    let disc = Discretisation::new(&l.lists, &l.pairs, &l.volumes);
    let (mut raw, mut sharp) = (0.0, 0.0);
    for offset in 0..5 {
        let centre = Vec2::new(0.5 + 0.137 * offset as f64 * dx, 0.5 + 0.291 * offset as f64 * dx);
        let phase: Vec<u8> =
            l.positions.iter().map(|&p| u8::from((p - centre).norm() < ratio * dx)).collect();
        let count = phase.iter().filter(|&&p| p == 1).count() as f64;
        let from_area = (count * dx * dx / std::f64::consts::PI).sqrt();
        let colour = idiag::smoothed_colour(&disc, &phase, 1);
        let points = idiag::interface_points(&disc, &l.positions, &phase, &colour, 1, 0, dx);
        let circle = idiag::fit_circle(&points).unwrap();
        raw += circle.radius / from_area - 1.0;
        sharp += circle.sharp(shift).radius / from_area - 1.0;
    }
    (raw / 5.0, sharp / 5.0)
}

#[test]
fn the_smoothed_colour_contour_lies_inside_a_circle_by_half_the_kernel_line_moment() {
    // The ½ contour of the smoothed indicator of a disc lies ½⟨x²⟩/R inside it: with the
    // quintic spline's ⟨x²⟩ = h²/2 and h = 1.3Δx, 0.42 % of R at R/Δx = 10 and 0.08 % at 23.
    // Measured (regular lattice): raw −0.41 % / −0.18 % / −0.08 % at R/Δx = 10, 15, 23, moved
    // back +0.012 % / +0.009 % / +0.003 %. The bounds: the raw error must be at least half the
    // predicted shift (it is the bias being corrected), the corrected one a tenth of it.
    let l = Lattice::new(100, 0.0);
    for ratio in [10.0, 15.0, 23.0] {
        let (raw, sharp) = painted_disc_radius_error(&l, ratio);
        let predicted = 0.5 * 0.5 * 1.3f64.powi(2) / ratio.powi(2);
        assert!(raw < -0.5 * predicted, "R/Δx = {ratio}: raw {raw:.2e}, predicted −{predicted:.2e}");
        assert!(
            sharp.abs() < 0.1 * predicted,
            "R/Δx = {ratio}: moved back {sharp:.2e}, shift {predicted:.2e}"
        );
    }
}

#[test]
fn the_extended_curvature_carries_the_force_over_the_whole_colour_gradient() {
    // The reliable-normal filter (|∇C̃| > ε/h) cuts the band where the colour gradient is still
    // a few per cent of its peak; with κ = 0 beyond, γκ∇C̃ is not the gradient of γκC̃ there and
    // the projection cannot balance it (see `CsfParams::extend_curvature`). Extended, every
    // particle within one support of the band carries a curvature taken from the band itself.
    let l = Lattice::new(80, 0.0);
    let phase = drop_phases(&l, 0.25, 1, |_| 0);
    let cut = l.force(&unit_two_phase(), &phase);
    let params = CsfParams { extend_curvature: true, ..CsfParams::default() };
    let table = TensionTable::from_pairs(2, &[(0, 1, 1.0)]).unwrap();
    let ext = l.force(&Csf::new(table, params).unwrap(), &phase);
    let g = &cut.gradient[0];
    let peak = max_norm(g);
    let (kc, ke) = (&cut.curvature[0], &ext.curvature[0]);
    let band: Vec<f64> = kc.iter().copied().filter(|&k| k != 0.0).collect();
    let (lo, hi) = band.iter().fold((f64::MAX, f64::MIN), |(lo, hi), &k| (lo.min(k), hi.max(k)));
    let mut uncovered = [0usize; 2];
    let mut outside_band = 0;
    for i in 0..kc.len() {
        if g[i].norm() > 1e-3 * peak {
            uncovered[0] += usize::from(kc[i] == 0.0);
            uncovered[1] += usize::from(ke[i] == 0.0);
        }
        if kc[i] != 0.0 {
            assert_eq!(kc[i], ke[i], "the band keeps its own curvature");
        } else if ke[i] != 0.0 {
            outside_band += 1;
            assert!(
                (lo..=hi).contains(&ke[i]),
                "an extended κ is a mean of the band's: {} ∉ [{lo}, {hi}]",
                ke[i]
            );
        }
    }
    // Measured on this lattice: 268 particles uncovered by the cut, 868 given a curvature.
    assert!(uncovered[0] > 100 && outside_band > uncovered[0], "the filter cuts the band: {uncovered:?}");
    assert_eq!(uncovered[1], 0, "{uncovered:?}");
    // The force integrated across the band is the pressure jump; the cut loses the tails.
    let jump = |f: &InterfaceFields| laplace_integral(&l, f);
    let expected = painted_laplace(&phase, 80);
    // Measured −0.42 % cut and +0.24 % extended at R/Δx = 20 (the rest is the band's spread in
    // 1/r and the curvature error, as in `force_points_into_the_drop_with_laplace_magnitude`).
    let (e_cut, e_ext) = (jump(&cut) / expected - 1.0, jump(&ext) / expected - 1.0);
    assert!(e_ext.abs() < 0.01 && e_ext > e_cut, "cut {e_cut:+.4}, extended {e_ext:+.4}");
}

/// The |∇C̃|-weighted mean of κ over the band, and the weighted RMS of κ about it, both
/// relative to the mean.
fn curvature_spread(f: &InterfaceFields) -> (f64, f64) {
    let (k, g) = (&f.curvature[0], &f.gradient[0]);
    let band = || k.iter().zip(g).filter(|(ki, _)| **ki != 0.0).map(|(ki, gi)| (*ki, gi.norm()));
    let sw: f64 = band().map(|(_, w)| w).sum();
    let mean = band().map(|(ki, w)| ki * w).sum::<f64>() / sw;
    let var = band().map(|(ki, w)| (ki - mean).powi(2) * w).sum::<f64>() / sw;
    (mean, var.sqrt() / mean.abs())
}

#[test]
fn normals_from_a_smoother_colour_lower_the_curvature_noise_of_a_disordered_drop() {
    // The once-smoothed colour's level sets follow the particles' disorder, and the divergence
    // of their normals turns it into curvature noise along the interface, the part of the force
    // that is not a gradient. One extra pass for the normals (`CsfParams::normal_smoothing`)
    // averages the disorder over a wider support; the force keeps the once-smoothed ∇C̃.
    let l = Lattice::new(100, 0.2);
    let phase = drop_phases(&l, 0.2, 1, |_| 0);
    let table = TensionTable::from_pairs(2, &[(0, 1, 1.0)]).unwrap();
    let spread = |passes| {
        let params = CsfParams { normal_smoothing: passes, ..CsfParams::default() };
        curvature_spread(&l.force(&Csf::new(table.clone(), params).unwrap(), &phase))
    };
    let ((mean0, rms0), (mean1, rms1)) = (spread(0), spread(1));
    // Measured on this painted disc (R/Δx = 20, ±0.2Δx disorder): RMS 0.93 of the mean with the
    // once-smoothed colour, 0.64 with one extra pass (0.87 against 0.58 on the regular lattice,
    // where the staircase is the disorder). The bound asks for at least a fifth less.
    assert!(rms1 < 0.8 * rms0, "RMS of κ/κ̄: {rms0:.3} once smoothed, {rms1:.3} with a pass more");
    // The mean curvature is the pressure jump; the wider normals moved it by 0.25 %.
    assert!((mean1 / mean0 - 1.0).abs() < 5e-3, "κ̄ {mean0} against {mean1}");
    // A second pass lowers the noise further (measured 0.48).
    assert!(spread(2).1 < rms1, "two passes are smoother than one");
}

/// The force model refuses a normal threshold that is not positive, naming the field, as the
/// scene build does for `csf.normal_threshold`.
#[test]
fn a_normal_threshold_that_is_not_positive_is_refused() {
    let table = TensionTable::from_pairs(2, &[(0, 1, 1.0)]).unwrap();
    for bad in [0.0, -0.01, f64::NAN] {
        let params = CsfParams { normal_threshold: bad, ..CsfParams::default() };
        let shown = Csf::new(table.clone(), params).expect_err("refused").to_string();
        assert!(shown.starts_with("csf.normal_threshold: must be positive"), "{shown}");
        assert!(Csf::general(table.clone(), params).is_err());
    }
    assert!(Csf::new(table, CsfParams::default()).is_ok());
}

/// A straight a|b interface meeting a floor wall at `actual` degrees inside phase 1, the walls
/// wetting at `prescribed` degrees (none: neutral): the largest force |f|·h² (γ = 1) among the
/// fluid particles within 6h of the contact point, and among those farther than 8h from it, the
/// floor and the periodic seam at x = 0 (where the half-plane meets its image).
fn contact_curvature(actual: f64, prescribed: Option<f64>) -> (f64, f64) {
    let n = 40;
    let dx = 1.0 / n as f64;
    let h = 1.3 * dx;
    let kernel = Kernel::new(KernelKind::QuinticSpline, h).unwrap();
    let layers = 4;
    let domain = Domain::new([0.0, -(layers as f64) * dx], [1.0, 1.0]).with_periodic([true, false]);
    let mut positions: Vec<Vec2> =
        (0..n * n).map(|k| Vec2::new(((k % n) as f64 + 0.5) * dx, ((k / n) as f64 + 0.5) * dx)).collect();
    let nf = positions.len();
    positions.extend(
        (0..n * layers).map(|k| Vec2::new(((k % n) as f64 + 0.5) * dx, -((k / n) as f64 + 0.5) * dx)),
    );
    let mut search = NeighborSearch::new(domain, kernel.support_radius()).unwrap();
    let lists = search.build(&positions).unwrap();
    let pairs = PairTable::new(&positions, &domain, &lists, &kernel);
    let vols = volumes(&number_density(&lists, &pairs));
    let disc = Discretisation::with_boundary(&lists, &pairs, &vols, nf);
    let corr = GradientCorrection::new(&disc);
    // Phase 1 fills the wedge of angle θ between the floor on the left and the interface.
    let contact = Vec2::new(0.5, 0.0);
    let theta = actual.to_radians();
    let into_drop = Vec2::new(-theta.sin(), -theta.cos());
    let phase: Vec<u8> =
        positions[..nf].iter().map(|&p| u8::from((p - contact).dot(&into_drop) > 0.0)).collect();
    let mut csf = unit_two_phase();
    if let Some(deg) = prescribed {
        let mut w = tripsph_multiphase_tension::Wetting::new(2);
        w.set_angle(1, 0, f64::to_radians(deg)).unwrap();
        csf = csf.with_wetting(w).unwrap();
    }
    let walls = vec![Vec2::new(0.0, 1.0); positions.len() - nf];
    let mut out = InterfaceFields::default();
    let mut ws = tripsph_multiphase_tension::CsfWorkspace::default();
    csf.compute_weighted(&disc, &corr, &phase, h, None, Some(&walls), &mut out, &mut ws);
    let (mut near, mut far) = (0.0f64, 0.0f64);
    for (i, p) in positions[..nf].iter().enumerate() {
        let f = out.force[i].norm() * h * h;
        if (p - contact).norm() < 6.0 * h {
            near = near.max(f);
        } else if p.y > 8.0 * h && p.y < 0.6 && (p.x - 0.5).abs() < 0.5 - 8.0 * h {
            far = far.max(f);
        }
    }
    (near, far)
}

#[test]
fn a_wall_that_wets_at_the_interfaces_own_angle_leaves_it_straight() {
    for actual in [60.0, 120.0] {
        let (consistent, far) = contact_curvature(actual, Some(actual));
        let (off_by_30, _) = contact_curvature(actual, Some(actual - 30.0));
        let (neutral, _) = contact_curvature(actual, None);
        // A straight interface on a lattice carries the staircase's force everywhere; at its own
        // angle the wall adds nothing to it, where another angle or a neutral wall bends it.
        assert!(consistent < 1.25 * far, "{actual}°: |f|h² {consistent:.3e} at the wall, {far:.3e} away");
        assert!(off_by_30 > 2.0 * far, "{actual}°: |f|h² {off_by_30:.3e} 30° off, {far:.3e} away");
        assert!(neutral > 1.5 * far, "{actual}°: |f|h² {neutral:.3e} at a neutral wall, {far:.3e} away");
    }
}
