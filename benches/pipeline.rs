//! Benchmarks of the pipeline stages on the shipped workspace-sharing example.
//! Run: `cargo bench --bench pipeline`. Medians are what the notes report.

use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use riskrl::cell::Cell;
use riskrl::risk::{Conditions, RiskModel, assess};
use riskrl::scene::Scene;

fn example() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/workspace-sharing/cell.yaml")
}

fn load_and_build(c: &mut Criterion) {
    let path = example();
    c.bench_function("cell load + scene build (workspace-sharing)", |b| {
        b.iter(|| {
            let cell = Cell::load(&path).expect("example loads");
            Scene::build(&cell).expect("scene builds")
        })
    });
}

fn assessment(c: &mut Criterion) {
    let path = example();
    c.bench_function("assess from the cell file (workspace-sharing)", |b| {
        b.iter(|| {
            let cell = Cell::load(&path).expect("example loads");
            let scene = Scene::build(&cell).expect("scene builds");
            let model = RiskModel::new(&cell, &scene).expect("risk model");
            let conditions = Conditions::baseline(&cell, &scene);
            assess(&scene, &model, &conditions)
        })
    });
    let cell = Cell::load(&path).expect("example loads");
    let scene = Scene::build(&cell).expect("scene builds");
    let model = RiskModel::new(&cell, &scene).expect("risk model");
    let conditions = Conditions::baseline(&cell, &scene);
    c.bench_function("risk computation on a built scene (workspace-sharing)", |b| {
        b.iter(|| assess(&scene, &model, &conditions))
    });
}

criterion_group! {
    name = pipeline;
    config = Criterion::default().sample_size(30);
    targets = load_and_build, assessment
}
criterion_main!(pipeline);
