//! The arithmetic safety engineers look up daily: permissible contact speeds per body region
//! (ISO/TS 15066:2016 Annex A) and the ISO 13855 minimum distance of an electro-
//! sensitive protective device (ESPE, e.g. a light curtain) approached orthogonally (ISO 13855:2010).
//!
//! All inputs and outputs are SI (m, s, kg, m/s, m²); the tabulated units of the standards
//! (N/mm, N/cm², mm, mm/s) are converted here and nowhere else.

use crate::body::{BodyModel, BodyRegion, RegionLimits};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// What tables say of skull/forehead and face.
pub const NO_CONTACT_PERMITTED: &str = "no contact permitted";

/// N/mm (Table A.3) → N/m.
const N_PER_M_PER_N_PER_MM: f64 = 1000.0;
/// N/cm² (Table A.2) → N/m² (Pa).
const PA_PER_N_PER_CM2: f64 = 1.0e4;

/// Tolerance on length comparisons (detection capability and distance thresholds), in m, so
/// that a value written as exactly 40 mm lands in the ≤ 40 mm branch despite rounding.
const LENGTH_TOLERANCE_M: f64 = 1e-9;

/// ISO 13855:2010 approach speed of hand/arm, 2000 mm/s, in m/s.
const HAND_APPROACH_SPEED_MPS: f64 = 2.0;
/// ISO 13855:2010 approach speed of walking (whole body), 1600 mm/s, in m/s.
const WALKING_APPROACH_SPEED_MPS: f64 = 1.6;
/// Largest detection capability of the hand rule `C = 8(d − 14)`: 40 mm.
const HAND_RULE_MAX_RESOLUTION_M: f64 = 0.040;
/// Largest detection capability of the arm rule `C = 850 mm`: 70 mm.
const ARM_RULE_MAX_RESOLUTION_M: f64 = 0.070;
/// Resolution below which the hand-rule intrusion distance would turn negative: 14 mm.
const HAND_RULE_ZERO_INTRUSION_RESOLUTION_M: f64 = 0.014;
/// Slope of `C = 8(d − 14)`: mm of intrusion per mm of resolution (dimensionless).
const HAND_RULE_INTRUSION_PER_RESOLUTION: f64 = 8.0;
/// Arm-length intrusion distance for 40 mm < d ≤ 70 mm: 850 mm.
const ARM_INTRUSION_M: f64 = 0.850;
/// Smallest minimum distance in any case: 100 mm.
const MIN_DISTANCE_FLOOR_M: f64 = 0.100;
/// Limit of the hand approach speed: above 500 mm K = 1600 applies, and S stays ≥ 500 mm.
const HAND_SPEED_LIMIT_DISTANCE_M: f64 = 0.500;

/// Effective robot mass `m_R = M/2 + m_L` (ISO/TS 15066:2016 Annex A.3), in kg.
///
/// `moving_mass_kg` is M, the total mass of the moving robot parts; `payload_kg` is `m_L`,
/// the effective payload including tooling and workpiece.
///
/// # Errors
/// [`LimitsError::InvalidQuantity`] when M is not finite and positive or `m_L` is not finite
/// and at least 0.
pub fn effective_robot_mass_kg(moving_mass_kg: f64, payload_kg: f64) -> Result<f64, LimitsError> {
    if !(moving_mass_kg.is_finite() && moving_mass_kg > 0.0) {
        return Err(LimitsError::InvalidQuantity {
            quantity: "moving mass (kg)",
            value: moving_mass_kg,
            requirement: "a finite number greater than 0",
        });
    }
    if !(payload_kg.is_finite() && payload_kg >= 0.0) {
        return Err(LimitsError::InvalidQuantity {
            quantity: "payload (kg)",
            value: payload_kg,
            requirement: "a finite number of at least 0",
        });
    }
    Ok(moving_mass_kg / 2.0 + payload_kg)
}

/// Which limit sets a permissible speed: the force limit or the pressure limit × area.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Governing {
    /// The force limit gives the lower speed (or the same).
    Force,
    /// The pressure limit times the contact area gives the lower speed.
    Pressure,
}

/// The kind of contact (docs/risk-model.md §5); serde names as in the JSON report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactType {
    /// Free impact: the person can recoil.
    Transient,
    /// Clamping or crushing against a fixed surface: the person cannot recoil.
    QuasiStatic,
}

impl ContactType {
    /// The word tables use: `clamping` or `transient`.
    pub fn word(self) -> &'static str {
        match self {
            ContactType::Transient => "transient",
            ContactType::QuasiStatic => "clamping",
        }
    }

    /// The mechanical hazard of ISO 12100:2010 Annex B (Table B.1) this contact is:
    /// clamping against a fixed surface crushes, a free contact is an impact.
    pub fn iso12100_hazard(self) -> &'static str {
        match self {
            ContactType::Transient => "impact",
            ContactType::QuasiStatic => "crushing",
        }
    }
}

/// Permissible relative speeds of one body region against a given robot (ISO/TS 15066:2016 Annex A.3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PermissibleSpeed {
    /// Transient contact, in m/s; `None` where transient contact is not permissible at any
    /// speed (skull/forehead and face).
    pub transient_mps: Option<f64>,
    /// Quasi-static (clamping) contact, in m/s.
    pub quasi_static_mps: f64,
    /// What sets `transient_mps`; `None` exactly when `transient_mps` is.
    pub transient_governed_by: Option<Governing>,
    /// What sets `quasi_static_mps`.
    pub quasi_static_governed_by: Governing,
}

impl PermissibleSpeed {
    /// The permissible speed for a contact of this type, in m/s; `None` where no speed is
    /// permissible.
    pub fn for_contact(&self, contact: ContactType) -> Option<f64> {
        match contact {
            ContactType::Transient => self.transient_mps,
            ContactType::QuasiStatic => Some(self.quasi_static_mps),
        }
    }

    /// Speed ratio `ρ = v / v_perm` of a contact at `contact_speed_mps` (docs/risk-model.md §6);
    /// `None` where the contact type is not permissible at any speed, which the risk model
    /// rates as the highest severity.
    pub fn speed_ratio(&self, contact: ContactType, contact_speed_mps: f64) -> Option<f64> {
        // v_perm > 0 always: permissible_speed divides positive limits by a finite root.
        self.for_contact(contact).map(|permissible_mps| contact_speed_mps / permissible_mps)
    }
}

/// Permissible speeds of the region `limits` against a robot of effective mass
/// `effective_robot_mass_kg` (`m_R`, see [`effective_robot_mass_kg`]) whose smallest contact
/// area is `contact_area_m2` (ISO/TS 15066:2016 Annex A.3):
///
/// - transient: `v = F_T / √(μ k)` and `v = p_T A / √(μ k)`, `F_T`, `p_T` = factor × the
///   quasi-static limits, `μ = (1/m_H + 1/m_R)⁻¹`; the smaller wins;
/// - quasi-static: the same with `F_s`, `p_s` and `μ = m_R`, because a clamped person cannot
///   recoil (this is what reproduces the published UR10e figure, Svarny et al., arXiv:2009.01036).
///
/// # Errors
/// [`LimitsError::InvalidQuantity`] when `m_R` or the contact area is not finite and positive.
pub fn permissible_speed(
    limits: &RegionLimits,
    effective_robot_mass_kg: f64,
    contact_area_m2: f64,
) -> Result<PermissibleSpeed, LimitsError> {
    if !(effective_robot_mass_kg.is_finite() && effective_robot_mass_kg > 0.0) {
        return Err(LimitsError::InvalidQuantity {
            quantity: "effective robot mass (kg)",
            value: effective_robot_mass_kg,
            requirement: "a finite number greater than 0",
        });
    }
    if !(contact_area_m2.is_finite() && contact_area_m2 > 0.0) {
        return Err(LimitsError::InvalidQuantity {
            quantity: "contact area (m²)",
            value: contact_area_m2,
            requirement: "a finite number greater than 0",
        });
    }
    let spring_constant_n_per_m = limits.spring_constant_n_per_mm() * N_PER_M_PER_N_PER_MM;
    let transient =
        limits.transient_force_n().zip(limits.transient_pressure_n_per_cm2()).map(|(force_n, pressure_n_per_cm2)| {
            let reduced_mass = reduced_mass_kg(limits.effective_mass_kg(), effective_robot_mass_kg);
            limited_speed(force_n, pressure_n_per_cm2, contact_area_m2, reduced_mass, spring_constant_n_per_m)
        });
    let quasi_static = limited_speed(
        limits.quasi_static_force_n(),
        limits.quasi_static_pressure_n_per_cm2(),
        contact_area_m2,
        effective_robot_mass_kg,
        spring_constant_n_per_m,
    );
    Ok(PermissibleSpeed {
        transient_mps: transient.map(|speed| speed.speed_mps),
        quasi_static_mps: quasi_static.speed_mps,
        transient_governed_by: transient.map(|speed| speed.governed_by),
        quasi_static_governed_by: quasi_static.governed_by,
    })
}

/// Reduced mass of the two-body model, `μ = (1/m_H + 1/m_R)⁻¹`, in kg.
fn reduced_mass_kg(body_mass_kg: f64, robot_mass_kg: f64) -> f64 {
    // Same value as the reciprocal form, with one division instead of three.
    body_mass_kg * robot_mass_kg / (body_mass_kg + robot_mass_kg)
}

/// One permissible speed and the limit that set it.
#[derive(Debug, Clone, Copy)]
struct LimitedSpeed {
    speed_mps: f64,
    governed_by: Governing,
}

/// `min(F, p·A) / √(μ k)`: the energy `½ μ v²` of the contact may not exceed `F²/(2k)`
/// (ISO/TS 15066:2016 Annex A.3), for F the force limit and for the force p·A the pressure allows.
fn limited_speed(
    force_n: f64,
    pressure_n_per_cm2: f64,
    contact_area_m2: f64,
    reduced_mass_kg: f64,
    spring_constant_n_per_m: f64,
) -> LimitedSpeed {
    let pressure_force_n = pressure_n_per_cm2 * PA_PER_N_PER_CM2 * contact_area_m2;
    let root = (reduced_mass_kg * spring_constant_n_per_m).sqrt();
    if force_n <= pressure_force_n {
        LimitedSpeed { speed_mps: force_n / root, governed_by: Governing::Force }
    } else {
        LimitedSpeed { speed_mps: pressure_force_n / root, governed_by: Governing::Pressure }
    }
}

/// Edition of ISO 13855 ("Positioning of safeguards with respect to the approach of the
/// human body"); serde names and [`FromStr`] accept "2010" and "2024".
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Iso13855Edition {
    /// ISO 13855:2010, `S = K·T + C`.
    #[serde(rename = "2010")]
    E2010,
    /// ISO 13855:2024, `S = K·T + D_DS + Z`: recognised, but not computed (see
    /// [`iso13855_min_distance`]).
    #[serde(rename = "2024")]
    E2024,
}

impl Iso13855Edition {
    /// The edition's year, as written in files, flags and JSON.
    pub fn year(self) -> &'static str {
        match self {
            Iso13855Edition::E2010 => "2010",
            Iso13855Edition::E2024 => "2024",
        }
    }
}

impl fmt::Display for Iso13855Edition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.year())
    }
}

impl FromStr for Iso13855Edition {
    type Err = LimitsError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text.trim() {
            "2010" => Ok(Iso13855Edition::E2010),
            "2024" => Ok(Iso13855Edition::E2024),
            other => Err(LimitsError::UnknownEdition { given: other.to_string() }),
        }
    }
}

/// An ISO 13855 minimum distance, with the constants actually used (SI units).
///
/// `min_distance_m` can exceed `k_mps · T + c_m` where a floor applied: 100 mm at
/// K = 2000 mm/s, or 500 mm after the recomputation with K = 1600 mm/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MinimumDistance {
    /// The edition the distance was computed by.
    pub edition: Iso13855Edition,
    /// Approach speed K, in m/s.
    pub k_mps: f64,
    /// Intrusion distance C, in m.
    pub c_m: f64,
    /// Minimum distance S from the detection zone to the hazard, in m.
    pub min_distance_m: f64,
}

/// Minimum distance S between an ESPE's detection zone, approached orthogonally, and the
/// hazard (ISO 13855:2010).
///
/// `stop_time_s` is T, the overall system stopping performance (ESPE response + control
/// response + machine stopping time); `resolution_m` is d, the detection capability.
///
/// - d ≤ 40 mm: S = 2000·T + C with C = 8(d − 14) mm, but not less than 0; at least 100 mm.
///   If S > 500 mm: S = 1600·T + C, and at least 500 mm.
/// - 40 mm < d ≤ 70 mm: S = 1600·T + 850 mm.
///
/// # Errors
/// - [`LimitsError::InvalidQuantity`]: T not finite or negative, d not finite or not positive;
/// - [`LimitsError::EditionNotImplemented`]: the 2024 edition, whose tables riskrl has not
///   verified;
/// - [`LimitsError::ResolutionTooCoarse`]: d > 70 mm.
pub fn iso13855_min_distance(
    stop_time_s: f64,
    resolution_m: f64,
    edition: Iso13855Edition,
) -> Result<MinimumDistance, LimitsError> {
    if !(stop_time_s.is_finite() && stop_time_s >= 0.0) {
        return Err(LimitsError::InvalidQuantity {
            quantity: "stopping time T (s)",
            value: stop_time_s,
            requirement: "a finite number of at least 0",
        });
    }
    if !(resolution_m.is_finite() && resolution_m > 0.0) {
        return Err(LimitsError::InvalidQuantity {
            quantity: "detection capability (resolution) d (m)",
            value: resolution_m,
            requirement: "a finite number greater than 0",
        });
    }
    if edition == Iso13855Edition::E2024 {
        return Err(LimitsError::EditionNotImplemented { edition });
    }
    let (k_mps, c_m, min_distance_m) = if resolution_m <= HAND_RULE_MAX_RESOLUTION_M + LENGTH_TOLERANCE_M {
        hand_detection_distance(stop_time_s, resolution_m)
    } else if resolution_m <= ARM_RULE_MAX_RESOLUTION_M + LENGTH_TOLERANCE_M {
        let s = WALKING_APPROACH_SPEED_MPS * stop_time_s + ARM_INTRUSION_M;
        (WALKING_APPROACH_SPEED_MPS, ARM_INTRUSION_M, s)
    } else {
        return Err(LimitsError::ResolutionTooCoarse { resolution_m });
    };
    Ok(MinimumDistance { edition, k_mps, c_m, min_distance_m })
}

/// ISO 13855:2010 for d ≤ 40 mm: (K, C, S) in SI units. The two-step K rule is the one the
/// Rockwell 450L and SICK manuals spell out (Rockwell GuardShield 450L manual; SICK miniTwin4 manual); "C not less than 0" keeps
/// curtains finer than 14 mm from getting a negative intrusion distance.
fn hand_detection_distance(stop_time_s: f64, resolution_m: f64) -> (f64, f64, f64) {
    let c_m = (HAND_RULE_INTRUSION_PER_RESOLUTION * (resolution_m - HAND_RULE_ZERO_INTRUSION_RESOLUTION_M)).max(0.0);
    let s_hand = HAND_APPROACH_SPEED_MPS * stop_time_s + c_m;
    if s_hand <= HAND_SPEED_LIMIT_DISTANCE_M + LENGTH_TOLERANCE_M {
        (HAND_APPROACH_SPEED_MPS, c_m, s_hand.max(MIN_DISTANCE_FLOOR_M))
    } else {
        let s_walking = WALKING_APPROACH_SPEED_MPS * stop_time_s + c_m;
        (WALKING_APPROACH_SPEED_MPS, c_m, s_walking.max(HAND_SPEED_LIMIT_DISTANCE_M))
    }
}

/// Why a limit could not be computed, in words for the person who gave the input.
#[derive(Debug, Clone, PartialEq)]
pub enum LimitsError {
    /// A quantity outside the range where the formula means anything.
    InvalidQuantity {
        /// What the quantity is, with its unit.
        quantity: &'static str,
        /// The value given.
        value: f64,
        /// What it must be.
        requirement: &'static str,
    },
    /// A detection capability coarser than 70 mm.
    ResolutionTooCoarse {
        /// The value given, in m.
        resolution_m: f64,
    },
    /// An edition recognised but not computed.
    EditionNotImplemented {
        /// The edition asked for.
        edition: Iso13855Edition,
    },
    /// An edition name that is not 2010 or 2024.
    UnknownEdition {
        /// The text given.
        given: String,
    },
}

impl fmt::Display for LimitsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LimitsError::InvalidQuantity { quantity, value, requirement } => {
                write!(f, "{quantity} is {value}, but it must be {requirement}")
            }
            LimitsError::ResolutionTooCoarse { resolution_m } => write!(
                f,
                "a detection capability (resolution) of {} mm is coarser than 70 mm; the ISO \
                 13855:2010 orthogonal-approach formulas riskrl computes cover 70 mm at most. \
                 Multi-beam and single-beam devices need the standard's rules for their beam \
                 count and heights: use the device manufacturer's minimum distance",
                resolution_m * 1000.0
            ),
            LimitsError::EditionNotImplemented { edition } => write!(
                f,
                "ISO 13855:{edition} is not implemented: its separation distances D_DS \
                 (reaching over, through and under the detection zone) come from tables \
                 that riskrl has not verified against the standard. Use edition 2010, or \
                 the minimum distance the device manufacturer gives for the {edition} edition"
            ),
            LimitsError::UnknownEdition { given } => write!(
                f,
                "unknown ISO 13855 edition `{given}`: use 2010 (or 2024, which riskrl \
                 recognises but does not compute)"
            ),
        }
    }
}

impl std::error::Error for LimitsError {}

/// `riskrl limits --json`, robot part (SI units).
#[derive(Debug, Clone, Serialize)]
pub struct RobotMasses {
    pub moving_mass: f64,
    pub payload: f64,
    pub effective_mass: f64,
    pub contact_area: f64,
}

/// One row of the permissible-speed table.
#[derive(Debug, Clone, Serialize)]
pub struct RegionSpeeds {
    pub id: BodyRegion,
    /// False for skull/forehead and face: the assessment permits no contact with them at
    /// any speed, whatever the speeds below (the body model's values) say.
    pub contact_permitted: bool,
    /// `null` where transient contact is not permissible.
    pub transient_mps: Option<f64>,
    pub quasi_static_mps: f64,
    /// What sets the quasi-static (clamping) speed, the binding case.
    pub governed_by: Governing,
    /// What sets the transient speed (`null` with it).
    pub transient_governed_by: Option<Governing>,
}

/// The whole `limits` speed document.
#[derive(Debug, Clone, Serialize)]
pub struct SpeedLimits {
    pub robot: RobotMasses,
    pub regions: Vec<RegionSpeeds>,
}

/// Permissible speeds of every region for a robot.
pub fn speed_limits(
    body: &BodyModel,
    moving_mass_kg: f64,
    payload_kg: f64,
    contact_area_m2: f64,
) -> Result<SpeedLimits, LimitsError> {
    let m_r = effective_robot_mass_kg(moving_mass_kg, payload_kg)?;
    let mut regions = Vec::with_capacity(12);
    for r in BodyRegion::ALL {
        let p = permissible_speed(body.get(r), m_r, contact_area_m2)?;
        regions.push(RegionSpeeds {
            id: r,
            contact_permitted: r.contact_permitted(),
            transient_mps: p.transient_mps,
            quasi_static_mps: p.quasi_static_mps,
            governed_by: p.quasi_static_governed_by,
            transient_governed_by: p.transient_governed_by,
        });
    }
    Ok(SpeedLimits {
        robot: RobotMasses {
            moving_mass: moving_mass_kg,
            payload: payload_kg,
            effective_mass: m_r,
            contact_area: contact_area_m2,
        },
        regions,
    })
}

/// The permissible-speed table for people.
pub fn render_speed_limits(s: &SpeedLimits, body: &BodyModel) -> String {
    use comfy_table::{Table, presets::UTF8_FULL_CONDENSED};
    let mut t = Table::new();
    t.load_style(UTF8_FULL_CONDENSED).set_header(vec![
        "region",
        "body region",
        "F_s (N)",
        "p_s (N/cm²)",
        "transient (m/s)",
        "quasi-static (m/s)",
        "governed by",
    ]);
    let name = |g: Governing| match g {
        Governing::Force => "force",
        Governing::Pressure => "pressure",
    };
    for r in &s.regions {
        let l = body.get(r.id);
        // The assessment permits no contact with the head at any speed, so speeds the
        // body model's values would give are not printed for it: they would read as limits.
        let (transient, clamping, governed) = if r.id.contact_permitted() {
            (
                r.transient_mps.map(|v| format!("{v:.3}")).unwrap_or_else(|| "not permissible".into()),
                format!("{:.3}", r.quasi_static_mps),
                match r.transient_governed_by {
                    Some(tg) => format!("{} (transient), {} (clamping)", name(tg), name(r.governed_by)),
                    None => format!("{} (clamping)", name(r.governed_by)),
                },
            )
        } else {
            let none = NO_CONTACT_PERMITTED.to_string();
            (none.clone(), none, "–".to_string())
        };
        t.add_row(vec![
            r.id.id().to_string(),
            r.id.label().to_string(),
            format!("{:.0}", l.quasi_static_force_n()),
            format!("{:.0}", l.quasi_static_pressure_n_per_cm2()),
            transient,
            clamping,
            governed,
        ]);
    }
    format!(
        "Robot: M = {:.3} kg, m_L = {:.3} kg, m_R = M/2 + m_L = {:.3} kg, contact area {:.2} cm²\n{t}\n\
         Limits from ISO/TS 15066:2016 Annex A (Tables A.2, A.3) as reproduced by public sources: check them against your licensed copy.\n",
        s.robot.moving_mass,
        s.robot.payload,
        s.robot.effective_mass,
        s.robot.contact_area * 1e4
    )
}

/// The ISO 13855 result for people.
pub fn render_min_distance(d: &MinimumDistance, stop_time_s: f64, resolution_m: f64) -> String {
    format!(
        "ISO 13855:{} minimum distance for T = {stop_time_s} s, d = {:.1} mm:\n  K = {:.0} mm/s, C = {:.0} mm\n  S = {:.1} mm ({:.4} m)\n",
        d.edition,
        resolution_m * 1e3,
        d.k_mps * 1e3,
        d.c_m * 1e3,
        d.min_distance_m * 1e3,
        d.min_distance_m
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::{BodyModel, BodyRegion, RegionOverride};

    /// Published figures are checked to 1 mm/s (the brief's precision).
    const PUBLISHED: f64 = 1e-3;
    /// Values derived here by the same arithmetic are checked to rounding.
    const EXACT: f64 = 1e-12;
    /// Smallest robot contact area used by the SaRA-shield PFL speed limit (https://github.com/JakobThumm/sara-shield): 1 cm².
    const ONE_CM2_IN_M2: f64 = 1.0e-4;

    fn assert_close(actual: f64, expected: f64, tolerance: f64, what: &str) {
        assert!((actual - expected).abs() <= tolerance, "{what}: got {actual}, expected {expected} (± {tolerance})");
    }

    fn hand() -> RegionLimits {
        *BodyModel::iso_ts_15066().get(BodyRegion::Hand)
    }

    /// UR5e of the SaRA-shield parameters (robot_parameters_ur5e.yaml): M = Σ(link 2…6 masses) of the listed link masses
    /// (3.7, 8.393, 2.275, 1.219, 1.219, 0.1889 kg) = 13.2949 kg (13.295), `m_L` = 1 kg.
    fn ur5e_effective_mass_kg() -> f64 {
        let link_masses_kg = [3.7, 8.393, 2.275, 1.219, 1.219, 0.1889];
        let moving_mass_kg: f64 = link_masses_kg[1..].iter().sum();
        assert_close(moving_mass_kg, 13.295, 1e-3, "UR5e M");
        effective_robot_mass_kg(moving_mass_kg, 1.0).expect("valid masses")
    }

    #[test]
    fn effective_mass_is_half_the_moving_mass_plus_payload() {
        assert_eq!(effective_robot_mass_kg(33.5, 0.0), Ok(16.75));
        assert_eq!(effective_robot_mass_kg(20.0, 2.0), Ok(12.0));
        assert_close(ur5e_effective_mass_kg(), 13.2949 / 2.0 + 1.0, EXACT, "UR5e m_R");
        for (moving, payload) in [(0.0, 1.0), (-1.0, 0.0), (f64::NAN, 0.0), (10.0, -0.5)] {
            assert!(effective_robot_mass_kg(moving, payload).is_err(), "M {moving}, m_L {payload}");
        }
    }

    #[test]
    fn oracle_1_ur10e_back_of_hand_clamping() {
        // Svarny et al., arXiv:2009.01036: UR10e M = 33.5 kg, m_L = 0, back of hand clamped at 140 N,
        // μ = m_R: 140 / √(16.75 · 75 000) = 0.125 m/s, published as 0.13 m/s.
        let m_r = effective_robot_mass_kg(33.5, 0.0).expect("valid masses");
        let speed = permissible_speed(&hand(), m_r, ONE_CM2_IN_M2).expect("valid inputs");
        assert_close(speed.quasi_static_mps, 0.125, PUBLISHED, "UR10e quasi-static");
        assert_close(speed.quasi_static_mps, 140.0 / (16.75_f64 * 75_000.0).sqrt(), EXACT, "UR10e quasi-static, exact");
        assert_eq!(speed.quasi_static_governed_by, Governing::Force);
        // The exact value is 0.12491 m/s: the paper's two-digit "0.13" is 0.125 rounded
        // again, so it is the 3-digit 0.125 of the reproduction that is pinned above.
    }

    #[test]
    fn oracle_1_with_recoil_would_give_the_unpublished_0_67() {
        // Svarny et al., arXiv:2009.01036: the same 140 N with μ including m_H = 0.6 kg gives 0.67 m/s,
        // which is why the quasi-static path must use μ = m_R. Factor 1 keeps F at 140 N.
        let model = BodyModel::iso_ts_15066()
            .with_override(
                BodyRegion::Hand,
                &RegionOverride { transient_factor: Some(Some(1.0)), ..RegionOverride::default() },
            )
            .expect("valid override");
        let speed = permissible_speed(model.get(BodyRegion::Hand), 16.75, ONE_CM2_IN_M2).expect("valid inputs");
        let transient = speed.transient_mps.expect("hand transient is permissible");
        assert_close(transient, 0.672, PUBLISHED, "UR10e hand, recoil");
    }

    #[test]
    fn oracle_2_override_reproduces_the_ros2_controller() {
        // SaRA-shield PFL limit: m_H 3.6 kg, factor 1, k 75 N/mm, F 140 N, M 13.295 kg,
        // m_L 1 kg → m_R 7.6475 kg, μ 2.448 kg, v_max 0.327 m/s.
        let change = RegionOverride {
            effective_mass_kg: Some(3.6),
            transient_factor: Some(Some(1.0)),
            spring_constant_n_per_mm: Some(75.0),
            quasi_static_force_n: Some(140.0),
            ..RegionOverride::default()
        };
        let model = BodyModel::iso_ts_15066().with_override(BodyRegion::Hand, &change).expect("valid override");
        let m_r = ur5e_effective_mass_kg();
        assert_close(reduced_mass_kg(3.6, m_r), 2.448, PUBLISHED, "Oracle 2 μ");
        let speed = permissible_speed(model.get(BodyRegion::Hand), m_r, ONE_CM2_IN_M2).expect("valid inputs");
        let transient = speed.transient_mps.expect("permissible");
        assert_close(transient, 0.327, PUBLISHED, "Oracle 2 v_max");
        assert_close(transient, 140.0 / (reduced_mass_kg(3.6, m_r) * 75_000.0).sqrt(), EXACT, "Oracle 2 v_max, exact");
        // 190 N/cm² × 1 cm² = 190 N > 140 N: pressure does not govern.
        assert_eq!(speed.transient_governed_by, Some(Governing::Force));
    }

    #[test]
    fn oracle_2_robot_with_the_default_hand() {
        // Svarny et al., arXiv:2009.01036: the same UR5e and the default hand give 1.371 m/s transient and
        // 0.185 m/s quasi-static at A = 1 cm². Both are force-governed: p·A is 380 N > 280 N
        // transient and 190 N > 140 N quasi-static.
        let m_r = ur5e_effective_mass_kg();
        let speed = permissible_speed(&hand(), m_r, ONE_CM2_IN_M2).expect("valid inputs");
        let transient = speed.transient_mps.expect("permissible");
        assert_close(transient, 1.371, PUBLISHED, "UR5e hand transient");
        assert_close(speed.quasi_static_mps, 0.185, PUBLISHED, "UR5e hand quasi-static");
        let mu = 0.6 * m_r / (0.6 + m_r);
        assert_close(transient, 280.0 / (mu * 75_000.0).sqrt(), EXACT, "transient exact");
        assert_close(speed.quasi_static_mps, 140.0 / (m_r * 75_000.0).sqrt(), EXACT, "quasi-static exact");
        assert_eq!(speed.transient_governed_by, Some(Governing::Force));
        assert_eq!(speed.quasi_static_governed_by, Governing::Force);
    }

    #[test]
    fn pressure_governs_below_the_crossover_area() {
        // Hand, A = 0.5 cm²: p·A = 190 · 0.5 = 95 N < 140 N quasi-static, 190 N < 280 N
        // transient. Crossover at 140/190 cm² ≈ 0.737 cm².
        let area_m2 = 0.5e-4;
        let m_r = 10.0;
        let speed = permissible_speed(&hand(), m_r, area_m2).expect("valid inputs");
        assert_eq!(speed.quasi_static_governed_by, Governing::Pressure);
        assert_eq!(speed.transient_governed_by, Some(Governing::Pressure));
        assert_close(speed.quasi_static_mps, 95.0 / (m_r * 75_000.0).sqrt(), EXACT, "pressure-governed quasi-static");
        let mu = 0.6 * m_r / (0.6 + m_r);
        assert_close(
            speed.transient_mps.expect("permissible"),
            190.0 / (mu * 75_000.0).sqrt(),
            EXACT,
            "pressure-governed transient",
        );
    }

    #[test]
    fn skull_and_face_have_no_transient_speed() {
        let model = BodyModel::iso_ts_15066();
        for region in [BodyRegion::Skull, BodyRegion::Face] {
            let speed = permissible_speed(model.get(region), 16.75, ONE_CM2_IN_M2).expect("valid inputs");
            assert_eq!(speed.transient_mps, None, "{region}");
            assert_eq!(speed.transient_governed_by, None, "{region}");
            assert!(speed.quasi_static_mps > 0.0, "{region}");
            assert_eq!(speed.speed_ratio(ContactType::Transient, 0.01), None);
            assert!(speed.speed_ratio(ContactType::QuasiStatic, 0.01).is_some());
        }
        // Skull quasi-static: p·A = 110 N < 130 N, so pressure governs at 1 cm².
        let skull = permissible_speed(model.get(BodyRegion::Skull), 16.75, ONE_CM2_IN_M2).expect("valid inputs");
        assert_eq!(skull.quasi_static_governed_by, Governing::Pressure);
        assert_close(skull.quasi_static_mps, 110.0 / (16.75_f64 * 150_000.0).sqrt(), EXACT, "skull quasi-static");
    }

    #[test]
    fn every_permissible_transient_speed_exceeds_the_quasi_static_one() {
        // Factor 2 and μ < m_R both raise the transient speed: a sanity check on every region.
        let model = BodyModel::iso_ts_15066();
        for limits in model.regions() {
            let speed = permissible_speed(limits, 7.6475, ONE_CM2_IN_M2).expect("valid inputs");
            assert!(speed.quasi_static_mps.is_finite() && speed.quasi_static_mps > 0.0);
            if let Some(transient) = speed.transient_mps {
                assert!(transient > speed.quasi_static_mps, "{}", limits.region());
            }
        }
    }

    #[test]
    fn speed_ratio_is_contact_speed_over_permissible_speed() {
        let speed = PermissibleSpeed {
            transient_mps: Some(0.5),
            quasi_static_mps: 0.125,
            transient_governed_by: Some(Governing::Force),
            quasi_static_governed_by: Governing::Force,
        };
        assert_eq!(speed.speed_ratio(ContactType::QuasiStatic, 0.25), Some(2.0));
        assert_eq!(speed.speed_ratio(ContactType::Transient, 0.25), Some(0.5));
        assert_eq!(speed.for_contact(ContactType::QuasiStatic), Some(0.125));
    }

    #[test]
    fn permissible_speed_rejects_unusable_robot_values() {
        for (mass, area) in
            [(0.0, ONE_CM2_IN_M2), (-1.0, ONE_CM2_IN_M2), (f64::INFINITY, ONE_CM2_IN_M2), (10.0, 0.0), (10.0, f64::NAN)]
        {
            let error = permissible_speed(&hand(), mass, area).expect_err("unusable input");
            assert!(error.to_string().contains("must be"), "{error}");
        }
    }

    #[test]
    fn permissible_speed_json_shape() {
        let model = BodyModel::iso_ts_15066();
        let skull = permissible_speed(model.get(BodyRegion::Skull), 16.75, ONE_CM2_IN_M2).expect("valid inputs");
        let json = serde_json::to_value(skull).expect("serializes");
        assert!(json["transient_mps"].is_null());
        assert!(json["transient_governed_by"].is_null());
        assert_eq!(json["quasi_static_governed_by"], "pressure");
        assert_eq!(serde_json::to_value(ContactType::QuasiStatic).expect("serializes"), "quasi_static");
        assert_eq!(serde_json::to_value(Governing::Force).expect("serializes"), "force");
    }

    fn distance(stop_time_s: f64, resolution_m: f64) -> MinimumDistance {
        iso13855_min_distance(stop_time_s, resolution_m, Iso13855Edition::E2010).expect("valid inputs")
    }

    fn assert_distance(actual: MinimumDistance, k_mps: f64, c_m: f64, s_m: f64, what: &str) {
        assert_eq!(actual.edition, Iso13855Edition::E2010, "{what}");
        assert_close(actual.k_mps, k_mps, EXACT, &format!("{what}: K"));
        assert_close(actual.c_m, c_m, EXACT, &format!("{what}: C"));
        assert_close(actual.min_distance_m, s_m, EXACT, &format!("{what}: S"));
    }

    #[test]
    fn iso13855_case_a_rockwell() {
        // Rockwell 450L manual worked case: T 0.32 s, d 14 mm: 2000·0.32 = 640 > 500, so
        // 1600·0.32 = 512 mm.
        assert_distance(distance(0.32, 0.014), 1.6, 0.0, 0.512, "case A");
    }

    #[test]
    fn iso13855_case_d_rockwell_at_exactly_40_mm() {
        // SICK miniTwin4 manual worked case: T 0.30 s, d 40 mm (the ≤ 40 mm branch): 2000·0.3 + 208 =
        // 808 > 500, so 1600·0.3 + 208 = 688 mm.
        assert_distance(distance(0.30, 0.040), 1.6, 0.208, 0.688, "case D");
        // Rounding noise on 40 mm stays in the hand branch.
        assert_distance(
            distance(0.30, 0.040 + 5e-10),
            1.6,
            8.0 * (0.040 + 5e-10 - 0.014),
            1.6 * 0.30 + 8.0 * (0.040 + 5e-10 - 0.014),
            "case D + 0.5 nm",
        );
    }

    #[test]
    fn iso13855_hand_speed_applies_up_to_500_mm() {
        // T 0.1 s, d 30 mm: 2000·0.1 + 8·16 = 328 mm ≤ 500, so K stays 2000 mm/s.
        assert_distance(distance(0.1, 0.030), 2.0, 0.128, 0.328, "K = 2000");
        // T 0.25 s, d 14 mm: exactly 500 mm is still the K = 2000 case.
        assert_distance(distance(0.25, 0.014), 2.0, 0.0, 0.5, "S = 500 exactly");
    }

    #[test]
    fn iso13855_floor_of_100_mm() {
        // T 0.01 s, d 14 mm: 20 mm < 100 mm, so 100 mm.
        assert_distance(distance(0.01, 0.014), 2.0, 0.0, 0.1, "100 mm floor");
        assert_distance(distance(0.0, 0.020), 2.0, 0.048, 0.1, "T = 0");
    }

    #[test]
    fn iso13855_floor_of_500_mm_after_recomputing() {
        // T 0.3 s, d 14 mm: 2000·0.3 = 600 > 500; 1600·0.3 = 480 < 500, so 500 mm, K 1600.
        assert_distance(distance(0.3, 0.014), 1.6, 0.0, 0.5, "500 mm floor");
    }

    #[test]
    fn iso13855_intrusion_is_never_negative() {
        // d 10 mm: 8·(10 − 14) = −32 mm, taken as 0 ("but not less than 0").
        assert_distance(distance(0.1, 0.010), 2.0, 0.0, 0.2, "d 10 mm");
    }

    #[test]
    fn iso13855_arm_detection_between_40_and_70_mm() {
        assert_distance(distance(0.0, 0.050), 1.6, 0.85, 0.85, "d 50 mm, T 0");
        assert_distance(distance(0.2, 0.050), 1.6, 0.85, 1.17, "d 50 mm, T 0.2 s");
        assert_distance(distance(0.1, 0.0401), 1.6, 0.85, 1.01, "d just over 40 mm");
        assert_distance(distance(0.1, 0.070), 1.6, 0.85, 1.01, "d exactly 70 mm");
    }

    #[test]
    fn iso13855_rejects_coarse_resolution() {
        let error = iso13855_min_distance(0.1, 0.071, Iso13855Edition::E2010).expect_err("d > 70 mm is out of scope");
        assert!(matches!(error, LimitsError::ResolutionTooCoarse { .. }));
        assert!(error.to_string().contains("70 mm"), "{error}");
    }

    #[test]
    fn iso13855_rejects_unusable_inputs() {
        for (t, d) in
            [(-0.01, 0.014), (f64::NAN, 0.014), (f64::INFINITY, 0.014), (0.1, 0.0), (0.1, -0.014), (0.1, f64::NAN)]
        {
            let error = iso13855_min_distance(t, d, Iso13855Edition::E2010).expect_err("unusable input");
            assert!(matches!(error, LimitsError::InvalidQuantity { .. }), "T {t}, d {d}: {error}");
        }
    }

    #[test]
    fn iso13855_2024_is_refused_in_plain_words() {
        let error = iso13855_min_distance(0.32, 0.014, Iso13855Edition::E2024).expect_err("2024 is not implemented");
        assert_eq!(error, LimitsError::EditionNotImplemented { edition: Iso13855Edition::E2024 });
        let message = error.to_string();
        assert!(message.contains("not implemented"), "{message}");
        assert!(message.contains("not verified"), "{message}");
        assert!(message.contains("2010"), "{message}");
        assert!(message.contains("manufacturer"), "{message}");
    }

    #[test]
    fn iso13855_edition_names() {
        assert_eq!("2010".parse::<Iso13855Edition>(), Ok(Iso13855Edition::E2010));
        assert_eq!("2024".parse::<Iso13855Edition>(), Ok(Iso13855Edition::E2024));
        assert!("2011".parse::<Iso13855Edition>().is_err());
        let parsed: Iso13855Edition = serde_json::from_str("\"2024\"").expect("deserializes");
        assert_eq!(parsed, Iso13855Edition::E2024);
        let json = serde_json::to_value(distance(0.32, 0.014)).expect("serializes");
        assert_eq!(json["edition"], "2010");
        let keys: Vec<&String> = json.as_object().expect("an object").keys().collect();
        assert_eq!(keys.len(), 4);
        for key in ["edition", "k_mps", "c_m", "min_distance_m"] {
            assert!(json.get(key).is_some(), "missing {key}");
        }
    }
}
