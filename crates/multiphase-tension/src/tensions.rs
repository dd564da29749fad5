//! The pairwise tension matrix γ_ab of a scene, its decomposition into phase-specific tensions
//! γ^a (Smith, Solis & Chopp 2002), and the checks that refuse an ill-posed set.
//!
//! The decomposition γ_ab = γ^a + γ^b has a unique solution for two phases (γ^1 = γ^2 = ½γ_12)
//! and three phases (docs/theory.md §1). For four or more phases the system is
//! over-determined and has no solution in general, so it is refused rather than approximated.

use crate::TensionError;

/// The pairwise (physical) tensions γ_ab between the phases of a scene; a pair not set has none.
#[derive(Clone, Debug, PartialEq)]
pub struct TensionTable {
    n_phases: usize,
    /// Row-major n × n, symmetric, zero diagonal.
    gamma: Vec<f64>,
}

impl TensionTable {
    /// A table for `n_phases` phases with every tension zero.
    pub fn new(n_phases: usize) -> Self {
        Self { n_phases, gamma: vec![0.0; n_phases * n_phases] }
    }

    /// Sets γ_ab (and γ_ba). Fails for a = b, an index out of range, or a negative or
    /// non-finite value (a negative physical tension makes the interface itself unstable).
    pub fn set(&mut self, a: usize, b: usize, gamma: f64) -> Result<(), TensionError> {
        if a >= self.n_phases || b >= self.n_phases {
            return Err(TensionError::UnknownPhase { a, b, n_phases: self.n_phases });
        }
        if a == b {
            return Err(TensionError::SelfPair { phase: a });
        }
        if !(gamma.is_finite() && gamma >= 0.0) {
            return Err(TensionError::NegativePairTension { a, b, gamma });
        }
        self.gamma[a * self.n_phases + b] = gamma;
        self.gamma[b * self.n_phases + a] = gamma;
        Ok(())
    }

    /// A table from `(a, b, γ_ab)` triples.
    pub fn from_pairs(n_phases: usize, pairs: &[(usize, usize, f64)]) -> Result<Self, TensionError> {
        let mut t = Self::new(n_phases);
        for &(a, b, g) in pairs {
            t.set(a, b, g)?;
        }
        Ok(t)
    }

    /// Number of phases.
    pub fn n_phases(&self) -> usize {
        self.n_phases
    }

    /// γ_ab (zero on the diagonal).
    pub fn get(&self, a: usize, b: usize) -> f64 {
        self.gamma[a * self.n_phases + b]
    }

    /// True when no pair has a tension: the scene needs no tension model at all.
    pub fn is_zero(&self) -> bool {
        self.gamma.iter().all(|&g| g == 0.0)
    }

    /// Every pair a < b with a non-zero tension.
    pub fn active_pairs(&self) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        let n = self.n_phases;
        (0..n).flat_map(move |a| (a + 1..n).map(move |b| (a, b, self.get(a, b)))).filter(|&(_, _, g)| g > 0.0)
    }

    /// The phase-specific tensions γ^a, checked for well-posedness.
    ///
    /// One phase: none. Two: γ^1 = γ^2 = ½γ_12. Three: Smith et al.'s decomposition, refused
    /// when γ^1γ^2 + γ^1γ^3 + γ^2γ^3 ≤ 0 (Boyer & Lapuerta 2006: the model is then ill-posed,
    /// at most one γ^a may be negative), except for a zero sum without a negative γ^a: two
    /// phase-specific tensions zero, i.e. two phases that act as one (the paper's diamond). Four or more with any tension: refused.
    pub fn phase_specific(&self) -> Result<Vec<f64>, TensionError> {
        match self.n_phases {
            0 | 1 => Ok(vec![0.0; self.n_phases]),
            2 => {
                let g = 0.5 * self.get(0, 1);
                Ok(vec![g, g])
            }
            3 => {
                let (g12, g13, g23) = (self.get(0, 1), self.get(0, 2), self.get(1, 2));
                let g = phase_specific_tensions(g12, g13, g23);
                if self.is_zero() {
                    return Ok(g.to_vec());
                }
                // The sign of the sum, computed on the tensions scaled to at most 1 so that no
                // product overflows (at γ ~ 1e160 the plain products are inf − inf = NaN, and a NaN
                // sum would pass any comparison).
                let scale = g.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
                let u = g.map(|x| x / scale);
                let s = u[0] * u[1] + u[0] * u[2] + u[1] * u[2];
                // Σ = 0 with no negative γ^a is the paper's diamond (γ_12 = 0: two phases act as
                // one, γ^1 = γ^2 = 0), a two-phase problem in disguise and well posed as such.
                if s < 0.0 || (s == 0.0 && g.iter().any(|&x| x < 0.0)) {
                    return Err(TensionError::IllPosed {
                        gamma_12: g12,
                        gamma_13: g13,
                        gamma_23: g23,
                        sum: s * scale * scale,
                    });
                }
                Ok(g.to_vec())
            }
            n if self.is_zero() => Ok(vec![0.0; n]),
            n => Err(TensionError::TooManyPhases { n_phases: n }),
        }
    }

    /// The capillary time-step scale √(ρ̄Δx³/(2πγ_ab)) of the most restrictive pair (Brackbill
    /// et al. 1992, ρ̄ the mean density of the pair), or infinity without tension.
    pub fn capillary_time_scale(&self, densities: &[f64], dx: f64) -> f64 {
        self.active_pairs()
            .map(|(a, b, g)| {
                let rho = 0.5 * (densities[a] + densities[b]);
                (rho * dx.powi(3) / (2.0 * std::f64::consts::PI * g)).sqrt()
            })
            .fold(f64::INFINITY, f64::min)
    }
}

/// Phase-specific tensions γ^a from the pairwise tensions of three phases
/// (Smith, Solis & Chopp 2002; docs/theory.md §1):
/// γ^1 = ½(γ_12 + γ_13 − γ_23), γ^2 = ½(γ_12 − γ_13 + γ_23), γ^3 = ½(−γ_12 + γ_13 + γ_23).
///
/// They satisfy γ_ab = γ^a + γ^b for every pair.
pub fn phase_specific_tensions(gamma_12: f64, gamma_13: f64, gamma_23: f64) -> [f64; 3] {
    [
        0.5 * (gamma_12 + gamma_13 - gamma_23),
        0.5 * (gamma_12 - gamma_13 + gamma_23),
        0.5 * (-gamma_12 + gamma_13 + gamma_23),
    ]
}

/// How three phases meet, from the signs of the phase-specific tensions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WettingRegime {
    /// All γ^a > 0: the three interfaces meet at triple junctions (a lens forms).
    PartialWetting,
    /// γ^a < 0 for this phase: it spreads into a film between the other two
    /// (spreading coefficient S_a = γ_bc − γ_ab − γ_ac > 0).
    Spreading(usize),
    /// γ^a = 0 for this phase: the two other phases behave as one where they meet it, e.g. the
    /// paper's diamond case.
    Neutral(usize),
}

impl std::fmt::Display for WettingRegime {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::PartialWetting => write!(f, "partial wetting (all phase-specific tensions positive)"),
            Self::Spreading(a) => {
                write!(f, "phase {a} spreads into a film (negative phase-specific tension)")
            }
            Self::Neutral(a) => write!(f, "phase {a} has zero phase-specific tension"),
        }
    }
}

/// The wetting regime of a three-phase set of phase-specific tensions.
pub fn wetting_regime(gamma: [f64; 3]) -> WettingRegime {
    if let Some(a) = (0..3).find(|&a| gamma[a] < 0.0) {
        WettingRegime::Spreading(a)
    } else if let Some(a) = (0..3).find(|&a| gamma[a] == 0.0) {
        WettingRegime::Neutral(a)
    } else {
        WettingRegime::PartialWetting
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decomposition_recovers_every_pair() {
        let (g12, g13, g23) = (1.0, 0.8, 0.7);
        let g = phase_specific_tensions(g12, g13, g23);
        assert!((g[0] + g[1] - g12).abs() < 1e-15);
        assert!((g[0] + g[2] - g13).abs() < 1e-15);
        assert!((g[1] + g[2] - g23).abs() < 1e-15);
    }

    #[test]
    fn paper_diamond_case_leaves_only_phase_three_active() {
        // γ_12 = 0, γ_13 = γ_23 = 1: fluids 1 and 2 behave as one (docs/theory.md §1).
        assert_eq!(phase_specific_tensions(0.0, 1.0, 1.0), [0.0, 0.0, 1.0]);
        let t = TensionTable::from_pairs(3, &[(0, 2, 1.0), (1, 2, 1.0)]).unwrap();
        assert_eq!(t.phase_specific().unwrap(), vec![0.0, 0.0, 1.0]);
        assert_eq!(wetting_regime([0.0, 0.0, 1.0]), WettingRegime::Neutral(0));
    }

    #[test]
    fn two_phases_split_the_tension_evenly() {
        let t = TensionTable::from_pairs(2, &[(0, 1, 0.7)]).unwrap();
        assert_eq!(t.phase_specific().unwrap(), vec![0.35, 0.35]);
    }

    #[test]
    fn spreading_phase_is_accepted_and_named() {
        // γ_12 = 1, γ_13 = γ_23 = 0.4: γ^3 = −0.1 < 0 but Σγ^aγ^b = 0.25 − 0.06 − 0.06 > 0.
        let t = TensionTable::from_pairs(3, &[(0, 1, 1.0), (0, 2, 0.4), (1, 2, 0.4)]).unwrap();
        let g = t.phase_specific().unwrap();
        assert!(g[2] < 0.0);
        assert_eq!(wetting_regime([g[0], g[1], g[2]]), WettingRegime::Spreading(2));
    }

    #[test]
    fn ill_posed_triple_is_refused_with_its_tensions() {
        // γ^1 = γ^2 = 1, γ^3 = −0.9: Σγ^aγ^b = 1 − 0.9 − 0.9 < 0 (total spreading of phase 3).
        let t = TensionTable::from_pairs(3, &[(0, 1, 2.0), (0, 2, 0.1), (1, 2, 0.1)]).unwrap();
        let err = t.phase_specific().unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("γ_12 = 2") && msg.contains("γ_13 = 0.1"), "{msg}");
        // The same triple at any scale: the test's products would overflow to NaN at 1e160.
        for scale in [1e-160, 1e160, 1e300] {
            let t =
                TensionTable::from_pairs(3, &[(0, 1, 2.0 * scale), (0, 2, 0.1 * scale), (1, 2, 0.1 * scale)])
                    .unwrap();
            assert!(matches!(t.phase_specific(), Err(TensionError::IllPosed { .. })), "at scale {scale}");
            let t = TensionTable::from_pairs(3, &[(0, 1, scale), (0, 2, scale), (1, 2, scale)]).unwrap();
            assert!(t.phase_specific().is_ok(), "a well-posed triple at scale {scale}");
        }
    }

    #[test]
    fn negative_pair_tension_and_four_phases_are_refused() {
        assert!(TensionTable::new(2).set(0, 1, -1.0).is_err());
        assert!(TensionTable::new(2).set(0, 0, 1.0).is_err());
        assert!(TensionTable::new(2).set(0, 2, 1.0).is_err());
        let t = TensionTable::from_pairs(4, &[(0, 1, 1.0)]).unwrap();
        assert!(matches!(t.phase_specific(), Err(TensionError::TooManyPhases { n_phases: 4 })));
        assert_eq!(TensionTable::new(4).phase_specific().unwrap(), vec![0.0; 4]);
    }

    #[test]
    fn capillary_scale_takes_the_stiffest_pair() {
        let t = TensionTable::from_pairs(3, &[(0, 1, 1.0), (0, 2, 4.0)]).unwrap();
        let dt = t.capillary_time_scale(&[1.0, 1.0, 1.0], 0.01);
        let expect = (1e-6 / (2.0 * std::f64::consts::PI * 4.0)).sqrt();
        assert!((dt - expect).abs() < 1e-15 * expect.max(1.0));
        assert_eq!(TensionTable::new(3).capillary_time_scale(&[1.0; 3], 0.01), f64::INFINITY);
    }
}
