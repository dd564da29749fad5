//! Viscous normal modes of a 2-D drop in another viscous fluid: the linearised Navier–Stokes
//! equations on both sides of a circular interface, solved exactly (Prosperetti's normal-mode
//! analysis, 1980, written for a cylinder).
//!
//! Why not Lamb's period with a damping correction: with an outer fluid the two potential flows
//! slip past each other at the interface (their tangential velocities have opposite signs), and
//! the vortical layer that removes the slip dissipates at order √(νω), not ν. At the Ohnesorge
//! numbers SPH can reach (Oh ≈ 0.1) this shifts the period by several per cent and doubles the
//! damping, so the only honest reference is the exact linear mode.
//!
//! The mode is e^{inθ + st}. In each fluid the velocity is u = ∇φ + ∇×(ψẑ) with φ harmonic
//! (r^n inside, r^{−n} outside) and (∇² − s/ν)ψ = 0 (I_n(kr) inside, K_n(kr) outside,
//! k = √(s/ν)); the pressure is −ρsφ. At r = R the velocity and the shear stress are continuous
//! and the normal stress jumps by the tension times the curvature perturbation,
//! σ_rr,in − σ_rr,out = −γ(n² − 1)ζ/R² with sζ = u_r. A rigid no-slip circle at R_w > R may
//! close the outer fluid (u = 0 there; the outer fluid then also carries r^n and I_n(kr)). The
//! growth rate s is a zero of the determinant of that 4 × 4 (or 6 × 6) system, found by the
//! secant method from the inviscid mode.

use nalgebra::Complex;
use std::f64::consts::PI;

type C64 = Complex<f64>;

/// One fluid's density and dynamic viscosity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fluid {
    /// Density ρ.
    pub density: f64,
    /// Dynamic viscosity μ.
    pub viscosity: f64,
}

/// A 2-D drop of radius `radius` and fluid `inner` in fluid `outer`, tension `gamma`, and its
/// shape mode `n` (2 is the lowest that oscillates; 1 is a translation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DropModeProblem {
    /// Mode number n ≥ 2.
    pub mode: u32,
    /// Drop radius R.
    pub radius: f64,
    /// Interfacial tension γ.
    pub tension: f64,
    /// The drop's fluid.
    pub inner: Fluid,
    /// The surrounding fluid.
    pub outer: Fluid,
    /// Radius of a rigid no-slip circle around the drop; `None` for an unbounded outer fluid.
    pub wall_radius: Option<f64>,
}

/// A normal mode: the amplitude goes as e^{Re(s) t} cos(Im(s) t).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DropMode {
    /// The complex growth rate s (Re s < 0: damped).
    pub growth: C64,
}

impl DropMode {
    /// Oscillation period 2π/Im(s).
    pub fn period(&self) -> f64 {
        2.0 * PI / self.growth.im
    }

    /// Damping rate −Re(s) of the amplitude.
    pub fn damping(&self) -> f64 {
        -self.growth.re
    }
}

/// Why no oscillating mode was found.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum NormalModeError {
    /// The inputs are not a drop (non-positive radius, tension or density, negative viscosity,
    /// wall inside the drop, mode below 2).
    #[error("not a valid drop problem: {0}")]
    Invalid(&'static str),
    /// The secant iteration did not converge, or converged to an overdamped (non-oscillating)
    /// root, for which this solver's Bessel quadratures do not hold.
    #[error(
        "no oscillating normal mode found (last growth rate {last}): the mode may be overdamped (Ohnesorge number of order 1 or more)"
    )]
    NotFound {
        /// The last iterate, s.
        last: C64,
    },
}

impl DropModeProblem {
    /// Lamb's inviscid angular frequency, ω² = (n³ − n)γ/((ρ_in + ρ_out q)R³), q the outer
    /// fluid's added-mass factor (1 + (R/R_w)^{2n})/(1 − (R/R_w)^{2n}) in a rigid circle, 1 without.
    pub fn inviscid_frequency(&self) -> f64 {
        let n = self.mode as f64;
        let q = self.wall_radius.map_or(1.0, |rw| {
            let e = (self.radius / rw).powf(2.0 * n);
            (1.0 + e) / (1.0 - e)
        });
        ((n.powi(3) - n) * self.tension
            / ((self.inner.density + self.outer.density * q) * self.radius.powi(3)))
        .sqrt()
    }

    /// The least-damped oscillating mode n.
    pub fn solve(&self) -> Result<DropMode, NormalModeError> {
        self.validate()?;
        let n = self.mode as f64;
        let r2 = self.radius * self.radius;
        // Start from the inviscid mode with the viscous-potential-flow damping
        // n[μ_in(2n − 2) + μ_out(2n + 2)]/((ρ_in + ρ_out)R²).
        let lambda = n * (self.inner.viscosity * (2.0 * n - 2.0) + self.outer.viscosity * (2.0 * n + 2.0))
            / ((self.inner.density + self.outer.density) * r2);
        let w0 = self.inviscid_frequency();
        let mut s0 = C64::new(-lambda.min(0.5 * w0), (w0 * w0 - lambda.min(0.5 * w0).powi(2)).sqrt());
        let mut s1 = s0 * C64::new(1.0 + 1e-4, 1e-4);
        let mut f0 = self.determinant(s0);
        let mut f1 = self.determinant(s1);
        for _ in 0..100 {
            if !(f1.re.is_finite() && f1.im.is_finite()) || f1 == f0 {
                break;
            }
            let step = f1 * (s1 - s0) / (f1 - f0);
            s0 = s1;
            f0 = f1;
            s1 -= step;
            if !(s1.im > 0.0 && s1.arg() < 0.95 * PI) {
                break;
            }
            if step.norm() <= 1e-13 * s1.norm() {
                return Ok(DropMode { growth: s1 });
            }
            f1 = self.determinant(s1);
        }
        Err(NormalModeError::NotFound { last: s1 })
    }

    fn validate(&self) -> Result<(), NormalModeError> {
        let positive = |x: f64| x > 0.0 && x.is_finite();
        if self.mode < 2 {
            return Err(NormalModeError::Invalid("the mode number must be 2 or more"));
        }
        if !(positive(self.radius) && positive(self.tension)) {
            return Err(NormalModeError::Invalid("radius and tension must be positive"));
        }
        for f in [self.inner, self.outer] {
            if !(positive(f.density) && positive(f.viscosity)) {
                return Err(NormalModeError::Invalid(
                    "densities and viscosities must be positive (use a small viscosity for a nearly inviscid fluid)",
                ));
            }
        }
        if let Some(rw) = self.wall_radius
            && !(rw > self.radius && rw.is_finite())
        {
            return Err(NormalModeError::Invalid("the wall must lie outside the drop"));
        }
        Ok(())
    }

    /// The determinant of the interface (and wall) conditions at growth rate s. Columns are
    /// scaled by e^{∓kr} so that no entry over- or underflows; that multiplies the determinant
    /// by a non-zero analytic factor and leaves its zeros alone.
    fn determinant(&self, s: C64) -> C64 {
        let n = self.mode;
        let r = self.radius;
        let (fi, fo) = (self.inner, self.outer);
        let k_in = (s * (fi.density / fi.viscosity)).sqrt();
        let k_out = (s * (fo.density / fo.viscosity)).sqrt();
        let tension_row = C64::from(self.tension * ((n * n) as f64 - 1.0) / (r * r)) / s;
        // Interface rows: [u_r, u_θ, σ_rθ, σ_rr + tension term (inner only)], inner − outer.
        let interface = |b: Basis, fluid: Fluid, inner: bool| -> [C64; 4] {
            let e = b.eval(n, r, s, fluid);
            let sign = if inner { 1.0 } else { -1.0 };
            let extra = if inner { tension_row * e.u_r } else { C64::from(0.0) };
            [e.u_r * sign, e.u_theta * sign, e.s_rt * sign, e.s_rr * sign + extra]
        };
        match self.wall_radius {
            None => {
                let cols = [
                    interface(Basis::Power(n as i32), fi, true),
                    interface(Basis::I { k: k_in, scale_at: r }, fi, true),
                    interface(Basis::Power(-(n as i32)), fo, false),
                    interface(Basis::K { k: k_out, scale_at: r }, fo, false),
                ];
                let mut m = [[C64::from(0.0); 4]; 4];
                for (c, col) in cols.iter().enumerate() {
                    for (row, v) in col.iter().enumerate() {
                        m[row][c] = *v;
                    }
                }
                determinant(m)
            }
            Some(rw) => {
                let wall = |b: Basis| -> [C64; 2] {
                    let e = b.eval(n, rw, s, fo);
                    [e.u_r, e.u_theta]
                };
                let outer = [
                    Basis::Power(-(n as i32)),
                    Basis::K { k: k_out, scale_at: r },
                    Basis::Power(n as i32),
                    Basis::I { k: k_out, scale_at: rw },
                ];
                let mut m = [[C64::from(0.0); 6]; 6];
                let inner_cols = [
                    interface(Basis::Power(n as i32), fi, true),
                    interface(Basis::I { k: k_in, scale_at: r }, fi, true),
                ];
                for (c, col) in inner_cols.iter().enumerate() {
                    for (row, v) in col.iter().enumerate() {
                        m[row][c] = *v;
                    }
                }
                for (c, b) in outer.iter().enumerate() {
                    let top = interface(*b, fo, false);
                    let bottom = wall(*b);
                    for row in 0..4 {
                        m[row][c + 2] = top[row];
                    }
                    m[4][c + 2] = bottom[0];
                    m[5][c + 2] = bottom[1];
                }
                determinant(m)
            }
        }
    }
}

/// A radial basis function of one fluid's velocity field.
#[derive(Clone, Copy, Debug)]
enum Basis {
    /// Potential φ = r^m.
    Power(i32),
    /// Stream function ψ = I_n(kr) e^{−k·scale_at}.
    I { k: C64, scale_at: f64 },
    /// Stream function ψ = K_n(kr) e^{k·scale_at}.
    K { k: C64, scale_at: f64 },
}

/// Velocity and stresses of one basis function at a radius (the e^{inθ} factor dropped).
struct Evaluated {
    u_r: C64,
    u_theta: C64,
    s_rt: C64,
    s_rr: C64,
}

impl Basis {
    fn eval(self, n: u32, r: f64, s: C64, fluid: Fluid) -> Evaluated {
        let i_n = C64::new(0.0, n as f64);
        let zero = C64::from(0.0);
        // φ, φ', φ'' and ψ, ψ', ψ''.
        let (phi, dphi, ddphi, psi, dpsi, ddpsi) = match self {
            Basis::Power(m) => {
                let m = m as f64;
                let p = r.powf(m);
                (C64::from(p), C64::from(m * p / r), C64::from(m * (m - 1.0) * p / (r * r)), zero, zero, zero)
            }
            Basis::I { k, scale_at } => {
                let z = k * r;
                let (f, df) = scaled_bessel_i(n, z);
                let w = (k * (r - scale_at)).exp();
                let psi = f * w;
                let dpsi = k * df * w;
                (zero, zero, zero, psi, dpsi, stream_second_derivative(n, r, k, psi, dpsi))
            }
            Basis::K { k, scale_at } => {
                let z = k * r;
                let (f, df) = scaled_bessel_k(n, z);
                let w = (-k * (r - scale_at)).exp();
                let psi = f * w;
                let dpsi = k * df * w;
                (zero, zero, zero, psi, dpsi, stream_second_derivative(n, r, k, psi, dpsi))
            }
        };
        let u_r = dphi + i_n * psi / r;
        let u_theta = i_n * phi / r - dpsi;
        let du_r = ddphi + i_n * (dpsi / r - psi / (r * r));
        let du_theta = i_n * (dphi / r - phi / (r * r)) - ddpsi;
        let mu = fluid.viscosity;
        Evaluated {
            u_r,
            u_theta,
            s_rt: (du_theta - u_theta / r + i_n * u_r / r) * mu,
            s_rr: phi * s * fluid.density + du_r * (2.0 * mu),
        }
    }
}

/// ψ'' from the modified Bessel equation ψ'' + ψ'/r − n²ψ/r² = k²ψ.
fn stream_second_derivative(n: u32, r: f64, k: C64, psi: C64, dpsi: C64) -> C64 {
    k * k * psi - dpsi / r + psi * ((n * n) as f64 / (r * r))
}

/// e^{−z}I_n(z) and e^{−z}I_n'(z) for Re z > 0, from I_m(z) = (1/π)∫₀^π e^{z cos θ} cos mθ dθ by
/// the trapezoid rule, which is spectrally accurate for this periodic integrand once the number
/// of points exceeds |z| by a margin (the integrand's Fourier coefficients are I_m(z)).
fn scaled_bessel_i(n: u32, z: C64) -> (C64, C64) {
    let points = 64 + 2 * z.norm().ceil() as usize;
    let h = PI / points as f64;
    let mut acc = [C64::from(0.0); 3];
    for j in 0..=points {
        let theta = j as f64 * h;
        let w = if j == 0 || j == points { 0.5 } else { 1.0 };
        let e = (z * (theta.cos() - 1.0)).exp() * w;
        for (m, a) in acc.iter_mut().enumerate() {
            // orders n − 1, n, n + 1 (I_{−1} = I_1)
            let order = (n as i64 - 1 + m as i64).unsigned_abs() as f64;
            *a += e * (order * theta).cos();
        }
    }
    let [lo, mid, hi] = acc.map(|a| a * (h / PI));
    (mid, (lo + hi) * 0.5)
}

/// e^{z}K_n(z) and e^{z}K_n'(z) for Re z > 0, from K_m(z) = ∫₀^∞ e^{−z cosh t} cosh mt dt by the
/// trapezoid rule: the integrand is analytic in the strip |Im t| < π/2 − |arg z| and decays
/// doubly exponentially, so a step well inside that strip is exact to round-off.
fn scaled_bessel_k(n: u32, z: C64) -> (C64, C64) {
    let strip = (0.5 * PI - z.arg().abs()).max(0.05);
    let h = (strip / 12.0).min(0.25 / z.norm().sqrt().max(1.0));
    let mut acc = [C64::from(0.0); 3];
    let mut t = 0.0_f64;
    loop {
        let w = if t == 0.0 { 0.5 } else { 1.0 };
        let decay = z * (t.cosh() - 1.0);
        let e = (-decay).exp() * w;
        for (m, a) in acc.iter_mut().enumerate() {
            let order = (n as i64 - 1 + m as i64).unsigned_abs() as f64;
            *a += e * (order * t).cosh();
        }
        // Stop once the terms are below round-off relative to the leading one, including the
        // growth of cosh((n + 1)t).
        if decay.re - (n as f64 + 1.0) * t > 60.0 {
            break;
        }
        t += h;
    }
    let [lo, mid, hi] = acc.map(|a| a * h);
    (mid, -(lo + hi) * 0.5)
}

/// Determinant by Gaussian elimination with partial pivoting.
fn determinant<const N: usize>(mut m: [[C64; N]; N]) -> C64 {
    let mut det = C64::from(1.0);
    for c in 0..N {
        let p = (c..N).max_by(|&a, &b| m[a][c].norm().total_cmp(&m[b][c].norm())).unwrap_or(c);
        if m[p][c].norm() == 0.0 {
            return C64::from(0.0);
        }
        if p != c {
            m.swap(p, c);
            det = -det;
        }
        det *= m[c][c];
        let pivot_row = m[c];
        for row in m.iter_mut().skip(c + 1) {
            let f = row[c] / pivot_row[c];
            for (x, p) in row.iter_mut().zip(&pivot_row).skip(c) {
                *x -= f * p;
            }
        }
    }
    det
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drop(nu_in: f64, rho_out: f64, nu_out: f64, wall: Option<f64>) -> DropModeProblem {
        DropModeProblem {
            mode: 2,
            radius: 0.2,
            tension: 1.0,
            inner: Fluid { density: 1.0, viscosity: nu_in },
            outer: Fluid { density: rho_out, viscosity: rho_out * nu_out },
            wall_radius: wall,
        }
    }

    #[test]
    fn bessel_quadratures_match_tabulated_values() {
        // I_2(1) = 0.1357476697670383, K_2(1) = 1.624838898635177 (Abramowitz & Stegun
        // table 9.8), I_2'(1) = (I_1 + I_3)/2 = 0.3127559797... , K_2'(1) = −(K_1 + K_3)/2.
        let z = C64::from(1.0);
        let (i2, _) = scaled_bessel_i(2, z);
        let (k2, dk2) = scaled_bessel_k(2, z);
        let e = 1f64.exp();
        assert!((i2.re * e - 0.1357476697670383).abs() < 1e-13, "{}", i2.re * e);
        assert!((k2.re / e - 1.624838898635177).abs() < 1e-12, "{}", k2.re / e);
        let k1 = 0.6019072301972346;
        let k3 = 7.101262824737945;
        assert!((dk2.re / e + 0.5 * (k1 + k3)).abs() < 1e-12);
    }

    #[test]
    fn bessel_quadratures_satisfy_the_wronskian_off_the_real_axis() {
        // I_n(z)K_n'(z) − I_n'(z)K_n(z) = −1/z for every z, so the scaled product also is −1/z.
        for &(m, arg) in &[(0.3, 0.7), (3.0, 0.8), (20.0, 0.9), (150.0, 0.85)] {
            let z = C64::from_polar(m, arg);
            let (i, di) = scaled_bessel_i(2, z);
            let (k, dk) = scaled_bessel_k(2, z);
            let w = i * dk - di * k;
            let err = (w * z + 1.0).norm();
            assert!(err < 1e-10, "|z| = {m}, arg = {arg}: Wronskian off by {err:e}");
        }
    }

    #[test]
    fn a_nearly_inviscid_drop_oscillates_at_lambs_frequency() {
        // Viscous corrections go as √(ν/(ωR²)) ≈ 1e-4 here.
        let p = drop(1e-8, 1.0, 1e-8, None);
        let mode = p.solve().unwrap();
        let w0 = p.inviscid_frequency();
        assert!((mode.growth.im / w0 - 1.0).abs() < 1e-3, "{} vs {w0}", mode.growth.im);
        assert!(mode.damping() > 0.0 && mode.damping() < 1e-2 * w0);
    }

    #[test]
    fn a_drop_in_a_tenuous_fluid_damps_like_a_free_cylinder() {
        // Outer fluid 10⁻⁶ as dense: the free-surface limit, where the damping is 2n(n − 1)ν/R²
        // to leading order in ν (no slip layer: the free surface carries no shear), 0.05 here
        // with ω ≈ 27; the next order is O(ν/(ωR²)) ≈ 4e-4 relative.
        let nu = 1e-4;
        let p = drop(nu, 1e-6, nu, None);
        let mode = p.solve().unwrap();
        let expect = 2.0 * 2.0 * 1.0 * nu / 0.04;
        assert!((mode.damping() / expect - 1.0).abs() < 0.02, "{} vs {expect}", mode.damping());
        let w0 = (6.0 / 0.008_f64).sqrt();
        assert!((mode.growth.im / w0 - 1.0).abs() < 1e-3);
    }

    #[test]
    fn an_outer_fluid_damps_at_order_root_nu() {
        // With an outer fluid of the same ν the interface slip layer dominates: halving ν must
        // cut the damping by about √2 (between √2 and 2 once the O(ν) part is included), not 2.
        let a = drop(1e-4, 1.0, 1e-4, None).solve().unwrap().damping();
        let b = drop(0.5e-4, 1.0, 0.5e-4, None).solve().unwrap().damping();
        let ratio = a / b;
        assert!(ratio > 1.3 && ratio < 1.5, "damping ratio for ν halved: {ratio}");
    }

    #[test]
    fn a_distant_wall_changes_nothing_and_a_near_one_adds_outer_inertia() {
        let free = drop(1e-3, 1.0, 1e-3, None).solve().unwrap();
        let far = drop(1e-3, 1.0, 1e-3, Some(20.0)).solve().unwrap();
        assert!((far.growth - free.growth).norm() < 1e-8 * free.growth.norm());
        // At R_w = 0.5 (R/R_w = 0.4) the inviscid added mass lowers ω by 1.3 %; the viscous
        // mode must follow to within its own O(√ν) correction.
        let p = drop(1e-6, 1.0, 1e-6, Some(0.5));
        let near = p.solve().unwrap();
        assert!((near.growth.im / p.inviscid_frequency() - 1.0).abs() < 2e-3);
        let unbounded = drop(1e-6, 1.0, 1e-6, None).inviscid_frequency();
        assert!(near.growth.im < unbounded * 0.995);
    }

    #[test]
    fn bad_problems_are_refused() {
        let mut p = drop(1e-3, 1.0, 1e-3, None);
        p.mode = 1;
        assert!(matches!(p.solve(), Err(NormalModeError::Invalid(_))));
        let p = drop(1e-3, 1.0, 1e-3, Some(0.1));
        assert!(matches!(p.solve(), Err(NormalModeError::Invalid(_))));
    }
}
