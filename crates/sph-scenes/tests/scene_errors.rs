//! The corpus of invalid scenes in `tests/scene_errors/`: every file must fail to load or build
//! with the message, field and `file:line:col` listed for it in `expected.txt`, and every file
//! must be listed.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/scene_errors")
}

/// One line of `expected.txt`: `file | line:col | field | message fragment`.
struct Case {
    file: String,
    position: String,
    field: String,
    fragment: String,
}

fn manifest() -> Vec<Case> {
    let text = std::fs::read_to_string(corpus().join("expected.txt")).expect("expected.txt");
    text.lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(|line| {
            let parts: Vec<&str> = line.split(" | ").map(str::trim).collect();
            assert_eq!(parts.len(), 4, "malformed manifest line: {line}");
            Case {
                file: parts[0].into(),
                position: parts[1].into(),
                field: parts[2].into(),
                fragment: parts[3].into(),
            }
        })
        .collect()
}

fn error_of(path: &Path) -> String {
    match sph_scenes::load(path).and_then(|s| s.build(&Default::default())) {
        Ok(setup) => panic!(
            "{} loads and builds ({} particles) but should be refused",
            path.display(),
            setup.positions.len()
        ),
        Err(e) => e.to_string(),
    }
}

#[test]
fn every_invalid_scene_names_the_field_and_its_position() {
    let mut failures = Vec::new();
    for case in manifest() {
        let path = corpus().join(&case.file);
        let message = error_of(&path);
        let at = format!("{}:{}", path.display(), case.position);
        let field = format!("`{}`", case.field);
        for (what, needle) in [
            ("position", &at),
            ("field", &field),
            ("fragment", &case.fragment),
        ] {
            if !message.contains(needle.as_str()) {
                failures.push(format!("{}: no {what} {needle:?} in: {message}", case.file));
            }
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

#[test]
fn every_corpus_file_is_listed_once() {
    let listed: Vec<String> = manifest().into_iter().map(|c| c.file).collect();
    let unique: BTreeSet<&String> = listed.iter().collect();
    assert_eq!(unique.len(), listed.len(), "a file is listed twice");
    let on_disk: BTreeSet<String> = std::fs::read_dir(corpus())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".ron"))
        .collect();
    let listed: BTreeSet<String> = listed.into_iter().collect();
    assert_eq!(on_disk, listed, "files on disk vs. files in expected.txt");
}

/// The corpus scenes differ from a valid scene by one change: that scene must build.
#[test]
fn the_corpus_base_scene_is_valid() {
    let base = r#"Scene(
    name: "base",
    domain: (min: (0, 0, 0), max: (1, 1, 1)),
    fluid: [(min: (0, 0, 0), counts: (4, 4, 4))],
    particles: (spacing: 0.05),
    material: (rest_density: 1000, eos: Tait(stiffness: 2e5)),
    kernel: (support: 0.1),
    time: (dt: 0.0005, duration: 0.01),
)"#;
    let setup = sph_scenes::parse(base, None)
        .unwrap()
        .build(&Default::default())
        .unwrap();
    assert_eq!(setup.positions.len(), 64);
}

/// Prints every corpus file's message (`cargo test -p sph-scenes --test scene_errors -- --ignored
/// --nocapture`), to write new manifest lines.
#[test]
#[ignore]
fn print_messages() {
    let mut files: Vec<PathBuf> = std::fs::read_dir(corpus())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    files.sort();
    for path in files {
        let message = sph_scenes::load(&path)
            .and_then(|s| s.build(&Default::default()))
            .err()
            .map_or("BUILDS".into(), |e| e.to_string());
        println!("{message}");
    }
}
