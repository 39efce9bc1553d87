//! The proposers as the shared flow sees them: the policy's rollouts (with a search
//! started from them) and the cross-entropy search, each handing back its ranked
//! candidates.

use super::*;

/// What a proposer hands the shared flow: its environment at the policy resolution,
/// its candidates best first (each with the verdict at the cell's own resolution when
/// the proposer asked for one), and what it did.
pub(super) struct Proposed {
    pub(super) spec: Arc<EnvSpec>,
    pub(super) ranked: Vec<(Candidate, Option<bool>)>,
    /// The policy's deterministic rollout (argmax type, mean parameters): what it
    /// learnt to propose, whether or not the policy resolution calls it a success.
    pub(super) deterministic: Option<Candidate>,
    pub(super) info: ProposerInfo,
}

/// The search's ranked candidates: CEM at the policy resolution, each new success
/// cheaper than the cheapest accepted verified by `judge` as it goes.
pub(super) fn search(
    assessed: &AssessedCell,
    judge: &mut CellJudge,
    config: &CemConfig,
    progress: bool,
) -> Result<Proposed, Error> {
    let spec = Arc::new(EnvSpec::new(&assessed.cell, config.env)?);
    let bar = progress_bar(progress, config.budget, &assessed.cell.file.name);
    let mut verified = 0usize;
    let mut verify = |m: &[Measure]| {
        verified += 1;
        judge.accepted_report(&file_form(m, &assessed.cell)).is_some()
    };
    let outcome = cem::search(spec.clone(), config, &mut verify, &bar);
    bar.finish_and_clear();
    let best = outcome.archive.first().map(|(c, _)| c);
    let info = SearchInfo {
        method: "cem",
        seed: config.seed,
        budget_s: config.budget.as_secs_f64(),
        population: config.population,
        policy_resolution: config.env.into(),
        stats: outcome.stats,
        reward: best.map(|c| c.episode_return).unwrap_or(0.0),
        policy_success: best.is_some_and(|c| c.success),
        verified,
        warm_start_model: None,
        warm_start_s: 0.0,
    };
    Ok(Proposed { spec, ranked: outcome.archive, deterministic: None, info: ProposerInfo::Search(info) })
}

/// The cell's environment at the policy's resolution; a cell whose observations the
/// network cannot read is refused, naming the policy file.
pub fn policy_env(policy: &Policy, cell: &Cell) -> Result<Arc<EnvSpec>, Error> {
    let mut spec = EnvSpec::new(cell, policy.metadata.env)?;
    // The observations the network was trained on, of whichever version.
    spec.observation = policy.metadata.observation;
    let spec = Arc::new(spec);
    match policy.metadata.misfit(&spec) {
        Some(why) => Err(Error::Input(InputError::new(
            &policy.path,
            "metadata",
            format!("{why}; it cannot read the cell {}", riskrl_core::text::shown_path(&cell.path)),
        ))),
        None => Ok(spec),
    }
}

/// A policy's rollouts as the search's starting point.
pub(super) struct WarmStart {
    pub(super) model: String,
    pub(super) sequences: Vec<Vec<Action>>,
    pub(super) wall_s: f64,
}

pub(super) fn warm_start(
    assessed: &AssessedCell,
    mut policy: Policy,
    config: &PolicyRollouts,
) -> Result<WarmStart, Error> {
    let started = Instant::now();
    let spec = policy_env(&policy, &assessed.cell)?;
    let (candidates, _) = rollouts(&mut policy, &spec, config.samples, config.seed)?;
    Ok(WarmStart {
        model: riskrl_core::text::shown_path(&config.model),
        sequences: candidates.into_iter().map(|c| c.actions).collect(),
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// The policy's rollouts, ranked (the deterministic one ahead on a tie).
pub(super) fn roll_out(
    assessed: &AssessedCell,
    mut policy: Policy,
    config: &PolicyRollouts,
    path: &Path,
) -> Result<Proposed, Error> {
    let spec = policy_env(&policy, &assessed.cell)?;
    let digest = cell_digest(&assessed.cell).map_err(|e| InputError::new(path, "", e))?;
    let m = &policy.metadata;
    let trained = m.trained_on(&assessed.cell.file.name, &digest);
    let trained_on_this_cell = trained == Some(true);
    let model_shown = riskrl_core::text::shown_path(&config.model);
    let warning = (!trained_on_this_cell).then(|| {
        let which = match trained {
            Some(_) => {
                "was trained on another version of this cell (the SHA-256 of its cell file, URDF and trajectory differs)"
            }
            None => "was not trained on this cell",
        };
        // How far the cell lies from what the policy saw, where its file says.
        let traits = CellTraits::of(&assessed.cell, &assessed.scene.robot.name);
        let distance = m.training.set.as_ref().map_or(String::new(), |set| format!("; {}", set.describe(&traits)));
        format!(
            "the policy {model_shown} {which}{distance}: its proposal may not be accepted. Polish and verification \
             still run on this cell; to do better, train on it with `riskrl train {}`, or propose by search with \
             `--search cem`.",
            riskrl_core::text::shown_path(path)
        )
    });
    let (candidates, stats) = rollouts(&mut policy, &spec, config.samples, config.seed)?;
    // Rollout 0 is the deterministic one.
    let deterministic = candidates.first().cloned();
    let ranked: Vec<(Candidate, Option<bool>)> = candidate::rank(candidates).into_iter().map(|c| (c, None)).collect();
    let best = ranked.first().map(|(c, _)| c);
    let m = &policy.metadata;
    let model = ModelInfo {
        path: model_shown,
        sha256: policy.sha256.clone(),
        riskrl_version: m.riskrl_version.clone(),
        trained_on: m.training.cells.iter().map(|c| c.name.clone()).collect(),
        training_steps: m.training.steps,
        training_seed: m.training.seed,
        policy_resolution: m.env.into(),
        trained_on_this_cell,
    };
    let rollouts = RolloutInfo {
        samples: config.samples,
        seed: config.seed,
        stats,
        reward: best.map(|c| c.episode_return).unwrap_or(0.0),
        policy_success: best.is_some_and(|c| c.success),
        verified: 0,
        first_accepted_s: None,
    };
    Ok(Proposed { spec, ranked, deterministic, info: ProposerInfo::Policy { model, rollouts, warning } })
}
