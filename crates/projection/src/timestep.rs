//! Time-step limits (docs/theory.md §4) and the choice of Δt.

use crate::config::{TimeStepFactors, TimeStepMode, ViscosityMode};
use std::fmt;

/// The stability limits of one step, each already multiplied by its factor; `f64::INFINITY`
/// where a limit does not apply (no flow, no viscosity, no tension, no gravity).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeStepLimits {
    /// C_a h / max|v|.
    pub advection: f64,
    /// C_v min_phase(ρ/μ) h² (explicit viscosity only).
    pub viscous: f64,
    /// C_c √(ρ̄ Δx³ / (2π γ)) for the most restrictive pair (supplied by the tension model).
    pub capillary: f64,
    /// C_g √(h/|g|).
    pub body_force: f64,
}

/// Which limit set Δt.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Limit {
    /// Advection (CFL).
    Advection,
    /// Explicit viscosity.
    Viscous,
    /// Capillary waves.
    Capillary,
    /// Body force.
    BodyForce,
    /// The user's maximum, or a fixed Δt.
    User,
}

impl fmt::Display for Limit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Limit::Advection => "advection (C h/max|v|)",
            Limit::Viscous => "explicit viscous (C ρh²/μ)",
            Limit::Capillary => "capillary (C √(ρ̄Δx³/(2πγ)))",
            Limit::BodyForce => "body force (C √(h/|g|))",
            Limit::User => "user",
        })
    }
}

impl TimeStepLimits {
    /// Evaluates the limits. `rho_over_mu_min` is min over viscous phases of ρ/μ (infinite when
    /// every phase is inviscid); `capillary_scale` is √(ρ̄Δx³/(2πγ)) or infinity without tension.
    #[allow(clippy::too_many_arguments)]
    pub fn evaluate(
        factors: &TimeStepFactors,
        h: f64,
        max_speed: f64,
        rho_over_mu_min: f64,
        viscosity: ViscosityMode,
        capillary_scale: f64,
        gravity: f64,
    ) -> Self {
        let advection = if max_speed > 0.0 { factors.advection * h / max_speed } else { f64::INFINITY };
        let viscous = match viscosity {
            ViscosityMode::Explicit => factors.viscous * rho_over_mu_min * h * h,
            ViscosityMode::Implicit => f64::INFINITY,
        };
        let body_force =
            if gravity > 0.0 { factors.body_force * (h / gravity).sqrt() } else { f64::INFINITY };
        Self { advection, viscous, capillary: factors.capillary * capillary_scale, body_force }
    }

    /// The binding limit and its value.
    pub fn binding(&self) -> (Limit, f64) {
        [
            (Limit::Advection, self.advection),
            (Limit::Viscous, self.viscous),
            (Limit::Capillary, self.capillary),
            (Limit::BodyForce, self.body_force),
        ]
        .into_iter()
        .fold((Limit::User, f64::INFINITY), |best, l| if l.1 < best.1 { l } else { best })
    }

    /// Limits that a fixed Δt exceeds, with their values.
    pub fn exceeded_by(&self, dt: f64) -> Vec<(Limit, f64)> {
        [
            (Limit::Advection, self.advection),
            (Limit::Viscous, self.viscous),
            (Limit::Capillary, self.capillary),
            (Limit::BodyForce, self.body_force),
        ]
        .into_iter()
        .filter(|l| dt > l.1)
        .collect()
    }
}

/// Picks Δt for the mode: the binding limit (capped by `max`), or the fixed value.
/// Returns `None` when adaptive and nothing binds and no finite maximum was given.
pub fn choose(mode: &TimeStepMode, limits: &TimeStepLimits) -> Option<(f64, Limit)> {
    match *mode {
        TimeStepMode::Fixed { dt } => Some((dt, Limit::User)),
        TimeStepMode::Adaptive { max, .. } => {
            let (limit, dt) = limits.binding();
            if dt.is_finite() && dt <= max {
                Some((dt, limit))
            } else if max.is_finite() {
                Some((max, Limit::User))
            } else {
                None
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_setup_limits() {
        // ρ = μ = 1, Δx = 0.01, h = 1.3Δx (docs/theory.md §4): the explicit viscous limit is about 2e-5
        // and the capillary one about 4e-4.
        let f = TimeStepFactors::default();
        let dx: f64 = 0.01;
        let cap = (dx.powi(3) / (2.0 * std::f64::consts::PI)).sqrt();
        let l = TimeStepLimits::evaluate(&f, 1.3 * dx, 0.0, 1.0, ViscosityMode::Explicit, cap, 0.0);
        assert!((l.viscous - 0.125 * 1.69e-4).abs() < 1e-12);
        assert!((l.capillary - 3.99e-4).abs() < 1e-6);
        assert_eq!(l.binding().0, Limit::Viscous);
        let li = TimeStepLimits::evaluate(&f, 1.3 * dx, 0.0, 1.0, ViscosityMode::Implicit, cap, 0.0);
        assert_eq!(li.binding().0, Limit::Capillary);
        assert_eq!(li.exceeded_by(1e-3), vec![(Limit::Capillary, li.capillary)]);
    }

    #[test]
    fn nothing_binds_without_a_maximum() {
        let l = TimeStepLimits::evaluate(
            &TimeStepFactors::default(),
            0.01,
            0.0,
            f64::INFINITY,
            ViscosityMode::Implicit,
            f64::INFINITY,
            0.0,
        );
        assert!(choose(&TimeStepMode::default(), &l).is_none());
        let capped = TimeStepMode::Adaptive { factors: TimeStepFactors::default(), max: 1e-3 };
        assert_eq!(choose(&capped, &l), Some((1e-3, Limit::User)));
    }
}
