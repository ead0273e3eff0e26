//! No heap allocation per CSV row, with or without a column selection
//! (`run --columns`), counted by a global allocator.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use snake_core::record::{ColumnSelection, CsvWriter, GuidanceColumns};
use snake_core::{Scenario, Simulation};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn bump() {
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_in<R>(f: impl FnOnce() -> R) -> (u64, R) {
    let before = ALLOCATIONS.with(Cell::get);
    let r = f();
    (ALLOCATIONS.with(Cell::get) - before, r)
}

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
    }
}
