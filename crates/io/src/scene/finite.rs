//! The first number in a scene that is not finite (`NaN`, `inf`, or a literal such as `1e400`
//! that overflows to infinity), with the path of its field, found by serialising the scene
//! through a serializer that looks only at the numbers. Every field of every section is covered
//! without a rule per field, so a field added later is covered too.

use serde::ser::{self, Serialize};
use std::fmt;

/// Where the first non-finite number sits: the field path in the form the scene's messages use
/// (`gravity`, `regions[1].shape.radius`, `tension.top.lens`), which component of a tuple it is
/// (`Some(1)` for the second of `(x, y)`), and the value.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct NonFinite {
    /// Field path.
    pub field: String,
    /// Index inside a tuple, if the number is one component of one.
    pub component: Option<usize>,
    /// The value (NaN or ±∞).
    pub value: f64,
}

/// The first non-finite number in `value`, if there is one.
pub(crate) fn first_non_finite<T: Serialize + ?Sized>(value: &T) -> Option<NonFinite> {
    let mut walker = Walker { path: Vec::new(), found: None };
    // The walker's only error is the find itself, which stops the walk.
    let _ = value.serialize(&mut walker);
    walker.found
}

#[derive(Clone, Debug)]
enum Step {
    Field(String),
    Index(usize),
    Component(usize),
}

struct Walker {
    path: Vec<Step>,
    found: Option<NonFinite>,
}

impl Walker {
    fn number(&mut self, v: f64) -> Result<(), Found> {
        if v.is_finite() {
            return Ok(());
        }
        let mut field = String::new();
        let mut component = None;
        for step in &self.path {
            match step {
                Step::Field(name) => {
                    if !field.is_empty() {
                        field.push('.');
                    }
                    field.push_str(name);
                }
                Step::Index(k) => field.push_str(&format!("[{k}]")),
                Step::Component(k) => component = Some(*k),
            }
        }
        self.found = Some(NonFinite { field, component, value: v });
        Err(Found)
    }

    fn within<T: Serialize + ?Sized>(&mut self, step: Step, value: &T) -> Result<(), Found> {
        self.path.push(step);
        let r = value.serialize(&mut *self);
        self.path.pop();
        r
    }
}

/// Stops the walk at the first find.
#[derive(Debug)]
struct Found;

impl fmt::Display for Found {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a non-finite number")
    }
}

impl std::error::Error for Found {}

impl ser::Error for Found {
    fn custom<T: fmt::Display>(_: T) -> Self {
        Found
    }
}

/// A sequence, tuple or map being walked: counts its elements.
struct Compound<'a> {
    walker: &'a mut Walker,
    next: usize,
    /// Tuples' elements are components of one field; sequences' are items.
    tuple: bool,
    /// The last map key, as text.
    key: Option<String>,
}

impl Compound<'_> {
    fn element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Found> {
        let k = self.next;
        self.next += 1;
        let step = if self.tuple { Step::Component(k) } else { Step::Index(k) };
        self.walker.within(step, value)
    }
}

macro_rules! numbers {
    ($($method:ident: $t:ty),*) => {
        $(fn $method(self, v: $t) -> Result<(), Found> { self.number(f64::from(v)) })*
    };
}

macro_rules! nothing {
    ($($method:ident: $t:ty),*) => {
        $(fn $method(self, _: $t) -> Result<(), Found> { Ok(()) })*
    };
}

impl<'a> ser::Serializer for &'a mut Walker {
    type Ok = ();
    type Error = Found;
    type SerializeSeq = Compound<'a>;
    type SerializeTuple = Compound<'a>;
    type SerializeTupleStruct = Compound<'a>;
    type SerializeTupleVariant = Compound<'a>;
    type SerializeMap = Compound<'a>;
    type SerializeStruct = Compound<'a>;
    type SerializeStructVariant = Compound<'a>;

    numbers!(serialize_f64: f64, serialize_f32: f32);
    nothing!(
        serialize_bool: bool, serialize_i8: i8, serialize_i16: i16, serialize_i32: i32, serialize_i64: i64,
        serialize_u8: u8, serialize_u16: u16, serialize_u32: u32, serialize_u64: u64, serialize_char: char,
        serialize_str: &str, serialize_bytes: &[u8]
    );

    fn serialize_none(self) -> Result<(), Found> {
        Ok(())
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Result<(), Found> {
        value.serialize(self)
    }
    fn serialize_unit(self) -> Result<(), Found> {
        Ok(())
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<(), Found> {
        Ok(())
    }
    fn serialize_unit_variant(self, _: &'static str, _: u32, _: &'static str) -> Result<(), Found> {
        Ok(())
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        value: &T,
    ) -> Result<(), Found> {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        value: &T,
    ) -> Result<(), Found> {
        value.serialize(self)
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Compound<'a>, Found> {
        Ok(Compound { walker: self, next: 0, tuple: false, key: None })
    }
    fn serialize_tuple(self, _: usize) -> Result<Compound<'a>, Found> {
        Ok(Compound { walker: self, next: 0, tuple: true, key: None })
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Compound<'a>, Found> {
        Ok(Compound { walker: self, next: 0, tuple: true, key: None })
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Compound<'a>, Found> {
        Ok(Compound { walker: self, next: 0, tuple: true, key: None })
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Compound<'a>, Found> {
        Ok(Compound { walker: self, next: 0, tuple: false, key: None })
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Compound<'a>, Found> {
        Ok(Compound { walker: self, next: 0, tuple: false, key: None })
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Compound<'a>, Found> {
        Ok(Compound { walker: self, next: 0, tuple: false, key: None })
    }
}

/// The sequence-like compounds: each element is the next item or tuple component.
macro_rules! elements {
    ($($trait:ident: $method:ident),*) => {$(
        impl ser::$trait for Compound<'_> {
            type Ok = ();
            type Error = Found;
            fn $method<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Found> {
                self.element(value)
            }
            fn end(self) -> Result<(), Found> {
                Ok(())
            }
        }
    )*};
}

elements!(
    SerializeSeq: serialize_element,
    SerializeTuple: serialize_element,
    SerializeTupleStruct: serialize_field,
    SerializeTupleVariant: serialize_field
);

/// The struct-like compounds: each field is a named step of the path.
macro_rules! fields {
    ($($trait:ident),*) => {$(
        impl ser::$trait for Compound<'_> {
            type Ok = ();
            type Error = Found;
            fn serialize_field<T: Serialize + ?Sized>(&mut self, key: &'static str, value: &T) -> Result<(), Found> {
                self.walker.within(Step::Field(key.to_string()), value)
            }
            fn end(self) -> Result<(), Found> {
                Ok(())
            }
        }
    )*};
}

fields!(SerializeStruct, SerializeStructVariant);

impl ser::SerializeMap for Compound<'_> {
    type Ok = ();
    type Error = Found;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, key: &T) -> Result<(), Found> {
        // Keys are phase names here; any other key is named by its JSON form.
        self.key = Some(match serde_json::to_value(key) {
            Ok(serde_json::Value::String(s)) => s,
            Ok(other) => other.to_string(),
            Err(_) => String::from("?"),
        });
        Ok(())
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Found> {
        let key = self.key.take().unwrap_or_default();
        self.walker.within(Step::Field(key), value)
    }
    fn end(self) -> Result<(), Found> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Serialize;
    use std::collections::BTreeMap;

    #[derive(Serialize)]
    enum Shape {
        #[serde(rename = "circle")]
        Circle { centre: (f64, f64), radius: f64 },
    }

    #[derive(Serialize)]
    struct Region {
        shape: Shape,
    }

    #[derive(Serialize)]
    struct Scene {
        gravity: Option<(f64, f64)>,
        regions: Vec<Region>,
        tension: BTreeMap<String, BTreeMap<String, f64>>,
    }

    fn scene() -> Scene {
        let circle = |r| Region { shape: Shape::Circle { centre: (0.5, 0.5), radius: r } };
        Scene {
            gravity: Some((0.0, -1.0)),
            regions: vec![circle(0.1), circle(0.2)],
            tension: BTreeMap::from([("a".into(), BTreeMap::from([("b".into(), 1.0)]))]),
        }
    }

    #[test]
    fn finds_the_first_non_finite_number_with_its_path() {
        assert_eq!(first_non_finite(&scene()), None);
        let mut s = scene();
        s.gravity = Some((0.0, f64::NEG_INFINITY));
        assert_eq!(
            first_non_finite(&s),
            Some(NonFinite { field: "gravity".into(), component: Some(1), value: f64::NEG_INFINITY })
        );
        let mut s = scene();
        s.regions[1].shape = Shape::Circle { centre: (0.5, 0.5), radius: f64::INFINITY };
        assert_eq!(first_non_finite(&s).unwrap().field, "regions[1].shape.radius");
        let mut s = scene();
        s.tension.get_mut("a").unwrap().insert("b".into(), f64::NAN);
        let found = first_non_finite(&s).unwrap();
        assert_eq!((found.field.as_str(), found.component), ("tension.a.b", None));
        assert!(found.value.is_nan());
    }
}
