//! The layout rule of docs/architecture.md, checked: `snake-core` is the
//! numerical core only — its dependencies are nalgebra and thiserror (no
//! serde, toml, CSV, libc …), it has no `unsafe` (`#![forbid(unsafe_code)]`
//! in its lib.rs, so the compiler refuses any), and no module of it does
//! file or process I/O; `snake-io` and `snake-scenario` forbid `unsafe`
//! too (`renameat2` goes through rustix).

use std::fs;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn manifest(krate: &str) -> toml::Table {
    let path = root().join("crates").join(krate).join("Cargo.toml");
    let text = fs::read_to_string(&path).unwrap();
    text.parse::<toml::Table>()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Every `.rs` file under `dir`.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn the_core_depends_on_nalgebra_and_thiserror_only() {
    let m = manifest("snake-core");
    let deps: Vec<&String> = m
        .get("dependencies")
        .and_then(|d| d.as_table())
        .map(|t| t.keys().collect())
        .unwrap_or_default();
    for dep in &deps {
        assert!(
            ["nalgebra", "thiserror"].contains(&dep.as_str()),
            "snake-core depends on `{dep}`: the numerical core may use nalgebra and thiserror only \
             (file formats go in snake-scenario or snake-io)"
        );
    }
    for section in ["target", "build-dependencies", "features"] {
        assert!(
            !m.contains_key(section),
            "snake-core's Cargo.toml has a [{section}] section: platform, build-time or optional \
             dependencies are not part of the numerical core"
        );
    }
    let package = m["package"].as_table().unwrap();
    assert!(
        !package.contains_key("build"),
        "snake-core has a build script"
    );
    assert!(!root().join("crates/snake-core/build.rs").exists());
}

#[test]
fn the_core_io_and_scenario_crates_forbid_unsafe() {
    for krate in ["snake-core", "snake-io", "snake-scenario"] {
        let lib = root().join("crates").join(krate).join("src/lib.rs");
        let text = fs::read_to_string(&lib).unwrap();
        assert!(
            text.lines().any(|l| l.trim() == "#![forbid(unsafe_code)]"),
            "{} lacks #![forbid(unsafe_code)]",
            lib.display()
        );
    }
}

#[test]
fn no_core_module_does_file_or_process_io() {
    let mut files = Vec::new();
    sources(&root().join("crates/snake-core/src"), &mut files);
    assert!(files.len() > 20, "found only {} sources", files.len());
    for file in files {
        let text = fs::read_to_string(&file).unwrap();
        for (n, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            for forbidden in [
                "std::fs",
                "std::net",
                "std::process",
                "std::env",
                "File::",
                "serde",
                "toml::",
                "println!",
                "eprintln!",
            ] {
                assert!(
                    !code.contains(forbidden),
                    "{}:{}: `{forbidden}` in the numerical core: {line}",
                    file.display(),
                    n + 1
                );
            }
        }
    }
}
