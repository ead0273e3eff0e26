//! No heap allocation per CSV row, with or without a column selection
//! (`run --columns`), counted by a global allocator.

use snake_core::Simulation;
use snake_io::record::{ColumnSelection, CsvFormatter, CsvText, CsvWriter, GuidanceColumns};
use snake_scenario::Scenario;

// The workspace's one counting allocator (see its module docs).
#[path = "../../../tests/common/alloc.rs"]
mod alloc;
use alloc::allocations_in;
use snake_scenario::FromScenario;

#[global_allocator]
static GLOBAL: alloc::Counting = alloc::Counting;

#[test]
fn rows_are_written_without_allocating() {
    // The counter can fail: one Vec is one allocation.
    let (count, v) = allocations_in(|| std::hint::black_box(Vec::<u8>::with_capacity(1)));
    assert_eq!(count, 1);
    drop(v);

    let mut scenario = Scenario::paper();
    scenario.simulation.duration = 2.0;
    let mut sim = Simulation::from_scenario(&scenario.to_valid("paper").unwrap()).unwrap();
    let mut samples = Vec::new();
    sim.run(&scenario.output_times(), None, &mut samples)
        .unwrap();
    for columns in [
        ColumnSelection::all(5, GuidanceColumns::None),
        ColumnSelection::parse("vt,t,theta_*,power", 5, GuidanceColumns::None).unwrap(),
    ] {
        let mut csv = CsvWriter::with_columns(std::io::sink(), &columns).unwrap();
        // The first row may size what is reused; the rest must not allocate.
        csv.write(&samples[0]).unwrap();
        let (count, ()) = allocations_in(|| {
            for o in &samples[1..] {
                csv.write(o).unwrap();
            }
        });
        assert_eq!(count, 0, "{:?}", columns.names());
        // The formatting workers' path: rows into one text, cleared
        // batch after batch, grown only by the first batch.
        let mut formatter = CsvFormatter::new(&columns);
        let mut text = CsvText::default();
        for o in &samples[..50] {
            formatter.append(o, &mut text).unwrap();
        }
        let (count, ()) = allocations_in(|| {
            for batch in samples.chunks(50) {
                text.clear();
                for o in batch {
                    formatter.append(o, &mut text).unwrap();
                }
            }
        });
        assert_eq!(count, 0, "{:?}", columns.names());
    }
}
