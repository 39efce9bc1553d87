//! How to propose: which proposer and its settings, the budget, the alternatives, the
//! engineer's file and the cost weights.

use super::*;

/// Which proposer, and its settings.
#[derive(Debug, Clone)]
pub enum Proposer {
    /// The cross-entropy method over action sequences, without a model.
    Search(CemConfig),
    /// A trained policy file (ONNX).
    Policy(PolicyRollouts),
}

/// Settings of the policy proposer.
#[derive(Debug, Clone)]
pub struct PolicyRollouts {
    pub model: PathBuf,
    /// Sampled rollouts beside the deterministic one.
    pub samples: usize,
    /// Seed of the sampled rollouts.
    pub seed: u64,
}

/// How to propose.
#[derive(Debug, Clone)]
pub struct ProposeOptions {
    pub proposer: Proposer,
    /// Show a progress bar on stderr (only when stderr is a terminal).
    pub progress: bool,
    /// The whole proposal's time: the proposer, polish and every verification.
    /// Loading the cell comes on top, and so may the last refined check when polish
    /// used its share to the end.
    pub budget: Duration,
    /// Proposals to report on the cost frontier (1: the proposal alone).
    pub alternatives: usize,
    /// The engineer's own measures file, costed beside the proposal.
    pub against: Option<PathBuf>,
    /// Cost weights over the cell file's (`--cost`).
    pub cost: Option<CostOverrides>,
    /// Most sets each polish run judges: with a budget that does not run out first,
    /// the proposal is the same on every machine.
    pub polish_moves: usize,
    /// With a search: the policy whose rollouts the search starts from.
    pub warm_start: Option<PolicyRollouts>,
    /// A set polish also starts from when the cell accepts it (its start is named
    /// `reference`): the expert of `riskrl train --imitate` gives a generated cell's
    /// planted reference, so that its answer is the cheapest of every start polished.
    pub also_from: Option<Vec<Measure>>,
}

impl ProposeOptions {
    /// `proposer` with the defaults of the command line: `budget`, one proposal, the
    /// engineer's file beside the cell, the cell's cost weights.
    pub fn new(proposer: Proposer, budget: Duration) -> ProposeOptions {
        ProposeOptions {
            proposer,
            progress: false,
            budget,
            alternatives: 1,
            against: None,
            cost: None,
            polish_moves: MAX_POLISH_EVALUATIONS,
            warm_start: None,
            also_from: None,
        }
    }

    /// The policy file the run reads: the proposer's, or the one a search starts from.
    pub fn policy(&self) -> Option<&PolicyRollouts> {
        match (&self.proposer, &self.warm_start) {
            (Proposer::Policy(config), _) => Some(config),
            (Proposer::Search(_), warm) => warm.as_ref(),
        }
    }
}

/// Most alternatives `--alternatives` may ask for: each is a polish run of its own.
pub const MAX_ALTERNATIVES: usize = 4;
