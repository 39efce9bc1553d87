//! `riskrl inspect`: what riskrl made of a cell file — robot, trajectory, grid and
//! areas — as tables for people and JSON (see the README) for programs.

use comfy_table::{Table, presets::UTF8_FULL_CONDENSED};
use serde::Serialize;

use crate::cell::{Cell, MovingMass};
use crate::grids::{BitGrid, rasterize_polygon_centers};
use crate::limits::effective_robot_mass_kg;
use crate::scene::Scene;
use crate::text::{count, fixed, shown_path};

/// `inspect --json`, robot part.
#[derive(Debug, Serialize)]
pub struct RobotSummary {
    pub name: String,
    /// Names of all URDF links.
    pub links: Vec<String>,
    /// Names of the movable joints, URDF order.
    pub joints: Vec<String>,
    /// M, kg.
    pub moving_mass: f64,
    /// m_R = M/2 + m_L, kg.
    pub effective_mass: f64,
    pub surface_points: usize,
}

/// `inspect --json`, grid part.
#[derive(Debug, Serialize)]
pub struct GridSummary {
    pub nx: usize,
    pub ny: usize,
    /// Cell edge, m.
    pub cell: f64,
}

/// `inspect --json`, one frame (world frame, SI units).
#[derive(Debug, Serialize)]
pub struct FrameSummary {
    pub t: f64,
    /// Values of the trajectory joints, in the trajectory's order.
    pub q: Vec<f64>,
    pub tcp: [f64; 3],
    pub tcp_speed: f64,
    pub stop_time: f64,
}

/// The whole `inspect --json` document.
#[derive(Debug, Serialize)]
pub struct Inspection {
    pub robot: RobotSummary,
    pub grid: GridSummary,
    pub frames: Vec<FrameSummary>,
    pub warnings: Vec<String>,
}

/// What `inspect` reports of a built scene.
pub fn inspect(cell: &Cell, scene: &Scene) -> Inspection {
    let robot = &scene.robot;
    let moving = robot.moving_mass_kg(cell.file.robot.moving_mass, scene.tcp.link);
    let frames = (0..scene.frames())
        .map(|t| FrameSummary {
            t: scene.times_s[t],
            q: scene.joint_map.columns.iter().map(|&j| scene.q_at(t)[j]).collect(),
            tcp: scene.tcp_pos[t].coords.into(),
            tcp_speed: scene.tcp_vel[t].norm(),
            stop_time: scene.stop_time_s[t],
        })
        .collect();
    let mut warnings = scene.warnings.clone();
    for (c, peak) in scene.peak_joint_speeds().into_iter().enumerate() {
        let j = &robot.joints[scene.joint_map.columns[c]];
        if let Some(limit) = j.velocity_limit.filter(|l| peak > *l) {
            warnings.push(format!(
                "joint `{}` reaches {peak:.3} rad/s, over its URDF velocity limit of {limit} rad/s",
                j.name
            ));
        }
    }
    Inspection {
        robot: RobotSummary {
            name: robot.name.clone(),
            links: robot.links.iter().map(|l| l.name.clone()).collect(),
            joints: robot.movable_joint_names().into_iter().map(String::from).collect(),
            moving_mass: moving,
            effective_mass: effective_robot_mass_kg(moving, cell.file.robot.payload_kg).unwrap_or(f64::NAN),
            surface_points: scene.points.len(),
        },
        grid: GridSummary { nx: cell.grid.nx, ny: cell.grid.ny, cell: cell.grid.cell_m },
        frames,
        warnings,
    }
}

fn table(header: &[&str]) -> Table {
    let mut t = Table::new();
    t.load_style(UTF8_FULL_CONDENSED).set_header(header.to_vec());
    t
}

/// The tables `inspect` prints.
pub fn render_tables(cell: &Cell, scene: &Scene, report: &Inspection) -> String {
    let robot = &scene.robot;
    let spec = &cell.file.robot;
    let mut out = String::new();

    let mut t = table(&["Robot", ""]);
    t.add_row(vec!["name".to_string(), robot.name.clone()]);
    t.add_row(vec!["URDF".to_string(), shown_path(&spec.urdf)]);
    t.add_row(vec!["surface geometry".to_string(), robot.geometry.name().to_string()]);
    t.add_row(vec!["links".to_string(), robot.links.len().to_string()]);
    t.add_row(vec!["movable joints".to_string(), report.robot.joints.join(", ")]);
    let mass_source = match spec.moving_mass {
        MovingMass::Auto => "sum of URDF link masses moved by the first joint",
        MovingMass::Kg(_) => "given in the cell file",
    };
    t.add_row(vec!["moving mass M".to_string(), format!("{:.3} kg ({mass_source})", report.robot.moving_mass)]);
    t.add_row(vec!["payload m_L".to_string(), format!("{:.3} kg", spec.payload_kg)]);
    t.add_row(vec!["effective mass m_R = M/2 + m_L".to_string(), format!("{:.3} kg", report.robot.effective_mass)]);
    t.add_row(vec!["surface points".to_string(), format!("{} (seed {})", report.robot.surface_points, spec.seed)]);
    t.add_row(vec!["TCP".to_string(), format!("{} + {:?} m", spec.tcp.link, spec.tcp.xyz_m)]);
    // The profile every TCP zone is judged by (docs/risk-model.md §10.4).
    t.add_row(vec!["safety controller".to_string(), cell.controller.describe()]);
    out.push_str(&format!("{t}\n"));

    let mut t = table(&["Joint", "type", "limits", "velocity limit (rad/s)", "peak speed (rad/s)", "use"]);
    let peaks = scene.peak_joint_speeds();
    for j in robot.joints.iter().filter(|j| j.kind.is_movable()) {
        let column = scene.joint_map.columns.iter().position(|&c| robot.joints[c].name == j.name);
        let peak = column.map(|c| peaks[c]);
        let over = matches!((peak, j.velocity_limit), (Some(p), Some(l)) if p > l);
        t.add_row(vec![
            j.name.clone(),
            format!("{:?}", j.kind).to_lowercase(),
            j.limits.map(|(lo, hi)| format!("[{}, {}]", fixed(lo, 4), fixed(hi, 4))).unwrap_or_else(|| "none".into()),
            j.velocity_limit.map(|v| format!("{v:.3}")).unwrap_or_else(|| "none".into()),
            peak.map(|p| format!("{p:.3}{}", if over { "  OVER LIMIT" } else { "" })).unwrap_or_else(|| "-".into()),
            if column.is_some() {
                "trajectory".into()
            } else if j.mimic.is_some() {
                "mimic".into()
            } else {
                format!("held at {}", scene.joint_map.held[robot.joint_index(&j.name).unwrap_or(0)])
            },
        ]);
    }
    out.push_str(&format!("{t}\n"));

    let mut t = table(&["Trajectory", ""]);
    let (peak_i, peak_v) = report
        .frames
        .iter()
        .enumerate()
        .map(|(i, f)| (i, f.tcp_speed))
        .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    let max_stop = report.frames.iter().map(|f| f.stop_time).fold(0.0, f64::max);
    t.add_row(vec![
        "duration".to_string(),
        format!(
            "{:.3} s ({})",
            scene.path.duration_s(),
            if scene.cycle { "cycle: last waypoint = first" } else { "open path" }
        ),
    ]);
    t.add_row(vec![
        "waypoints / interpolation".to_string(),
        format!("{} / {:?}", cell.waypoints.times_s.len(), cell.file.trajectory.interpolation).to_lowercase(),
    ]);
    t.add_row(vec!["frames".to_string(), format!("{} every {:.4} s", scene.frames(), scene.frame_dt_s)]);
    t.add_row(vec!["peak TCP speed".to_string(), format!("{peak_v:.3} m/s at t = {:.3} s", report.frames[peak_i].t)]);
    t.add_row(vec!["longest stop time T_s".to_string(), format!("{max_stop:.3} s")]);
    out.push_str(&format!("{t}\n"));

    let g = &cell.grid;
    let mut t = table(&["Grid", ""]);
    t.add_row(vec!["cells".to_string(), format!("{} × {} of {} m", g.nx, g.ny, g.cell_m)]);
    let r = g.rect();
    t.add_row(vec![
        "extent".to_string(),
        format!(
            "x {} … {} m, y {} … {} m",
            fixed(r.min[0], 3),
            fixed(r.max[0], 3),
            fixed(r.min[1], 3),
            fixed(r.max[1], 3)
        ),
    ]);
    t.add_row(vec![
        "components (WC)".to_string(),
        format!("{} covering {}", cell.components.len(), count(scene.wc.count(), "cell", "cells")),
    ]);
    let mut swept = BitGrid::for_grid(g);
    scene.sro().iter().for_each(|s| swept.union_with(s));
    t.add_row(vec![
        "robot sweep (SRO over the cycle)".to_string(),
        format!("{}, {:.2} m²", count(swept.count(), "cell", "cells"), swept.count() as f64 * g.cell_m * g.cell_m),
    ]);
    out.push_str(&format!("{t}\n"));

    let mut t = table(&["Area", "person", "aware", "exposure", "occupied", "floor (m²)"]);
    for a in &cell.file.areas {
        let mut cells = BitGrid::for_grid(g);
        rasterize_polygon_centers(g, &a.polygon, &mut cells);
        let human = &cell.file.humans.types[&a.human];
        t.add_row(vec![
            a.name.clone(),
            a.human.clone(),
            human.aware.to_string(),
            format!("{:?}", a.exposure).to_lowercase(),
            a.during_s.map(|[a0, a1]| format!("{a0} … {a1} s")).unwrap_or_else(|| "whole cycle".into()),
            format!("{:.2}", cells.count() as f64 * g.cell_m * g.cell_m),
        ]);
    }
    for m in &cell.file.mandatory_access {
        let mut cells = BitGrid::for_grid(g);
        rasterize_polygon_centers(g, &m.polygon, &mut cells);
        t.add_row(vec![
            m.name.clone(),
            "must stay reachable".into(),
            "-".into(),
            "-".into(),
            "every frame".into(),
            format!("{:.2}", cells.count() as f64 * g.cell_m * g.cell_m),
        ]);
    }
    out.push_str(&format!("{t}\n"));
    for w in &report.warnings {
        out.push_str(&format!("warning: {w}\n"));
    }
    out
}
