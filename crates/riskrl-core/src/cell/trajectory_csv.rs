//! The waypoint table, from the cell file's rows or from a CSV file.

use std::path::Path;

use super::*;
use crate::error::InputError;
use crate::text::{number, quote};

impl Waypoints {
    /// Fills the table from rows `[time, q1..qn]`, checking widths and times.
    pub(super) fn with_rows(
        mut self,
        rows: &[Vec<f64>],
        key_of: impl Fn(usize) -> String,
    ) -> Result<Waypoints, InputError> {
        if rows.len() < 2 {
            return Err(InputError::new(
                &self.source,
                &self.key,
                format!("at least 2 waypoints are needed, got {}", rows.len()),
            ));
        }
        let width = self.joints.len() + 1;
        for (i, row) in rows.iter().enumerate() {
            if row.len() != width {
                return Err(InputError::new(
                    &self.source,
                    key_of(i),
                    format!("has {} values, expected {width} (time and {} joints)", row.len(), self.joints.len()),
                ));
            }
            if let Some(j) = row.iter().position(|x| !x.is_finite()) {
                return Err(InputError::new(&self.source, key_of(i), format!("value {} is NaN or infinite", j + 1)));
            }
            if i > 0 && row[0] <= rows[i - 1][0] {
                return Err(InputError::new(
                    &self.source,
                    key_of(i),
                    format!("time {} s does not increase after {} s", number(row[0]), number(rows[i - 1][0])),
                ));
            }
            self.times_s.push(row[0]);
            self.q.push(row[1..].to_vec());
        }
        Ok(self)
    }
}

/// The refusal of `rows` ("123 456", "more than 100 000") waypoints over `max`.
pub(super) fn over_waypoint_budget(rows: &str, max: usize) -> String {
    format!("{rows} waypoints is over the budget of {max} (raise `budget.max_waypoints` if you mean it)")
}

/// Longest joint name a CSV header may give: URDF joint names are short words, and a
/// longer "name" is a file that is not a trajectory.
const MAX_JOINT_NAME_CHARS: usize = 200;

/// Reads `time,<joint>,...` rows from a CSV file (comma separated, `#` comments; line
/// ends `\n`, `\r\n` or a lone `\r`), stopping at `max_waypoints` rows.
pub(super) fn read_trajectory_csv(
    csv: &Path,
    joints: &[String],
    cell_path: &Path,
    max_waypoints: usize,
) -> Result<Waypoints, InputError> {
    let text = crate::files::read_capped_text(csv, "trajectory CSV", crate::files::MAX_CSV_BYTES)
        .map_err(|m| InputError::new(cell_path, "trajectory.csv", m))?;
    // Old Mac exports end lines with a lone CR; `lines()` would see a single line.
    let text = if text.contains('\n') { text } else { text.replace('\r', "\n") };
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((header_at, header)) = lines.next() else {
        return Err(InputError::new(csv, "", "the trajectory CSV is empty"));
    };
    let header_key = format!("line {}", header_at + 1);
    let names: Vec<String> = header.split(',').map(|s| s.trim().to_string()).collect();
    if names.first().map(String::as_str) != Some("time") {
        return Err(InputError::new(csv, header_key, "the header must start with `time`, followed by the joint names"));
    }
    if let Some((c, long)) = names.iter().enumerate().find(|(_, n)| n.chars().count() > MAX_JOINT_NAME_CHARS) {
        return Err(InputError::new(
            csv,
            header_key,
            format!("column {} `{}` is too long for a joint name; is this a trajectory CSV?", c + 1, quote(long)),
        ));
    }
    let csv_joints = names[1..].to_vec();
    if !joints.is_empty() && joints != csv_joints.as_slice() {
        return Err(InputError::new(
            cell_path,
            "trajectory.joints",
            format!(
                "the joints ({}) differ from the CSV header ({})",
                quote(&joints.join(", ")),
                quote(&csv_joints.join(", "))
            ),
        ));
    }
    let mut rows = Vec::new();
    let mut line_numbers = Vec::new();
    for (n, line) in lines {
        if rows.len() == max_waypoints {
            let rows = format!("more than {max_waypoints}");
            return Err(InputError::new(cell_path, "trajectory.csv", over_waypoint_budget(&rows, max_waypoints)));
        }
        let mut row = Vec::with_capacity(names.len());
        for (c, field) in line.split(',').enumerate() {
            let x: f64 = field.trim().parse().map_err(|_| {
                InputError::new(
                    csv,
                    format!("line {}", n + 1),
                    format!("column {} `{}` is not a number", c + 1, quote(field.trim())),
                )
            })?;
            row.push(x);
        }
        rows.push(row);
        line_numbers.push(n + 1);
    }
    Waypoints {
        joints: csv_joints,
        times_s: vec![],
        q: vec![],
        source: csv.to_path_buf(),
        key: "trajectory.csv".into(),
    }
    .with_rows(&rows, |i| line_numbers.get(i).map(|n| format!("line {n}")).unwrap_or_default())
}
