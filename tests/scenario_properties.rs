//! Property tests: the scenario loader and the `--set` parser never panic,
//! whatever they are fed, and whatever they accept is valid.

use proptest::prelude::*;
use snake_scenario::Scenario;
use snake_scenario::KEYS;

/// Fragments that make plausible-looking and broken scenario text.
fn fragment() -> impl Strategy<Value = String> {
    let keys: Vec<String> = KEYS
        .iter()
        .map(|k| k.split_once('.').unwrap().1.to_string())
        .collect();
    let sections = [
        "robot",
        "friction",
        "gait",
        "controller",
        "solver",
        "simulation",
        "robt",
        "",
    ];
    let values = [
        "5",
        "-1",
        "0",
        "1e308",
        "1e-320",
        "nan",
        "inf",
        "-inf",
        "2.5",
        "\"links\"",
        "\"joints\"",
        "\"pd\"",
        "true",
        "[1, 2]",
        "{ a = 1 }",
        "\"\"",
        "9999999999999999999",
        "0x10",
        "1_000",
    ];
    prop_oneof![
        proptest::sample::select(sections.to_vec()).prop_map(|s| format!("[{s}]\n")),
        (
            proptest::sample::select(keys),
            proptest::sample::select(values.to_vec())
        )
            .prop_map(|(k, v)| format!("{k} = {v}\n")),
        "[ -~\\n]{0,40}".prop_map(|s| s),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn loader_never_panics_and_accepts_only_valid(parts in proptest::collection::vec(fragment(), 0..12)) {
        let text: String = parts.concat();
        if let Ok(s) = Scenario::from_toml_str(&text, "fuzz.toml") {
            prop_assert!(s.validate("again").is_ok());
        }
    }

    #[test]
    fn arbitrary_bytes_never_panic(text in "\\PC{0,200}") {
        let _ = Scenario::from_toml_str(&text, "fuzz.toml");
    }

    #[test]
    fn set_parser_never_panics_and_accepts_only_valid(
        key in proptest::sample::select(KEYS.to_vec()),
        value in prop_oneof![
            "[ -~]{0,20}".prop_map(|s| s),
            any::<f64>().prop_map(|v| format!("{v:e}")),
            any::<i64>().prop_map(|v| v.to_string()),
        ],
        mangle in 0u8..4,
    ) {
        let assignment = match mangle {
            0 => format!("{key}={value}"),
            1 => format!("{key} = {value}"),
            2 => value.clone(),
            _ => format!("{key}{value}"),
        };
        let paper = Scenario::paper();
        if let Ok(s) = paper.with_override_str(&assignment, "--set") {
            prop_assert!(s.validate("again").is_ok());
        }
        if let Ok(s) = paper.with_overrides_str(&[assignment.as_str(), "friction.cn=4"], "--set") {
            prop_assert!(s.validate("again").is_ok());
            prop_assert_eq!(s.friction.cn, 4.0);
        }
    }
}

#[test]
fn deeply_nested_input_is_an_error_not_a_crash() {
    for depth in [100usize, 10_000] {
        let text = format!("x = {}{}", "[".repeat(depth), "]".repeat(depth));
        assert!(Scenario::from_toml_str(&text, "deep.toml").is_err());
        let text = format!("x = {}1{}", "{ a = ".repeat(depth), " }".repeat(depth));
        assert!(Scenario::from_toml_str(&text, "deep.toml").is_err());
    }
}
