//! Behaviour of the output writers, checked by reading every file back: VTU files through `vtkio`
//! (an independent reader, so a misunderstanding of the format cannot hide behind a matching
//! misunderstanding in our own parser), PVD collections and CSV files by parsing their text.

use std::fs;
use std::path::Path;

use tripsph_io::{
    CsvWriter, Encoding, Error, Field, FieldValues, Snapshot, SnapshotOfState, VtuSeries, write_atomic,
    write_atomic_with, write_vtu,
};
use tripsph_operators::Vec2;
use tripsph_projection::ParticleState;
use vtkio::model::{Attribute, CellType, DataSet, Piece, UnstructuredGridPiece, VertexNumbers};

/// Values chosen to expose lost digits, signed zero and extreme exponents.
fn synthetic_snapshot() -> Snapshot {
    let positions = vec![[0.0, 1.0], [1.0 / 3.0, -2.5], [1e-300, 7e200], [-0.0, 0.1], [0.2 + 0.1, 5.0]];
    Snapshot::new(
        0.1 + 0.2,
        42,
        positions,
        vec![
            Field::scalar("pressure", vec![1.0, -2.0 / 3.0, 1e-310, 3.5e7, 0.0]),
            Field::integer("phase", vec![0, 1, 2, -1, i32::MAX]),
            Field::vector(
                "velocity",
                vec![[1.0, 2.0], [-3.0, 0.25], [1.0 / 7.0, 0.0], [0.0, -1.0], [9.0, 1e-9]],
            ),
            Field::scalar("odd <name> & \"quotes\"", vec![5.0, 4.0, 3.0, 2.0, 1.0]),
        ],
    )
    .unwrap()
}

/// Reads a VTU file with vtkio and returns its single inline piece.
fn read_vtu(path: &Path) -> UnstructuredGridPiece {
    let vtk =
        vtkio::Vtk::import(path).unwrap_or_else(|e| panic!("vtkio cannot read {}: {e:?}", path.display()));
    let DataSet::UnstructuredGrid { mut pieces, .. } = vtk.data else { panic!("not an unstructured grid") };
    assert_eq!(pieces.len(), 1);
    match pieces.remove(0) {
        Piece::Inline(piece) => *piece,
        _ => panic!("piece is not inline"),
    }
}

fn pad3(v: &[[f64; 2]]) -> Vec<f64> {
    v.iter().flat_map(|&[x, y]| [x, y, 0.0]).collect()
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Checks points, vertex cells and every field of `piece` against `snapshot`, bit for bit.
fn assert_matches(piece: UnstructuredGridPiece, snapshot: &Snapshot) {
    let n = snapshot.len();
    assert_eq!(piece.num_points(), n);
    let points = piece.points.into_vec::<f64>().expect("points are Float64");
    assert_eq!(bits(&points), bits(&pad3(snapshot.positions())));

    assert_eq!(piece.cells.types, vec![CellType::Vertex; n]);
    let VertexNumbers::XML { connectivity, offsets } = piece.cells.cell_verts else { panic!("legacy cells") };
    assert_eq!(connectivity, (0..n as u64).collect::<Vec<_>>());
    assert_eq!(offsets, (1..=n as u64).collect::<Vec<_>>());

    assert_eq!(piece.data.point.len(), snapshot.fields().len());
    for field in snapshot.fields() {
        let array = piece
            .data
            .point
            .iter()
            .find_map(|a| match a {
                Attribute::DataArray(d) if d.name == field.name => Some(d.data.clone()),
                _ => None,
            })
            .unwrap_or_else(|| panic!("field {} missing", field.name));
        match &field.values {
            FieldValues::Scalar(v) => {
                assert_eq!(bits(&array.into_vec::<f64>().unwrap()), bits(v), "{}", field.name)
            }
            FieldValues::Integer(v) => assert_eq!(&array.into_vec::<i32>().unwrap(), v, "{}", field.name),
            FieldValues::Vector(v) => {
                assert_eq!(bits(&array.into_vec::<f64>().unwrap()), bits(&pad3(v)), "{}", field.name)
            }
        }
    }
}

#[test]
fn vtu_reads_back_exactly_in_both_encodings() {
    let dir = tempfile::tempdir().unwrap();
    let snapshot = synthetic_snapshot();
    for encoding in [Encoding::Binary, Encoding::Ascii] {
        let path = dir.path().join(format!("{encoding:?}.vtu"));
        write_vtu(&path, &snapshot, encoding).unwrap();
        assert_matches(read_vtu(&path), &snapshot);
    }
}

#[test]
fn empty_snapshot_is_a_valid_vtu() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("empty.vtu");
    let snapshot = Snapshot::new(0.0, 0, Vec::new(), vec![Field::scalar("p", Vec::new())]).unwrap();
    write_vtu(&path, &snapshot, Encoding::Binary).unwrap();
    assert_matches(read_vtu(&path), &snapshot);
}

/// Three fluid particles of two phases and two wall particles.
fn small_state(step: u64) -> ParticleState {
    let v = |x, y| Vec2::new(x, y);
    ParticleState {
        position: vec![v(0.1, 0.2), v(0.3, 0.2), v(0.5, 0.2), v(0.0, 0.0), v(0.1, 0.0)],
        velocity: vec![v(1.0, -1.0), v(0.5, 0.25), v(0.0, 2.0), v(0.0, 0.0), v(-0.1, 0.0)],
        pressure: vec![10.0, 11.5, 12.25, 13.0, 14.0],
        phase: vec![0, 1, 1],
        wall_normal: vec![v(0.0, 1.0), v(0.0, 1.0)],
        reference_volume: vec![0.01; 5],
        n_fluid: 3,
        time: 0.125 * step as f64,
        step,
        // Fields this crate does not write (e.g. the particle identities) keep their defaults.
        ..ParticleState::default()
    }
}

#[test]
fn snapshot_from_state_labels_walls_and_reads_back() {
    let state = small_state(7);
    let snapshot = Snapshot::from_state(&state).unwrap();
    assert_eq!(snapshot.field("phase"), Some(&FieldValues::Integer(vec![0, 1, 1, -1, -1])));
    assert_eq!(snapshot.field("kind"), Some(&FieldValues::Integer(vec![0, 0, 0, 1, 1])));
    assert_eq!(snapshot.field("pressure"), Some(&FieldValues::Scalar(state.pressure.clone())));
    assert_eq!((snapshot.time, snapshot.step), (state.time, state.step));

    let dir = tempfile::tempdir().unwrap();
    let mut series = VtuSeries::create(dir.path(), "state", Encoding::Binary).unwrap();
    let path = series.write(&snapshot).unwrap();
    assert_eq!(path, dir.path().join("state_00000007.vtu"));
    assert_matches(read_vtu(&path), &snapshot);
}

#[test]
fn state_with_wrong_lengths_is_an_error() {
    let mut state = small_state(0);
    state.velocity.pop();
    assert!(
        matches!(Snapshot::from_state(&state), Err(Error::FieldLength { ref name, .. }) if name == "velocity")
    );
}

/// (timestep, file) of every `<DataSet>` in a PVD file.
fn pvd_entries(path: &Path) -> Vec<(f64, String)> {
    let text = fs::read_to_string(path).unwrap();
    let attr = |line: &str, key: &str| {
        let start = line.find(&format!("{key}=\"")).unwrap() + key.len() + 2;
        line[start..].split('"').next().unwrap().to_owned()
    };
    text.lines()
        .filter(|l| l.trim_start().starts_with("<DataSet"))
        .map(|l| (attr(l, "timestep").parse().unwrap(), attr(l, "file")))
        .collect()
}

#[test]
fn pvd_lists_every_snapshot_with_its_time_after_each_write() {
    let dir = tempfile::tempdir().unwrap();
    let mut series = VtuSeries::create(dir.path().join("out"), "run", Encoding::Binary).unwrap();
    let pvd = dir.path().join("out/run.pvd");
    assert_eq!(pvd_entries(&pvd), vec![]);

    let mut expected = Vec::new();
    for step in [0, 10, 20] {
        let snapshot = Snapshot::from_state(&small_state(step)).unwrap();
        series.write(&snapshot).unwrap();
        expected.push((snapshot.time, format!("run_{step:08}.vtu")));
        // Rewritten after every snapshot, so a viewer opening it mid-run sees everything so far.
        assert_eq!(pvd_entries(&pvd), expected);
    }
    for (time, file) in &expected {
        let piece = read_vtu(&dir.path().join("out").join(file));
        assert_eq!(piece.num_points(), 5, "{file} at t = {time}");
    }
    // Re-writing a step (e.g. after a restart) replaces its entry instead of listing it twice.
    series.write(&Snapshot::from_state(&small_state(10)).unwrap()).unwrap();
    assert_eq!(pvd_entries(&pvd), expected);
    assert_eq!(series.pvd().entries().len(), 3);
}

#[test]
fn csv_round_trips_and_rejects_a_short_row() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("diagnostics.csv");
    let rows = [[0.0, 1.0 / 3.0, -1e-300], [0.1, 2.5e10, f64::MAX], [0.2, f64::NAN, f64::NEG_INFINITY]];
    let mut csv = CsvWriter::create(&path, &["time", "kinetic_energy", "residual"]).unwrap();
    for row in &rows {
        csv.write_row(row).unwrap();
        // Flushed per row: what is on disk is already a complete file up to this row.
        assert!(fs::read_to_string(&path).unwrap().ends_with('\n'));
    }
    let before = fs::read_to_string(&path).unwrap();
    assert!(matches!(csv.write_row(&[1.0, 2.0]), Err(Error::RowLength { expected: 3, actual: 2, .. })));
    assert_eq!(fs::read_to_string(&path).unwrap(), before, "a rejected row writes nothing");
    drop(csv);

    let mut lines = before.lines();
    assert_eq!(lines.next(), Some("time,kinetic_energy,residual"));
    let parsed: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    assert_eq!(parsed.len(), rows.len());
    for (got, want) in parsed.iter().zip(&rows) {
        assert_eq!(bits(got), bits(want));
    }
}

#[test]
fn csv_resume_keeps_rows_and_upgrades_an_older_header() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("diagnostics.csv");
    let mut csv = CsvWriter::create(&path, &["time", "max_speed", "lens_diameter"]).unwrap();
    for k in 0..4 {
        csv.write_row(&[0.1 * k as f64, 1.0 / (k + 1) as f64, 0.3 + 0.01 * k as f64]).unwrap();
    }
    drop(csv);
    // Same columns: the first `keep` rows stay byte for byte, the rest (past the checkpoint) go,
    // but only once the resumed series writes: a resume that stops before that changes nothing.
    let original = fs::read_to_string(&path).unwrap();
    let (csv, rows) = CsvWriter::resume(&path, &["time", "max_speed", "lens_diameter"], 3).unwrap();
    assert_eq!(rows.len(), 3);
    drop(csv);
    assert_eq!(fs::read_to_string(&path).unwrap(), original, "nothing written, nothing lost");
    let (mut csv, _) = CsvWriter::resume(&path, &["time", "max_speed", "lens_diameter"], 3).unwrap();
    csv.write_row(&[0.3, 0.2, 0.4]).unwrap();
    drop(csv);
    let kept: String = original.lines().take(4).map(|l| format!("{l}\n")).collect();
    assert_eq!(fs::read_to_string(&path).unwrap(), kept + "3e-1,2e-1,4e-1\n");
    // A newer version writes one more column in the middle: old rows get NaN there.
    let newer = ["time", "max_speed", "rms_speed", "lens_diameter"];
    let (mut csv, rows) = CsvWriter::resume(&path, &newer, 3).unwrap();
    assert_eq!(rows[2][0], 0.2);
    assert_eq!(rows[2][1], 1.0 / 3.0);
    assert!(rows[2][2].is_nan());
    assert_eq!(rows[2][3], 0.32);
    csv.write_row(&[0.3, 0.25, 0.1, 0.33]).unwrap();
    drop(csv);
    let text = fs::read_to_string(&path).unwrap();
    assert_eq!(text.lines().next(), Some("time,max_speed,rms_speed,lens_diameter"));
    assert_eq!(text.lines().nth(3), Some("2e-1,3.333333333333333e-1,NaN,3.2e-1"));
    assert_eq!(text.lines().count(), 5);
    // A file with a column this version does not write is refused and left alone.
    let before = fs::read_to_string(&path).unwrap();
    let err = CsvWriter::resume(&path, &["time", "max_speed"], 3).unwrap_err();
    assert!(err.to_string().contains("rms_speed"), "{err}");
    assert_eq!(fs::read_to_string(&path).unwrap(), before);
}

#[test]
fn csv_rejects_column_names_that_need_quoting() {
    let dir = tempfile::tempdir().unwrap();
    for bad in [&["a,b"][..], &["a", "a"], &[""], &["x\ny"]] {
        let path = dir.path().join("bad.csv");
        assert!(matches!(CsvWriter::create(&path, bad), Err(Error::ColumnName { .. })), "{bad:?}");
        assert!(!path.exists());
    }
}

fn dir_listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> =
        fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    names
}

#[test]
fn atomic_write_replaces_or_keeps_the_old_content() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("checkpoint.bin");
    write_atomic(&path, b"old").unwrap();
    write_atomic(&path, b"new content").unwrap();
    assert_eq!(fs::read(&path).unwrap(), b"new content");

    let failed = write_atomic_with(&path, |w| {
        std::io::Write::write_all(w, b"half of a fi")?;
        Err(std::io::Error::other("disk on fire"))
    });
    assert!(matches!(failed, Err(Error::Io { path: ref p, .. }) if p == &path));
    assert_eq!(fs::read(&path).unwrap(), b"new content");
    assert_eq!(dir_listing(dir.path()), ["checkpoint.bin"]);
}

#[test]
fn failing_atomic_write_leaves_no_target_and_no_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("never.vtu");
    let failed = write_atomic_with(&path, |_| Err(std::io::Error::other("interrupted")));
    assert!(failed.is_err());
    let panicked = std::panic::catch_unwind(|| write_atomic_with(&path, |_| panic!("writer bug")));
    assert!(panicked.is_err());
    assert_eq!(dir_listing(dir.path()), Vec::<String>::new());
}

#[test]
fn atomic_write_into_a_missing_directory_reports_the_target() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("missing/out.csv");
    let err = write_atomic(&path, b"x").unwrap_err();
    assert!(err.to_string().contains("missing/out.csv"), "{err}");
}
