//! The trajectory table of a scenario: which columns its CSV has. One
//! place for every writer of a whole trajectory (`snake-cli run`, a
//! sweep's `--keep`, Python's `Result`), so that they all write the same
//! table for the same scenario.

use snake_io::record::{ColumnError, ColumnSelection};
use snake_scenario::Scenario;

/// The columns of `scenario`'s trajectory CSV: all of them (`list` None)
/// or those of a `--columns` list (`t,px,theta_*`), in the table of that
/// scenario: the guidance columns after `power` when it has guidance, then
/// `contact_fn_1 … contact_fn_n` with obstacles or walls, then
/// `stop_torque_1 … stop_torque_(n-1)` with `[joints]` stops (selected
/// for the whole table; with a list, only the table grows by them).
pub fn trajectory_columns(
    scenario: &Scenario,
    list: Option<&str>,
) -> Result<ColumnSelection, ColumnError> {
    let links = scenario.robot.links as usize;
    let guidance = scenario.guidance_columns();
    let mut selection = match list {
        None => ColumnSelection::all(links, guidance),
        Some(list) => ColumnSelection::parse(list, links, guidance)?,
    };
    if scenario.has_contacts() {
        selection = selection.with_contact_columns(links, list.is_none());
    }
    if scenario.joints.max_angle_deg.is_some() {
        selection = selection.with_stop_columns(links, list.is_none());
    }
    Ok(selection)
}
