//! A pass/fail check of a report: what `verify` lists beside the hazards.

use serde::Serialize;

/// One pass/fail check of the report (the check ids are listed in the README).
#[derive(Debug, Clone, Serialize)]
pub struct Check {
    pub id: &'static str,
    pub passed: bool,
    /// False when there is nothing to check (no fence for `barriers_clear_of_robot`):
    /// the check then passes, and reports say "not applicable" rather than "pass".
    pub applicable: bool,
    pub detail: String,
}

impl Check {
    /// A check with something to check.
    pub fn new(id: &'static str, passed: bool, detail: String) -> Check {
        Check { id, passed, applicable: true, detail }
    }

    /// A check with nothing to check: `why` says what is missing.
    pub fn not_applicable(id: &'static str, why: &str) -> Check {
        Check { id, passed: true, applicable: false, detail: why.to_string() }
    }

    /// The result column of the tables: `pass`, `FAIL` or `not applicable`.
    pub fn result(&self) -> &'static str {
        match (self.applicable, self.passed) {
            (false, _) => "not applicable",
            (true, true) => "pass",
            (true, false) => "FAIL",
        }
    }
}
