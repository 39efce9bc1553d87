//! The decision process (README, "The decision process"): an episode builds prevention measures one action
//! at a time, at a policy resolution (N_T frames, N_H × N_W cells) independent of the
//! cell's own. Completing a measure applies it — or rejects it, as §5 says — through
//! the same assessment code path as `assess` and `verify`, and the reward prices what
//! changed against the cell's own baseline.

use std::sync::Arc;

use rayon::prelude::*;

use riskrl_core::cell::{Cell, Grid};
use riskrl_core::controller::fit_zone;
use riskrl_core::cost::Cost;
use riskrl_core::error::InputError;
use riskrl_core::grids::{BitGrid, rasterize_segment_supercover};
use riskrl_core::measures::{
    Applied, DetectionBarrier, EvaluationCache, Measure, PhysicalBarrier, Refusal, TcpZone, ZONE_MAX_HEIGHT_M,
    apply_measures, apply_measures_cached, barrier_cells, in_window, quick_refusal, validate_measure,
};
use riskrl_core::risk::RiskModel;
use riskrl_core::robot::Robot;
use riskrl_core::scene::Scene;

/// Action types, in the order of the one-hot encoding and the type logits.
pub const ACTION_TYPES: [&str; 5] = ["PB", "DB", "TCP", "P+", "END"];
/// Grid channels of the observation, in order.
pub const CHANNELS: [&str; 8] = ["WC", "RO", "SRO", "PBO", "DBO", "HAA", "MHAA", "R/5"];
/// Width of an executed-action token: one-hot type and three parameters.
pub const ACTION_TOKEN: usize = 8;
/// A frame's TCP row: its position (3 values), then 6 values per zone slot.
pub const TCP_ROW_BASE: usize = 3;
pub const TCP_ROW_PER_ZONE: usize = 6;

/// How the observation encodes the heights of the TCP zones in a frame's TCP row
/// (docs/training.md, "Observations"). A policy reads observations of one version;
/// its file says which (`riskrl.observation`), and `propose` feeds that one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(into = "u32", try_from = "u32")]
pub enum Observation {
    /// riskrl 0.1 (the shipped `models/policy.onnx`): a zone's z as z / 2.5 m in
    /// [0, 1], while the TCP's own z was 2 z / 2.5 m − 1 in [−1, 1].
    V1,
    /// Every coordinate of the row in [−1, 1] over its range: x and y over the grid,
    /// z over [0, 2.5 m] (the zone height range), the TCP's and the zones' alike.
    V2,
}

impl Observation {
    /// The version this riskrl trains.
    pub const CURRENT: Observation = Observation::V2;
}

impl From<Observation> for u32 {
    fn from(o: Observation) -> u32 {
        match o {
            Observation::V1 => 1,
            Observation::V2 => 2,
        }
    }
}

impl TryFrom<u32> for Observation {
    type Error = String;
    fn try_from(n: u32) -> Result<Observation, String> {
        match n {
            1 => Ok(Observation::V1),
            2 => Ok(Observation::V2),
            _ => Err(format!("observation version {n} is not one this riskrl knows (1 or 2)")),
        }
    }
}

/// The kind of an action.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActionType {
    /// Start a physical barrier at p.xy.
    Fence = 0,
    /// Start a detection barrier active during the window p.xy.
    Curtain = 1,
    /// Start a TCP zone with its first corner at p.xyz.
    Zone = 2,
    /// Next point of the open barrier; second corner, then window, of the open zone.
    Point = 3,
    /// Finish the episode.
    End = 4,
}

impl ActionType {
    pub const ALL: [ActionType; 5] =
        [ActionType::Fence, ActionType::Curtain, ActionType::Zone, ActionType::Point, ActionType::End];
}

/// One action: a type and three parameters in [-1, 1] (clipped here, at the boundary).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Action {
    pub kind: ActionType,
    pub p: [f32; 3],
}

impl Action {
    /// The action a network or a search chose, as a type index (in [`ACTION_TYPES`]
    /// order) and its raw parameters; the environment clips them to [-1, 1]. An index
    /// past the last type is END.
    pub fn decode(kind: usize, params: &[f32]) -> Action {
        let p = |j: usize| params.get(j).copied().unwrap_or(0.0);
        Action { kind: ActionType::ALL.get(kind).copied().unwrap_or(ActionType::End), p: [p(0), p(1), p(2)] }
    }
}

/// What an episode did, recorded step by step: the one record kept by training, the
/// policy's rollouts and the search, so that a proposer proposes what the learner earned.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Episode {
    pub actions: Vec<Action>,
    /// Sum of the rewards (success bonus and penalties included).
    pub episode_return: f64,
    /// The episode ended with every risk acceptable and every check passed.
    pub success: bool,
    /// The episode has ended (success, END or `max_actions`).
    pub done: bool,
}

impl Episode {
    /// Takes `action` in `env` and records it.
    pub fn step(&mut self, env: &mut Env, action: Action) -> Step {
        let step = env.step(action);
        self.actions.push(action);
        self.episode_return += step.reward;
        if step.terminated || step.truncated {
            self.success = step.success;
            self.done = true;
        }
        step
    }

    /// One whole episode from `env`'s reset state, each action chosen by `choose` from
    /// the environment and the step's index.
    pub fn run(env: &mut Env, mut choose: impl FnMut(&Env, usize) -> Action) -> Episode {
        env.reset();
        let mut episode = Episode::default();
        // The environment ends every episode by `max_actions`; the bound only guards that.
        for k in 0..=env.spec.max_actions() {
            if episode.done {
                break;
            }
            let action = choose(env, k);
            episode.step(env, action);
        }
        episode
    }
}

/// Sizes of the policy's view of the cell.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EnvConfig {
    /// N_T frames.
    pub frames: usize,
    /// N_H cells along y.
    pub rows: usize,
    /// N_W cells along x.
    pub cols: usize,
    /// Surface points of the robot at the policy resolution.
    pub surface_points: usize,
}

impl Default for EnvConfig {
    fn default() -> Self {
        EnvConfig { frames: 16, rows: 32, cols: 32, surface_points: 200 }
    }
}

/// Why completed measures were rejected, for diagnosing training.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Rejections {
    /// Outside the grid, repeated points, empty window or zone, too few points.
    pub invalid_geometry: u64,
    /// A fence the robot would hit.
    pub barrier_hit: u64,
    /// A light curtain too close to the stopping robot at some frame of its window.
    pub curtain_ineffective: u64,
    /// A measure that cuts off mandatory access.
    pub mhaa_blocked: u64,
}

impl Rejections {
    pub fn add(&mut self, o: &Rejections) {
        self.invalid_geometry += o.invalid_geometry;
        self.barrier_hit += o.barrier_hit;
        self.curtain_ineffective += o.curtain_ineffective;
        self.mhaa_blocked += o.mhaa_blocked;
    }
}

/// What one step returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    pub reward: f64,
    /// Success or END: the episode is over.
    pub terminated: bool,
    /// `max_actions` reached without success.
    pub truncated: bool,
    pub success: bool,
    /// A measure was completed and rejected at this step.
    pub rejected: bool,
}

/// The figures the reward compares, for a set of applied measures.
#[derive(Debug, Clone, PartialEq)]
pub struct RewardFigures {
    pub po_sum: f64,
    pub r_sum: u64,
    /// The user's cost of the measures (`riskrl_core::cost`, the cell's weights).
    pub cost: f64,
    pub success: bool,
}

impl RewardFigures {
    fn of(applied: &Applied, cell: &Cell, cost: f64) -> RewardFigures {
        let a = &applied.assessment;
        let checks_pass = applied.checks(cell.file.measures.tcp_zone.min_speed_ratio).iter().all(|c| c.passed);
        RewardFigures {
            po_sum: a.po_sum,
            r_sum: a.r_sum,
            cost,
            success: checks_pass && a.max_risk <= cell.file.risk.acceptable && a.mhaa_blocked.is_empty(),
        }
    }
}

/// The cell at the policy resolution, shared by all environments of a vector.
pub struct EnvSpec {
    pub cell: Cell,
    pub scene: Scene,
    pub model: RiskModel,
    pub config: EnvConfig,
    /// RewardFigures of the cell without measures: the reward's normalisations.
    pub baseline: RewardFigures,
    /// Number of (area, region, frame, point) entries with R > 0 without measures.
    pub baseline_r_entries: u64,
    /// The observation encoding: [`Observation::CURRENT`] unless a policy of an
    /// older one reads it.
    pub observation: Observation,
    baseline_applied: Arc<Applied>,
    mhaa: BitGrid,
}

impl EnvSpec {
    /// Maps a cell onto the policy resolution: square cells covering the cell's grid,
    /// `config.frames` frames, `config.surface_points` points.
    pub fn new(cell: &Cell, config: EnvConfig) -> Result<EnvSpec, InputError> {
        EnvSpec::with_robot(cell, config, Robot::load(cell)?)
    }

    /// [`EnvSpec::new`] with the cell's robot already loaded.
    pub fn with_robot(cell: &Cell, config: EnvConfig, robot: Robot) -> Result<EnvSpec, InputError> {
        let g = &cell.grid;
        let extent = [g.nx as f64 * g.cell_m, g.ny as f64 * g.cell_m];
        let cell_m = (extent[0] / config.cols as f64).max(extent[1] / config.rows as f64);
        let grid = Grid { origin_m: g.origin_m, cell_m, nx: config.cols, ny: config.rows };
        let mut policy = cell.clone();
        policy.grid = grid;
        policy.file.trajectory.frames = config.frames;
        policy.file.robot.surface_points = config.surface_points;
        let scene = Scene::from_robot(&policy, robot)?;
        // The cell passed these checks at its own resolution: one that fails on the
        // policy's coarser grid must say at which grid, or it reads as a fault of the file.
        let model = RiskModel::new(&policy, &scene).map_err(|mut e| {
            e.message = format!(
                "{} (on the policy's {} × {} grid of {} m cells, not the cell's {} m)",
                e.message,
                config.cols,
                config.rows,
                riskrl_core::text::fixed(cell_m, 3),
                riskrl_core::text::number(g.cell_m)
            );
            e
        })?;
        let baseline_applied = apply_measures(&policy, &scene, &model, &[]);
        // Without measures nothing is slowed or closed: the cost is 0.
        let baseline = RewardFigures::of(&baseline_applied, &policy, 0.0);
        let mut mhaa = BitGrid::for_grid(&grid);
        for (_, cells) in &model.mandatory {
            mhaa.union_with(cells);
        }
        Ok(EnvSpec {
            baseline_r_entries: baseline_applied.assessment.r_entries,
            observation: Observation::CURRENT,
            cell: policy,
            scene,
            model,
            config,
            baseline,
            baseline_applied: Arc::new(baseline_applied),
            mhaa,
        })
    }

    fn max_actions(&self) -> usize {
        self.cell.file.measures.max_actions
    }

    /// The cell without measures at the policy resolution.
    pub fn baseline_applied(&self) -> &Applied {
        &self.baseline_applied
    }

    /// What `measures` cost, and whether they succeed (every risk acceptable, every
    /// check passed), at the policy resolution; `cache` and `hints` (the zones' speed
    /// ratios to start from) as in `apply_measures_cached`.
    pub fn judge(&self, measures: &[Measure], cache: &mut EvaluationCache, hints: &[f64]) -> (Cost, bool, Applied) {
        let applied = apply_measures_cached(&self.cell, &self.scene, &self.model, measures, cache, hints);
        let cost = self.cost_of(&applied, measures.len());
        let figures = RewardFigures::of(&applied, &self.cell, cost.total);
        (cost, figures.success, applied)
    }

    /// The cost of an applied set of `count` measures at the policy resolution.
    pub fn cost_of(&self, applied: &Applied, count: usize) -> Cost {
        Cost::of(
            &self.cell.file.cost,
            &self.scene,
            &self.baseline_applied.assessment,
            &applied.assessment,
            count,
            applied.tcp_volume_time(),
        )
    }

    /// Floor point of parameters in [-1, 1]² over the grid's extent.
    fn floor_point(&self, p: [f32; 3]) -> [f64; 2] {
        let g = &self.cell.grid;
        let u = |v: f32| ((v.clamp(-1.0, 1.0) as f64) + 1.0) / 2.0;
        [g.origin_m[0] + u(p[0]) * g.nx as f64 * g.cell_m, g.origin_m[1] + u(p[1]) * g.ny as f64 * g.cell_m]
    }

    fn space_point(&self, p: [f32; 3]) -> [f64; 3] {
        let [x, y] = self.floor_point(p);
        [x, y, ((p[2].clamp(-1.0, 1.0) as f64) + 1.0) / 2.0 * ZONE_MAX_HEIGHT_M]
    }

    /// A time window from p.xy mapped onto the cycle, sorted.
    fn window(&self, p: [f32; 3]) -> [f64; 2] {
        let t0 = self.scene.path.start_s();
        let span = self.scene.path.duration_s();
        let t = |v: f32| t0 + ((v.clamp(-1.0, 1.0) as f64) + 1.0) / 2.0 * span;
        let (a, b) = (t(p[0]), t(p[1]));
        [a.min(b), a.max(b)]
    }

    /// The parameter in [-1, 1] that [`EnvSpec::floor_point`] maps onto `p`.
    fn floor_params(&self, p: [f64; 2]) -> [f32; 2] {
        let g = &self.cell.grid;
        let v = |x: f64, o: f64, n: usize| ((2.0 * (x - o) / (n as f64 * g.cell_m) - 1.0).clamp(-1.0, 1.0)) as f32;
        [v(p[0], g.origin_m[0], g.nx), v(p[1], g.origin_m[1], g.ny)]
    }

    /// The parameters in [-1, 1]³ that [`EnvSpec::space_point`] maps onto `p`.
    fn space_params(&self, p: [f64; 3]) -> [f32; 3] {
        let [x, y] = self.floor_params([p[0], p[1]]);
        [x, y, ((2.0 * p[2] / ZONE_MAX_HEIGHT_M - 1.0).clamp(-1.0, 1.0)) as f32]
    }

    /// The parameters that [`EnvSpec::window`] maps onto `w` (the third unused).
    fn window_params(&self, w: [f64; 2]) -> [f32; 3] {
        let (t0, span) = (self.scene.path.start_s(), self.scene.path.duration_s());
        let v = |t: f64| ((2.0 * (t - t0) / span - 1.0).clamp(-1.0, 1.0)) as f32;
        [v(w[0]), v(w[1]), 0.0]
    }

    /// The actions that build `measures` one after another, then END: the inverse of
    /// how [`Env::step`] maps parameters onto the floor, the zone height and the cycle,
    /// so that a set found by search or polish becomes an episode a policy can learn
    /// to repeat. Fences first, then light curtains, then zones by the start of their
    /// window: one order for every set, so that the same set is always the same
    /// sequence. A barrier's points beyond the cell's `max_points`, zones beyond its
    /// `max_zones`, and measures whose actions would not fit in `max_actions` with END
    /// are left out: the environment would not take them.
    pub fn actions_for(&self, measures: &[Measure]) -> Vec<Action> {
        let m = &self.cell.file.measures;
        let rank = |x: &Measure| match x {
            Measure::PhysicalBarrier(_) => (0, 0.0, 0.0),
            Measure::DetectionBarrier(b) => (1, b.active_s[0], 0.0),
            Measure::TcpZone(z) => (2, z.active_s.map_or(f64::NEG_INFINITY, |w| w[0]), z.min_m[0]),
        };
        let mut ordered: Vec<&Measure> = measures.iter().collect();
        ordered.sort_by(|a, b| {
            let (ka, ta, xa) = rank(a);
            let (kb, tb, xb) = rank(b);
            ka.cmp(&kb).then(ta.total_cmp(&tb)).then(xa.total_cmp(&xb))
        });
        let xy = |p: [f32; 2]| [p[0], p[1], 0.0];
        let (mut out, mut zones) = (Vec::new(), 0);
        for measure in ordered {
            let mut actions = Vec::new();
            match measure {
                Measure::PhysicalBarrier(b) => {
                    for (i, p) in b.points.iter().take(m.physical_barrier.max_points).enumerate() {
                        let kind = if i == 0 { ActionType::Fence } else { ActionType::Point };
                        actions.push(Action { kind, p: xy(self.floor_params(*p)) });
                    }
                }
                Measure::DetectionBarrier(b) => {
                    actions.push(Action { kind: ActionType::Curtain, p: self.window_params(b.active_s) });
                    for p in b.points.iter().take(m.detection_barrier.max_points) {
                        actions.push(Action { kind: ActionType::Point, p: xy(self.floor_params(*p)) });
                    }
                }
                Measure::TcpZone(z) => {
                    actions.push(Action { kind: ActionType::Zone, p: self.space_params(z.min_m) });
                    actions.push(Action { kind: ActionType::Point, p: self.space_params(z.max_m) });
                    if let Some(w) = z.active_s {
                        actions.push(Action { kind: ActionType::Point, p: self.window_params(w) });
                    }
                }
            }
            let is_zone = matches!(measure, Measure::TcpZone(_));
            // END needs the last action.
            if out.len() + actions.len() < self.max_actions() && (!is_zone || zones < self.cell.max_zones()) {
                zones += usize::from(is_zone);
                out.extend(actions);
            }
        }
        out.push(Action { kind: ActionType::End, p: [0.0; 3] });
        out
    }

    /// Observation sizes: grids `[N_T, C, N_H, N_W]`, tcp `[N_T, 3 + 6·N_TCP]`,
    /// actions `[N_max, 8]`, mask `[5]`.
    pub fn observation_sizes(&self) -> [usize; 4] {
        let (t, h, w) = (self.config.frames, self.config.rows, self.config.cols);
        [t * CHANNELS.len() * h * w, t * self.tcp_width(), self.max_actions() * ACTION_TOKEN, ACTION_TYPES.len()]
    }

    pub fn tcp_width(&self) -> usize {
        TCP_ROW_BASE + TCP_ROW_PER_ZONE * self.cell.file.measures.tcp_zone.max_zones
    }
}

/// A measure under construction.
#[derive(Debug, Clone, PartialEq)]
enum UnfinishedMeasure {
    Fence(Vec<[f64; 2]>),
    Curtain { window: [f64; 2], points: Vec<[f64; 2]> },
    Zone { first: [f64; 3], second: Option<[f64; 3]>, window: Option<[f64; 2]> },
}

/// One environment: the measures built so far in this episode.
pub struct Env {
    spec: Arc<EnvSpec>,
    /// Accepted measures.
    measures: Vec<Measure>,
    open: Option<UnfinishedMeasure>,
    /// Executed action tokens, one per step.
    tokens: Vec<[f32; ACTION_TOKEN]>,
    /// Shared with the spec's baseline until a measure is accepted: a reset copies nothing.
    applied: Arc<Applied>,
    figures: RewardFigures,
    /// Cells of the accepted fences (PBO).
    fence_cells: BitGrid,
    /// Window and cells of each accepted light curtain (DBO at the frames of its window).
    curtain_cells: Vec<([f64; 2], BitGrid)>,
    pub rejections: Rejections,
    /// Floor states of recent evaluations: most completions change only part of it.
    floor_cache: EvaluationCache,
}

impl Env {
    pub fn new(spec: Arc<EnvSpec>) -> Env {
        let applied = spec.baseline_applied.clone();
        let figures = spec.baseline.clone();
        let tokens = Vec::with_capacity(spec.max_actions());
        let fence_cells = BitGrid::for_grid(&spec.cell.grid);
        Env {
            spec,
            measures: Vec::new(),
            open: None,
            tokens,
            applied,
            figures,
            fence_cells,
            curtain_cells: Vec::new(),
            rejections: Rejections::default(),
            floor_cache: EvaluationCache::sequential(),
        }
    }

    /// Starts the next episode on the cell of `spec` (a training set's next draw): a
    /// new cell brings its own baseline and floor-state cache; the rejection counters
    /// are kept. The same cell is a plain [`Env::reset`].
    pub fn reset_to(&mut self, spec: &Arc<EnvSpec>) {
        if Arc::ptr_eq(&self.spec, spec) {
            self.reset();
            return;
        }
        let rejections = std::mem::take(&mut self.rejections);
        *self = Env::new(spec.clone());
        self.rejections = rejections;
    }

    /// Back to the cell without measures (keeps the rejection counters).
    pub fn reset(&mut self) {
        self.measures.clear();
        self.open = None;
        self.tokens.clear();
        self.applied = self.spec.baseline_applied.clone();
        self.fence_cells.clear();
        self.curtain_cells.clear();
        self.figures = self.spec.baseline.clone();
    }

    pub fn measures(&self) -> &[Measure] {
        &self.measures
    }
    pub fn applied(&self) -> &Applied {
        &self.applied
    }
    pub fn spec(&self) -> &Arc<EnvSpec> {
        &self.spec
    }
    pub fn figures(&self) -> &RewardFigures {
        &self.figures
    }

    fn open_is_complete(&self) -> bool {
        match &self.open {
            None => true,
            Some(UnfinishedMeasure::Fence(p)) => p.len() >= 2,
            Some(UnfinishedMeasure::Curtain { points, .. }) => points.len() >= 2,
            Some(UnfinishedMeasure::Zone { second, .. }) => second.is_some(),
        }
    }

    fn open_is_full(&self) -> bool {
        let m = &self.spec.cell.file.measures;
        match &self.open {
            None => true,
            Some(UnfinishedMeasure::Fence(p)) => p.len() >= m.physical_barrier.max_points,
            Some(UnfinishedMeasure::Curtain { points, .. }) => points.len() >= m.detection_barrier.max_points,
            Some(UnfinishedMeasure::Zone { window, .. }) => window.is_some(),
        }
    }

    /// Valid action types: P+ while a measure is open and not full; a new measure only
    /// when the open one is complete (a zone also only below `max_zones`); END once
    /// nothing is incomplete.
    pub fn mask(&self) -> [bool; 5] {
        let complete = self.open_is_complete();
        let zones = self.measures.iter().filter(|m| matches!(m, Measure::TcpZone(_))).count()
            + matches!(self.open, Some(UnfinishedMeasure::Zone { .. })) as usize;
        let zones_left = zones < self.spec.cell.max_zones();
        [complete, complete, complete && zones_left, self.open.is_some() && !self.open_is_full(), complete]
    }

    /// Which of the three parameters an action of `kind` would use now: the learner's
    /// log-probability sums only those. PB and DB use p.xy (first point, window), TCP
    /// p.xyz (first corner); P+ uses p.xy for a barrier point, p.xyz for a zone's second
    /// corner and p.xy for its window; END none.
    pub fn params_used(&self, kind: ActionType) -> [bool; 3] {
        const XY: [bool; 3] = [true, true, false];
        const XYZ: [bool; 3] = [true; 3];
        match kind {
            ActionType::Fence | ActionType::Curtain => XY,
            ActionType::Zone => XYZ,
            ActionType::End => [false; 3],
            ActionType::Point => match &self.open {
                Some(UnfinishedMeasure::Zone { second: None, .. }) => XYZ,
                Some(_) => XY,
                None => [false; 3],
            },
        }
    }

    /// Applies one action. Invalid types (masked out) are refused by the mask; a
    /// caller that sends one anyway gets it treated as END.
    pub fn step(&mut self, action: Action) -> Step {
        let spec = self.spec.clone();
        let mask = self.mask();
        let kind = if mask[action.kind as usize] { action.kind } else { ActionType::End };
        let mut token = [0f32; ACTION_TOKEN];
        token[kind as usize] = 1.0;
        for k in 0..3 {
            token[5 + k] = action.p[k].clamp(-1.0, 1.0);
        }
        if self.tokens.len() < spec.max_actions() {
            self.tokens.push(token);
        }
        let mut outcome = Step { reward: 0.0, terminated: false, truncated: false, success: false, rejected: false };
        match kind {
            ActionType::Point => match &mut self.open {
                Some(UnfinishedMeasure::Fence(points)) | Some(UnfinishedMeasure::Curtain { points, .. }) => {
                    points.push(spec.floor_point(action.p))
                }
                Some(UnfinishedMeasure::Zone { second, window, .. }) => match second {
                    None => *second = Some(spec.space_point(action.p)),
                    Some(_) => *window = Some(spec.window(action.p)),
                },
                None => {}
            },
            ActionType::End | ActionType::Fence | ActionType::Curtain | ActionType::Zone => {
                if let Some(open) = self.open.take() {
                    self.complete(open, &mut outcome);
                }
                self.open = match kind {
                    ActionType::Fence => Some(UnfinishedMeasure::Fence(vec![spec.floor_point(action.p)])),
                    ActionType::Curtain => {
                        Some(UnfinishedMeasure::Curtain { window: spec.window(action.p), points: Vec::new() })
                    }
                    ActionType::Zone => {
                        Some(UnfinishedMeasure::Zone { first: spec.space_point(action.p), second: None, window: None })
                    }
                    _ => None,
                };
                if kind == ActionType::End {
                    outcome.terminated = true;
                }
            }
        }
        if !outcome.success && !outcome.terminated && self.tokens.len() >= spec.max_actions() {
            // The last action may have finished a measure that no later action will
            // complete: apply (or reject) it before the episode is cut off.
            if let Some(open) = self.open.take() {
                self.complete(open, &mut outcome);
            }
            outcome.truncated = !outcome.success;
        }
        if outcome.success {
            outcome.terminated = true;
        }
        outcome
    }

    /// Applies or rejects a completed measure and prices the change.
    fn complete(&mut self, open: UnfinishedMeasure, outcome: &mut Step) {
        let spec = self.spec.clone();
        let measure = match open {
            UnfinishedMeasure::Fence(points) => Measure::PhysicalBarrier(PhysicalBarrier { points }),
            UnfinishedMeasure::Curtain { window, points } => {
                Measure::DetectionBarrier(DetectionBarrier { points, active_s: window })
            }
            UnfinishedMeasure::Zone { first, second, window } => {
                let second = second.unwrap_or(first);
                let lo = [first[0].min(second[0]), first[1].min(second[1]), first[2].min(second[2])];
                let hi = [first[0].max(second[0]), first[1].max(second[1]), first[2].max(second[2])];
                // The zone the policy points at, as the safety controller can take it.
                let zone = TcpZone { min_m: lo, max_m: hi, active_s: window, speed_limit_mps: None };
                Measure::TcpZone(fit_zone(&zone, &spec.cell.controller, &spec.cell.zone_bounds()))
            }
        };
        let reject = |env: &mut Env, outcome: &mut Step, count: fn(&mut Rejections) -> &mut u64| {
            *count(&mut env.rejections) += 1;
            outcome.rejected = true;
            outcome.reward -= spec.cell.file.reward.invalid_penalty;
        };
        if validate_measure(&measure, &spec.cell).is_err() {
            return reject(self, outcome, |r| &mut r.invalid_geometry);
        }
        match quick_refusal(&spec.cell, &spec.scene, &spec.model, &self.measures, &measure, &mut self.floor_cache.floor)
        {
            Some(Refusal::BarrierHit) => return reject(self, outcome, |r| &mut r.barrier_hit),
            Some(Refusal::CurtainIneffective) => return reject(self, outcome, |r| &mut r.curtain_ineffective),
            Some(Refusal::MhaaBlocked) => return reject(self, outcome, |r| &mut r.mhaa_blocked),
            None => {}
        }
        let mut trial = self.measures.clone();
        trial.push(measure);
        let hints: Vec<f64> = self.applied.zones.iter().map(|z| z.share()).collect();
        let applied =
            apply_measures_cached(&spec.cell, &spec.scene, &spec.model, &trial, &mut self.floor_cache, &hints);
        let new = trial.len() - 1;
        if applied.barrier_hits.iter().any(|h| h.measure == new) {
            return reject(self, outcome, |r| &mut r.barrier_hit);
        }
        if applied.curtains.iter().any(|c| c.measure == new && !c.effective_in_window()) {
            return reject(self, outcome, |r| &mut r.curtain_ineffective);
        }
        if applied.assessment.mhaa_blocked.len() > self.applied.assessment.mhaa_blocked.len() {
            return reject(self, outcome, |r| &mut r.mhaa_blocked);
        }
        let figures = RewardFigures::of(&applied, &spec.cell, spec.cost_of(&applied, trial.len()).total);
        outcome.reward += reward(&spec, &self.figures, &figures);
        if figures.success {
            outcome.reward += spec.cell.file.reward.success_bonus;
            outcome.success = true;
        }
        let grid = &spec.cell.grid;
        match &trial[new] {
            Measure::PhysicalBarrier(b) => self.fence_cells.union_with(&barrier_cells(
                grid,
                &b.points,
                spec.cell.file.measures.physical_barrier.thickness_m,
            )),
            Measure::DetectionBarrier(b) => {
                let mut bits = BitGrid::for_grid(grid);
                for w in b.points.windows(2) {
                    rasterize_segment_supercover(grid, w[0], w[1], &mut bits);
                }
                self.curtain_cells.push((b.active_s, bits));
            }
            Measure::TcpZone(_) => {}
        }
        self.measures = trial;
        self.applied = Arc::new(applied);
        self.figures = figures;
    }

    /// Writes the observation into `grids`, `tcp`, `actions` and `mask` (sizes of
    /// [`EnvSpec::observation_sizes`]), allocating nothing.
    pub fn observe(&self, grids: &mut [f32], tcp: &mut [f32], actions: &mut [f32], mask: &mut [f32]) {
        let spec = &*self.spec;
        let (nt, nh, nw) = (spec.config.frames, spec.config.rows, spec.config.cols);
        let cells = nh * nw;
        let c = CHANNELS.len();
        grids.fill(0.0);
        let cond = &self.applied.conditions;
        let a = &self.applied.assessment;
        for t in 0..nt {
            let frame = &mut grids[t * c * cells..(t + 1) * c * cells];
            let mut put = |channel: usize, bits: &BitGrid| {
                for (x, y) in bits.iter_set() {
                    frame[channel * cells + y * nw + x] = 1.0;
                }
            };
            put(0, &spec.scene.wc);
            put(1, &spec.scene.ro[t]);
            put(2, cond.sro_at(&spec.scene, t));
            put(5, &a.haa[t]);
            put(6, &spec.mhaa);
            put(3, &self.fence_cells);
            let time = spec.scene.times_s[t];
            for (window, bits) in &self.curtain_cells {
                if in_window(Some(*window), time) {
                    put(4, bits);
                }
            }
            let r = &a.r_grid[t * cells..(t + 1) * cells];
            for (o, l) in frame[7 * cells..8 * cells].iter_mut().zip(r) {
                *o = *l as f32 / 5.0;
            }
        }
        let width = spec.tcp_width();
        tcp.fill(0.0);
        let g = &spec.cell.grid;
        let norm = |v: f64, lo: f64, span: f64| (2.0 * (v - lo) / span - 1.0) as f32;
        let zone_z = |z: f64| match spec.observation {
            Observation::V1 => (z / ZONE_MAX_HEIGHT_M) as f32,
            Observation::V2 => norm(z, 0.0, ZONE_MAX_HEIGHT_M),
        };
        let (sx, sy) = (g.nx as f64 * g.cell_m, g.ny as f64 * g.cell_m);
        for t in 0..nt {
            let row = &mut tcp[t * width..(t + 1) * width];
            let p = spec.scene.tcp_pos[t];
            row[0] = norm(p.x, g.origin_m[0], sx);
            row[1] = norm(p.y, g.origin_m[1], sy);
            row[2] = norm(p.z, 0.0, ZONE_MAX_HEIGHT_M);
            let mut k = 0;
            for m in &self.measures {
                if let Measure::TcpZone(z) = m {
                    let active = in_window(z.active_s, spec.scene.times_s[t]);
                    if active && 3 + 6 * k + 6 <= width {
                        let o = &mut row[3 + 6 * k..3 + 6 * k + 6];
                        o[0] = norm(z.min_m[0], g.origin_m[0], sx);
                        o[1] = norm(z.min_m[1], g.origin_m[1], sy);
                        o[2] = zone_z(z.min_m[2]);
                        o[3] = norm(z.max_m[0], g.origin_m[0], sx);
                        o[4] = norm(z.max_m[1], g.origin_m[1], sy);
                        o[5] = zone_z(z.max_m[2]);
                    }
                    k += 1;
                }
            }
        }
        actions.fill(0.0);
        for (i, tok) in self.tokens.iter().enumerate() {
            actions[i * ACTION_TOKEN..(i + 1) * ACTION_TOKEN].copy_from_slice(tok);
        }
        for (o, m) in mask.iter_mut().zip(self.mask()) {
            *o = m as u8 as f32;
        }
    }
}

/// The reward of a change from `old` to `new` figures (README, "The decision process"):
/// the risk removed — probability of contact and risk levels, each relative to the
/// cell's own baseline so that neither vanishes with the grid's extent (0 when its
/// baseline is 0) — less the user's cost added (`riskrl_core::cost`), so that the policy is
/// pushed towards what the user would pick, not only towards the first success.
pub fn reward(spec: &EnvSpec, old: &RewardFigures, new: &RewardFigures) -> f64 {
    let k = &spec.cell.file.reward;
    let rel = |d: f64, b: f64| if b > 0.0 { d / b } else { 0.0 };
    let d_po = rel(new.po_sum - old.po_sum, spec.baseline.po_sum);
    let d_r = rel(new.r_sum as f64 - old.r_sum as f64, 5.0 * spec.baseline_r_entries as f64);
    -k.alpha_po * d_po - d_r - k.cost * (new.cost - old.cost)
}

/// E environments stepped in parallel (rayon), deterministic: each environment's
/// outcome depends only on its own actions.
pub struct VecEnv {
    pub envs: Vec<Env>,
}

impl VecEnv {
    pub fn new(spec: Arc<EnvSpec>, count: usize) -> VecEnv {
        VecEnv { envs: (0..count).map(|_| Env::new(spec.clone())).collect() }
    }

    /// Steps every environment with its action; finished episodes are reset.
    pub fn step(&mut self, actions: &[Action], out: &mut [Step]) {
        self.envs.par_iter_mut().zip(actions.par_iter()).zip(out.par_iter_mut()).for_each(|((env, a), o)| {
            *o = env.step(*a);
            if o.terminated || o.truncated {
                env.reset();
            }
        });
    }

    pub fn rejections(&self) -> Rejections {
        let mut r = Rejections::default();
        for e in &self.envs {
            r.add(&e.rejections);
        }
        r
    }
}

/// A from-scratch assessment of the environment's measures, for checking its state.
pub fn fresh_figures(env: &Env) -> RewardFigures {
    let spec = &env.spec;
    let applied = apply_measures(&spec.cell, &spec.scene, &spec.model, &env.measures);
    RewardFigures::of(&applied, &spec.cell, spec.cost_of(&applied, env.measures.len()).total)
}
