//! ParaView output: one VTU file (VTK XML UnstructuredGrid) per snapshot, and a PVD collection
//! that lists every snapshot with its time.
//!
//! Particles are written as VTK_VERTEX cells, one per point, so that ParaView's filters that need
//! cells (Glyph on a selection, Threshold) work without a Cell-to-Point step; points are 3-D with
//! z = 0, and vector fields are 3-component arrays with z = 0, because ParaView only glyphs and
//! colours by magnitude 3-component vectors.
//!
//! The default [`Encoding::Binary`] is VTK's inline "binary" format: each array is base64 of a
//! UInt64 byte count followed by the little-endian values, all in one base64 stream (the layout
//! VTK itself writes for uncompressed data). It is exact and about 2.5× smaller than ASCII.
//! [`Encoding::Ascii`] writes shortest round-trip decimals, readable in an editor for small
//! debugging runs; VTK's ASCII parser does not accept `NaN` or `inf`, so a diverged state should be
//! written in binary.
//!
//! Every file is replaced atomically, and the PVD is rewritten after each snapshot's VTU is in
//! place, so ParaView can open (and reload) the series while the run is still going.

use std::io::{self, Write};
use std::path::{Path, PathBuf};

use base64::engine::general_purpose::STANDARD;
use base64::write::EncoderWriter;

use crate::atomic::{write_atomic, write_atomic_with};
use crate::error::{Error, Result};
use crate::snapshot::{FieldValues, Snapshot};

/// VTK cell type of a single point.
const VTK_VERTEX: u8 = 1;

/// How the arrays of a VTU file are stored.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Encoding {
    /// Inline base64 of raw little-endian values: exact and compact (the default).
    #[default]
    Binary,
    /// Decimal text, shortest representation that round-trips; for small debugging runs.
    Ascii,
}

/// Writes `snapshot` to `path` as a VTU file, atomically.
pub fn write_vtu(path: impl AsRef<Path>, snapshot: &Snapshot, encoding: Encoding) -> Result<()> {
    write_atomic_with(path, |w| write_vtu_to(w, snapshot, encoding))
}

/// Writes `snapshot` as a VTU document to any writer (a file, a buffer in a test).
pub fn write_vtu_to<W: Write>(w: &mut W, snapshot: &Snapshot, encoding: Encoding) -> io::Result<()> {
    let n = snapshot.len();
    writeln!(w, r#"<?xml version="1.0"?>"#)?;
    writeln!(
        w,
        r#"<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">"#
    )?;
    writeln!(w, "<UnstructuredGrid>")?;
    // ParaView takes the time of a lone VTU file from a field called TimeValue.
    writeln!(w, "<FieldData>")?;
    write_array(w, "TimeValue", Array::F64(&[snapshot.time]), 1, encoding, Some(1))?;
    write_array(w, "Step", Array::U64(&[snapshot.step]), 1, encoding, Some(1))?;
    writeln!(w, "</FieldData>")?;
    writeln!(w, r#"<Piece NumberOfPoints="{n}" NumberOfCells="{n}">"#)?;

    write!(w, "<PointData")?;
    let first_of = |pick: fn(&FieldValues) -> bool| snapshot.fields().iter().find(|f| pick(&f.values));
    if let Some(f) = first_of(|v| matches!(v, FieldValues::Scalar(_))) {
        write!(w, r#" Scalars="{}""#, escape(&f.name))?;
    }
    if let Some(f) = first_of(|v| matches!(v, FieldValues::Vector(_))) {
        write!(w, r#" Vectors="{}""#, escape(&f.name))?;
    }
    writeln!(w, ">")?;
    for field in snapshot.fields() {
        match &field.values {
            FieldValues::Scalar(v) => write_array(w, &field.name, Array::F64(v), 1, encoding, None)?,
            FieldValues::Integer(v) => write_array(w, &field.name, Array::I32(v), 1, encoding, None)?,
            FieldValues::Vector(v) => {
                write_array(w, &field.name, Array::F64(&planar_to_3d(v)), 3, encoding, None)?
            }
        }
    }
    writeln!(w, "</PointData>")?;

    writeln!(w, "<Points>")?;
    write_array(w, "Points", Array::F64(&planar_to_3d(snapshot.positions())), 3, encoding, None)?;
    writeln!(w, "</Points>")?;

    let connectivity: Vec<i64> = (0..n as i64).collect();
    let offsets: Vec<i64> = (1..=n as i64).collect();
    writeln!(w, "<Cells>")?;
    write_array(w, "connectivity", Array::I64(&connectivity), 1, encoding, None)?;
    write_array(w, "offsets", Array::I64(&offsets), 1, encoding, None)?;
    write_array(w, "types", Array::U8(&vec![VTK_VERTEX; n]), 1, encoding, None)?;
    writeln!(w, "</Cells>")?;

    writeln!(w, "</Piece>")?;
    writeln!(w, "</UnstructuredGrid>")?;
    writeln!(w, "</VTKFile>")
}

/// Pads in-plane vectors with z = 0.
fn planar_to_3d(v: &[[f64; 2]]) -> Vec<f64> {
    v.iter().flat_map(|&[x, y]| [x, y, 0.0]).collect()
}

/// A typed view of one array's flat values.
enum Array<'a> {
    F64(&'a [f64]),
    I32(&'a [i32]),
    I64(&'a [i64]),
    U64(&'a [u64]),
    U8(&'a [u8]),
}

impl Array<'_> {
    fn vtk_type(&self) -> &'static str {
        match self {
            Self::F64(_) => "Float64",
            Self::I32(_) => "Int32",
            Self::I64(_) => "Int64",
            Self::U64(_) => "UInt64",
            Self::U8(_) => "UInt8",
        }
    }

    fn byte_len(&self) -> usize {
        match self {
            Self::F64(v) => v.len() * 8,
            Self::I32(v) => v.len() * 4,
            Self::I64(v) => v.len() * 8,
            Self::U64(v) => v.len() * 8,
            Self::U8(v) => v.len(),
        }
    }

    fn write_le<W: Write>(&self, w: &mut W) -> io::Result<()> {
        match self {
            Self::F64(v) => v.iter().try_for_each(|x| w.write_all(&x.to_le_bytes())),
            Self::I32(v) => v.iter().try_for_each(|x| w.write_all(&x.to_le_bytes())),
            Self::I64(v) => v.iter().try_for_each(|x| w.write_all(&x.to_le_bytes())),
            Self::U64(v) => v.iter().try_for_each(|x| w.write_all(&x.to_le_bytes())),
            Self::U8(v) => w.write_all(v),
        }
    }

    /// Decimal text, a line break every few values so an editor stays usable.
    fn write_ascii<W: Write>(&self, w: &mut W) -> io::Result<()> {
        fn each<W: Write, T>(
            w: &mut W,
            v: &[T],
            fmt: impl Fn(&mut W, &T) -> io::Result<()>,
        ) -> io::Result<()> {
            for (i, x) in v.iter().enumerate() {
                if i > 0 {
                    w.write_all(if i % 9 == 0 { b"\n" } else { b" " })?;
                }
                fmt(w, x)?;
            }
            Ok(())
        }
        match self {
            // Debug, not Display: shortest round-trip digits, switching to exponent notation for
            // very small and very large magnitudes instead of printing hundreds of zeros.
            Self::F64(v) => each(w, v, |w, x| write!(w, "{x:?}")),
            Self::I32(v) => each(w, v, |w, x| write!(w, "{x}")),
            Self::I64(v) => each(w, v, |w, x| write!(w, "{x}")),
            Self::U64(v) => each(w, v, |w, x| write!(w, "{x}")),
            Self::U8(v) => each(w, v, |w, x| write!(w, "{x}")),
        }
    }
}

/// One `<DataArray>` element. `tuples` is set for field data, which has no point count to imply it.
fn write_array<W: Write>(
    w: &mut W,
    name: &str,
    array: Array<'_>,
    components: usize,
    encoding: Encoding,
    tuples: Option<usize>,
) -> io::Result<()> {
    let format = match encoding {
        Encoding::Binary => "binary",
        Encoding::Ascii => "ascii",
    };
    write!(w, r#"<DataArray type="{}" Name="{}""#, array.vtk_type(), escape(name))?;
    if components != 1 {
        write!(w, r#" NumberOfComponents="{components}""#)?;
    }
    if let Some(t) = tuples {
        write!(w, r#" NumberOfTuples="{t}""#)?;
    }
    write!(w, r#" format="{format}">"#)?;
    match encoding {
        Encoding::Binary => {
            // No whitespace around the base64 text: some readers decode the element's text as is.
            let mut b64 = EncoderWriter::new(&mut *w, &STANDARD);
            b64.write_all(&(array.byte_len() as u64).to_le_bytes())?;
            array.write_le(&mut b64)?;
            b64.finish()?;
        }
        Encoding::Ascii => array.write_ascii(w)?,
    }
    writeln!(w, "</DataArray>")
}

/// Escapes text for an XML attribute value.
fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// One data set of a PVD collection.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PvdEntry {
    /// Simulated time of the data set.
    pub time: f64,
    /// The data set's file, relative to the PVD file's directory.
    pub file: String,
}

/// A PVD collection file, rewritten atomically whenever an entry is added.
#[derive(Clone, Debug)]
pub struct Pvd {
    path: PathBuf,
    entries: Vec<PvdEntry>,
}

impl Pvd {
    /// Starts an empty collection at `path` and writes it, replacing any file there.
    pub fn create(path: impl Into<PathBuf>) -> Result<Self> {
        let pvd = Self { path: path.into(), entries: Vec::new() };
        pvd.write()?;
        Ok(pvd)
    }

    /// Adds a data set (`file` relative to the PVD's directory) and rewrites the collection. An
    /// entry for the same file is replaced, so re-writing a snapshot does not list it twice.
    pub fn push(&mut self, time: f64, file: impl Into<String>) -> Result<()> {
        let file = file.into();
        match self.entries.iter_mut().find(|e| e.file == file) {
            Some(entry) => entry.time = time,
            None => self.entries.push(PvdEntry { time, file }),
        }
        self.write()
    }

    /// The entries, in the order they were added.
    pub fn entries(&self) -> &[PvdEntry] {
        &self.entries
    }

    /// Where the collection is written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn write(&self) -> Result<()> {
        let mut xml = String::from(
            "<?xml version=\"1.0\"?>\n\
             <VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n\
             <Collection>\n",
        );
        for e in &self.entries {
            xml.push_str(&format!(
                "<DataSet timestep=\"{:?}\" group=\"\" part=\"0\" file=\"{}\"/>\n",
                without_noise(e.time),
                escape(&e.file)
            ));
        }
        xml.push_str("</Collection>\n</VTKFile>\n");
        write_atomic(&self.path, xml.as_bytes())
    }
}

/// `t` rounded to 12 significant digits: a time reached by summing steps (0.30000000000000004)
/// is listed as the time it stands for (0.3); the VTU file keeps the exact value.
fn without_noise(t: f64) -> f64 {
    format!("{t:.11e}").parse().unwrap_or(t)
}

/// A run's ParaView output: `dir/stem_SSSSSSSS.vtu` per snapshot (S the step number) and
/// `dir/stem.pvd` listing them.
#[derive(Clone, Debug)]
pub struct VtuSeries {
    dir: PathBuf,
    stem: String,
    encoding: Encoding,
    pvd: Pvd,
}

impl VtuSeries {
    /// Creates `dir` if needed and starts an empty `dir/stem.pvd`, replacing an earlier run's.
    pub fn create(dir: impl Into<PathBuf>, stem: &str, encoding: Encoding) -> Result<Self> {
        let dir = dir.into();
        if stem.is_empty() || stem.contains(['/', '\\']) || stem == "." || stem == ".." {
            return Err(Error::NotAFilePath { path: dir.join(stem) });
        }
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        let pvd = Pvd::create(dir.join(format!("{stem}.pvd")))?;
        Ok(Self { dir, stem: stem.to_owned(), encoding, pvd })
    }

    /// Continues a series after an interruption with the PVD entries written up to the last
    /// checkpoint (later snapshots of the interrupted run are overwritten as the run redoes
    /// them).
    pub fn resume(
        dir: impl Into<PathBuf>,
        stem: &str,
        encoding: Encoding,
        entries: Vec<PvdEntry>,
    ) -> Result<Self> {
        let mut series = Self::create(dir, stem, encoding)?;
        series.pvd.entries = entries;
        series.pvd.write()?;
        Ok(series)
    }

    /// Writes `snapshot` and then lists it in the PVD, so the collection never names a file that is
    /// not complete. Returns the VTU's path.
    pub fn write(&mut self, snapshot: &Snapshot) -> Result<PathBuf> {
        let file = format!("{}_{:08}.vtu", self.stem, snapshot.step);
        let path = self.dir.join(&file);
        write_vtu(&path, snapshot, self.encoding)?;
        self.pvd.push(snapshot.time, file)?;
        Ok(path)
    }

    /// The collection written so far.
    pub fn pvd(&self) -> &Pvd {
        &self.pvd
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_escaped_in_attributes() {
        assert_eq!(escape(r#"a<"b">&'c'"#), "a&lt;&quot;b&quot;&gt;&amp;&apos;c&apos;");
    }

    #[test]
    fn a_stem_with_a_separator_is_rejected() {
        let dir = std::env::temp_dir();
        assert!(matches!(VtuSeries::create(dir, "a/b", Encoding::Binary), Err(Error::NotAFilePath { .. })));
    }
}
