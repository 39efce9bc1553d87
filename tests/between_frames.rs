//! A verdict that holds between frames: every frame interval bounded, so that finer
//! sampling can never turn an accepted cell unacceptable (docs/risk-model.md §9.1).

mod common;

use std::path::PathBuf;

use riskrl::measures::load_measures;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/between-frames").join(name)
}

/// A generated cell (`riskrl generate --seed 20261222`, cell 53, its robot beside it) and
/// a zone the shipped policy proposed for it when frames were sampled: accepted at the
/// cell's 40 frames and at 160, refused at 320 and 640 (`aisle/hand/gripper/crushing`,
/// the gripper reaching towards the aisle between frames). Bounded, the file is refused
/// at the cell's own 40 frames already.
#[test]
fn a_file_accepted_only_between_the_samples_is_refused_at_the_cells_own_frames() {
    let cell = fixture("cell.yaml");
    let (code, stdout, stderr, _) = common::run_bounded(
        &[
            "verify",
            &cell.to_string_lossy(),
            "--measures",
            &fixture("sampled.measures.yaml").to_string_lossy(),
            "--format",
            "json",
        ],
        std::time::Duration::from_secs(120),
    );
    assert_eq!(code, Some(1), "{stderr}");
    let json: serde_json::Value = serde_json::from_slice(&stdout).unwrap();
    let trials = json["frames"]["trials"].as_array().unwrap();
    assert_eq!(trials[0]["frames"], 40);
    assert!(trials.iter().all(|t| t["accepted"] == false), "{trials:?}");
    let acceptable = json["summary"]["acceptable_level"].as_u64().unwrap();
    assert!(
        json["hazards"]
            .as_array()
            .unwrap()
            .iter()
            .any(|h| h["id"] == "aisle/hand/gripper/crushing" && h["risk"].as_u64().unwrap() > acceptable),
        "the hazard between the samples"
    );
}

/// The report of a measures file at `frames` exactly, as `verify` builds it.
fn at(cell: &std::path::Path, frames: usize, measures: &[riskrl::measures::Measure]) -> riskrl::report::Report {
    let mut cell = riskrl::cell::Cell::load(cell).unwrap();
    cell.file.trajectory.frames = frames;
    let scene = riskrl::scene::Scene::build(&cell).unwrap();
    let model = riskrl::risk::RiskModel::new(&cell, &scene).unwrap();
    let before = riskrl::risk::assess(&scene, &model, &riskrl::risk::Conditions::baseline(&cell, &scene));
    let applied = riskrl::measures::apply_measures(&cell, &scene, &model, measures);
    riskrl::report::Report::with_measures(&cell, &scene, &model, measures, &applied, &before)
}

/// Every hazard id's highest risk in a report.
fn risks(report: &riskrl::report::Report) -> std::collections::BTreeMap<String, u8> {
    let mut m = std::collections::BTreeMap::new();
    for h in &report.hazards {
        let e = m.entry(h.id.clone()).or_insert(0);
        *e = (*e).max(h.risk);
    }
    m
}

/// Accepted at N ⇒ accepted at 2N and 4N, and no hazard's risk rises from N to 2N to
/// 4N: on the shipped examples with their engineers' files (a curtain and zones) and
/// with proposals of the search and polish, and on the generated cell above with its
/// policy-proposed zone. A file that sets its zones' limits keeps its cycle time.
#[test]
fn refining_the_frames_never_raises_a_risk() {
    let examples = common::examples();
    let cases: Vec<(PathBuf, PathBuf, usize)> = vec![
        (examples.join("workspace-sharing/cell.yaml"), examples.join("workspace-sharing/measures.yaml"), 40),
        (examples.join("direct-collaboration/cell.yaml"), examples.join("direct-collaboration/measures.yaml"), 40),
        (examples.join("direct-collaboration/cell.yaml"), examples.join("direct-collaboration/measures.yaml"), 80),
        (fixture("cell.yaml"), fixture("sampled.measures.yaml"), 40),
        // Proposals of `propose --search cem --budget 30 --seed 3` (CEM, then polish),
        // with the speed limits they were judged with.
        (examples.join("workspace-sharing/cell.yaml"), fixture("workspace-sharing.cem.measures.yaml"), 40),
        (examples.join("direct-collaboration/cell.yaml"), fixture("direct-collaboration.cem.measures.yaml"), 160),
    ];
    for (cell, file, n) in cases {
        let loaded = riskrl::cell::Cell::load(&cell).unwrap();
        let measures = load_measures(&file, &loaded).unwrap();
        let reports: Vec<_> = [n, 2 * n, 4 * n].iter().map(|&f| at(&cell, f, &measures)).collect();
        for k in 0..2 {
            let (coarse, fine) = (&reports[k], &reports[k + 1]);
            let what = format!("{} with {} at {} → {} frames", cell.display(), file.display(), n << k, n << (k + 1));
            assert!(!coarse.summary.accepted || fine.summary.accepted, "{what}: accepted, then not");
            if file.to_string_lossy().contains(".cem.") {
                let (a, b) = (coarse.summary.cycle_time, fine.summary.cycle_time);
                assert!((a - b).abs() <= 0.005 * a, "{what}: cycle time {a} → {b}");
            }
            let (rc, rf) = (risks(coarse), risks(fine));
            for (id, level) in &rf {
                let before = rc.get(id).copied().unwrap_or(0);
                assert!(*level <= before, "{what}: {id} {before} → {level}");
            }
        }
    }
}
