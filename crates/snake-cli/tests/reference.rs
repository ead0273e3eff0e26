//! The generated reference pages and schemas in docs/ are what the code
//! generates today (`snake-cli reference`), `snake-cli keys` lists the
//! page's keys, and the editor and shell integration commands work.

mod common;

use common::{repo, run_in, scratch, stderr};

/// The files `snake-cli reference` writes, relative to docs/.
const GENERATED: &[&str] = &[
    "scenario-keys.md",
    "csv-columns.md",
    "metrics.md",
    "study-files.md",
    "exit-codes.md",
    "schema/scenario.schema.json",
    "schema/sweep.schema.json",
    "schema/optimize.schema.json",
];

const REGENERATE: &str = "cargo run --release -p snake-cli -- reference docs";

#[test]
fn the_reference_pages_in_docs_are_up_to_date() {
    let dir = scratch("reference");
    let out = run_in(&["reference", dir.to_str().unwrap()], &dir);
    assert!(out.status.success(), "{}", stderr(&out));
    let mut stale = Vec::new();
    for name in GENERATED {
        let fresh = std::fs::read_to_string(dir.join(name)).unwrap();
        let committed = std::fs::read_to_string(repo().join("docs").join(name)).unwrap_or_default();
        if fresh != committed {
            stale.push(format!("docs/{name}"));
        }
    }
    let written = walk(&dir);
    assert_eq!(
        written.len(),
        GENERATED.len(),
        "snake-cli reference wrote {written:?}; list them in GENERATED"
    );
    assert!(
        stale.is_empty(),
        "stale generated reference files: {}; regenerate them with `{REGENERATE}` and commit them",
        stale.join(", ")
    );
}

fn walk(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut files = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files.extend(walk(&p));
        } else {
            files.push(p);
        }
    }
    files
}

/// `snake-cli keys` prints the keys of the page, one per line, in order.
#[test]
fn keys_prints_the_keys_of_the_page() {
    let out = run_in(&["keys"], &repo());
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let listed: Vec<&str> = text
        .lines()
        .skip(1)
        .map(|l| l.split_whitespace().next().unwrap())
        .collect();
    let page = std::fs::read_to_string(repo().join("docs/scenario-keys.md")).unwrap();
    let on_page: Vec<&str> = page
        .lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split('`').next())
        // The world's tables ([[obstacle]], …) are not single keys.
        .filter(|k| !k.starts_with('['))
        .collect();
    assert_eq!(listed, on_page);
    assert!(listed.contains(&"robot.links") && listed.len() > 30);
    let out = run_in(&["keys", "frction"], &repo());
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
}

/// `schema` prints the committed schema; a bad output path is exit 2 with
/// nothing written.
#[test]
fn schema_prints_and_refuses_a_bad_path() {
    for (kind, file) in [
        ("scenario", "scenario"),
        ("sweep", "sweep"),
        ("optimize", "optimize"),
    ] {
        let out = run_in(&["schema", "--file", kind], &repo());
        assert!(out.status.success(), "{}", stderr(&out));
        let committed =
            std::fs::read(repo().join(format!("docs/schema/{file}.schema.json"))).unwrap();
        assert_eq!(out.stdout, committed, "{kind}");
    }
    let dir = scratch("schema-bad");
    let out = run_in(&["schema", "-o", "no/such/dir/s.json"], &dir);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(walk(&dir).is_empty());
    let out = run_in(&["schema", "--file", "scenrio"], &dir);
    assert_eq!(out.status.code(), Some(2));
}

/// Completion scripts for bash, zsh and fish name the subcommands; the
/// man page is roff with every command.
#[test]
fn completions_and_man_page() {
    for (shell, marker) in [
        ("bash", "complete -F"),
        ("zsh", "#compdef snake-cli"),
        ("fish", "complete -c snake-cli"),
    ] {
        let out = run_in(&["completions", shell], &repo());
        assert!(out.status.success(), "{shell}: {}", stderr(&out));
        let text = String::from_utf8(out.stdout).unwrap();
        assert!(text.contains(marker), "{shell}: no `{marker}`");
        for sub in ["run", "sweep", "optimize", "plot", "keys", "schema"] {
            assert!(text.contains(sub), "{shell} completion lacks `{sub}`");
        }
    }
    let out = run_in(&["completions", "tcsh"], &repo());
    assert_eq!(out.status.code(), Some(2));
    let out = run_in(&["man"], &repo());
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.starts_with(".ie") || text.contains(".TH snake-cli"),
        "{}",
        &text[..200.min(text.len())]
    );
    assert!(text.contains("sweep") && text.contains("completions"));
    let dir = scratch("man");
    let out = run_in(&["man", "-o", dir.to_str().unwrap()], &dir);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(dir.join("snake-cli.1").is_file() && dir.join("snake-cli-run.1").is_file());
}
