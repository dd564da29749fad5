//! The scenes of `cases/` as the studies run them: read from the repository's own files with
//! `--set`-style overrides and built, so that a study and the scene a user runs cannot differ.

use std::path::{Path, PathBuf};
use tripsph_io::scene::{Scene, SceneSetup, Source};

/// The folder of the scene files, `cases/` at the workspace root.
pub fn cases_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cases")
}

/// Reads `cases/<file>` and applies each override (`path.to.field=value`, as `tripsph run --set`
/// takes them) in turn: the scene, and its file as the run records it.
pub fn read(file: &str, overrides: &[String]) -> Result<(Scene, Source), String> {
    let path = cases_dir().join(file);
    let (mut scene, text) = Scene::read(&path).map_err(|e| e.to_string())?;
    for o in overrides {
        scene = scene.set(o).map_err(|e| e.to_string())?;
    }
    Ok((scene, Source { file: path.display().to_string(), text }))
}

/// [`read`], then the scene built: the simulation, walls laid, and what goes with it.
pub fn build(file: &str, overrides: &[String]) -> Result<SceneSetup, String> {
    let (scene, source) = read(file, overrides)?;
    scene.build(Some(&source)).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scene_is_built_with_its_overrides_and_a_bad_one_is_named() {
        let setup = build("taylor-green.ron", &["resolution=20".into()]).unwrap();
        assert_eq!(setup.simulation.state().n_fluid, 400);
        let err = build("taylor-green.ron", &["solver.tolerence=1e-6".into()]).err().unwrap();
        assert!(err.contains("`tolerence`") && err.contains("`solver`"), "{err}");
    }
}
