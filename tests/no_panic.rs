//! No public path panics on a value a user can put in a scenario (issue
//! 17): adversarial values (zero, negative, huge, NaN, infinite, wrong
//! names, links 0, 1 and beyond the limit) written straight into the
//! public fields of a [`Scenario`], bypassing the loader's checks, go
//! through validation and, when accepted, building a model, a simulation
//! and a few steps, under `catch_unwind`. A refusal must name a key.

mod common;

use std::panic::{catch_unwind, AssertUnwindSafe};

use common::Rng;
use snake_core::Simulation;
use snake_scenario::FromScenario;
use snake_scenario::Scenario;
use snake_scenario::KEYS;

/// Values of every type a key can hold, chosen to break things.
fn adversarial(rng: &mut Rng) -> toml::Value {
    use toml::Value::{Array, Boolean, Float, Integer, String as Text};
    let floats = [
        0.0,
        -0.0,
        -1.0,
        1e-320,
        -1e-300,
        1e-12,
        1e300,
        -1e300,
        f64::MAX,
        f64::MIN_POSITIVE,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        0.5,
        3.0,
        1e6,
    ];
    let integers = [
        0,
        1,
        2,
        -1,
        -3,
        3,
        10_000,
        10_001,
        1_000_000,
        i64::MAX,
        i64::MIN,
        i32::MAX as i64 + 1,
    ];
    let names = [
        "",
        "links",
        "joints",
        "pd",
        "external",
        "banded",
        "reduced",
        "auto",
        "stiff",
        "dopri5",
        "rodas5p",
        "viscous",
        "coulomb",
        "viscous_coulomb",
        "none",
        "heading",
        "path",
        "pi",
        "integral",
        "lateral_undulation",
        "x",
        "\u{0}",
    ];
    match rng.unit() {
        u if u < 0.45 => Float(floats[(rng.unit() * floats.len() as f64) as usize]),
        u if u < 0.70 => Integer(integers[(rng.unit() * integers.len() as f64) as usize]),
        u if u < 0.85 => Text(names[(rng.unit() * names.len() as f64) as usize].to_string()),
        u if u < 0.90 => Boolean(rng.unit() < 0.5),
        _ => {
            // A waypoint list: empty, one point, repeated points, NaN.
            let points = (rng.unit() * 4.0) as usize;
            Array(
                (0..points)
                    .map(|_| {
                        Array(vec![
                            Float(floats[(rng.unit() * floats.len() as f64) as usize]),
                            Float(if rng.unit() < 0.5 { 0.0 } else { 1.0 }),
                        ])
                    })
                    .collect(),
            )
        }
    }
}

/// `scenario` with `key` set to `value` in its public fields, without
/// validation; `None` if the value does not have the field's type.
fn with_raw(scenario: &Scenario, key: &str, value: toml::Value) -> Option<Scenario> {
    let mut table = toml::Table::try_from(scenario).unwrap();
    let (section, field) = key.split_once('.').unwrap();
    table
        .get_mut(section)?
        .as_table_mut()?
        .insert(field.to_string(), value);
    table.try_into().ok()
}

/// Validates `scenario` and, if it is accepted, builds its model and
/// simulation and takes a few steps; every failure is an `Err` naming a key
/// (for a refusal) or the solver's reason, never a panic.
fn exercise(scenario: &Scenario) -> Result<(), String> {
    let valid = scenario.to_valid("fuzz").map_err(|e| {
        let text = e.to_string();
        assert!(
            KEYS.iter().any(|k| text.contains(k)),
            "a refusal names a key: {text}"
        );
        text
    })?;
    let mut sim = Simulation::from_scenario(&valid).map_err(|e| e.to_string())?;
    if valid.links() <= 40 {
        // A few bounded steps: accepted values must give a working run (or
        // a solver error), not a panic.
        let _ = sim.advance_to_within(valid.simulation.duration.min(0.5), 20);
        let _ = sim.observe();
    }
    let _ = valid.metrics_window();
    let _ = valid.output_times();
    Ok(())
}

fn no_panic(scenario: &Scenario, what: &str) -> Result<(), String> {
    catch_unwind(AssertUnwindSafe(|| exercise(scenario)))
        .unwrap_or_else(|_| panic!("panicked on {what}: {scenario:?}"))
}

#[test]
fn every_key_alone_with_adversarial_values_never_panics_and_refusals_name_it() {
    let paper = Scenario::paper();
    let mut rng = Rng::new(17);
    let (mut refused, mut accepted) = (0, 0);
    let mut other_key = Vec::new();
    for key in KEYS {
        for _ in 0..40 {
            let value = adversarial(&mut rng);
            let Some(s) = with_raw(&paper, key, value.clone()) else {
                continue;
            };
            match no_panic(&s, &format!("{key} = {value}")) {
                Ok(()) => accepted += 1,
                Err(e) if e.starts_with("fuzz") => {
                    refused += 1;
                    if !e.contains(key) {
                        other_key.push(format!("{key} = {value}: {e}"));
                    }
                }
                Err(_solver) => accepted += 1,
            }
        }
    }
    // One bad key: the refusal names that key.
    assert!(other_key.is_empty(), "{}", other_key.join("\n"));
    // The generator reaches both sides.
    assert!(refused > 200, "refused {refused}");
    assert!(accepted > 100, "accepted {accepted}");
}

#[test]
fn many_keys_at_once_never_panic() {
    let paper = Scenario::paper();
    let mut rng = Rng::new(2026);
    let mut tried = 0;
    for _ in 0..600 {
        let mut s = paper.clone();
        for _ in 0..1 + (rng.unit() * 5.0) as usize {
            let key = KEYS[(rng.unit() * KEYS.len() as f64) as usize];
            if let Some(next) = with_raw(&s, key, adversarial(&mut rng)) {
                s = next;
            }
        }
        let _ = no_panic(&s, "several keys");
        tried += 1;
    }
    assert_eq!(tried, 600);
}

#[test]
fn link_counts_out_of_range_are_refused_by_name() {
    for links in [i64::MIN, -3, -1, 0, 1, 10_001, i64::MAX] {
        let mut s = Scenario::paper();
        s.robot.links = links;
        let e = no_panic(&s, "links").unwrap_err();
        assert!(
            e.contains("robot.links") && e.contains(&links.to_string()),
            "{e}"
        );
    }
    for links in [2, 10_000] {
        let mut s = Scenario::paper();
        s.robot.links = links;
        s.solver.dynamics = snake_scenario::DynamicsName::Banded;
        s.simulation.output_interval = 1.0; // within the output limit
        let valid = s.into_valid("test").unwrap();
        assert_eq!(valid.links(), links as usize);
        assert_eq!(valid.build_model().links(), links as usize);
    }
}

#[test]
fn a_zero_or_non_finite_duration_is_refused_not_a_nan_metric() {
    for duration in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let mut s = Scenario::paper();
        s.simulation.duration = duration;
        let e = s.to_valid("test").unwrap_err().to_string();
        assert!(e.contains("simulation.duration"), "{e}");
    }
}

#[test]
fn external_torques_of_the_wrong_length_are_an_error_not_a_panic() {
    let s = Scenario::paper()
        .with_override_str("controller.kind=external", "test")
        .unwrap()
        .into_valid("test")
        .unwrap();
    let mut sim = Simulation::from_scenario(&s).unwrap();
    for wrong in [&[][..], &[1.0; 3][..], &[1.0; 5][..]] {
        let e = sim.set_external_torques(wrong).unwrap_err();
        assert_eq!((e.expected, e.found), (4, wrong.len()));
        assert_eq!(sim.model().external_torques(), &[0.0; 4], "unchanged");
    }
    sim.set_external_torques(&[0.1, 0.2, 0.3, 0.4]).unwrap();
    assert_eq!(sim.model().external_torques(), &[0.1, 0.2, 0.3, 0.4]);
}
