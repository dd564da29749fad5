//! A format-neutral picture of the particles at one instant: positions plus named point fields.
//!
//! Writers (the VTU writer) take a [`Snapshot`] rather than a `ParticleState`, so that a scene can add
//! derived fields (colour, curvature, tension force) without the writers learning about physics,
//! and so that the length checks happen once, here, instead of in every format.

use crate::error::{Error, Result};

/// Values of one point field, one entry per point.
#[derive(Clone, Debug, PartialEq)]
pub enum FieldValues {
    /// One real number per point (pressure, density, curvature).
    Scalar(Vec<f64>),
    /// One integer per point (phase, particle kind).
    Integer(Vec<i32>),
    /// One in-plane vector per point (velocity, force); written as 3-vectors with z = 0.
    Vector(Vec<[f64; 2]>),
}

impl FieldValues {
    /// Number of points the field has values for.
    pub fn len(&self) -> usize {
        match self {
            Self::Scalar(v) => v.len(),
            Self::Integer(v) => v.len(),
            Self::Vector(v) => v.len(),
        }
    }

    /// True when the field has no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A named point field.
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    /// Name shown in ParaView; distinct within a snapshot.
    pub name: String,
    /// The values, one per point.
    pub values: FieldValues,
}

impl Field {
    /// A scalar field.
    pub fn scalar(name: impl Into<String>, values: Vec<f64>) -> Self {
        Self { name: name.into(), values: FieldValues::Scalar(values) }
    }

    /// An integer field.
    pub fn integer(name: impl Into<String>, values: Vec<i32>) -> Self {
        Self { name: name.into(), values: FieldValues::Integer(values) }
    }

    /// An in-plane vector field.
    pub fn vector(name: impl Into<String>, values: Vec<[f64; 2]>) -> Self {
        Self { name: name.into(), values: FieldValues::Vector(values) }
    }
}

/// Value of the `kind` field for a fluid particle.
pub const KIND_FLUID: i32 = 0;
/// Value of the `kind` field for a wall particle.
pub const KIND_WALL: i32 = 1;
/// Value of the `phase` field for a wall particle, which belongs to no phase.
pub const WALL_PHASE: i32 = -1;

/// Particle positions and point fields at one instant, with one value per point in every field.
///
/// The invariant is checked on construction and on every added field, so the fields are kept
/// private.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    /// Simulated time.
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    positions: Vec<[f64; 2]>,
    fields: Vec<Field>,
}

impl Snapshot {
    /// A snapshot of `positions` with `fields`; fails if a field has the wrong length or two
    /// fields share a name.
    pub fn new(time: f64, step: u64, positions: Vec<[f64; 2]>, fields: Vec<Field>) -> Result<Self> {
        let mut snapshot = Self { time, step, positions, fields: Vec::with_capacity(fields.len()) };
        for field in fields {
            snapshot.push(field)?;
        }
        Ok(snapshot)
    }

    /// Adds a field; fails if it has the wrong length or its name is empty or taken.
    pub fn push(&mut self, field: Field) -> Result<()> {
        if field.name.is_empty() || self.field(&field.name).is_some() {
            return Err(Error::FieldName { name: field.name });
        }
        if field.values.len() != self.positions.len() {
            return Err(Error::FieldLength {
                name: field.name,
                expected: self.positions.len(),
                actual: field.values.len(),
            });
        }
        self.fields.push(field);
        Ok(())
    }

    /// Builder form of [`push`](Self::push).
    pub fn with(mut self, field: Field) -> Result<Self> {
        self.push(field)?;
        Ok(self)
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True when there are no points.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// The point positions.
    pub fn positions(&self) -> &[[f64; 2]] {
        &self.positions
    }

    /// The fields, in the order they were added (which is the order writers emit them).
    pub fn fields(&self) -> &[Field] {
        &self.fields
    }

    /// The field called `name`, if any.
    pub fn field(&self, name: &str) -> Option<&FieldValues> {
        self.fields.iter().find(|f| f.name == name).map(|f| &f.values)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_short_field_is_rejected_with_its_name() {
        let err = Snapshot::new(0.0, 0, vec![[0.0; 2]; 3], vec![Field::scalar("p", vec![1.0, 2.0])]);
        assert!(matches!(err, Err(Error::FieldLength { ref name, expected: 3, actual: 2 }) if name == "p"));
    }

    #[test]
    fn a_repeated_name_is_rejected() {
        let s = Snapshot::new(0.0, 0, vec![[0.0; 2]], vec![Field::scalar("p", vec![1.0])]).unwrap();
        assert!(matches!(s.with(Field::integer("p", vec![1])), Err(Error::FieldName { .. })));
    }
}
