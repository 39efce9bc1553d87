//! `riskrl train`: PPO on the risk environment of one or more cells, with metrics
//! (JSONL), checkpoints (safetensors plus a JSON of the configuration), resume, and
//! the best deterministic episode written as a measures file that `verify` accepts.

use std::fs::OpenOptions;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::{Deserialize, Serialize};
use tch::{Device, Kind, Tensor, nn};

use super::imitate::{self, ImitatedCell, ImitationOptions, ImitationRecord};
use super::policy::{ObsDims, PolicyConfig, RiskPolicy};
use super::ppo::{ActorCritic, ObsBatch, Ppo, PpoConfig, RateAnchor, UpdateStats, deterministic_action};
use super::risk_env::{RiskVecEnv, observe_one};
use super::{EnvShape, file_error as runtime, safe_file_stem};
use riskrl_advise::env::{ACTION_TOKEN, ACTION_TYPES, Action, CHANNELS, Env, EnvConfig, EnvSpec, Episode, Observation};
use riskrl_advise::onnx::contract::{TrainedCell, TrainingSummary, cell_digest};
use riskrl_advise::onnx::training_set::{CellTraits, TrainingSet};
use riskrl_advise::propose::{file_form, measures_file_text};
use riskrl_core::error::{Error, InputError};
use riskrl_core::loaded::AssessedCell;
use riskrl_core::measures::{Measure, validate_measure};
use riskrl_core::svg::{CurvePoint, learning_curve};
use riskrl_core::text::shown_path;

/// Steps per environment per rollout: two episodes of 16 actions.
const ROLLOUT_STEPS: usize = 32;

/// Files in the output folder.
const CHECKPOINT_JSON: &str = "checkpoint.json";
const CHECKPOINT_WEIGHTS: &str = "policy.safetensors";
/// Adam's moments and step count.
const CHECKPOINT_OPTIMISER: &str = "optimiser.safetensors";
const METRICS: &str = "metrics.jsonl";
const POLICY_ONNX: &str = "policy.onnx";
const BEST_POLICY_ONNX: &str = "best-policy.onnx";
const LEARNING_CURVE: &str = "learning-curve.svg";
/// Largest metrics file read back for the curve: a line per update is under 1 kB.
const METRICS_MAX_BYTES: u64 = 256 << 20;
/// Largest checkpoint JSON read back: it is a few hundred bytes.
const CHECKPOINT_JSON_MAX_BYTES: u64 = 1 << 20;
/// Policy resolution bounds: the 8 × 8 patch encoder needs 8 cells a side; beyond 128
/// a rollout no longer fits memory (bytes per grid value, 16 frames × 8 channels); a
/// cycle needs 2 frames (`propose` refuses a policy of fewer).
const MIN_GRID: usize = 8;
const MAX_GRID: usize = 128;
const MIN_FRAMES: usize = 2;
const MAX_FRAMES: usize = 64;
/// Most environments stepped together: [`MEMORY_BUDGET_BYTES`] decides below it.
const MAX_ENVS: usize = 10_000;
/// Most environment steps of a run: 30 years at 10 000 steps/s; a larger number is a typo.
const MAX_STEPS: u64 = 10_000_000_000_000;
/// What a run may allocate, estimated from its sizes before anything is allocated
/// ([`memory_estimate`]): the memory of a large workstation. A run over it is refused
/// with the estimate, not killed by the system halfway.
pub const MEMORY_BUDGET_BYTES: u64 = 16 << 30;
/// What one environment keeps once its caches of frame results, floor states and
/// stopping footprints are full: a part of its own and a part per grid cell of the
/// policy resolution. Twice what `tests/env.rs` (`environment_memory_once_its_caches_are_full`)
/// measured on workspace-sharing, 10.5 MB at 32 × 32 cells and 16.7 MB at 64 × 64,
/// whatever the frames and surface points: a cell of more areas keeps more.
const ENV_BASE_BYTES: u64 = 16 << 20;
const ENV_BYTES_PER_CELL: u64 = 4 << 10;
/// libtorch's activations and gradients of a batch, per f32 of its observations: the
/// grids with coordinate channels, the convolutions' outputs and their gradients.
const ACTIVATION_BYTES_PER_INPUT_VALUE: u64 = 24;
/// Largest checkpoint weights or optimiser file read: a network of
/// [`MAX_POLICY_PARAMETERS`] is 64 MB, its Adam moments twice that.
const CHECKPOINT_TENSORS_MAX_BYTES: u64 = 256 << 20;
/// Most parameters of a network: its policy file must stay under the 64 MB that
/// `propose` reads (`onnx::runtime::MAX_MODEL_BYTES`, 4 bytes a parameter).
const MAX_POLICY_PARAMETERS: u64 = riskrl_advise::onnx::runtime::MAX_MODEL_BYTES / 4;
/// Episodes over which the mean and max return and the success rate are taken (as the
/// learning curves of the paper's Figure 5).
const STATS_EPISODES: usize = 1000;

/// What `riskrl train` was asked to do.
#[derive(Debug, Clone)]
pub struct TrainOptions {
    pub cells: Vec<PathBuf>,
    /// Total environment steps, counted across resumes.
    pub steps: u64,
    pub envs: usize,
    pub seed: u64,
    pub cuda: bool,
    pub out: PathBuf,
    pub resume: bool,
    pub env: EnvConfig,
    /// Iterations between deterministic evaluations and checkpoints.
    pub eval_every: u64,
    /// PPO epochs per update and minibatches per epoch of a new run (a resumed run
    /// keeps its checkpoint's).
    pub epochs: usize,
    pub minibatches: usize,
    /// The network of a new run (a resumed run keeps its checkpoint's).
    pub policy: PolicyConfig,
    pub progress: bool,
    /// Clone an expert's answers before PPO (`--imitate`); a resumed run that has
    /// cloned already does not clone again.
    pub imitate: Option<ImitationOptions>,
}

/// The checkpoint's JSON: everything needed to rebuild the network and go on.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Checkpoint {
    pub riskrl: String,
    pub cells: Vec<String>,
    pub seed: u64,
    pub global_step: u64,
    pub iteration: u64,
    pub episodes: u64,
    pub env: EnvConfig,
    pub policy: PolicyConfig,
    pub ppo: PpoConfig,
    pub dims: ObsDims,
    /// Best deterministic return per cell so far (None: no accepted episode yet).
    pub best_return: Vec<Option<f64>>,
    /// The training cells' names and file digests, for the policy file's metadata.
    #[serde(default)]
    pub cell_files: Vec<TrainedCell>,
    #[serde(default)]
    pub envs: usize,
    /// Wall time of training so far, over every resumed run, s.
    #[serde(default)]
    pub wall_s: f64,
    /// The deterministic evaluation of `best-policy.onnx`.
    #[serde(default)]
    pub best_policy: Option<BestPolicy>,
    /// The observation encoding the network was trained on (checkpoints written
    /// before the key existed are version 1).
    #[serde(default = "observation_v1")]
    pub observation: Observation,
    /// Where the learning-rate schedule stands (absent in older checkpoints: worked
    /// out from their step count, [`rate_anchor_of_older`]).
    #[serde(default)]
    pub rate_anchor: Option<RateAnchor>,
    /// The ranges of the training cells' features, for the policy file's metadata.
    #[serde(default)]
    pub training_set: Option<TrainingSet>,
    /// What cloning the expert did, when the run began with it.
    #[serde(default)]
    pub imitation: Option<ImitationRecord>,
}

fn observation_v1() -> Observation {
    Observation::V1
}

/// How well the best policy so far did in its deterministic evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BestPolicy {
    pub steps: u64,
    /// Cells on which its deterministic episode was accepted at the cell's own resolution.
    pub accepted_cells: usize,
    pub mean_return: f64,
}

impl BestPolicy {
    fn beats(&self, other: &BestPolicy) -> bool {
        (self.accepted_cells, self.mean_return) > (other.accepted_cells, other.mean_return)
    }
}

/// One cell: at the policy resolution for training, at its own for verification.
struct TrainCell {
    assessed: AssessedCell,
    file: TrainedCell,
    spec: Arc<EnvSpec>,
    best_return: Option<f64>,
    measures_path: PathBuf,
}

/// A deterministic episode (argmax type, mean parameters).
#[derive(Debug, Clone, Serialize)]
pub struct Evaluation {
    pub cell: String,
    #[serde(rename = "return")]
    pub ret: f64,
    /// Success at the policy resolution.
    pub success: bool,
    /// Verified at the cell's own resolution (only checked for a new best success).
    pub accepted: Option<bool>,
    pub measures: usize,
}

pub struct Trainer {
    options: TrainOptions,
    pub ppo: Ppo<RiskPolicy>,
    env: RiskVecEnv,
    cells: Vec<TrainCell>,
    dims: ObsDims,
    started: Instant,
    steps_at_start: u64,
    /// Training wall time of the runs before a resume, s.
    wall_before_s: f64,
    best_policy: Option<BestPolicy>,
    /// The ranges of the training cells' features, for the checkpoint.
    training_set: TrainingSet,
    imitation: Option<ImitationRecord>,
}

impl Trainer {
    /// Loads every cell (exit 2 for one that does not load, before any training) and
    /// builds a fresh network, or the checkpoint's with `--resume`. Every size is
    /// checked, and the memory the run will need estimated against
    /// [`MEMORY_BUDGET_BYTES`], before anything sized by them is allocated.
    pub fn new(options: TrainOptions) -> Result<Trainer, Error> {
        keep_freed_memory();
        check_options(&options)?;
        let device = if options.cuda {
            if !tch::Cuda::is_available() {
                return Err(Error::usage(
                    "--device",
                    "cuda was asked for but libtorch sees no CUDA GPU; use --device cpu",
                ));
            }
            Device::Cuda(0)
        } else {
            Device::Cpu
        };
        let checkpoint = if options.resume { Some(read_checkpoint(&options.out, "--resume")?) } else { None };
        if let Some(c) = &checkpoint
            && c.observation != Observation::CURRENT
        {
            return Err(Error::Input(InputError::new(
                &options.out.join(CHECKPOINT_JSON),
                "observation",
                format!(
                    "the network was trained on observations of version {} (docs/training.md, \"Observations\"); this \
                     riskrl trains version {}: start a new run (`riskrl export` still writes its policy)",
                    u32::from(c.observation),
                    u32::from(Observation::CURRENT)
                ),
            )));
        }
        let env_config = checkpoint.as_ref().map_or(options.env, |c| c.env);
        let mut cells: Vec<TrainCell> = Vec::new();
        for path in &options.cells {
            let assessed = AssessedCell::load(path)?;
            let stem = safe_file_stem(&assessed.cell.file.name);
            // Names that read alike as file names would share one measures file.
            if let Some(other) = cells.iter().find(|c| safe_file_stem(&c.file.name).eq_ignore_ascii_case(&stem)) {
                return Err(Error::Input(InputError::new(
                    path,
                    "name",
                    format!(
                        "the cell `{}` and the cell `{}` of {} both write best-{stem}.measures.yaml; give them names \
                         that differ in letters or digits",
                        riskrl_core::text::quote(&assessed.cell.file.name),
                        riskrl_core::text::quote(&other.file.name),
                        shown_path(&other.assessed.cell.path)
                    ),
                )));
            }
            let spec = Arc::new(EnvSpec::new(&assessed.cell, env_config)?);
            let sha256 = cell_digest(&assessed.cell).map_err(|m| Error::Input(InputError::new(path, "", m)))?;
            let digest = TrainedCell { name: assessed.cell.file.name.clone(), sha256 };
            cells.push(TrainCell {
                assessed,
                file: digest,
                spec,
                best_return: None,
                measures_path: options.out.join(format!("best-{stem}.measures.yaml")),
            });
        }
        let traits: Vec<CellTraits> =
            cells.iter().map(|c| CellTraits::of(&c.assessed.cell, &c.assessed.scene.robot.name)).collect();
        let training_set = TrainingSet::of(&traits);
        let shape = RiskVecEnv::shape_of(cells[0].spec.observation_sizes());
        let dims = obs_dims(&cells[0].spec, &shape);
        let (policy, mut ppo_config, seed) = match &checkpoint {
            Some(c) => {
                if c.dims != dims {
                    return Err(Error::usage(
                        "--resume",
                        "the checkpoint was trained on cells of another observation size",
                    ));
                }
                (c.policy, c.ppo.clone(), c.seed)
            }
            None => (options.policy, risk_ppo_config(&options), options.seed),
        };
        check_memory(options.envs, &ppo_config, &dims)?;
        let specs: Vec<Arc<EnvSpec>> = cells.iter().map(|c| c.spec.clone()).collect();
        let resumed_at = checkpoint.as_ref().map_or(0, |c| c.global_step);
        let env = RiskVecEnv::new(&specs, options.envs, seed ^ resumed_at).map_err(|m| Error::usage("CELL", m))?;
        std::fs::create_dir_all(&options.out).map_err(|e| {
            Error::usage(
                "--out",
                format!("cannot create {}: {}", shown_path(&options.out), riskrl_core::files::plain_io_error(&e)),
            )
        })?;
        ppo_config.total_steps = options.steps;
        // A resumed run draws fresh samples (and cells) rather than repeating the first ones.
        tch::manual_seed((seed ^ resumed_at) as i64);
        let mut vs = nn::VarStore::new(device);
        let net = RiskPolicy::new(&vs.root(), dims, policy);
        if checkpoint.is_some() {
            load_weights(&mut vs, &options.out)?;
        }
        let mut ppo = Ppo::new(ppo_config, vs, net, shape, options.envs, seed ^ resumed_at);
        if checkpoint.is_some() {
            let path = options.out.join(CHECKPOINT_OPTIMISER);
            let state = read_safetensors(&path)?;
            ppo.opt.load_state(&state).map_err(|m| checkpoint_file(&path, m))?;
        }
        if let Some(c) = &checkpoint {
            ppo.global_step = c.global_step;
            ppo.iteration = c.iteration;
            ppo.episodes = c.episodes;
            ppo.rate_anchor = c.rate_anchor.unwrap_or_else(|| rate_anchor_of_older(c, options.envs));
            for (cell, best) in cells.iter_mut().zip(&c.best_return) {
                cell.best_return = *best;
            }
        }
        let wall_before_s = checkpoint.as_ref().map_or(0.0, |c| c.wall_s);
        let best_policy = checkpoint.as_ref().and_then(|c| c.best_policy.clone());
        let imitation = checkpoint.as_ref().and_then(|c| c.imitation.clone());
        Ok(Trainer {
            imitation,
            steps_at_start: ppo.global_step,
            options,
            ppo,
            env,
            cells,
            dims,
            started: Instant::now(),
            wall_before_s,
            best_policy,
            training_set,
        })
    }

    /// Trains until `--steps`, evaluating and saving every `eval_every` iterations and
    /// at the end.
    pub fn run(&mut self) -> Result<Vec<Evaluation>, Error> {
        let mut last = Vec::new();
        if let Some(options) = self.options.imitate.clone()
            && self.imitation.is_none()
        {
            self.imitate(&options)?;
            last = self.evaluate()?;
            self.save()?;
        }
        let bar = self.progress_bar();
        while self.ppo.global_step < self.options.steps {
            if let Some(e) = self.update()? {
                last = e;
            }
            bar.set_position(self.ppo.global_step);
            bar.set_message(self.summary_line());
        }
        bar.finish_and_clear();
        Ok(last)
    }

    /// Clones the expert's answers on the training cells (`learn::imitate`), each
    /// pass logged to the metrics.
    fn imitate(&mut self, options: &ImitationOptions) -> Result<(), Error> {
        let cells: Vec<ImitatedCell> = self
            .cells
            .iter()
            .map(|c| ImitatedCell {
                path: &c.assessed.cell.path,
                name: &c.file.name,
                sha256: &c.file.sha256,
                assessed: &c.assessed,
                spec: &c.spec,
            })
            .collect();
        let imitate::Answers { answers, from_reference, expert_s, expert_sha256 } =
            imitate::demonstrations(&cells, options, &self.options.out, self.options.progress)?;
        let started = Instant::now();
        let replayed = imitate::replay(&cells, &answers);
        let metrics = self.options.out.join(METRICS);
        let mut log = |epoch: usize, nll: f64, held_out: Option<f64>| {
            let line = serde_json::json!({
                "imitation_epoch": epoch,
                "nll": nll,
                "held_out_nll": held_out,
                "wall_s": started.elapsed().as_secs_f64(),
            });
            append_line(&metrics, &line.to_string())
        };
        let (kept_epoch, nll, held_out_nll) =
            imitate::clone_expert(&mut self.ppo, &replayed, options.epochs, self.options.progress, &mut log)?;
        self.imitation = Some(ImitationRecord {
            expert: shown_path(&options.expert),
            expert_sha256,
            polish_moves: options.polish_moves,
            cells: cells.len(),
            accepted: replayed.answers,
            from_reference,
            replay_success: replayed.success,
            samples: replayed.train.len(),
            held_out_samples: replayed.held_out.len(),
            epochs: options.epochs,
            kept_epoch,
            nll,
            held_out_nll,
            expert_s,
            cloning_s: started.elapsed().as_secs_f64(),
        });
        Ok(())
    }

    /// One PPO update, logged; every `eval_every` updates and at `--steps` also the
    /// deterministic evaluations (returned) and a checkpoint.
    pub fn update(&mut self) -> Result<Option<Vec<Evaluation>>, Error> {
        let stats = self.ppo.iterate(&mut self.env);
        let done = self.ppo.global_step >= self.options.steps;
        let evaluations = if done || self.ppo.iteration.is_multiple_of(self.options.eval_every) {
            Some(self.evaluate()?)
        } else {
            None
        };
        self.log(&stats, evaluations.as_deref())?;
        if evaluations.is_some() {
            // After the log line, so that the learning curve has this update.
            self.save()?;
        }
        Ok(evaluations)
    }

    fn progress_bar(&self) -> ProgressBar {
        if !self.options.progress {
            return ProgressBar::hidden();
        }
        let bar = ProgressBar::with_draw_target(Some(self.options.steps), ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template("train [{bar:30}] {pos}/{len} steps {elapsed} {msg}") {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_position(self.ppo.global_step);
        bar
    }

    /// Steps per second of this process (a resumed run counts from its own start).
    pub fn steps_per_second(&self) -> f64 {
        (self.ppo.global_step - self.steps_at_start) as f64 / self.started.elapsed().as_secs_f64().max(1e-9)
    }

    pub fn summary_line(&self) -> String {
        let pct = |v: Option<f64>| v.map_or("-".into(), |v| format!("{:.0} %", 100.0 * v));
        let ret = self.ppo.mean_return().map_or("-".into(), |v| format!("{v:.3}"));
        format!("{:.0} steps/s, mean return {ret}, success {}", self.steps_per_second(), pct(self.ppo.success_rate()))
    }

    fn log(&self, s: &UpdateStats, evaluations: Option<&[Evaluation]>) -> Result<(), Error> {
        let max_return = self
            .ppo
            .recent
            .iter()
            .map(|e| e.ret as f64)
            .fold(None, |m: Option<f64>, r| Some(m.map_or(r, |m| m.max(r))));
        let line = serde_json::json!({
            "steps": self.ppo.global_step,
            "iteration": self.ppo.iteration,
            "wall_s": self.started.elapsed().as_secs_f64(),
            "sps": self.steps_per_second(),
            "episodes": self.ppo.episodes,
            "return_mean": self.ppo.mean_return(),
            "return_max": max_return,
            "success_rate": self.ppo.success_rate(),
            "policy_loss": s.policy_loss,
            "value_loss": s.value_loss,
            "entropy": s.entropy,
            "approx_kl": s.approx_kl,
            "clipfrac": s.clip_fraction,
            "explained_variance": s.explained_variance,
            "learning_rate": s.learning_rate,
            "env_s": s.env_s,
            "forward_s": s.forward_s,
            "update_s": s.update_s,
            "deterministic": evaluations,
        });
        append_line(&self.options.out.join(METRICS), &line.to_string())
    }

    /// One deterministic episode per cell. A success is verified at the cell's own
    /// resolution; an accepted one better than the cell's best so far is written as its
    /// measures file. A policy whose deterministic episodes are accepted on more cells
    /// (then: with a higher mean return) than any before is written as
    /// `best-policy.onnx`: later updates can lose what an earlier one had found.
    pub fn evaluate(&mut self) -> Result<Vec<Evaluation>, Error> {
        let mut out = Vec::new();
        for cell in &mut self.cells {
            let (measures, ret, success) = deterministic_episode(&self.ppo.net, &cell.spec, self.ppo.device());
            let mut accepted = None;
            if success {
                let file = file_form(&measures, &cell.assessed.cell);
                let ok = file.iter().all(|m| validate_measure(m, &cell.assessed.cell).is_ok())
                    && cell.assessed.verify(&file).1.summary.accepted;
                accepted = Some(ok);
                if ok && cell.best_return.is_none_or(|b| ret > b) {
                    cell.best_return = Some(ret);
                    let text = measures_file_text(&file, &cell.assessed.cell, true, "PPO policy");
                    std::fs::write(&cell.measures_path, text).map_err(|e| runtime("write", &cell.measures_path, e))?;
                }
            }
            out.push(Evaluation {
                cell: cell.assessed.cell.file.name.clone(),
                ret,
                success,
                accepted,
                measures: measures.len(),
            });
        }
        let score = BestPolicy {
            steps: self.ppo.global_step,
            accepted_cells: out.iter().filter(|e| e.accepted == Some(true)).count(),
            mean_return: out.iter().map(|e| e.ret).sum::<f64>() / out.len() as f64,
        };
        if score.accepted_cells > 0 && self.best_policy.as_ref().is_none_or(|b| score.beats(b)) {
            self.best_policy = Some(score);
            let c = self.checkpoint();
            write_onnx(&self.ppo.vs, &c, &self.options.out.join(BEST_POLICY_ONNX))?;
        }
        Ok(out)
    }

    /// Writes the network (safetensors), the checkpoint JSON beside it and the policy
    /// as ONNX (`policy.onnx`, what `riskrl propose --model` reads).
    pub fn save(&self) -> Result<(), Error> {
        let weights = self.options.out.join(CHECKPOINT_WEIGHTS);
        self.ppo.vs.save(&weights).map_err(|e| runtime("write", &weights, e))?;
        let optimiser = self.options.out.join(CHECKPOINT_OPTIMISER);
        Tensor::write_safetensors(&self.ppo.opt.state(), &optimiser).map_err(|e| runtime("write", &optimiser, e))?;
        let c = self.checkpoint();
        let path = self.options.out.join(CHECKPOINT_JSON);
        let text = serde_json::to_string_pretty(&c).map_err(|e| runtime("write", &path, e))?;
        std::fs::write(&path, text + "\n").map_err(|e| runtime("write", &path, e))?;
        write_onnx(&self.ppo.vs, &c, &self.options.out.join(POLICY_ONNX))?;
        self.write_learning_curve()
    }

    /// `learning-curve.svg` from every line of metrics.jsonl (resumed runs included).
    fn write_learning_curve(&self) -> Result<(), Error> {
        let metrics = self.options.out.join(METRICS);
        let text = riskrl_core::files::read_capped_text(&metrics, "metrics file", METRICS_MAX_BYTES)
            .map_err(|m| runtime("read", &metrics, m))?;
        let points: Vec<CurvePoint> = text.lines().filter_map(curve_point).collect();
        let names: Vec<&str> = self.cells.iter().map(|c| c.assessed.cell.file.name.as_str()).collect();
        let path = self.options.out.join(LEARNING_CURVE);
        std::fs::write(&path, learning_curve(&names.join(", "), &points)).map_err(|e| runtime("write", &path, e))
    }

    fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            riskrl: env!("CARGO_PKG_VERSION").into(),
            cells: self.cells.iter().map(|c| c.assessed.cell.file.name.clone()).collect(),
            seed: self.options.seed,
            global_step: self.ppo.global_step,
            iteration: self.ppo.iteration,
            episodes: self.ppo.episodes,
            env: self.cells[0].spec.config,
            policy: *self.policy_config(),
            ppo: self.ppo.config.clone(),
            dims: self.dims,
            best_return: self.cells.iter().map(|c| c.best_return).collect(),
            cell_files: self.cells.iter().map(|c| c.file.clone()).collect(),
            envs: self.options.envs,
            wall_s: self.wall_before_s + self.started.elapsed().as_secs_f64(),
            best_policy: self.best_policy.clone(),
            observation: Observation::CURRENT,
            rate_anchor: Some(self.ppo.rate_anchor),
            training_set: Some(self.training_set.clone()),
            imitation: self.imitation.clone(),
        }
    }

    pub fn policy_config(&self) -> &PolicyConfig {
        self.ppo.net.config()
    }

    /// The measures file of the best deterministic episode of cell `i`, once one is accepted.
    pub fn best_measures_path(&self, i: usize) -> Option<&Path> {
        self.cells[i].best_return.map(|_| self.cells[i].measures_path.as_path())
    }
}

/// The command line's sizes, each in its range (exit 2 naming the option).
fn check_options(o: &TrainOptions) -> Result<(), Error> {
    if o.cells.is_empty() {
        return Err(Error::usage("CELL", "name at least one cell file to train on"));
    }
    if !(1..=MAX_ENVS).contains(&o.envs) {
        return Err(Error::usage("--envs", format!("environments are 1 to {MAX_ENVS}; got {}", o.envs)));
    }
    // Cloning alone (`--imitate` and no PPO) is 0 steps.
    let fewest = u64::from(o.imitate.is_none());
    if !(fewest..=MAX_STEPS).contains(&o.steps) {
        return Err(Error::usage("--steps", format!("steps are {fewest} to {MAX_STEPS}; got {}", o.steps)));
    }
    if o.eval_every == 0 {
        return Err(Error::usage("--eval-every", "evaluate at least every update (1 or more)"));
    }
    if o.policy.layers > MAX_LAYERS {
        return Err(Error::usage("--layers", format!("layers are 0 to {MAX_LAYERS}; got {}", o.policy.layers)));
    }
    if !(1..=MAX_EPOCHS).contains(&o.epochs) {
        return Err(Error::usage("--epochs", format!("epochs are 1 to {MAX_EPOCHS}; got {}", o.epochs)));
    }
    if !(1..=MAX_MINIBATCHES).contains(&o.minibatches) || o.minibatches > o.envs.saturating_mul(ROLLOUT_STEPS) {
        return Err(Error::usage(
            "--minibatches",
            format!(
                "minibatches are 1 to {MAX_MINIBATCHES} and at most the {} samples of a rollout; got {}",
                o.envs.saturating_mul(ROLLOUT_STEPS),
                o.minibatches
            ),
        ));
    }
    let c = o.env;
    if !(MIN_FRAMES..=MAX_FRAMES).contains(&c.frames) {
        return Err(Error::usage("--frames", format!("frames are {MIN_FRAMES} to {MAX_FRAMES}; got {}", c.frames)));
    }
    if !(MIN_GRID..=MAX_GRID).contains(&c.rows) || !(MIN_GRID..=MAX_GRID).contains(&c.cols) {
        return Err(Error::usage(
            "--grid",
            format!("the policy grid is {MIN_GRID} to {MAX_GRID} cells a side; got {}", c.rows),
        ));
    }
    Ok(())
}

/// Bytes a run of `envs` environments with these PPO settings and observations will
/// hold at most, estimated: the rollout (grid values a byte each, the rest as f32),
/// the step's observation rows, each environment's own state, and libtorch's
/// activations and gradients of the largest batch it evaluates (the environments at
/// a rollout step, or a minibatch in the update). Saturates rather than overflows.
pub fn memory_estimate(envs: usize, ppo: &PpoConfig, dims: &ObsDims) -> u64 {
    let u = |v: usize| v as u64;
    let samples = u(envs).saturating_mul(u(ppo.num_steps));
    let grid = u(dims.grid_len());
    let floats = u(dims.obs_len()) - grid;
    let (k, p) = (u(dims.types), u(dims.params));
    // Levels, f32 parts, masks and parameter use, kind, parameters, log-prob, value, reward, end.
    let per_sample = grid + 4 * floats + k + k * p + 8 + 4 * p + 4 + 4 + 4 + 1;
    let rollout = samples.saturating_mul(per_sample);
    // `obs` and `final_obs` of a step, and the tensor made of them.
    let step_rows = u(envs).saturating_mul(3 * 4 * u(dims.obs_len()));
    let states = u(envs).saturating_mul(ENV_BASE_BYTES + ENV_BYTES_PER_CELL * u(dims.rows * dims.cols));
    let minibatch = samples / u(ppo.num_minibatches.max(1));
    let rows = minibatch.max(u(envs));
    let network = rows.saturating_mul(u(dims.obs_len())).saturating_mul(ACTIVATION_BYTES_PER_INPUT_VALUE);
    rollout.saturating_add(step_rows).saturating_add(states).saturating_add(network)
}

/// Refuses a run whose [`memory_estimate`] is over [`MEMORY_BUDGET_BYTES`].
fn check_memory(envs: usize, ppo: &PpoConfig, dims: &ObsDims) -> Result<(), Error> {
    let bytes = memory_estimate(envs, ppo, dims);
    if bytes > MEMORY_BUDGET_BYTES {
        let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
        return Err(Error::usage(
            "--envs",
            format!(
                "{envs} environments of {} frames on {} × {} cells need about {:.1} GiB, over the budget of {:.0} GiB; \
                 use fewer --envs or a smaller --grid or --frames",
                dims.frames,
                dims.cols,
                dims.rows,
                gib(bytes),
                gib(MEMORY_BUDGET_BYTES)
            ),
        ));
    }
    Ok(())
}

/// The schedule's anchor of a checkpoint written before anchors were saved: its last
/// update as that riskrl scheduled it (the rate falling linearly from the configured
/// one to 0 at the checkpoint's own total steps).
fn rate_anchor_of_older(c: &Checkpoint, envs: usize) -> RateAnchor {
    // Checkpoints of the first riskrl runs did not record their environments.
    let envs = if c.envs > 0 { c.envs } else { envs };
    let batch = envs.saturating_mul(c.ppo.num_steps) as u64;
    let step = c.global_step.saturating_sub(batch);
    let left = 1.0 - step as f64 / c.ppo.total_steps.max(1) as f64;
    RateAnchor { step, rate: c.ppo.learning_rate * left.max(0.0) }
}

/// Every rollout step and minibatch allocates and frees tensors of megabytes. glibc
/// serves blocks over its mmap threshold (128 KiB to 32 MiB, adapting) by mmap and
/// hands them back at free, so each one costs page faults, most of a step's time in
/// the kernel (docs/benchmarks.md, "Freed tensors kept in the heap"). Raising the
/// threshold and the trim threshold keeps freed blocks in the heap for reuse.
pub fn keep_freed_memory() {
    const ONE_GIB: i32 = 1 << 30;
    // SAFETY: mallopt only sets allocator parameters; it is called before the
    // training allocates and takes plain integers.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, ONE_GIB);
        libc::mallopt(libc::M_TRIM_THRESHOLD, ONE_GIB);
    }
}

/// Appends one line to a log file (created if missing).
fn append_line(path: &Path, line: &str) -> Result<(), Error> {
    let mut file = OpenOptions::new().create(true).append(true).open(path).map_err(|e| runtime("write", path, e))?;
    writeln!(file, "{line}").map_err(|e| runtime("write", path, e))
}

/// PPO settings for the risk environment: CleanRL's defaults, with rollouts of 32
/// steps (two episodes of 16 actions), the epochs and minibatches asked for and the
/// statistics over 1000 episodes.
fn risk_ppo_config(o: &TrainOptions) -> PpoConfig {
    PpoConfig {
        num_steps: ROLLOUT_STEPS,
        update_epochs: o.epochs,
        num_minibatches: o.minibatches,
        stats_window: STATS_EPISODES,
        ..PpoConfig::default()
    }
}

/// The policy's observation layout for a cell's environment of that shape.
pub fn obs_dims(spec: &EnvSpec, shape: &EnvShape) -> ObsDims {
    let c = spec.config;
    ObsDims {
        frames: c.frames,
        channels: CHANNELS.len(),
        rows: c.rows,
        cols: c.cols,
        tcp_width: spec.tcp_width(),
        max_actions: spec.cell.file.measures.max_actions,
        action_token: ACTION_TOKEN,
        types: shape.action_types,
        params: shape.params,
    }
}

/// The policy of a checkpoint as an ONNX file.
fn write_onnx(vs: &nn::VarStore, c: &Checkpoint, path: &Path) -> Result<(), Error> {
    let training = TrainingSummary {
        cells: c.cell_files.clone(),
        steps: c.global_step,
        seed: c.seed,
        envs: c.envs,
        wall_s: c.wall_s,
        set: c.training_set.clone(),
    };
    let mut meta = super::export::metadata(&c.dims, c.env, training);
    meta.observation = c.observation;
    let model = super::export::policy_model(vs, &c.dims, &c.policy, &meta);
    // Through a temporary file and a rename: a `propose` reading the policy while
    // training writes it sees the old file or the new one, never half of one.
    let part = path.with_extension("onnx.part");
    std::fs::write(&part, riskrl_advise::onnx::graph::encode(&model)).map_err(|e| runtime("write", &part, e))?;
    std::fs::rename(&part, path).map_err(|e| runtime("write", path, e))
}

/// `riskrl export`: the policy of a training folder (or of its checkpoint.json) as
/// an ONNX file.
pub fn export_checkpoint(checkpoint: &Path, out: &Path) -> Result<(), Error> {
    let dir = if checkpoint.is_dir() {
        checkpoint
    } else if checkpoint.file_name().is_some_and(|n| n == CHECKPOINT_JSON) {
        checkpoint.parent().unwrap_or(Path::new("."))
    } else {
        return Err(Error::usage(
            "CHECKPOINT",
            format!("{} is neither a training folder nor its {CHECKPOINT_JSON}", shown_path(checkpoint)),
        ));
    };
    let c = read_checkpoint(dir, "CHECKPOINT")?;
    let mut vs = nn::VarStore::new(Device::Cpu);
    // Creating the network declares its variables in `vs`, which `load` then fills.
    RiskPolicy::new(&vs.root(), c.dims, c.policy);
    load_weights(&mut vs, dir)?;
    write_onnx(&vs, &c, out)
}

/// A checkpoint file that is missing, truncated or not what checkpoint.json describes:
/// bad input (exit 2), naming the file.
fn checkpoint_file(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Input(InputError::new(
        path,
        "",
        format!("not the tensors of this checkpoint: {}", riskrl_core::files::clip(&e.to_string().replace('\n', " "))),
    ))
}

/// The tensors of a checkpoint's safetensors file, refused (exit 2) when it is no
/// regular file, is over [`CHECKPOINT_TENSORS_MAX_BYTES`] or does not parse.
fn read_safetensors(path: &Path) -> Result<Vec<(String, Tensor)>, Error> {
    let len = riskrl_core::files::regular_file_len(path, "checkpoint file")
        .map_err(|m| Error::Input(InputError::new(path, "", m)))?;
    if len > CHECKPOINT_TENSORS_MAX_BYTES {
        return Err(Error::Input(InputError::new(
            path,
            "",
            format!("{len} bytes is over the {CHECKPOINT_TENSORS_MAX_BYTES} a checkpoint's tensors take"),
        )));
    }
    Tensor::read_safetensors(path).map_err(|e| checkpoint_file(path, e))
}

/// Fills the network's variables from `policy.safetensors` in `dir`: every variable,
/// of its shape (exit 2 naming the file otherwise).
fn load_weights(vs: &mut nn::VarStore, dir: &Path) -> Result<(), Error> {
    let path = dir.join(CHECKPOINT_WEIGHTS);
    let tensors: std::collections::HashMap<String, Tensor> = read_safetensors(&path)?.into_iter().collect();
    let _guard = tch::no_grad_guard();
    for (name, mut var) in vs.variables() {
        let Some(saved) = tensors.get(&name) else {
            return Err(checkpoint_file(&path, format!("it has no `{name}`")));
        };
        if saved.size() != var.size() {
            return Err(checkpoint_file(
                &path,
                format!("`{name}` is {:?}, checkpoint.json's network has {:?}", saved.size(), var.size()),
            ));
        }
        var.copy_(saved);
    }
    Ok(())
}

/// Reads and checks `checkpoint.json` in `out`; `option` is the command-line argument
/// that named the folder, for the message when there is none.
fn read_checkpoint(out: &Path, option: &str) -> Result<Checkpoint, Error> {
    let path = out.join(CHECKPOINT_JSON);
    let text = riskrl_core::files::read_capped_text(&path, "checkpoint", CHECKPOINT_JSON_MAX_BYTES)
        .map_err(|m| Error::usage(option, format!("no training checkpoint in {}: {m}", shown_path(out))))?;
    let c: Checkpoint = serde_json::from_str(&text).map_err(|e| {
        Error::Input(InputError::new(
            &path,
            "",
            format!("not a riskrl checkpoint: {}", riskrl_core::files::clip(&e.to_string())),
        ))
    })?;
    check_sizes(&c).map_err(|(key, m)| Error::Input(InputError::new(&path, key, m)))?;
    Ok(c)
}

/// Most of each network size a checkpoint may give: a hand-edited one with more
/// would build for minutes or fail inside libtorch. The defaults are 64, 4 heads, 2
/// layers and 128.
const MAX_D_MODEL: usize = 1024;
const MAX_HEADS: usize = 64;
const MAX_LAYERS: usize = 32;
const MAX_FFN: usize = 8192;
/// The rollout and update settings a checkpoint may give (CleanRL's defaults are 128
/// steps, 4 minibatches and 4 epochs).
const MAX_ROLLOUT_STEPS: usize = 4096;
const MAX_MINIBATCHES: usize = 1024;
const MAX_EPOCHS: usize = 100;

/// Sizes and settings a hand-edited checkpoint could break the network or the run
/// with, each bounded before anything is built from them.
fn check_sizes(c: &Checkpoint) -> Result<(), (&'static str, String)> {
    let p = &c.policy;
    let within = |key: &'static str, v: usize, lo: usize, hi: usize| {
        if (lo..=hi).contains(&v) { Ok(()) } else { Err((key, format!("{v} is not in {lo} to {hi}"))) }
    };
    within("policy.d_model", p.d_model, 1, MAX_D_MODEL)?;
    within("policy.heads", p.heads, 1, MAX_HEADS)?;
    within("policy.layers", p.layers, 0, MAX_LAYERS)?;
    within("policy.ffn", p.ffn, 1, MAX_FFN)?;
    if !(p.init_std > 0.0 && p.init_std <= 10.0) {
        return Err(("policy.init_std", format!("a standard deviation in (0, 10], got {}", p.init_std)));
    }
    if !p.d_model.is_multiple_of(p.heads) {
        return Err(("policy.heads", format!("{} heads do not divide d_model {}", p.heads, p.d_model)));
    }
    if let Some(patch) = p.encoder.patch()
        && (patch == 0 || patch > c.dims.rows || patch > c.dims.cols)
    {
        return Err((
            "policy.encoder",
            format!("a patch of {patch} cells does not fit the {} × {} grid", c.dims.rows, c.dims.cols),
        ));
    }
    let d = &c.dims;
    if (d.frames, d.rows, d.cols) != (c.env.frames, c.env.rows, c.env.cols) {
        return Err(("dims", "the network's sizes differ from the environment's (env)".into()));
    }
    if !(MIN_FRAMES..=MAX_FRAMES).contains(&d.frames)
        || !(MIN_GRID..=MAX_GRID).contains(&d.rows)
        || !(MIN_GRID..=MAX_GRID).contains(&d.cols)
    {
        return Err((
            "dims",
            format!("frames are {MIN_FRAMES} to {MAX_FRAMES} and the grid {MIN_GRID} to {MAX_GRID} cells a side"),
        ));
    }
    let ours = (CHANNELS.len(), ACTION_TOKEN, ACTION_TYPES.len(), riskrl_advise::onnx::contract::PARAMS);
    if (d.channels, d.action_token, d.types, d.params) != ours {
        return Err(("dims", format!("channels, action token, types and parameters are {ours:?} in this riskrl")));
    }
    within("dims.max_actions", d.max_actions, 1, riskrl_core::cell::MAX_ACTIONS)?;
    let widest = riskrl_advise::env::TCP_ROW_BASE + riskrl_advise::env::TCP_ROW_PER_ZONE * riskrl_core::cell::MAX_ZONES;
    within("dims.tcp_width", d.tcp_width, riskrl_advise::env::TCP_ROW_BASE, widest)?;
    let parameters = super::policy::parameter_count(d, p);
    if parameters > MAX_POLICY_PARAMETERS {
        return Err((
            "policy",
            format!(
                "the network would have {parameters} parameters; a policy file holds at most {MAX_POLICY_PARAMETERS}"
            ),
        ));
    }
    let o = &c.ppo;
    within("ppo.num_steps", o.num_steps, 1, MAX_ROLLOUT_STEPS)?;
    within("ppo.num_minibatches", o.num_minibatches, 1, MAX_MINIBATCHES)?;
    within("ppo.update_epochs", o.update_epochs, 1, MAX_EPOCHS)?;
    within("ppo.stats_window", o.stats_window, 1, 1_000_000)?;
    let rates = [
        ("ppo.learning_rate", o.learning_rate, 1.0),
        ("ppo.clip_coef", o.clip_coef, 10.0),
        ("ppo.ent_coef", o.ent_coef, 100.0),
        ("ppo.vf_coef", o.vf_coef, 100.0),
        ("ppo.max_grad_norm", o.max_grad_norm, 1e6),
        ("ppo.gamma", o.gamma as f64, 1.0),
        ("ppo.gae_lambda", o.gae_lambda as f64, 1.0),
    ];
    for (key, v, hi) in rates {
        if !(0.0..=hi).contains(&v) {
            return Err((key, format!("{v} is not in 0 to {hi}")));
        }
    }
    Ok(())
}

/// A learning-curve point from a metrics line (None for a line without returns yet).
fn curve_point(line: &str) -> Option<CurvePoint> {
    let v: serde_json::Value = serde_json::from_str(line).ok()?;
    let f = |key: &str| v.get(key).and_then(serde_json::Value::as_f64);
    Some(CurvePoint {
        steps: f("steps")?,
        return_mean: f("return_mean")?,
        return_max: f("return_max")?,
        success_rate: f("success_rate")?,
    })
}

/// Runs the deterministic policy (argmax type, mean parameters) for one episode from
/// the empty cell: the measures it built, its return and whether it succeeded.
pub fn deterministic_episode(net: &RiskPolicy, spec: &Arc<EnvSpec>, device: Device) -> (Vec<Measure>, f64, bool) {
    let _guard = tch::no_grad_guard();
    let sizes = spec.observation_sizes();
    let shape = RiskVecEnv::shape_of(sizes);
    let (k, p) = (ACTION_TYPES.len(), 3);
    let mut obs = vec![0f32; sizes[0] + sizes[1] + sizes[2]];
    let (mut type_mask, mut param_use) = (vec![false; k], vec![false; k * p]);
    let mut env = Env::new(spec.clone());
    let episode = Episode::run(&mut env, |env, _| {
        observe_one(env, sizes, &mut obs, &mut type_mask, &mut param_use);
        let x = ObsBatch::from_rows(&shape, &obs, device);
        let mask = Tensor::from_slice(&type_mask).view([1, k as i64]).to_device(device);
        let heads = net.forward(&x);
        let (kind, params) = deterministic_action(&heads, &mask);
        let kind = i64::try_from(kind.get(0)).expect("kind") as usize;
        let params: Vec<f32> =
            Vec::try_from(params.get(0).to_device(Device::Cpu).to_kind(Kind::Float)).expect("params");
        Action::decode(kind, &params)
    });
    (env.measures().to_vec(), episode.episode_return, episode.success)
}
