//! The cell file's `cost:` section (and `--cost` on the command line): what
//! "cheaper" means for the cell's proposals. `crate::cost` prices a set of measures
//! with these weights.

use serde::{Deserialize, Serialize};

/// Weights of the cost's parts (cell file `cost:`; `--cost` on the command line).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct CostWeights {
    /// Per unit of relative cycle-time increase (1 = +100 %).
    pub cycle_time: f64,
    /// Per unit of the share of the floor not covered by components lost (1 = all of it).
    pub floor: f64,
    /// Per measure.
    pub measure: f64,
    /// Per m³·s of TCP zone volume × active time.
    pub zone_volume_time: f64,
}

impl Default for CostWeights {
    fn default() -> Self {
        CostWeights { cycle_time: 1.0, floor: 1.0, measure: 0.01, zone_volume_time: 1e-4 }
    }
}

/// The largest weight accepted: a million times the cycle time's default already
/// makes the other parts vanish; more is a typo.
pub const MAX_WEIGHT: f64 = 1e6;

impl CostWeights {
    /// The weights with their cell-file keys, in the order they are written.
    pub fn named(&self) -> [(&'static str, f64); 4] {
        [
            ("cycle_time", self.cycle_time),
            ("floor", self.floor),
            ("measure", self.measure),
            ("zone_volume_time", self.zone_volume_time),
        ]
    }

    /// The first weight that is not a finite number in [0, MAX_WEIGHT], with why; all
    /// zero is refused too (every file would cost the same).
    pub fn invalid(&self) -> Option<(&'static str, String)> {
        for (key, w) in self.named() {
            if !(0.0..=MAX_WEIGHT).contains(&w) {
                return Some((key, format!("a cost weight lies in [0, {MAX_WEIGHT}], got {}", crate::text::number(w))));
            }
        }
        if self.named().iter().all(|(_, w)| *w == 0.0) {
            return Some(("cycle_time", "at least one cost weight must be above 0".into()));
        }
        None
    }

    /// These weights with `overrides` set over them.
    ///
    /// # Errors
    /// Weights `invalid` refuses (all zero), with the key and why.
    pub fn overridden(mut self, overrides: &CostOverrides) -> Result<CostWeights, (&'static str, String)> {
        for &(key, value) in &overrides.pairs {
            *self.slot(key) = value;
        }
        match self.invalid() {
            Some(why) => Err(why),
            None => Ok(self),
        }
    }

    fn slot(&mut self, key: &str) -> &mut f64 {
        match key {
            "cycle_time" => &mut self.cycle_time,
            "floor" => &mut self.floor,
            "measure" => &mut self.measure,
            _ => &mut self.zone_volume_time,
        }
    }
}

/// Weights set over a cell file's own (`--cost KEY=VALUE,...`), parsed once: each key
/// a weight's, given once, its value a weight [`CostWeights::invalid`] takes. Whether
/// the weights they make are usable (not all zero) depends on the cell's, so
/// [`CostWeights::overridden`] says that.
#[derive(Debug, Clone, PartialEq)]
pub struct CostOverrides {
    pairs: Vec<(&'static str, f64)>,
    /// As given, for the records of a run.
    text: String,
}

impl CostOverrides {
    /// # Errors
    /// A pair that is not KEY=VALUE, an unknown key, a key given twice, a value that
    /// is not a number in [0, MAX_WEIGHT].
    pub fn parse(text: &str) -> Result<CostOverrides, String> {
        let mut pairs: Vec<(&'static str, f64)> = Vec::new();
        for pair in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let (key, value) =
                pair.split_once('=').ok_or_else(|| format!("`{pair}` is not KEY=VALUE (e.g. cycle_time=1,floor=2)"))?;
            let value: f64 =
                value.trim().parse().map_err(|_| format!("`{}` in `{pair}` is not a number", value.trim()))?;
            let Some((key, _)) = CostWeights::default().named().into_iter().find(|(k, _)| *k == key.trim()) else {
                return Err(format!(
                    "unknown cost weight `{}`; the weights are cycle_time, floor, measure, zone_volume_time",
                    key.trim()
                ));
            };
            // A key given twice would silently take the last value.
            if pairs.iter().any(|(k, _)| *k == key) {
                return Err(format!("`{key}` is given twice; give each weight once"));
            }
            if !(0.0..=MAX_WEIGHT).contains(&value) {
                return Err(format!(
                    "{key}: a cost weight lies in [0, {MAX_WEIGHT}], got {}",
                    crate::text::number(value)
                ));
            }
            pairs.push((key, value));
        }
        if pairs.is_empty() {
            return Err("give at least one KEY=VALUE (e.g. cycle_time=1,floor=2)".into());
        }
        Ok(CostOverrides { pairs, text: text.to_string() })
    }

    /// The overrides as given.
    pub fn text(&self) -> &str {
        &self.text
    }
}
