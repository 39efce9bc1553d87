//! The ISO/TS 15066 body model: twelve body regions, their biomechanical limits
//! and riskrl's geometric model of where each region is on a standing person.
//!
//! Sources (the figures and their origins are listed in `docs/risk-model.md` §2):
//! - quasi-static force `F_s` and pressure `p_s`: ISO/TS 15066:2016 Table A.2 (§1.1), the
//!   smallest value over the region's body locations, force and pressure taken separately;
//! - transient factor: Table A.2 gives transient limits as 2 × the quasi-static ones and none
//!   for skull/forehead and face, where Annex A.3.2 says contact is not permissible (§1.0, §1.1);
//! - spring constant `k` and effective mass `m_H`: Table A.3 (§1.2), 75 kg adult;
//! - crushing gap: ISO 13854:2017 minimum gaps (Table 1), mapped to regions as docs/risk-model.md §5 does;
//! - height bands and reaches: riskrl's own model (docs/risk-model.md §2), not values of a standard.
//!
//! ISO standards are copyrighted: these values are as reproduced by public secondary sources
//! and must be checked against a licensed copy of the standard. Every value can be overridden
//! per region from the cell file ([`RegionOverride`]).

use serde::{Deserialize, Deserializer, Serialize};
use std::fmt;

/// Stature, in metres, for which the height bands below are given (docs/risk-model.md §2).
pub const REFERENCE_STATURE_M: f64 = 1.75;

/// One of the twelve body-model regions of ISO/TS 15066 Table A.3.
///
/// The serde names (`skull`, `upper_arm`, ...) are the ids used in cell files, flags and JSON.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BodyRegion {
    /// Skull and forehead.
    Skull,
    /// Face.
    Face,
    /// Neck.
    Neck,
    /// Back and shoulders.
    Back,
    /// Chest.
    Chest,
    /// Abdomen.
    Abdomen,
    /// Pelvis.
    Pelvis,
    /// Upper arms and elbow joints.
    UpperArm,
    /// Lower arms and wrist joints.
    LowerArm,
    /// Hands and fingers.
    Hand,
    /// Thighs and knees.
    Thigh,
    /// Lower legs.
    LowerLeg,
}

impl BodyRegion {
    /// All regions, head to foot, in the order of Table A.3 (and of every table riskrl prints).
    pub const ALL: [BodyRegion; 12] = [
        BodyRegion::Skull,
        BodyRegion::Face,
        BodyRegion::Neck,
        BodyRegion::Back,
        BodyRegion::Chest,
        BodyRegion::Abdomen,
        BodyRegion::Pelvis,
        BodyRegion::UpperArm,
        BodyRegion::LowerArm,
        BodyRegion::Hand,
        BodyRegion::Thigh,
        BodyRegion::LowerLeg,
    ];

    /// The id used in files, flags and JSON (the same string serde uses).
    pub fn id(self) -> &'static str {
        match self {
            BodyRegion::Skull => "skull",
            BodyRegion::Face => "face",
            BodyRegion::Neck => "neck",
            BodyRegion::Back => "back",
            BodyRegion::Chest => "chest",
            BodyRegion::Abdomen => "abdomen",
            BodyRegion::Pelvis => "pelvis",
            BodyRegion::UpperArm => "upper_arm",
            BodyRegion::LowerArm => "lower_arm",
            BodyRegion::Hand => "hand",
            BodyRegion::Thigh => "thigh",
            BodyRegion::LowerLeg => "lower_leg",
        }
    }

    /// The region with this id, or `None` for an unknown id (ids are case-sensitive).
    pub fn from_id(id: &str) -> Option<Self> {
        BodyRegion::ALL.into_iter().find(|region| region.id() == id)
    }

    /// The region's name as ISO/TS 15066 Table A.3 writes it, for reports.
    pub fn label(self) -> &'static str {
        match self {
            BodyRegion::Skull => "Skull and forehead",
            BodyRegion::Face => "Face",
            BodyRegion::Neck => "Neck",
            BodyRegion::Back => "Back and shoulders",
            BodyRegion::Chest => "Chest",
            BodyRegion::Abdomen => "Abdomen",
            BodyRegion::Pelvis => "Pelvis",
            BodyRegion::UpperArm => "Upper arms and elbow joints",
            BodyRegion::LowerArm => "Lower arms and wrist joints",
            BodyRegion::Hand => "Hands and fingers",
            BodyRegion::Thigh => "Thighs and knees",
            BodyRegion::LowerLeg => "Lower legs",
        }
    }

    /// Position in [`BodyRegion::ALL`], for per-region arrays.
    /// Skull/forehead and face: no contact with them is permitted at any speed
    /// (docs/risk-model.md §6, ISO/TS 15066 A.3.2), whatever the body model's limits say.
    pub fn contact_permitted(self) -> bool {
        !matches!(self, BodyRegion::Skull | BodyRegion::Face)
    }

    pub fn index(self) -> usize {
        // Declaration order is the order of ALL (a test pins this).
        self as usize
    }
}

impl fmt::Display for BodyRegion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.id())
    }
}

/// Limits and geometry of one body region.
///
/// Values are created only by [`BodyModel::iso_ts_15066`] and [`BodyModel::with_override`],
/// which checks them, so every instance holds finite, positive values and a proper band.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RegionLimits {
    region: BodyRegion,
    quasi_static_force_n: f64,
    quasi_static_pressure_n_per_cm2: f64,
    transient_factor: Option<f64>,
    spring_constant_n_per_mm: f64,
    effective_mass_kg: f64,
    band_low_m: f64,
    band_high_m: f64,
    reach_m: f64,
    crushing_gap_m: f64,
}

impl RegionLimits {
    /// The region these limits belong to.
    pub fn region(&self) -> BodyRegion {
        self.region
    }

    /// Quasi-static (clamping) force limit `F_s`, in N.
    pub fn quasi_static_force_n(&self) -> f64 {
        self.quasi_static_force_n
    }

    /// Quasi-static (clamping) pressure limit `p_s`, in N/cm².
    pub fn quasi_static_pressure_n_per_cm2(&self) -> f64 {
        self.quasi_static_pressure_n_per_cm2
    }

    /// Transient limits as a multiple of the quasi-static ones; `None` where transient
    /// contact is not permissible at all (skull/forehead and face, ISO/TS 15066 A.3.2).
    pub fn transient_factor(&self) -> Option<f64> {
        self.transient_factor
    }

    /// Transient force limit `F_T = factor · F_s`, in N; `None` where not permissible.
    pub fn transient_force_n(&self) -> Option<f64> {
        self.transient_factor.map(|factor| factor * self.quasi_static_force_n)
    }

    /// Transient pressure limit `p_T = factor · p_s`, in N/cm²; `None` where not permissible.
    pub fn transient_pressure_n_per_cm2(&self) -> Option<f64> {
        self.transient_factor.map(|factor| factor * self.quasi_static_pressure_n_per_cm2)
    }

    /// Effective spring constant `k` of the region, in N/mm as Table A.3 gives it
    /// (multiply by 1000 for N/m).
    pub fn spring_constant_n_per_mm(&self) -> f64 {
        self.spring_constant_n_per_mm
    }

    /// Effective mass `m_H` of the region, in kg.
    pub fn effective_mass_kg(&self) -> f64 {
        self.effective_mass_kg
    }

    /// Lower edge of the region's height band for a person of [`REFERENCE_STATURE_M`], in m.
    pub fn band_low_m(&self) -> f64 {
        self.band_low_m
    }

    /// Upper edge of the region's height band for a person of [`REFERENCE_STATURE_M`], in m.
    pub fn band_high_m(&self) -> f64 {
        self.band_high_m
    }

    /// The height band `(low, high)`, in m above the floor, for a person of `stature_m`:
    /// both edges scale with `stature_m / 1.75` (docs/risk-model.md §2). The caller checks that the
    /// stature is a positive, finite number (the cell file's validation does).
    pub fn band_at_stature(&self, stature_m: f64) -> (f64, f64) {
        let scale = stature_m / REFERENCE_STATURE_M;
        (self.band_low_m * scale, self.band_high_m * scale)
    }

    /// Horizontal reach of the region from the person's floor position, in m. It does not
    /// scale with stature (docs/risk-model.md §2).
    pub fn reach_m(&self) -> f64 {
        self.reach_m
    }

    /// ISO 13854 minimum gap that avoids crushing this region, in m: a fixed surface closer
    /// than this (plus the robot's stopping travel) makes a contact quasi-static (docs/risk-model.md §5).
    pub fn crushing_gap_m(&self) -> f64 {
        self.crushing_gap_m
    }

    /// Checks the invariants every instance must hold; names the first offending field.
    fn validate(&self) -> Result<(), BodyModelError> {
        let positive = [
            ("quasi_static_force_n", self.quasi_static_force_n),
            ("quasi_static_pressure_n_per_cm2", self.quasi_static_pressure_n_per_cm2),
            ("spring_constant_n_per_mm", self.spring_constant_n_per_mm),
            ("effective_mass_kg", self.effective_mass_kg),
            ("band_high_m", self.band_high_m),
            ("reach_m", self.reach_m),
            ("crushing_gap_m", self.crushing_gap_m),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(self.error(field, value, "a finite number greater than 0"));
            }
        }
        if let Some(factor) = self.transient_factor
            && !(factor.is_finite() && factor > 0.0)
        {
            return Err(self.error(
                "transient_factor",
                factor,
                "a finite number greater than 0, or null where transient contact is not permissible",
            ));
        }
        if !(self.band_low_m.is_finite() && self.band_low_m >= 0.0) {
            return Err(self.error("band_low_m", self.band_low_m, "a finite number of at least 0"));
        }
        if self.band_low_m >= self.band_high_m {
            return Err(self.error("band_low_m", self.band_low_m, "below band_high_m, the top of the height band"));
        }
        Ok(())
    }

    fn error(&self, field: &'static str, value: f64, requirement: &'static str) -> BodyModelError {
        BodyModelError { region: self.region, field, value, requirement }
    }
}

/// The default ISO/TS 15066 table, in the order of [`BodyRegion::ALL`].
///
/// Row numbers "A.2 #n" are those of the 29-location Table A.2 of ISO/TS 15066:2016 Annex A; the
/// region value is the minimum over its rows (docs/risk-model.md §2). Bands are for H = 1.75 m.
const ISO_TS_15066: [RegionLimits; 12] = [
    RegionLimits {
        region: BodyRegion::Skull,
        // A.2 #1 middle of forehead 130 N, #2 temple 130 N → 130 N.
        quasi_static_force_n: 130.0,
        // A.2 #1 forehead 130, #2 temple 110 N/cm² → 110 N/cm².
        quasi_static_pressure_n_per_cm2: 110.0,
        // A.2 gives no transient value; A.3.2: contact with skull/forehead not permissible.
        transient_factor: None,
        // A.3 "Skull and forehead": k 150 N/mm, m_H 4.4 kg.
        spring_constant_n_per_mm: 150.0,
        effective_mass_kg: 4.4,
        // docs/risk-model.md §2 model: skull 1.6–1.8 m; trunk/head/legs reach 0.15 m.
        band_low_m: 1.6,
        band_high_m: 1.8,
        reach_m: 0.15,
        // ISO 13854 head (worst position) 300 mm (ISO 13854:2017 Table 1; docs/risk-model.md §5).
        crushing_gap_m: 0.3,
    },
    RegionLimits {
        region: BodyRegion::Face,
        // A.2 #3 masticatory muscle 65 N (the only face location).
        quasi_static_force_n: 65.0,
        // A.2 #3 masticatory muscle 110 N/cm².
        quasi_static_pressure_n_per_cm2: 110.0,
        // A.2 gives no transient value; A.3.2: contact with the face not permissible.
        transient_factor: None,
        // A.3 "Face": k 75 N/mm, m_H 4.4 kg.
        spring_constant_n_per_mm: 75.0,
        effective_mass_kg: 4.4,
        // docs/risk-model.md §2 model: face 1.55–1.7 m; reach 0.15 m.
        band_low_m: 1.55,
        band_high_m: 1.7,
        reach_m: 0.15,
        // ISO 13854 head 300 mm.
        crushing_gap_m: 0.3,
    },
    RegionLimits {
        region: BodyRegion::Neck,
        // A.2 #4 neck muscle 150 N, #5 seventh neck muscle 150 N → 150 N.
        quasi_static_force_n: 150.0,
        // A.2 #4 140, #5 210 N/cm² → 140 N/cm².
        quasi_static_pressure_n_per_cm2: 140.0,
        // A.2 #4–5 transient multiplier 2.
        transient_factor: Some(2.0),
        // A.3 "Neck": k 50 N/mm, m_H 1.2 kg.
        spring_constant_n_per_mm: 50.0,
        effective_mass_kg: 1.2,
        // docs/risk-model.md §2 model: neck 1.45–1.55 m; reach 0.15 m.
        band_low_m: 1.45,
        band_high_m: 1.55,
        reach_m: 0.15,
        // ISO 13854 head 300 mm (docs/risk-model.md §5 groups the neck with the head).
        crushing_gap_m: 0.3,
    },
    RegionLimits {
        region: BodyRegion::Back,
        // A.2 #6 shoulder joint 210 N, #7 fifth lumbar vertebra 210 N → 210 N.
        quasi_static_force_n: 210.0,
        // A.2 #6 160, #7 210 N/cm² → 160 N/cm².
        quasi_static_pressure_n_per_cm2: 160.0,
        // A.2 #6–7 transient multiplier 2.
        transient_factor: Some(2.0),
        // A.3 "Back and shoulders": k 35 N/mm, m_H 40 kg.
        spring_constant_n_per_mm: 35.0,
        effective_mass_kg: 40.0,
        // docs/risk-model.md §2 model: back/shoulders 1.2–1.5 m; reach 0.15 m.
        band_low_m: 1.2,
        band_high_m: 1.5,
        reach_m: 0.15,
        // ISO 13854 body 500 mm.
        crushing_gap_m: 0.5,
    },
    RegionLimits {
        region: BodyRegion::Chest,
        // A.2 #8 sternum 140 N, #9 pectoral muscle 140 N → 140 N.
        quasi_static_force_n: 140.0,
        // A.2 #8 120, #9 170 N/cm² → 120 N/cm².
        quasi_static_pressure_n_per_cm2: 120.0,
        // A.2 #8–9 transient multiplier 2.
        transient_factor: Some(2.0),
        // A.3 "Chest": k 25 N/mm, m_H 40 kg.
        spring_constant_n_per_mm: 25.0,
        effective_mass_kg: 40.0,
        // docs/risk-model.md §2 model: chest 1.1–1.4 m; reach 0.15 m.
        band_low_m: 1.1,
        band_high_m: 1.4,
        reach_m: 0.15,
        // ISO 13854 body 500 mm.
        crushing_gap_m: 0.5,
    },
    RegionLimits {
        region: BodyRegion::Abdomen,
        // A.2 #10 abdominal muscle 110 N (the only abdomen location).
        quasi_static_force_n: 110.0,
        // A.2 #10 abdominal muscle 140 N/cm².
        quasi_static_pressure_n_per_cm2: 140.0,
        // A.2 #10 transient multiplier 2.
        transient_factor: Some(2.0),
        // A.3 "Abdomen": k 10 N/mm, m_H 40 kg.
        spring_constant_n_per_mm: 10.0,
        effective_mass_kg: 40.0,
        // docs/risk-model.md §2 model: abdomen 0.95–1.15 m; reach 0.15 m.
        band_low_m: 0.95,
        band_high_m: 1.15,
        reach_m: 0.15,
        // ISO 13854 body 500 mm.
        crushing_gap_m: 0.5,
    },
    RegionLimits {
        region: BodyRegion::Pelvis,
        // A.2 #11 pelvic bone 180 N (the only pelvis location).
        quasi_static_force_n: 180.0,
        // A.2 #11 pelvic bone 210 N/cm².
        quasi_static_pressure_n_per_cm2: 210.0,
        // A.2 #11 transient multiplier 2.
        transient_factor: Some(2.0),
        // A.3 "Pelvis": k 25 N/mm, m_H 40 kg.
        spring_constant_n_per_mm: 25.0,
        effective_mass_kg: 40.0,
        // docs/risk-model.md §2 model: pelvis 0.85–1.0 m; reach 0.15 m.
        band_low_m: 0.85,
        band_high_m: 1.0,
        reach_m: 0.15,
        // ISO 13854 body 500 mm.
        crushing_gap_m: 0.5,
    },
    RegionLimits {
        region: BodyRegion::UpperArm,
        // A.2 #12 deltoid muscle 150 N, #13 humerus 150 N → 150 N.
        quasi_static_force_n: 150.0,
        // A.2 #12 190, #13 220 N/cm² → 190 N/cm².
        quasi_static_pressure_n_per_cm2: 190.0,
        // A.2 #12–13 transient multiplier 2.
        transient_factor: Some(2.0),
        // A.3 "Upper arms and elbow joints": k 30 N/mm, m_H 3 kg.
        spring_constant_n_per_mm: 30.0,
        effective_mass_kg: 3.0,
        // docs/risk-model.md §2 model: upper arm 1.0–1.5 m, reach 0.3 m.
        band_low_m: 1.0,
        band_high_m: 1.5,
        reach_m: 0.3,
        // ISO 13854 arm 120 mm.
        crushing_gap_m: 0.12,
    },
    RegionLimits {
        region: BodyRegion::LowerArm,
        // A.2 #14 radial bone, #15 forearm muscle, #16 arm nerve: all 160 N → 160 N.
        quasi_static_force_n: 160.0,
        // A.2 #14 190, #15 180, #16 180 N/cm² → 180 N/cm².
        quasi_static_pressure_n_per_cm2: 180.0,
        // A.2 #14–16 transient multiplier 2.
        transient_factor: Some(2.0),
        // A.3 "Lower arms and wrist joints": k 40 N/mm, m_H 2 kg.
        spring_constant_n_per_mm: 40.0,
        effective_mass_kg: 2.0,
        // docs/risk-model.md §2 model: lower arm 0.8–1.4 m, reach 0.55 m.
        band_low_m: 0.8,
        band_high_m: 1.4,
        reach_m: 0.55,
        // ISO 13854 arm 120 mm.
        crushing_gap_m: 0.12,
    },
    RegionLimits {
        region: BodyRegion::Hand,
        // A.2 #17–25 (finger pads, end joints, thenar, palms, backs of the hand): all 140 N.
        quasi_static_force_n: 140.0,
        // A.2 #17–25 min: #25 back of the hand ND 190 N/cm² (others 200–300).
        quasi_static_pressure_n_per_cm2: 190.0,
        // A.2 #17–25 transient multiplier 2 (280 N / 140 N, cross-checked in §1.1 notes).
        transient_factor: Some(2.0),
        // A.3 "Hands and fingers": k 75 N/mm, m_H 0.6 kg.
        spring_constant_n_per_mm: 75.0,
        effective_mass_kg: 0.6,
        // docs/risk-model.md §2 model: hand 0.6–1.9 m, reach 0.85 m.
        band_low_m: 0.6,
        band_high_m: 1.9,
        reach_m: 0.85,
        // ISO 13854 hand/wrist/fist 100 mm (finger 25 mm is not a separate region here;
        // the larger hand gap classifies more contacts as clamping, the conservative side).
        crushing_gap_m: 0.1,
    },
    RegionLimits {
        region: BodyRegion::Thigh,
        // A.2 #26 thigh muscle 220 N, #27 kneecap 220 N → 220 N.
        quasi_static_force_n: 220.0,
        // A.2 #26 250, #27 220 N/cm² → 220 N/cm².
        quasi_static_pressure_n_per_cm2: 220.0,
        // A.2 #26–27 transient multiplier 2.
        transient_factor: Some(2.0),
        // A.3 "Thighs and knees": k 50 N/mm, m_H 75 kg.
        spring_constant_n_per_mm: 50.0,
        effective_mass_kg: 75.0,
        // docs/risk-model.md §2 model: thighs 0.45–0.9 m; reach 0.15 m.
        band_low_m: 0.45,
        band_high_m: 0.9,
        reach_m: 0.15,
        // ISO 13854 leg 180 mm.
        crushing_gap_m: 0.18,
    },
    RegionLimits {
        region: BodyRegion::LowerLeg,
        // A.2 #28 middle of shin 130 N, #29 calf muscle 130 N → 130 N.
        quasi_static_force_n: 130.0,
        // A.2 #28 220, #29 210 N/cm² → 210 N/cm².
        quasi_static_pressure_n_per_cm2: 210.0,
        // A.2 #28–29 transient multiplier 2.
        transient_factor: Some(2.0),
        // A.3 "Lower legs": k 60 N/mm, m_H 75 kg.
        spring_constant_n_per_mm: 60.0,
        effective_mass_kg: 75.0,
        // docs/risk-model.md §2 model: "legs" 0–0.5 m; reach 0.15 m.
        band_low_m: 0.0,
        band_high_m: 0.5,
        reach_m: 0.15,
        // ISO 13854 leg 180 mm.
        crushing_gap_m: 0.18,
    },
];

/// The body model: limits and geometry of all twelve regions.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyModel {
    regions: [RegionLimits; 12],
}

impl BodyModel {
    /// The default model: ISO/TS 15066 Tables A.2 and A.3, ISO 13854 gaps and the
    /// docs/risk-model.md §2 bands and reaches (cell-file `body_model: iso-ts-15066`).
    pub fn iso_ts_15066() -> Self {
        BodyModel { regions: ISO_TS_15066 }
    }

    /// The limits of one region.
    pub fn get(&self, region: BodyRegion) -> &RegionLimits {
        &self.regions[region.index()]
    }

    /// All regions, in the order of [`BodyRegion::ALL`].
    pub fn regions(&self) -> &[RegionLimits; 12] {
        &self.regions
    }

    /// This model with the values given in `change` replacing those of `region`. Band values
    /// in an override are for [`REFERENCE_STATURE_M`], like the defaults.
    ///
    /// # Errors
    /// [`BodyModelError`], naming the region and field, when the result would hold a
    /// non-finite or non-positive value, a negative band bottom, or a band whose bottom is
    /// not below its top.
    pub fn with_override(mut self, region: BodyRegion, change: &RegionOverride) -> Result<Self, BodyModelError> {
        let current = *self.get(region);
        let merged = RegionLimits {
            region,
            quasi_static_force_n: change.quasi_static_force_n.unwrap_or(current.quasi_static_force_n),
            quasi_static_pressure_n_per_cm2: change
                .quasi_static_pressure_n_per_cm2
                .unwrap_or(current.quasi_static_pressure_n_per_cm2),
            transient_factor: change.transient_factor.unwrap_or(current.transient_factor),
            spring_constant_n_per_mm: change.spring_constant_n_per_mm.unwrap_or(current.spring_constant_n_per_mm),
            effective_mass_kg: change.effective_mass_kg.unwrap_or(current.effective_mass_kg),
            band_low_m: change.band_low_m.unwrap_or(current.band_low_m),
            band_high_m: change.band_high_m.unwrap_or(current.band_high_m),
            reach_m: change.reach_m.unwrap_or(current.reach_m),
            crushing_gap_m: change.crushing_gap_m.unwrap_or(current.crushing_gap_m),
        };
        merged.validate()?;
        self.regions[region.index()] = merged;
        Ok(self)
    }
}

/// Values a cell file sets for one region; a field left out keeps the model's value.
///
/// Field names and units are those of [`RegionLimits`]. `transient_factor: null` declares
/// transient contact not permissible for the region (as for skull and face by default).
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionOverride {
    /// Quasi-static force limit `F_s`, in N.
    pub quasi_static_force_n: Option<f64>,
    /// Quasi-static pressure limit `p_s`, in N/cm².
    pub quasi_static_pressure_n_per_cm2: Option<f64>,
    /// Outer `None`: not given. `Some(None)`: written as `null`, transient contact not
    /// permissible. `Some(Some(f))`: transient limits are `f` × the quasi-static ones.
    #[serde(default, deserialize_with = "given_even_if_null")]
    pub transient_factor: Option<Option<f64>>,
    /// Effective spring constant `k`, in N/mm.
    pub spring_constant_n_per_mm: Option<f64>,
    /// Effective body mass `m_H`, in kg.
    pub effective_mass_kg: Option<f64>,
    /// Bottom of the height band for a 1.75 m person, in m.
    pub band_low_m: Option<f64>,
    /// Top of the height band for a 1.75 m person, in m.
    pub band_high_m: Option<f64>,
    /// Horizontal reach, in m (not scaled by stature).
    pub reach_m: Option<f64>,
    /// ISO 13854 minimum gap against crushing, in m.
    pub crushing_gap_m: Option<f64>,
}

/// Lets an explicit `null` mean "given, and empty" instead of "left out", which serde's
/// plain `Option` handling cannot tell apart.
fn given_even_if_null<'de, D>(deserializer: D) -> Result<Option<Option<f64>>, D::Error>
where
    D: Deserializer<'de>,
{
    Option::<f64>::deserialize(deserializer).map(Some)
}

/// A body-model value that cannot be used, with the region and field that hold it.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyModelError {
    /// The region whose override was refused.
    pub region: BodyRegion,
    /// The field name, as in the cell file.
    pub field: &'static str,
    /// The value it would have had.
    pub value: f64,
    /// What the value must be, in plain words.
    pub requirement: &'static str,
}

impl fmt::Display for BodyModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "body model, region `{}`: `{}` would be {}, but it must be {}",
            self.region, self.field, self.value, self.requirement
        )
    }
}

impl std::error::Error for BodyModelError {}

#[cfg(test)]
mod tests {
    use super::*;

    const EXACT: f64 = 1e-12;

    fn assert_close(actual: f64, expected: f64, tolerance: f64, what: &str) {
        assert!((actual - expected).abs() <= tolerance, "{what}: got {actual}, expected {expected} (± {tolerance})");
    }

    #[test]
    fn ids_are_the_design_ids_in_order() {
        let ids: Vec<&str> = BodyRegion::ALL.iter().map(|region| region.id()).collect();
        assert_eq!(
            ids,
            [
                "skull",
                "face",
                "neck",
                "back",
                "chest",
                "abdomen",
                "pelvis",
                "upper_arm",
                "lower_arm",
                "hand",
                "thigh",
                "lower_leg"
            ]
        );
        for (position, region) in BodyRegion::ALL.into_iter().enumerate() {
            assert_eq!(region.index(), position, "{region}");
            assert_eq!(BodyRegion::from_id(region.id()), Some(region));
        }
        assert_eq!(BodyRegion::from_id("hands"), None);
        assert_eq!(BodyRegion::from_id("Hand"), None);
        assert_eq!(BodyRegion::Hand.label(), "Hands and fingers");
    }

    #[test]
    fn serde_names_equal_ids() {
        for region in BodyRegion::ALL {
            let json = serde_json::to_string(&region).expect("a region serializes");
            assert_eq!(json, format!("\"{}\"", region.id()));
            let back: BodyRegion = serde_json::from_str(&json).expect("its id deserializes");
            assert_eq!(back, region);
        }
        assert!(serde_json::from_str::<BodyRegion>("\"upperArm\"").is_err());
    }

    #[test]
    fn region_minima_follow_from_the_29_locations_of_table_a2() {
        // ISO/TS 15066:2016 Table A.2, rows 1–29: (region, p_s N/cm², F_s N). Re-derives each region's
        // value as the minimum over its locations, independently of the table above.
        use BodyRegion::*;
        let locations = [
            (Skull, 130.0, 130.0),
            (Skull, 110.0, 130.0),
            (Face, 110.0, 65.0),
            (Neck, 140.0, 150.0),
            (Neck, 210.0, 150.0),
            (Back, 160.0, 210.0),
            (Back, 210.0, 210.0),
            (Chest, 120.0, 140.0),
            (Chest, 170.0, 140.0),
            (Abdomen, 140.0, 110.0),
            (Pelvis, 210.0, 180.0),
            (UpperArm, 190.0, 150.0),
            (UpperArm, 220.0, 150.0),
            (LowerArm, 190.0, 160.0),
            (LowerArm, 180.0, 160.0),
            (LowerArm, 180.0, 160.0),
            (Hand, 300.0, 140.0),
            (Hand, 270.0, 140.0),
            (Hand, 280.0, 140.0),
            (Hand, 220.0, 140.0),
            (Hand, 200.0, 140.0),
            (Hand, 260.0, 140.0),
            (Hand, 260.0, 140.0),
            (Hand, 200.0, 140.0),
            (Hand, 190.0, 140.0),
            (Thigh, 250.0, 220.0),
            (Thigh, 220.0, 220.0),
            (LowerLeg, 220.0, 130.0),
            (LowerLeg, 210.0, 130.0),
        ];
        let model = BodyModel::iso_ts_15066();
        for region in BodyRegion::ALL {
            let rows = locations.iter().filter(|(r, _, _)| *r == region);
            let min_p = rows.clone().map(|(_, p, _)| *p).fold(f64::INFINITY, f64::min);
            let min_f = rows.map(|(_, _, f)| *f).fold(f64::INFINITY, f64::min);
            let limits = model.get(region);
            assert_eq!(limits.quasi_static_pressure_n_per_cm2(), min_p, "{region} p_s");
            assert_eq!(limits.quasi_static_force_n(), min_f, "{region} F_s");
        }
    }

    #[test]
    fn quasi_static_limits_golden() {
        // (F_s N, p_s N/cm²) as docs/risk-model.md §2 lists them.
        let expected = [
            (130.0, 110.0),
            (65.0, 110.0),
            (150.0, 140.0),
            (210.0, 160.0),
            (140.0, 120.0),
            (110.0, 140.0),
            (180.0, 210.0),
            (150.0, 190.0),
            (160.0, 180.0),
            (140.0, 190.0),
            (220.0, 220.0),
            (130.0, 210.0),
        ];
        let model = BodyModel::iso_ts_15066();
        for (region, (force, pressure)) in BodyRegion::ALL.into_iter().zip(expected) {
            assert_eq!(model.get(region).quasi_static_force_n(), force, "{region}");
            assert_eq!(model.get(region).quasi_static_pressure_n_per_cm2(), pressure, "{region}");
        }
    }

    #[test]
    fn table_a3_spring_constants_and_masses() {
        // (k N/mm, m_H kg), ISO/TS 15066:2016 Table A.3.
        let expected = [
            (150.0, 4.4),
            (75.0, 4.4),
            (50.0, 1.2),
            (35.0, 40.0),
            (25.0, 40.0),
            (10.0, 40.0),
            (25.0, 40.0),
            (30.0, 3.0),
            (40.0, 2.0),
            (75.0, 0.6),
            (50.0, 75.0),
            (60.0, 75.0),
        ];
        let model = BodyModel::iso_ts_15066();
        for (region, (k, mass)) in BodyRegion::ALL.into_iter().zip(expected) {
            assert_eq!(model.get(region).spring_constant_n_per_mm(), k, "{region}");
            assert_eq!(model.get(region).effective_mass_kg(), mass, "{region}");
        }
    }

    #[test]
    fn transient_contact_not_permissible_for_skull_and_face_only() {
        let model = BodyModel::iso_ts_15066();
        for region in BodyRegion::ALL {
            let limits = model.get(region);
            match region {
                BodyRegion::Skull | BodyRegion::Face => {
                    assert_eq!(limits.transient_factor(), None, "{region}");
                    assert_eq!(limits.transient_force_n(), None, "{region}");
                    assert_eq!(limits.transient_pressure_n_per_cm2(), None, "{region}");
                }
                _ => assert_eq!(limits.transient_factor(), Some(2.0), "{region}"),
            }
        }
        // Hand: 280 N transient / 140 N quasi-static (ISO/TS 15066:2016 Table A.2 cross-check).
        let hand = model.get(BodyRegion::Hand);
        assert_eq!(hand.transient_force_n(), Some(280.0));
        assert_eq!(hand.transient_pressure_n_per_cm2(), Some(380.0));
    }

    #[test]
    fn bands_reaches_and_crushing_gaps_golden() {
        // (band low m, band high m, reach m, gap m): docs/risk-model.md §2 and §4.3.
        let expected = [
            (1.6, 1.8, 0.15, 0.3),
            (1.55, 1.7, 0.15, 0.3),
            (1.45, 1.55, 0.15, 0.3),
            (1.2, 1.5, 0.15, 0.5),
            (1.1, 1.4, 0.15, 0.5),
            (0.95, 1.15, 0.15, 0.5),
            (0.85, 1.0, 0.15, 0.5),
            (1.0, 1.5, 0.3, 0.12),
            (0.8, 1.4, 0.55, 0.12),
            (0.6, 1.9, 0.85, 0.1),
            (0.45, 0.9, 0.15, 0.18),
            (0.0, 0.5, 0.15, 0.18),
        ];
        let model = BodyModel::iso_ts_15066();
        for (region, (low, high, reach, gap)) in BodyRegion::ALL.into_iter().zip(expected) {
            let limits = model.get(region);
            assert_eq!(limits.band_low_m(), low, "{region}");
            assert_eq!(limits.band_high_m(), high, "{region}");
            assert_eq!(limits.reach_m(), reach, "{region}");
            assert_eq!(limits.crushing_gap_m(), gap, "{region}");
        }
    }

    #[test]
    fn every_default_region_is_valid_and_positive() {
        let model = BodyModel::iso_ts_15066();
        for (position, limits) in model.regions().iter().enumerate() {
            assert_eq!(limits.region().index(), position);
            assert_eq!(limits.validate(), Ok(()), "{}", limits.region());
            assert!(limits.quasi_static_force_n() > 0.0);
            assert!(limits.quasi_static_pressure_n_per_cm2() > 0.0);
            assert!(limits.spring_constant_n_per_mm() > 0.0);
            assert!(limits.effective_mass_kg() > 0.0);
            assert!(limits.reach_m() > 0.0);
            assert!(limits.crushing_gap_m() > 0.0);
            assert!(limits.band_low_m() >= 0.0 && limits.band_low_m() < limits.band_high_m());
        }
    }

    #[test]
    fn bands_scale_with_stature_and_reach_does_not() {
        let model = BodyModel::iso_ts_15066();
        let hand = model.get(BodyRegion::Hand);
        assert_eq!(hand.band_at_stature(REFERENCE_STATURE_M), (0.6, 1.9));
        let (low, high) = hand.band_at_stature(1.4);
        assert_close(low, 0.48, EXACT, "hand low at 1.40 m");
        assert_close(high, 1.52, EXACT, "hand high at 1.40 m");
        let (low, high) = model.get(BodyRegion::Skull).band_at_stature(1.925);
        assert_close(low, 1.76, EXACT, "skull low at 1.925 m");
        assert_close(high, 1.98, EXACT, "skull high at 1.925 m");
        assert_eq!(model.get(BodyRegion::LowerLeg).band_at_stature(1.4).0, 0.0);
        // Reach has no stature argument at all: the same 0.85 m for everyone.
        assert_eq!(hand.reach_m(), 0.85);
    }

    #[test]
    fn override_replaces_only_the_given_values() {
        // A worked example of ISO/TS 15066:2016 Annex A.3 (oracle 2 in the tests): m_H 3.6 kg (upper arm + hand), factor 1.
        let change: RegionOverride =
            serde_json::from_str(r#"{"effective_mass_kg": 3.6, "transient_factor": 1.0}"#).expect("a valid override");
        let default = BodyModel::iso_ts_15066();
        let model = default.clone().with_override(BodyRegion::Hand, &change).expect("valid values");
        let hand = model.get(BodyRegion::Hand);
        assert_eq!(hand.effective_mass_kg(), 3.6);
        assert_eq!(hand.transient_factor(), Some(1.0));
        assert_eq!(hand.transient_force_n(), Some(140.0));
        assert_eq!(hand.spring_constant_n_per_mm(), 75.0);
        assert_eq!(hand.quasi_static_force_n(), 140.0);
        for region in BodyRegion::ALL {
            if region != BodyRegion::Hand {
                assert_eq!(model.get(region), default.get(region), "{region}");
            }
        }
    }

    #[test]
    fn override_null_transient_factor_forbids_transient_contact() {
        let change: RegionOverride = serde_json::from_str(r#"{"transient_factor": null}"#).expect("a valid override");
        assert_eq!(change.transient_factor, Some(None));
        let model = BodyModel::iso_ts_15066().with_override(BodyRegion::Neck, &change).expect("valid values");
        assert_eq!(model.get(BodyRegion::Neck).transient_factor(), None);

        let left_out: RegionOverride = serde_json::from_str("{}").expect("an empty override");
        assert_eq!(left_out.transient_factor, None);
        let unchanged = BodyModel::iso_ts_15066().with_override(BodyRegion::Neck, &left_out).expect("valid values");
        assert_eq!(unchanged, BodyModel::iso_ts_15066());
    }

    #[test]
    fn override_rejects_unknown_fields() {
        let error = serde_json::from_str::<RegionOverride>(r#"{"effective_mass": 3.6}"#)
            .expect_err("a misspelt field must not be ignored");
        assert!(error.to_string().contains("effective_mass"), "{error}");
    }

    #[test]
    fn override_rejects_unusable_values_naming_the_field() {
        let model = BodyModel::iso_ts_15066();
        let cases = [
            (RegionOverride { effective_mass_kg: Some(-1.0), ..RegionOverride::default() }, "effective_mass_kg"),
            (
                RegionOverride { quasi_static_force_n: Some(f64::NAN), ..RegionOverride::default() },
                "quasi_static_force_n",
            ),
            (
                RegionOverride { spring_constant_n_per_mm: Some(0.0), ..RegionOverride::default() },
                "spring_constant_n_per_mm",
            ),
            (
                RegionOverride { transient_factor: Some(Some(f64::INFINITY)), ..RegionOverride::default() },
                "transient_factor",
            ),
            (RegionOverride { band_low_m: Some(2.0), ..RegionOverride::default() }, "band_low_m"),
            (RegionOverride { band_low_m: Some(-0.1), ..RegionOverride::default() }, "band_low_m"),
        ];
        for (change, field) in cases {
            let error =
                model.clone().with_override(BodyRegion::Hand, &change).expect_err("an unusable value must be refused");
            assert_eq!(error.region, BodyRegion::Hand);
            assert_eq!(error.field, field);
            let message = error.to_string();
            assert!(message.contains("`hand`") && message.contains(field), "{message}");
        }
    }
}
