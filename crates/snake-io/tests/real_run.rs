//! The trajectory table against a real run (the paper scenario, built by
//! `snake-scenario`; an integration test because `snake-scenario` depends
//! on this crate).

use snake_core::Simulation;
use snake_io::record::{estimated_csv_bytes, ColumnSelection, CsvWriter, GuidanceColumns};
use snake_scenario::{FromScenario, Scenario};

/// The size estimate is within 10 % of the paper run's real CSV (and
/// of a selection of it): the warning before a large output is honest.
#[test]
fn the_size_estimate_is_close_to_a_real_csv() {
    let scenario = Scenario::paper();
    let mut sim = Simulation::from_scenario(&scenario.to_valid("paper").unwrap()).unwrap();
    let mut samples = Vec::new();
    sim.run(&scenario.output_times(), None, &mut samples)
        .unwrap();
    assert_eq!(samples.len() as u64, scenario.output_times().len());
    for list in [None, Some("px,py,theta_*,u_*,x_*,y_*")] {
        let columns = match list {
            None => ColumnSelection::all(5, GuidanceColumns::None),
            Some(l) => ColumnSelection::parse(l, 5, GuidanceColumns::None).unwrap(),
        };
        let mut csv = CsvWriter::with_columns(Vec::new(), &columns).unwrap();
        for o in &samples {
            csv.write(o).unwrap();
        }
        let real = csv.finish().unwrap().len() as f64;
        let estimate = estimated_csv_bytes(samples.len() as u64, columns.len()) as f64;
        assert!(
            (estimate / real - 1.0).abs() < 0.1,
            "{list:?}: estimate {estimate}, real {real}"
        );
    }
}
