//! Holding a line across a hill (`configs/hill_traverse.toml`): the
//! joint-form snake follows the x axis across a 3° slope whose downhill
//! points to +y, on viscous + Coulomb ground (μt 0.1, μn 0.5), lookahead
//! 1.4 m, 120 s. Plain LOS leaves a steady cross-track bias downhill;
//! integral LOS removes it.
//!
//! The reference numbers come from an independent implementation of the
//! model (means and standard deviations of e over the last 40 s): LOS
//! e ≈ +0.19 m (std 0.03), ILOS with σ = 0.2 e ≈ −0.04 m (std 0.08, a slow
//! oscillation). They are not this code's output: the tolerances below are
//! what two implementations of the same equations, integrated at different
//! tolerances, may differ by.

mod common;

use common::samples_of as samples;
use snake_core::Observation;
use snake_scenario::Scenario;

fn hill() -> Scenario {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/hill_traverse.toml");
    let text = std::fs::read_to_string(path).unwrap();
    Scenario::from_toml_str(&text, path).unwrap()
}

/// Mean and (population) standard deviation of `f` over the samples of
/// the last 40 s.
fn last_40_s(obs: &[Observation], f: impl Fn(&Observation) -> f64) -> (f64, f64) {
    let end = obs.last().unwrap().t;
    let v: Vec<f64> = obs.iter().filter(|o| o.t >= end - 40.0).map(f).collect();
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n;
    (mean, var.sqrt())
}

fn cross_track(o: &Observation) -> f64 {
    o.guidance.unwrap().cross_track_error
}

fn with(s: &Scenario, sets: &[&str]) -> Scenario {
    s.with_overrides_str(sets, "test").unwrap()
}

#[test]
fn los_leaves_a_downhill_bias_that_ilos_removes() {
    let base = hill();
    assert_eq!(base.simulation.duration, 120.0);
    let los = samples(&base);
    let ilos_scenario = with(&base, &["guidance.kind=\"integral_path\""]);
    assert_eq!(ilos_scenario.guidance.integral_gain, 0.2);
    let ilos = samples(&ilos_scenario);

    let (e_los, sd_los) = last_40_s(&los, cross_track);
    let (e_ilos, sd_ilos) = last_40_s(&ilos, cross_track);
    // LOS: a steady bias to the left of the path (+y), which is downhill.
    assert!(
        (0.1..0.3).contains(&e_los),
        "LOS bias {e_los} m (downhill is +y: expected +0.1 to +0.3)"
    );
    assert!(sd_los < 0.05, "LOS is steady: std {sd_los}");
    // ILOS removes it: at least 3× smaller.
    assert!(
        e_ilos.abs() * 3.0 <= e_los,
        "ILOS {e_ilos} m vs LOS {e_los} m"
    );
    // The independent implementation's numbers.
    assert!((e_los - 0.19).abs() < 0.02, "LOS {e_los} vs +0.19 m");
    assert!((sd_los - 0.03).abs() < 0.01, "LOS std {sd_los} vs 0.03 m");
    assert!((e_ilos + 0.04).abs() < 0.03, "ILOS {e_ilos} vs −0.04 m");
    assert!(
        (sd_ilos - 0.08).abs() < 0.02,
        "ILOS std {sd_ilos} vs 0.08 m"
    );

    // ILOS holds the line by aiming off it as LOS does at its bias: the
    // same side force needs the same mean aim e + σ y_int ≈ e_LOS.
    let (aim, _) = last_40_s(&ilos, |o| cross_track(o) + 0.2 * o.integral_state.unwrap());
    assert!((aim - e_los).abs() < 0.05, "aim {aim} vs LOS bias {e_los}");
    // The integral state holding against the downhill (+y) pull is
    // positive on average (it swings slowly, about 0.1 to 1.8 m).
    let (y_int, _) = last_40_s(&ilos, |o| o.integral_state.unwrap());
    assert!(y_int > 0.5, "mean y_int {y_int}");
    assert!(los.iter().all(|o| o.integral_state.is_none()));
}

/// The bias is gravity's: on level ground (same ground, same path) both
/// laws hold the line to a centimetre on average (the CM still swings
/// about 3 cm with the gait); and turning the slope round
/// (downhill to −y) mirrors the LOS bias.
#[test]
fn the_bias_follows_the_slope() {
    let base = hill();
    for kind in ["\"path\"", "\"integral_path\""] {
        let flat = with(
            &base,
            &[&format!("guidance.kind={kind}"), "terrain.slope_deg=0"],
        );
        let (e, sd) = last_40_s(&samples(&flat), cross_track);
        assert!(
            e.abs() < 0.01 && sd < 0.04,
            "{kind} on level ground: {e} ± {sd}"
        );
    }
    let mirrored = with(&base, &["terrain.downhill_deg=-90"]);
    let (e_up, _) = last_40_s(&samples(&mirrored), cross_track);
    let (e_down, _) = last_40_s(&samples(&base), cross_track);
    // The gait is not mirror-symmetric (its phase), so only roughly.
    assert!(
        e_up < -0.1 && (e_up + e_down).abs() < 0.05,
        "downhill −y: {e_up}, +y: {e_down}"
    );
}
