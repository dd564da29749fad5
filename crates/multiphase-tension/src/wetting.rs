//! Contact angles at solid walls (docs/theory.md, "Walls that wet").
//!
//! A wall with two fluids a and b is a three-phase junction whose third phase does not move, and
//! Young's law is Neumann's triangle for it: cos θ_ab = (γ_wb − γ_wa)/γ_ab, θ_ab the angle inside
//! a between the wall and the a|b interface. The angle enters the force through the wall
//! particles near an a|b contact line, which continue the interface into the wall at θ_ab:
//! - their colour C^a is that of the continued interface (a particle at depth d lies inside a
//!   where d cot θ_ab exceeds its distance along the wall to the contact point, which the first
//!   fluid layer above it shows), so the smoothed colour and its gradient next to the wall see
//!   the interface at the angle it is to take, not at the neutral wall's 90°;
//! - they carry the normal n̂^a = −cos θ_ab n̂_w + sin θ_ab t̂ of Brackbill, Kothe & Zemach (1992),
//!   n̂_w the wall's inward normal and t̂ the wall's tangent pointing into a, in the curvature of
//!   the fluid particles next to them.
//!
//! An interface meeting the wall at θ_ab then feels no more force at the wall than elsewhere, and
//! one meeting it at another angle is bent towards θ_ab. A scene without contact angles keeps
//! neutral walls, which carry no normal and the Shepard colour (docs/theory.md, "Walls that
//! wet"; the measured angles in docs/measurements.md).

use crate::TensionError;
use tripsph_operators::Vec2;

/// A pair (a, b) whose wall tensions make |cos θ_ab| exceed 1, with that cosine: one of the two
/// spreads over the wall.
pub type Spreading = (usize, usize, f64);

/// The contact angle of every fluid pair that has one, at every wall.
#[derive(Clone, Debug, PartialEq)]
pub struct Wetting {
    n_phases: usize,
    /// cos θ_ab at `a * n_phases + b` (NaN: no angle, a neutral wall for that pair). Stored both
    /// ways, cos θ_ba = −cos θ_ab.
    cos: Vec<f64>,
}

impl Wetting {
    /// Neutral walls for `n_phases` fluids.
    pub fn new(n_phases: usize) -> Self {
        Self { n_phases, cos: vec![f64::NAN; n_phases * n_phases] }
    }

    /// Sets the angle θ_ab (radians, inside `a`) between the wall and the a|b interface, and so
    /// θ_ba = π − θ_ab. Refuses an angle outside [0, π] and a phase paired with itself.
    pub fn set_angle(&mut self, a: usize, b: usize, theta: f64) -> Result<(), TensionError> {
        self.check_pair(a, b)?;
        if !(0.0..=std::f64::consts::PI).contains(&theta) {
            return Err(TensionError::InvalidParameter {
                field: "contact_angle",
                rule: format!("an angle lies within 0° … 180°, got {:.6}°", theta.to_degrees()),
            });
        }
        self.set_cos(a, b, theta.cos());
        Ok(())
    }

    fn set_cos(&mut self, a: usize, b: usize, c: f64) {
        self.cos[a * self.n_phases + b] = c;
        self.cos[b * self.n_phases + a] = -c;
    }

    /// The angles from the wall's tensions with each fluid (`wall[a]`, `None` where not given)
    /// and the fluids' pairwise tensions, by Young's law. A pair whose |cos θ| would exceed 1
    /// spreads over the wall (complete wetting): its angle is 0 or π, and the pair is returned in
    /// the second list so the caller can warn. Pairs without a fluid tension or without both
    /// wall tensions stay neutral.
    pub fn from_wall_tensions(
        table: &crate::TensionTable,
        wall: &[Option<f64>],
    ) -> Result<(Self, Vec<Spreading>), TensionError> {
        let n = table.n_phases();
        let mut w = Self::new(n);
        let mut spreading = Vec::new();
        for (a, g) in wall.iter().enumerate() {
            if let Some(g) = *g
                && !(g.is_finite() && g >= 0.0)
            {
                return Err(TensionError::InvalidParameter {
                    field: "wall tension",
                    rule: format!("the wall's tension with phase {a} must be zero or positive, got {g}"),
                });
            }
        }
        for a in 0..n {
            for b in a + 1..n {
                let (Some(ga), Some(gb)) = (wall.get(a).copied().flatten(), wall.get(b).copied().flatten())
                else {
                    continue;
                };
                let gab = table.get(a, b);
                if gab <= 0.0 {
                    continue;
                }
                let c = (gb - ga) / gab;
                if c.abs() > 1.0 {
                    spreading.push((a, b, c));
                }
                w.check_pair(a, b)?;
                w.set_cos(a, b, c.clamp(-1.0, 1.0));
            }
        }
        Ok((w, spreading))
    }

    /// Number of fluid phases.
    pub fn n_phases(&self) -> usize {
        self.n_phases
    }

    /// cos θ_ab, or `None` where the pair has no angle.
    pub fn cos(&self, a: usize, b: usize) -> Option<f64> {
        let c = *self.cos.get(a * self.n_phases + b)?;
        (!c.is_nan()).then_some(c)
    }

    /// Whether no pair has an angle (every wall neutral).
    pub fn is_neutral(&self) -> bool {
        self.cos.iter().all(|c| c.is_nan())
    }

    fn check_pair(&self, a: usize, b: usize) -> Result<(), TensionError> {
        if a >= self.n_phases || b >= self.n_phases {
            return Err(TensionError::UnknownPhase { a, b, n_phases: self.n_phases });
        }
        if a == b {
            return Err(TensionError::SelfPair { phase: a });
        }
        Ok(())
    }
}

/// The Brackbill normal n̂ = −cos θ n̂_w + sin θ t̂ of a wall particle with inward normal `n_wall`,
/// where `towards` is a direction whose tangential part points along the wall into the phase
/// whose angle `cos_theta` is; `None` if that tangential part vanishes (no contact line in sight).
pub fn wall_normal(n_wall: Vec2, towards: Vec2, cos_theta: f64) -> Option<Vec2> {
    let t0 = Vec2::new(-n_wall.y, n_wall.x);
    let along = towards.dot(&t0);
    if along == 0.0 || !along.is_finite() {
        return None;
    }
    let t = t0 * along.signum();
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    Some(n_wall * (-cos_theta) + t * sin_theta)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::TensionTable;

    #[test]
    fn young_gives_the_angle_and_its_supplement() {
        let table = TensionTable::from_pairs(2, &[(0, 1, 1.0)]).unwrap();
        let (w, spreading) = Wetting::from_wall_tensions(&table, &[Some(0.5), Some(1.0)]).unwrap();
        assert!(spreading.is_empty());
        // cos θ_01 = (γ_w1 − γ_w0)/γ_01 = 0.5: 60° inside phase 0, 120° inside phase 1.
        assert!((w.cos(0, 1).unwrap() - 0.5).abs() < 1e-15);
        assert!((w.cos(1, 0).unwrap() + 0.5).abs() < 1e-15);
    }

    #[test]
    fn a_wall_tension_gap_above_the_pair_tension_spreads_and_is_reported() {
        let table = TensionTable::from_pairs(2, &[(0, 1, 1.0)]).unwrap();
        let (w, spreading) = Wetting::from_wall_tensions(&table, &[Some(0.0), Some(1.5)]).unwrap();
        assert_eq!(spreading.len(), 1);
        assert_eq!(w.cos(0, 1), Some(1.0));
    }

    #[test]
    fn a_negative_wall_tension_is_refused() {
        let table = TensionTable::from_pairs(2, &[(0, 1, 1.0)]).unwrap();
        let e = Wetting::from_wall_tensions(&table, &[Some(-0.5), Some(1.0)]).unwrap_err();
        assert!(e.to_string().contains("phase 0"), "{e}");
    }

    #[test]
    fn angles_outside_zero_to_pi_and_self_pairs_are_refused() {
        let mut w = Wetting::new(3);
        assert!(w.set_angle(0, 1, -0.1).is_err());
        assert!(w.set_angle(0, 1, 3.2).is_err());
        assert!(w.set_angle(1, 1, 1.0).is_err());
        assert!(w.set_angle(0, 3, 1.0).is_err());
        assert!(w.is_neutral());
        w.set_angle(2, 0, 1.0).unwrap();
        assert!(!w.is_neutral());
        assert!(w.cos(0, 1).is_none());
    }

    #[test]
    fn the_wall_normal_makes_the_angle_with_the_wall() {
        // Floor (inward normal +y), phase a to the left of the contact line.
        let n_wall = Vec2::new(0.0, 1.0);
        for deg in [30.0_f64, 60.0, 90.0, 120.0, 150.0] {
            let c = deg.to_radians().cos();
            let n = wall_normal(n_wall, Vec2::new(-1.0, 0.3), c).unwrap();
            assert!((n.norm() - 1.0).abs() < 1e-14);
            // The interface tangent (n rotated) meets the floor at θ measured inside a.
            assert!((n.dot(&n_wall) + c).abs() < 1e-14, "{deg}°");
            assert!(n.x < 0.0, "points along the wall into a");
        }
        assert!(wall_normal(n_wall, Vec2::new(0.0, 1.0), 0.5).is_none());
    }
}
