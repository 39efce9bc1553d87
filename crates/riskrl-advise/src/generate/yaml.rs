//! The files a generated cell is written as: the cell file, its planted reference
//! measures and the reference's sidecar (docs/generate.md, "What is written").

use serde::Serialize;

use super::families::{Draft, Family};
use super::layout::{GRID_CELL_M, m3};
use riskrl_core::cost::Cost;
use riskrl_core::measures::Measure;
use riskrl_core::text::fixed;

impl Draft {
    /// The cell file of cell `k` of `seed` at `frames`; `frames_note` says why that many.
    pub(super) fn to_yaml(&self, seed: u64, k: usize, frames: usize, frames_note: &str) -> String {
        let arm = self.arm;
        let mut y = String::new();
        let name = format!("cell-{seed}-{k}");
        let g = &self.grid;
        y += &format!(
            "# riskrl generated workstation {name} (`riskrl generate --seed {seed}{}`, cell {k}).\n\
             # A procedurally drawn cell for testing and comparing proposers, not a real\n\
             # workstation. Family `{}`: {}.\n\
             # {} on {} ({} m top), turned {} rad. Planted measures: reference.measures.yaml.\n\
             # Sources of the figures: docs/generate.md. Units: m, s, kg, rad.\n\n",
            super::mix_flag(self.family.mix()),
            self.family.name(),
            self.family.describe(),
            arm.name,
            self.mount,
            m3(self.base_z_m),
            fixed(self.yaw_rad, 4),
        );
        y += "riskrl: 1\n";
        y += &format!("name: {name}\n\n");
        y += &format!(
            "grid:\n  origin: [{}, {}]\n  size: [{}, {}]\n  cell: {}\n\n",
            m3(g.x0),
            m3(g.y0),
            m3(g.x1 - g.x0),
            m3(g.y1 - g.y0),
            GRID_CELL_M
        );
        y += "robot:\n";
        y += &format!("  urdf: ../robots/{0}/{0}.urdf\n", arm.name);
        y += &format!(
            "  base: {{ xyz: [0.0, 0.0, {}], rpy: [0.0, 0.0, {}] }}\n",
            m3(self.base_z_m),
            fixed(self.yaw_rad, 4)
        );
        y += &format!("  tcp: {{ link: {}, xyz: [0.0, 0.0, {}] }}\n", arm.tcp_link, fixed(arm.tcp_offset_m, 4));
        y += &format!("  surface_points: {}\n", self.surface_points);
        y += &format!(
            "  payload: {}              # kg, gripper and part (rated payload {} kg)\n",
            fixed(self.payload_kg, 1),
            fixed(arm.max_payload_kg, 1)
        );
        y += "  moving_mass: auto\n";
        y += "  stopping:\n";
        y += &format!("    reaction_time: {}\n", fixed(self.reaction_time_s, 3));
        y += &format!(
            "    # {}; times and angles x {} (a worn brake stops later)\n",
            arm.chart_note,
            fixed(self.chart_scale, 2)
        );
        y += "    joints:\n";
        for c in &arm.chart {
            y += &format!(
                "      {}: {{ time: {}, angle: {}, at_speed: {} }}\n",
                c.joint,
                fixed(c.time_s * self.chart_scale, 3),
                fixed(c.angle_rad * self.chart_scale, 3),
                fixed(arm.chart_speed_rad_s, 3)
            );
        }
        y += "\ntrajectory:\n";
        y += &format!("  joints: [{}]\n", arm.joints.join(", "));
        y += "  # Each move is a straight joint-space line at a trapezoidal speed profile, its rows\n";
        y += "  # on the profile; the key rows are named.\n";
        y += "  waypoints:\n";
        for r in &self.rows {
            let values: Vec<String> =
                std::iter::once(fixed(r.t_s, 3)).chain(r.q.iter().map(|v| fixed(*v, 4))).collect();
            match r.note {
                Some(note) => y += &format!("    - [{}]   # {note}\n", values.join(", ")),
                None => y += &format!("    - [{}]\n", values.join(", ")),
            }
        }
        y += &format!("  interpolation: {}\n", if self.cubic { "cubic" } else { "linear" });
        y += &format!("  frames: {frames}                   # {frames_note}\n\n");
        y += "components:\n";
        for p in &self.parts {
            y += &p.yaml();
        }
        y += "\nhumans:\n";
        y += &format!("  clearance: {}\n", m3(self.clearance_m));
        match &self.access {
            None => y += "  access: border\n",
            Some(segments) => {
                y += "  access:                      # doors on the edges of the grid\n";
                for s in segments {
                    y += &format!("    - [[{}, {}], [{}, {}]]\n", m3(s[0][0]), m3(s[0][1]), m3(s[1][0]), m3(s[1][1]));
                }
            }
        }
        y += "  types:\n";
        y += &format!("    operator:    {{ stature: {}, aware: true }}\n", fixed(self.statures_m[0], 2));
        y += &format!("    third_party: {{ stature: {}, aware: false }}\n", fixed(self.statures_m[1], 2));
        y += "\nareas:\n";
        for a in &self.areas {
            y += &format!(
                "  - {{ name: {}, human: {}, exposure: {}, polygon: {} }}\n",
                a.name,
                a.human,
                a.exposure,
                a.rect.polygon()
            );
        }
        if let Some(loading) = &self.loading {
            y += "\nmandatory_access:\n";
            y += &format!("  - {{ name: loading, polygon: {} }}\n", loading.polygon());
        }
        y
    }
}

/// The planted reference as a measures file: what each measure is for, how it was
/// checked and what it costs, then the measures as `propose` writes them.
pub(super) fn reference_yaml(name: &str, family: Family, why: &[String], measures: &[Measure], cost: &Cost) -> String {
    let mut y = format!(
        "# The planted reference of {name} (`riskrl generate`, family `{}`): measures built from\n\
         # why the generator put each hazard there, not found by a search. riskrl accepts them at the\n\
         # cell's own sampling and by the refined check (`riskrl verify --refine`).\n",
        family.name()
    );
    for (i, w) in why.iter().enumerate() {
        y += &format!("# {}. {w}\n", i + 1);
    }
    y += &format!("# {}\n", cost.describe());
    y += "riskrl: 1\nmeasures:\n";
    for m in measures {
        y += &format!("  - {}\n", crate::propose::measure_line(m));
    }
    y
}

/// The reference's sidecar, `reference.json`, for programs (an evaluation's upper
/// bound on the cost a good proposer reaches).
#[derive(Debug, Serialize)]
pub(super) struct ReferenceSidecar<'a> {
    pub cell: &'a str,
    pub family: &'a str,
    pub measures: usize,
    pub separation: bool,
    pub frames: usize,
    pub cost: Cost,
}
