//! docs/reproduction.md's table "The command behind each number": every
//! command runs, with `snake-cli` on PATH, and prints the numbers the page
//! states (those before any parenthesis in its "gives" cell).

mod common;

use common::repo;
use std::path::Path;
use std::process::Command;

/// The cells of a Markdown table row; `\|` is a literal bar.
fn cells(line: &str) -> Vec<String> {
    let mut cells = vec![String::new()];
    let mut chars = line.trim().trim_matches('|').chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\\' if chars.peek() == Some(&'|') => {
                cells.last_mut().unwrap().push('|');
                chars.next();
            }
            '|' => cells.push(String::new()),
            c => cells.last_mut().unwrap().push(c),
        }
    }
    cells.iter().map(|c| c.trim().to_string()).collect()
}

/// The decimal numbers in `text` (a leading `−` is a minus).
fn numbers(text: &str) -> Vec<String> {
    let mut found = Vec::new();
    let mut current = String::new();
    for c in text.chars().chain([' ']) {
        if c.is_ascii_digit() || (c == '.' && !current.is_empty()) {
            current.push(c);
        } else if c == '−' && current.is_empty() {
            current.push('-');
        } else {
            if current.contains('.') && !current.ends_with('.') {
                found.push(current.clone());
            }
            current.clear();
            if c == '−' {
                current.push('-');
            }
        }
    }
    found
}

#[test]
fn every_command_of_the_reproduction_page_gives_its_numbers() {
    let page = std::fs::read_to_string(repo().join("docs/reproduction.md")).unwrap();
    let start = page
        .find("### The command behind each number")
        .expect("the section exists");
    let rows: Vec<Vec<String>> = page[start..]
        .lines()
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .skip(2) // header and rule
        .map(cells)
        .collect();
    assert!(rows.len() >= 15, "{} rows", rows.len());
    let bin = Path::new(env!("CARGO_BIN_EXE_snake-cli")).parent().unwrap();
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let has_awk = Command::new("sh")
        .args(["-c", "command -v awk"])
        .output()
        .is_ok_and(|o| o.status.success());
    let mut failures = Vec::new();
    for row in &rows {
        assert_eq!(row.len(), 3, "{row:?}");
        let command = row[1].split('`').nth(1).expect("a command in backticks");
        assert!(command.starts_with("snake-cli run "), "{command}");
        if command.contains("awk") && !has_awk {
            continue;
        }
        let expected = numbers(row[2].split('(').next().unwrap());
        assert!(!expected.is_empty(), "{row:?}");
        let out = Command::new("sh")
            .args(["-c", command])
            .env("PATH", &path)
            .current_dir(repo())
            .output()
            .unwrap();
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        for n in &expected {
            if !out.status.success() || !text.contains(n.as_str()) {
                failures.push(format!(
                    "{}: `{command}` does not give {n}:\n{text}",
                    row[0]
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
