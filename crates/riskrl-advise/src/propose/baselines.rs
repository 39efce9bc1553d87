//! The sets a proposal is costed beside: the engineer's own file and the whole-grid
//! zone.

use super::*;

/// The engineer's file when `--against` names none: `measures.yaml` beside a cell
/// file named `cell.yaml` (a folder per workstation; in a folder of many cell files
/// one measures file could not be each one's).
pub fn engineer_file_beside(cell: &Path) -> Option<PathBuf> {
    beside_cell_yaml(cell, ENGINEER_FILE).filter(|f| f.is_file())
}

/// The path of the file `name` beside the cell file `cell` when that is a `cell.yaml`
/// (a folder per workstation), whether or not the file is there.
pub fn beside_cell_yaml(cell: &Path, name: &str) -> Option<PathBuf> {
    (cell.file_name()? == "cell.yaml").then(|| cell.parent().unwrap_or(Path::new(".")).join(name))
}

/// The name of the engineer's measures file beside a cell.
pub const ENGINEER_FILE: &str = "measures.yaml";

/// The whole-grid zone: one TCP zone over the grid up to the zone height, active all
/// cycle — the one-line answer every proposal is compared with.
pub fn whole_grid_zone(cell: &Cell) -> Vec<Measure> {
    let r = cell.grid.rect();
    file_form(
        &[Measure::TcpZone(TcpZone {
            min_m: [r.min[0], r.min[1], 0.0],
            max_m: [r.max[0], r.max[1], ZONE_MAX_HEIGHT_M],
            active_s: None,
            speed_limit_mps: None,
        })],
        cell,
    )
}
