//! `cargo xtask scenes`: writes `docs/scenes.md`, the reference of the scene format, from the two
//! places the format lives: the doc comments of the schema (`crates/io/src/scene/mod.rs`) for
//! what each field means, and the schema's own defaults (a scene that names nothing, parsed by
//! `tripsph-io` and written out) for what it is when left out. So the reference, `tripsph
//! check` ("the scene with every default") and a run cannot disagree. `cargo xtask tidy` fails
//! when the file is stale.

use anyhow::{Context, Result, bail};
use serde_json::Value;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::Path;

/// The smallest scene: only the fields that have no default.
const MINIMAL: &str =
    r#"(domain: (max: (1.0, 1.0)), phases: [(name: "fluid")], resolution: 10, end_time: 1.0)"#;

/// The top-level fields a scene must give (the minimal scene's own), and those of its sections.
const REQUIRED_TOP: &[&str] = &["domain", "phases", "end_time", "resolution"];
const REQUIRED_IN: &[(&str, &[&str])] =
    &[("domain", &["max"]), ("phases", &["name"]), ("regions", &["phase", "shape"])];

/// The schema's source, relative to the workspace root.
const SCHEMA: &str = "crates/io/src/scene/mod.rs";
/// The reference, relative to the workspace root.
const OUTPUT: &str = "docs/scenes.md";

/// A field of a struct (or of a struct-like enum variant) with its doc comment.
#[derive(Debug, Default)]
struct Field {
    name: String,
    ty: String,
    doc: String,
}

/// A struct or enum of the schema.
#[derive(Debug, Default)]
struct Item {
    doc: String,
    is_enum: bool,
    /// Struct fields, or enum variants (snake_case) with their own fields.
    fields: Vec<Field>,
    variants: Vec<(Field, Vec<Field>)>,
}

/// Writes `docs/scenes.md`.
pub fn run(root: &Path) -> Result<()> {
    let text = render(root)?;
    let out = root.join(OUTPUT);
    std::fs::write(&out, &text).with_context(|| format!("writing {}", out.display()))?;
    println!("written to {OUTPUT}");
    Ok(())
}

/// Fails when `docs/scenes.md` is not what [`run`] would write.
pub fn check(root: &Path) -> Result<()> {
    let want = render(root)?;
    let have = std::fs::read_to_string(root.join(OUTPUT)).unwrap_or_default();
    if have != want {
        bail!("{OUTPUT} is stale: run `cargo xtask scenes` and commit it");
    }
    Ok(())
}

fn render(root: &Path) -> Result<String> {
    let source = std::fs::read_to_string(root.join(SCHEMA)).with_context(|| format!("reading {SCHEMA}"))?;
    let items = parse_items(&source);
    let scene = tripsph_io::Scene::parse("minimal.ron", MINIMAL).map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let defaults = serde_json::to_value(&scene).context("writing the default scene")?;
    let top = items.get("Scene").context("the schema has no `Scene`")?;

    let mut out = String::new();
    let _ = writeln!(
        out,
        "# The scene format\n\nWritten by `cargo xtask scenes` from the schema's doc comments and its defaults; do not \
         edit.\n\nA scene is one RON value `( field: value, ... )`. Fields left out take the default shown, \
         which is what `tripsph check` writes out as \"the scene with every default\". `--set PATH=VALUE` \
         changes one field from the command line (`--set solver.tolerance=1e-10`). The scenes in \
         `cases/` are worked examples.\n"
    );
    let _ = writeln!(out, "## Top level\n");
    table(&mut out, &top.fields, defaults.as_object(), &items, REQUIRED_TOP);
    // Sections: the top-level fields whose type is a struct of the schema (for a list, one
    // entry's fields, with the defaults of the minimal scene's first entry).
    for f in &top.fields {
        let ty = inner_type(&f.ty);
        if let Some(item) = items.get(ty).filter(|i| !i.is_enum) {
            let _ = writeln!(out, "\n## `{}`\n\n{}\n", f.name, first_paragraph(&item.doc));
            let section = match defaults.get(&f.name) {
                Some(Value::Array(a)) => a.first().and_then(Value::as_object),
                Some(v) => v.as_object(),
                None => None,
            };
            let required = REQUIRED_IN.iter().find(|(s, _)| *s == f.name).map_or(&[][..], |(_, r)| *r);
            table(&mut out, &item.fields, section, &items, required);
        }
    }
    // The choices every enum offers, in the order of the source.
    let _ = writeln!(out, "\n## Choices\n");
    for (name, item) in items_in_order(&source, &items) {
        if !item.is_enum {
            continue;
        }
        let _ = writeln!(out, "### {name}\n\n{}\n", first_paragraph(&item.doc));
        for (v, fields) in &item.variants {
            let args = if v.ty == "tuple" {
                "(…)".to_string()
            } else if fields.is_empty() {
                String::new()
            } else {
                format!(
                    "({})",
                    fields.iter().map(|f| format!("{}: …", f.name)).collect::<Vec<_>>().join(", ")
                )
            };
            let _ = writeln!(out, "- `{}{args}`: {}", v.name, one_line(&v.doc));
            for f in fields {
                let _ = writeln!(out, "  - `{}`: {}", f.name, one_line(&f.doc));
            }
        }
        let _ = writeln!(out);
    }
    Ok(out)
}

/// One table row per field: name, default (or "required"), meaning.
fn table(
    out: &mut String,
    fields: &[Field],
    defaults: Option<&serde_json::Map<String, Value>>,
    items: &BTreeMap<String, Item>,
    required: &[&str],
) {
    let _ = writeln!(out, "| field | default | meaning |\n|---|---|---|");
    for f in fields {
        let section = items.get(inner_type(&f.ty)).is_some_and(|i| !i.is_enum);
        let default = match defaults.and_then(|d| d.get(&f.name)) {
            _ if f.name == "resolution" => "required (or `spacing`)".to_string(),
            _ if required.contains(&f.name.as_str()) => "required".to_string(),
            Some(Value::Object(_)) if section => "see below".to_string(),
            Some(Value::String(s)) if s.is_empty() => "empty".to_string(),
            Some(v) => format!("`{}`", ron_like(v)),
            None => "—".to_string(),
        };
        let _ = writeln!(out, "| `{}` | {default} | {} |", f.name, one_line(&f.doc).replace('|', "\\|"));
    }
}

/// A JSON value as the scene would write it: `none`, numbers, `name`, `name(field: value)`.
fn ron_like(v: &Value) -> String {
    match v {
        Value::Null => "None".into(),
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => {
            let x = n.as_f64().unwrap_or(f64::NAN);
            if x.fract() == 0.0 && x.abs() < 1e6 && !n.is_f64() { format!("{x}") } else { format!("{x:?}") }
        }
        Value::String(s) => s.clone(),
        Value::Array(a) if a.is_empty() => "[]".into(),
        Value::Array(a) => format!("({})", a.iter().map(ron_like).collect::<Vec<_>>().join(", ")),
        Value::Object(o) if o.is_empty() => "{}".into(),
        Value::Object(o) if o.len() == 1 => {
            let (k, inner) = o.iter().next().expect("one entry");
            match inner {
                Value::Object(fields) => format!(
                    "{k}({})",
                    fields
                        .iter()
                        .map(|(f, v)| format!("{f}: {}", ron_like(v)))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                other => format!("{k}: {}", ron_like(other)),
            }
        }
        Value::Object(o) => {
            format!(
                "({})",
                o.iter().map(|(f, v)| format!("{f}: {}", ron_like(v))).collect::<Vec<_>>().join(", ")
            )
        }
    }
}

/// `Option<Vec<X>>` → `X`.
fn inner_type(ty: &str) -> &str {
    let mut t = ty.trim();
    for wrapper in ["Option<", "Vec<", "Box<"] {
        if let Some(rest) = t.strip_prefix(wrapper) {
            t = rest.strip_suffix('>').unwrap_or(rest);
        }
    }
    t
}

fn first_paragraph(doc: &str) -> String {
    doc.split("\n\n").next().unwrap_or("").replace('\n', " ")
}

fn one_line(doc: &str) -> String {
    doc.replace("\n\n", " ").replace('\n', " ")
}

/// `CgAmg` → `cg_amg`, as serde's `rename_all = "snake_case"` writes it.
fn snake(name: &str) -> String {
    let mut s = String::new();
    for (k, c) in name.chars().enumerate() {
        if c.is_ascii_uppercase() {
            if k > 0 {
                s.push('_');
            }
            s.push(c.to_ascii_lowercase());
        } else {
            s.push(c);
        }
    }
    s
}

/// The schema's public structs and enums by name, with their docs, fields and variants.
fn parse_items(source: &str) -> BTreeMap<String, Item> {
    let mut items = BTreeMap::new();
    let mut doc = String::new();
    let mut current: Option<(String, Item)> = None;
    let mut variant: Option<(Field, Vec<Field>)> = None;
    for line in source.lines() {
        let trimmed = line.trim_start();
        let indent = line.len() - trimmed.len();
        if let Some(d) = trimmed.strip_prefix("///") {
            let d = d.strip_prefix(' ').unwrap_or(d);
            if !doc.is_empty() {
                doc.push('\n');
            }
            doc.push_str(d);
            continue;
        }
        if trimmed.starts_with("#[") || trimmed.is_empty() {
            if trimmed.is_empty() {
                doc.clear();
            }
            continue;
        }
        if indent == 0 {
            if let Some(rest) =
                trimmed.strip_prefix("pub struct ").or_else(|| trimmed.strip_prefix("pub enum "))
            {
                let name = rest.split([' ', '{', '<']).next().unwrap_or("").to_string();
                let is_enum = trimmed.starts_with("pub enum");
                current = Some((name, Item { doc: std::mem::take(&mut doc), is_enum, ..Item::default() }));
            } else if trimmed.starts_with('}')
                && let Some((name, item)) = current.take()
            {
                items.insert(name, item);
            }
            doc.clear();
            continue;
        }
        let Some((_, item)) = current.as_mut() else {
            doc.clear();
            continue;
        };
        if !item.is_enum && indent == 4 {
            if let Some(rest) = trimmed.strip_prefix("pub ")
                && let Some((name, ty)) = rest.split_once(':')
            {
                let ty = ty.trim().trim_end_matches(',').to_string();
                item.fields.push(Field { name: name.trim().to_string(), ty, doc: std::mem::take(&mut doc) });
            }
        } else if item.is_enum && indent == 4 {
            if trimmed.starts_with('}') {
                if let Some(v) = variant.take() {
                    item.variants.push(v);
                }
            } else {
                let name: String = trimmed.chars().take_while(|c| c.is_alphanumeric()).collect();
                let tuple = trimmed[name.len()..].starts_with('(');
                let ty = if tuple { "tuple".to_string() } else { String::new() };
                let field = Field { name: snake(&name), ty, doc: std::mem::take(&mut doc) };
                if trimmed.ends_with('{') {
                    variant = Some((field, Vec::new()));
                } else {
                    item.variants.push((field, Vec::new()));
                }
            }
        } else if item.is_enum
            && indent == 8
            && let Some((_, fields)) = variant.as_mut()
            && let Some((name, ty)) = trimmed.split_once(':')
        {
            fields.push(Field {
                name: name.trim().to_string(),
                ty: ty.trim().trim_end_matches(',').to_string(),
                doc: std::mem::take(&mut doc),
            });
        }
        doc.clear();
    }
    items
}

/// The items in the order the source declares them.
fn items_in_order<'a>(source: &str, items: &'a BTreeMap<String, Item>) -> Vec<(&'a str, &'a Item)> {
    let mut order: Vec<(usize, &str, &Item)> = items
        .iter()
        .filter_map(|(name, item)| {
            let at = source
                .find(&format!("pub enum {name} "))
                .or_else(|| source.find(&format!("pub struct {name} ")))?;
            Some((at, name.as_str(), item))
        })
        .collect();
    order.sort_by_key(|(at, _, _)| *at);
    order.into_iter().map(|(_, n, i)| (n, i)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_schema_parses_into_sections_with_documented_fields() {
        let root = crate::workspace_root();
        let source = std::fs::read_to_string(root.join(SCHEMA)).unwrap();
        let items = parse_items(&source);
        let scene = &items["Scene"];
        assert!(scene.fields.iter().any(|f| f.name == "solver" && f.ty == "SolverSpec"));
        assert!(scene.fields.iter().all(|f| !f.doc.is_empty()), "every scene field is documented");
        let solver = &items["SolverSpec"];
        assert!(solver.fields.iter().any(|f| f.name == "density_invariance"));
        let shifting = &items["Shifting"];
        assert!(shifting.is_enum);
        assert!(shifting.variants.iter().any(|(v, f)| v.name == "xu" && f.iter().any(|f| f.name == "beta")));
        assert_eq!(snake("BicgstabIlu0"), "bicgstab_ilu0");
        assert_eq!(inner_type("Option<Vec<Probe>>"), "Probe");
    }
}
