//! The assessment report: the JSON document of the README and its renderings as
//! tables (comfy-table) and Markdown (for a design checklist).

use comfy_table::{Table, presets::UTF8_FULL_CONDENSED};
use serde::Serialize;

use crate::body::BodyRegion;
use crate::cell::{BiomechanicalLimits, Cell};
use crate::cost::Cost;
use crate::grids::BitGrid;
use crate::limits::ContactType;
use crate::measures::{Applied, Measure, MeasureEntry};
use crate::risk::{Assessment, Check, Conditions, RiskModel, cycle_time_s};
use crate::scene::Scene;
use crate::text::{count, fixed, shown_path, signed};

/// `summary` of the JSON report.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Highest risk level found, 0..5.
    pub max_risk: u8,
    /// Highest acceptable level (the cell's `risk.acceptable`).
    pub acceptable_level: u8,
    /// Number of hazards.
    pub hazards: usize,
    /// Hazards above the acceptable level.
    pub unacceptable: usize,
    /// Every risk acceptable and every check passed.
    pub accepted: bool,
    /// Mean over frames of the accessible share of the floor not covered by components.
    pub haa_fraction: f64,
    /// Cycle time with the speed limits in force, s.
    pub cycle_time: f64,
    /// Relative increase of the cycle time over the programmed one (0 = none).
    pub cycle_time_increase: f64,
    /// Σ over TCP zones of volume × active time, m³·s.
    pub tcp_volume_time: f64,
}

/// One hazard of the JSON report.
#[derive(Debug, Clone, Serialize)]
pub struct HazardEntry {
    pub area: String,
    pub human: String,
    pub region: BodyRegion,
    pub link: String,
    pub contact: ContactType,
    pub contact_reason: String,
    /// First and last frame of the run (the last is smaller when it wraps round a cycle).
    pub frames: [usize; 2],
    /// Times of those frames, s.
    pub time: [f64; 2],
    pub speed_mps: f64,
    /// `null` where no speed is permissible (skull/forehead and face, any contact type).
    pub permissible_mps: Option<f64>,
    pub severity: u8,
    pub exposure: u8,
    pub probability: u8,
    pub avoidance: u8,
    pub risk: u8,
    /// Probability of contact PO of the worst point, 0..1.
    pub po: f64,
    /// The worst contact is faster than its permissible speed (or touches the head,
    /// where no speed is permissible).
    pub over_limit: bool,
}

/// The whole JSON report.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub cell: String,
    pub summary: Summary,
    /// The summary without measures, when measures were assessed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub before: Option<Summary>,
    /// What the measures cost (`crate::cost`), when measures were assessed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cost: Option<Cost>,
    pub hazards: Vec<HazardEntry>,
    pub measures: Vec<MeasureEntry>,
    pub checks: Vec<Check>,
    /// What the reader must know to read the figures: the rule for biomechanical
    /// limits, the timeline of hazard times, assumptions behind measures, warnings
    /// about the cell.
    pub notes: Vec<String>,
}

impl Report {
    /// The report of the cell without measures.
    pub fn new(cell: &Cell, scene: &Scene, model: &RiskModel, cond: &Conditions, a: &Assessment) -> Report {
        Report::with_volume(cell, scene, model, cond, a, Vec::new(), 0.0)
    }

    /// The report of the cell with measures applied, and the summary without them.
    pub fn with_measures(
        cell: &Cell,
        scene: &Scene,
        model: &RiskModel,
        measures: &[Measure],
        applied: &Applied,
        before: &Assessment,
    ) -> Report {
        let baseline = Conditions::baseline(cell, scene);
        let cost = Cost::of(
            &cell.file.cost,
            scene,
            before,
            &applied.assessment,
            measures.len(),
            applied.tcp_volume_time(),
        );
        let before = Report::new(cell, scene, model, &baseline, before).summary;
        let checks = applied.checks(cell.file.measures.tcp_zone.min_speed_ratio);
        let mut r = Report::with_volume(
            cell,
            scene,
            model,
            &applied.conditions,
            &applied.assessment,
            checks,
            applied.tcp_volume_time(),
        );
        r.before = Some(before);
        r.cost = Some(cost);
        r.measures = applied.entries(measures);
        r.notes.extend(windowed_curtain_notes(scene, measures));
        r
    }

    fn with_volume(
        cell: &Cell,
        scene: &Scene,
        model: &RiskModel,
        cond: &Conditions,
        a: &Assessment,
        extra_checks: Vec<Check>,
        tcp_volume_time: f64,
    ) -> Report {
        let times = &scene.times_s;
        let hazards: Vec<HazardEntry> = a
            .hazards
            .iter()
            .map(|h| {
                let area = &model.areas[h.area];
                HazardEntry {
                    area: area.name.clone(),
                    human: area.human.clone(),
                    region: h.region,
                    link: scene.robot.links[h.link].name.clone(),
                    contact: h.contact,
                    contact_reason: h.cause.describe(&cond.surfaces, h.region),
                    frames: h.frames,
                    time: [times[h.frames[0]], times[h.frames[1]]],
                    speed_mps: h.worst.speed_mps,
                    permissible_mps: h.worst.permissible_mps,
                    severity: h.worst.severity,
                    exposure: h.worst.exposure,
                    probability: h.worst.probability,
                    avoidance: h.worst.avoidance,
                    risk: h.worst.level,
                    po: h.worst.po,
                    over_limit: h.worst.over_limit,
                }
            })
            .collect();
        let unacceptable = hazards.iter().filter(|h| h.risk > model.acceptable).count();
        let mut checks = vec![
            Check {
                id: "risks_acceptable",
                passed: unacceptable == 0,
                detail: if unacceptable == 0 {
                    format!("every risk is at or below level {}", model.acceptable)
                } else {
                    format!(
                        "{unacceptable} of {} {} above level {} (highest {})",
                        count(hazards.len(), "hazard", "hazards"),
                        if unacceptable == 1 { "is" } else { "are" },
                        model.acceptable,
                        a.max_risk
                    )
                },
            },
            mhaa_check(model, scene, a),
        ];
        checks.extend(extra_checks);
        let haa_fraction = crate::cost::haa_fraction(scene, a);
        let ct = cycle_time_s(scene, &a.speed_ratio);
        let ct0 = cycle_time_s(scene, &vec![1.0; scene.frames()]);
        let accepted = checks.iter().all(|c| c.passed);
        Report {
            cell: cell.file.name.clone(),
            summary: Summary {
                max_risk: a.max_risk,
                acceptable_level: model.acceptable,
                hazards: hazards.len(),
                unacceptable,
                accepted,
                haa_fraction,
                cycle_time: ct,
                cycle_time_increase: if ct0 > 0.0 { ct / ct0 - 1.0 } else { 0.0 },
                tcp_volume_time,
            },
            before: None,
            cost: None,
            notes: assessment_notes(scene, model, a, &hazards),
            hazards,
            measures: Vec::new(),
            checks,
        }
    }
}

/// The notes every report carries: the rule for biomechanical limits, the timeline of
/// hazard times when the robot is slowed, and the scene's and risk model's warnings.
fn assessment_notes(scene: &Scene, model: &RiskModel, a: &Assessment, hazards: &[HazardEntry]) -> Vec<String> {
    let over = hazards.iter().filter(|h| h.over_limit).count();
    let mut notes = vec![match model.limits_rule {
        BiomechanicalLimits::Enforce => format!(
            "Biomechanical limits are enforced (`risk.biomechanical_limits: enforce`, the contact-limiting principle of ISO 10218-2:2025): a possible contact faster than its permissible speed is rated at least level {}, whatever the matrix gives; {} over the limit.",
            (model.acceptable + 1).min(5),
            count(over, "hazard is", "hazards are")
        ),
        BiomechanicalLimits::Matrix => format!(
            "The risk matrix alone rates contacts (`risk.biomechanical_limits: matrix`): {} faster than the permissible speed and rated by the matrix; under the contact-limiting principle of ISO 10218-2:2025 an auditor may not accept such a contact.",
            count(over, "hazard is", "hazards are")
        ),
    }];
    if a.speed_ratio.iter().any(|&r| r < 1.0) {
        notes.push(format!(
            "Hazard times are on the programmed timeline (the unslowed program's frame times); the slowed cycle takes {:.3} s instead of {:.3} s.",
            cycle_time_s(scene, &a.speed_ratio),
            cycle_time_s(scene, &vec![1.0; scene.frames()])
        ));
    }
    notes.extend(scene.warnings.iter().cloned());
    notes.extend(model.warnings.iter().cloned());
    notes
}

/// A note for every light curtain whose window is shorter than the cycle: it is
/// counted as separating the floor behind it at its active frames, which needs a
/// device that detects a person already behind it when it switches on.
fn windowed_curtain_notes(scene: &Scene, measures: &[Measure]) -> Vec<String> {
    let (t0, t1) = (scene.path.start_s(), scene.path.start_s() + scene.path.duration_s());
    measures
        .iter()
        .enumerate()
        .filter_map(|(i, m)| match m {
            Measure::DetectionBarrier(b) if b.active_s[0] > t0 + 1e-9 || b.active_s[1] < t1 - 1e-9 => Some(format!(
                "Measure {} (detection barrier, active {:.2}–{:.2} s of the {:.2}–{:.2} s cycle) is counted as keeping people out of the floor behind it while active. That holds only for a device that detects a person already behind it when it switches on (a laser scanner's protective field, or a presence check at start-up); a light curtain alone does not, since someone may have stepped in while it was off.",
                i + 1,
                b.active_s[0],
                b.active_s[1],
                t0,
                t1
            )),
            _ => None,
        })
        .collect()
}

fn mhaa_check(model: &RiskModel, scene: &Scene, a: &Assessment) -> Check {
    if model.mandatory.is_empty() {
        return Check { id: "mhaa_reachable", passed: true, detail: "no mandatory access areas in the cell".into() };
    }
    if a.mhaa_blocked.is_empty() {
        return Check {
            id: "mhaa_reachable",
            passed: true,
            detail: match model.mandatory.len() {
                1 => "the mandatory access area is reachable at every frame".into(),
                n => format!("all {n} mandatory access areas reachable at every frame"),
            },
        };
    }
    let mut names: Vec<String> = Vec::new();
    for &(m, t) in &a.mhaa_blocked {
        let n = format!("`{}` at t = {:.2} s", model.mandatory[m].0, scene.times_s[t]);
        if names.len() < 5 {
            names.push(n);
        }
    }
    Check {
        id: "mhaa_reachable",
        passed: false,
        detail: format!("not reachable: {}{}", names.join(", "), if a.mhaa_blocked.len() > 5 { ", ..." } else { "" }),
    }
}

/// The cells swept by the stopping robot over the whole cycle.
pub fn robot_sweep(scene: &Scene) -> BitGrid {
    let mut s = BitGrid::for_grid(&scene.grid);
    scene.sro.iter().for_each(|g| s.union_with(g));
    s
}

fn contact_name(c: ContactType) -> &'static str {
    match c {
        ContactType::Transient => "transient",
        ContactType::QuasiStatic => "clamping",
    }
}

fn fmt_perm(p: Option<f64>) -> String {
    p.map(|v| format!("{v:.3}")).unwrap_or_else(|| "none".into())
}

/// Hazards shown in the table view; JSON and Markdown list them all.
const TABLE_HAZARDS: usize = 25;

/// The table view of `assess`.
pub fn render_table(r: &Report) -> String {
    let mut out = String::new();
    let mut t = Table::new();
    t.load_style(UTF8_FULL_CONDENSED).set_header(vec![
        "#",
        "risk",
        "area (person)",
        "body region",
        "link",
        "contact",
        "speed / permissible (m/s)",
        "Se Fr Pr Av",
        "time (s)",
    ]);
    for (i, h) in r.hazards.iter().take(TABLE_HAZARDS).enumerate() {
        t.add_row(vec![
            (i + 1).to_string(),
            format!("{}{}", h.risk, if h.risk > r.summary.acceptable_level { " !" } else { "" }),
            format!("{} ({})", h.area, h.human),
            h.region.id().to_string(),
            h.link.clone(),
            contact_name(h.contact).to_string(),
            format!("{:.3} / {}{}", h.speed_mps, fmt_perm(h.permissible_mps), if h.over_limit { " OVER" } else { "" }),
            format!("{} {} {} {}", h.severity, h.exposure, h.probability, h.avoidance),
            format!("{:.2} – {:.2}", h.time[0], h.time[1]),
        ]);
    }
    if r.hazards.is_empty() {
        out.push_str("No possible contact between the moving robot and a person in any area.\n");
    } else {
        out.push_str(&format!("{t}\n"));
        if r.hazards.len() > TABLE_HAZARDS {
            out.push_str(&format!(
                "... and {} (see --format json or md)\n",
                count(r.hazards.len() - TABLE_HAZARDS, "more hazard", "more hazards")
            ));
        }
        out.push_str("Why (top hazards):\n");
        for (i, h) in r.hazards.iter().take(5).enumerate() {
            out.push_str(&format!("  {}. {}\n", i + 1, h.contact_reason));
        }
    }
    if !r.measures.is_empty() {
        out.push_str(&render_measures(r));
    }
    let mut t = Table::new();
    let rows = |s: &Summary| {
        vec![
            format!("{} (acceptable up to {})", s.max_risk, s.acceptable_level),
            format!("{} ({} unacceptable)", s.hazards, s.unacceptable),
            format!("{} % of the free floor", crate::text::fixed(s.haa_fraction * 100.0, 1)),
            format!("{} s ({} %)", crate::text::fixed(s.cycle_time, 3), signed(s.cycle_time_increase * 100.0, 1)),
            format!("{} m³·s", crate::text::fixed(s.tcp_volume_time, 3)),
            if s.accepted { "ACCEPTED".to_string() } else { "NOT ACCEPTED".to_string() },
        ]
    };
    let names =
        ["highest risk level", "hazards", "accessible floor", "cycle time", "TCP zone volume × time", "verdict"];
    let after = rows(&r.summary);
    match &r.before {
        Some(b) => {
            t.load_style(UTF8_FULL_CONDENSED).set_header(vec!["Summary", "without measures", "with measures"]);
            for ((n, b), a) in names.iter().zip(rows(b)).zip(after) {
                t.add_row(vec![n.to_string(), b, a]);
            }
        }
        None => {
            t.load_style(UTF8_FULL_CONDENSED).set_header(vec!["Summary", ""]);
            for (n, a) in names.iter().zip(after) {
                t.add_row(vec![n.to_string(), a]);
            }
        }
    }
    out.push_str(&format!("{t}\n"));
    if let Some(c) = &r.cost {
        out.push_str(&format!("Cost of the measures ({}): {}.\n", COST_WEIGHTS_DOC, c.describe()));
    }
    let mut t = Table::new();
    t.load_style(UTF8_FULL_CONDENSED).set_header(vec!["Check", "result", "detail"]);
    for c in &r.checks {
        t.add_row(vec![c.id.to_string(), if c.passed { "pass".into() } else { "FAIL".into() }, c.detail.clone()]);
    }
    out.push_str(&format!("{t}\n"));
    if !r.notes.is_empty() {
        out.push_str("Notes:\n");
        for n in &r.notes {
            out.push_str(&format!("  - {n}\n"));
        }
    }
    out
}

/// Where the cost's weights are explained, for the line that prints a cost.
const COST_WEIGHTS_DOC: &str = "weights: cell file `cost:`, docs/risk-model.md";

/// The Markdown report for a design checklist.
pub fn render_markdown(r: &Report, cell: &Cell, model: &RiskModel) -> String {
    let s = &r.summary;
    let mut md = String::new();
    md.push_str(&format!("# Risk assessment: {}\n\n", r.cell));
    md.push_str(&format!(
        "**Verdict: {}.** Highest risk level {} (acceptable up to {}); {}, {} above the acceptable level.\n\n",
        if s.accepted { "accepted" } else { "not accepted" },
        s.max_risk,
        s.acceptable_level,
        count(s.hazards, "hazard", "hazards"),
        s.unacceptable
    ));
    md.push_str("## Scope and assumptions\n\n");
    md.push_str(&format!(
        "- Cell file: `{}`; robot URDF `{}`.\n",
        shown_path(&cell.path),
        shown_path(&cell.file.robot.urdf)
    ));
    md.push_str(&format!(
        "- Effective robot mass m_R = M/2 + m_L = {:.3} kg; smallest robot contact area {:.1} cm².\n",
        model.effective_mass_kg,
        cell.file.robot.contact_area_m2 * 1e4
    ));
    md.push_str("- Body model: ISO/TS 15066:2016 Annex A (Table A.2 limits, smallest per region; Table A.3 k and m_H; transient limits 2 × quasi-static, none for skull/forehead and face), as carried into ISO 10218-2:2025");
    md.push_str(if cell.file.risk.body_overrides.is_empty() {
        ".\n"
    } else {
        ", with the cell's per-region overrides.\n"
    });
    md.push_str("- Contact type: clamping (quasi-static) when a fixed surface lies along the motion within the ISO 13854 minimum gap of the region plus the stopping travel; otherwise transient. Clamping between robot links is not modelled.\n");
    md.push_str("- Risk estimation: four factors Se, Fr, Pr, Av and class Cl = Fr + Pr + Av (IEC 62061 Annex A / ISO/TR 14121-2 hybrid method), mapped to levels 1..5 by the matrix below.\n");
    md.push_str(match model.limits_rule {
        BiomechanicalLimits::Enforce => "- Biomechanical limits are enforced (`risk.biomechanical_limits: enforce`): a contact faster than its permissible speed is unacceptable whatever the matrix gives (the contact-limiting principle of ISO 10218-2:2025).\n",
        BiomechanicalLimits::Matrix => "- Biomechanical limits are one factor of the matrix (`risk.biomechanical_limits: matrix`): a contact faster than its permissible speed can still be rated acceptable.\n",
    });
    md.push_str("- The limit values are as reproduced by public secondary sources: check them against your licensed copy of the standards. See `docs/risk-model.md` of riskrl for every default and its source.\n\n");
    md.push_str("Risk matrix (rows Se 4..1, columns Cl 3–4, 5–7, 8–10, 11–13, 14–15):\n\n| Se | 3–4 | 5–7 | 8–10 | 11–13 | 14–15 |\n|---|---|---|---|---|---|\n");
    for (i, row) in model.matrix.iter().enumerate() {
        md.push_str(&format!(
            "| {} | {} |\n",
            4 - i,
            row.iter().map(|l| l.to_string()).collect::<Vec<_>>().join(" | ")
        ));
    }
    md.push_str("\n## Hazards\n\n");
    if r.hazards.is_empty() {
        md.push_str("No possible contact between the moving robot and a person in any area.\n");
    } else {
        md.push_str("| # | risk | area (person) | region | link | contact | speed / permissible (m/s) | Se | Fr | Pr | Av | time (s) | why |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
        for (i, h) in r.hazards.iter().enumerate() {
            md.push_str(&format!(
                "| {} | {} | {} ({}) | {} | {} | {} | {:.3} / {}{} | {} | {} | {} | {} | {:.2}–{:.2} | {} |\n",
                i + 1,
                h.risk,
                h.area,
                h.human,
                h.region.id(),
                h.link,
                contact_name(h.contact),
                h.speed_mps,
                fmt_perm(h.permissible_mps),
                if h.over_limit { " **over**" } else { "" },
                h.severity,
                h.exposure,
                h.probability,
                h.avoidance,
                h.time[0],
                h.time[1],
                h.contact_reason.replace('|', "/")
            ));
        }
    }
    md.push_str("\n## Checks\n\n");
    for c in &r.checks {
        md.push_str(&format!("- [{}] **{}** — {}\n", if c.passed { "x" } else { " " }, c.id, c.detail));
    }
    if !r.notes.is_empty() {
        md.push_str("\n## Notes\n\n");
        for n in &r.notes {
            md.push_str(&format!("- {n}\n"));
        }
    }
    md.push_str(&format!(
        "\n## Figures\n\n- Accessible floor: {:.1} % of the floor not covered by components.\n- Cycle time: {:.3} s ({} %).\n",
        s.haa_fraction * 100.0,
        s.cycle_time,
        signed(s.cycle_time_increase * 100.0, 1)
    ));
    md
}

/// The measures table: each measure and how it fares.
fn render_measures(r: &Report) -> String {
    let mut t = Table::new();
    t.load_style(UTF8_FULL_CONDENSED).set_header(vec!["#", "measure", "where", "result"]);
    let pts = |p: &[[f64; 2]]| {
        p.iter().map(|q| format!("({}, {})", fixed(q[0], 2), fixed(q[1], 2))).collect::<Vec<_>>().join(" → ")
    };
    for (i, m) in r.measures.iter().enumerate() {
        let (kind, place, result) = match &m.measure {
            Measure::PhysicalBarrier(b) => (
                "fence",
                pts(&b.points),
                match &m.hit_by_robot {
                    Some(h) => format!("HIT by the robot at frame {}", h.frame),
                    None => "clear of the robot".to_string(),
                },
            ),
            Measure::DetectionBarrier(b) => (
                "light curtain",
                format!("{} during {:.2}–{:.2} s", pts(&b.points), b.active_s[0], b.active_s[1]),
                match m
                    .ineffective_frames
                    .iter()
                    .min_by(|a, b| (a.actual_m - a.required_m).total_cmp(&(b.actual_m - b.required_m)))
                {
                    None if m.effective == Some(false) => "NEVER monitors: its window holds no frame".to_string(),
                    None => "effective throughout its window".to_string(),
                    Some(f) => format!(
                        "NOT effective at {} (worst t = {:.2} s: {}, needs {:.3} m)",
                        count(m.ineffective_frames.len(), "frame", "frames"),
                        f.t,
                        if f.actual_m <= 0.0 {
                            "crosses the stopping robot's footprint".to_string()
                        } else {
                            format!("{:.3} m", f.actual_m)
                        },
                        f.required_m
                    ),
                },
            ),
            Measure::TcpZone(z) => (
                "TCP speed zone",
                format!(
                    "x {}…{}, y {}…{}, z {}…{} m{}",
                    fixed(z.min_m[0], 2),
                    fixed(z.max_m[0], 2),
                    fixed(z.min_m[1], 2),
                    fixed(z.max_m[1], 2),
                    fixed(z.min_m[2], 2),
                    fixed(z.max_m[2], 2),
                    z.active_s.map(|w| format!(" during {:.2}–{:.2} s", w[0], w[1])).unwrap_or_default()
                ),
                match &m.zone {
                    Some(zs) if zs.frames.is_empty() => "never holds the TCP".to_string(),
                    Some(zs) => format!(
                        "slow the motion to {:.1} % in the zone (TCP at most {:.3} m/s){}",
                        zs.speed_ratio * 100.0,
                        zs.tcp_limit_mps,
                        if zs.feasible { "" } else { " — NO ratio makes the contacts acceptable" }
                    ),
                    None => String::new(),
                },
            ),
        };
        t.add_row(vec![(i + 1).to_string(), kind.to_string(), place, result]);
    }
    format!("{t}\n")
}
