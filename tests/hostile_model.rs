//! Policy files that are valid ONNX with riskrl's metadata but whose graphs would build
//! huge tensors, or carry what riskrl's exporter never writes: `propose --model`
//! refuses each with exit 2 in one line naming the file, the node and what is wrong,
//! before ONNX Runtime builds a session (so before any of it is allocated) and within
//! a second. Each file is a small graph built here with the crate's protobuf types.

mod common;

use std::path::Path;
use std::time::Duration;

use prost::Message;
use riskrl::onnx::graph::{Attr, Dim, GraphBuilder};
use riskrl::onnx::proto::{ModelProto, StringStringEntryProto, TensorProto};

/// A refusal reads the model and the cell; ONNX Runtime is never loaded.
const REFUSAL_LIMIT: Duration = Duration::from_secs(10);

/// The shipped policy's metadata: valid for the workspace-sharing example.
fn metadata() -> Vec<(String, String)> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/policy.onnx");
    let model = ModelProto::decode(std::fs::read(path).unwrap().as_slice()).unwrap();
    model.metadata_props.into_iter().map(|e| (e.key, e.value)).collect()
}

/// A size the shipped policy's metadata give.
fn size(meta: &[(String, String)], key: &str) -> usize {
    meta.iter().find(|(k, _)| k == key).map(|(_, v)| v.parse().unwrap()).unwrap_or_else(|| panic!("no {key}"))
}

/// A graph with the contract's four inputs at the shipped policy's sizes, to which
/// `body` adds its nodes.
fn model(body: impl FnOnce(&mut GraphBuilder)) -> ModelProto {
    let meta = metadata();
    let (frames, rows, cols) = (size(&meta, "riskrl.frames"), size(&meta, "riskrl.rows"), size(&meta, "riskrl.cols"));
    let mut g = GraphBuilder::new("hostile");
    let b = || Dim::Named("batch");
    g.input("grids", &[b(), Dim::Fixed(frames), Dim::Fixed(8), Dim::Fixed(rows), Dim::Fixed(cols)]);
    g.input("tcp", &[b(), Dim::Fixed(frames), Dim::Fixed(size(&meta, "riskrl.tcp_width"))]);
    g.input("actions", &[b(), Dim::Fixed(size(&meta, "riskrl.max_actions")), Dim::Fixed(8)]);
    g.input("mask", &[b(), Dim::Fixed(5)]);
    body(&mut g);
    g.finish("hostile", &meta)
}

/// `model` with the last node's domain set to `domain`.
fn in_domain(mut m: ModelProto, domain: &str) -> ModelProto {
    m.graph.as_mut().unwrap().node.last_mut().unwrap().domain = domain.into();
    m
}

fn with_initializer(mut m: ModelProto, t: TensorProto) -> ModelProto {
    m.graph.as_mut().unwrap().initializer.push(t);
    m
}

struct Case {
    what: &'static str,
    model: ModelProto,
    expect: &'static [&'static str],
}

fn case(what: &'static str, model: ModelProto, expect: &'static [&'static str]) -> Case {
    Case { what, model, expect }
}

fn cases() -> Vec<Case> {
    let huge = [100_000i64, 100_000, 100_000];
    vec![
        case(
            "ConstantOfShape of 10^15 values",
            model(|g| {
                let shape = g.ints("shape", &huge);
                g.op("ConstantOfShape", &[&shape], &[]);
            }),
            &["graph.node[0]", "ConstantOfShape", "not one riskrl's exporter writes"],
        ),
        case(
            "Tile of the grids a million times over",
            model(|g| {
                let reps = g.ints("reps", &[1_000_000, 1, 1, 1, 1]);
                g.op("Tile", &[INPUT, &reps], &[]);
            }),
            &["graph.node[0]", "Tile", "not one riskrl's exporter writes"],
        ),
        case(
            "Expand of a scalar to 10^15 values",
            model(|g| {
                let one = g.scalar("one", 1.0);
                let shape = g.ints("shape", &huge);
                g.op("Expand", &[&one, &shape], &[]);
            }),
            &["graph.node[0]", "Expand", "1e15 values", "over the budget"],
        ),
        case(
            "Reshape of the grids to a shape of another size",
            model(|g| {
                let shape = g.ints("shape", &[1_000_000, 1_000_000]);
                g.op("Reshape", &[INPUT, &shape], &[]);
            }),
            &["graph.node[0]", "Reshape", "do not fill the shape"],
        ),
        case(
            "Conv padded by 100 000 cells",
            model(|g| {
                let frames = g.ints("frames", &[-1, 8, 32, 32]);
                let x = g.op("Reshape", &[INPUT, &frames], &[]);
                let w = g.init_f32("w", &[4, 8, 3, 3], &[0.0; 288]);
                let pads = ("pads", Attr::Ints(vec![100_000; 4]));
                g.op("Conv", &[&x, &w], &[("kernel_shape", Attr::Ints(vec![3, 3])), pads]);
            }),
            &["graph.node[1]", "Conv", "over the budget"],
        ),
        case(
            "a matrix product of 2^42 multiply-adds",
            model(|g| {
                let one = g.scalar("one", 1.0);
                let shape = g.ints("shape", &[16_384, 16_384]);
                let a = g.op("Expand", &[&one, &shape], &[]);
                g.op("MatMul", &[&a, &a], &[]);
            }),
            &["graph.node[1]", "MatMul", "multiply-adds"],
        ),
        case(
            "Cast of data to int64",
            model(|g| {
                g.op("Cast", &[INPUT], &[("to", Attr::Int(7))]);
            }),
            &["graph.node[0]", "Cast", "another type than float"],
        ),
        case(
            "Expand to a shape computed from data",
            model(|g| {
                let one = g.scalar("one", 1.0);
                let sizes = g.op("Abs", &[INPUT], &[]);
                g.op("Expand", &[&one, &sizes], &[]);
            }),
            &["graph.node[1]", "Expand", "not fixed by the graph"],
        ),
        case(
            "Conv with auto_pad",
            model(|g| {
                let w = g.init_f32("w", &[4, 8, 3, 3], &[0.0; 288]);
                g.op("Conv", &[INPUT, &w], &[("auto_pad", Attr::Int(0))]);
            }),
            &["graph.node[0]", "auto_pad", "not one riskrl writes"],
        ),
        case(
            "a node reading a value computed after it",
            model(|g| {
                g.op("Relu", &["later"], &[]);
            }),
            &["graph.node[0]", "later", "not computed before it"],
        ),
        case(
            "an operator of another domain",
            in_domain(
                model(|g| {
                    g.op("Relu", &[INPUT], &[]);
                }),
                "com.microsoft",
            ),
            &["graph.node[0]", "com.microsoft", "not ai.onnx"],
        ),
        case(
            "30 000 nodes",
            model(|g| {
                let mut x = INPUT.to_string();
                for _ in 0..30_000 {
                    x = g.op("Identity", &[&x], &[]);
                }
            }),
            &["`graph`", "30000 nodes", "20000"],
        ),
        case(
            "an initialiser declaring 10^10 values in 4 bytes",
            with_initializer(
                model(|_| {}),
                TensorProto {
                    dims: vec![100_000, 100_000],
                    data_type: 1,
                    name: "w".into(),
                    raw_data: vec![0; 4],
                    ..Default::default()
                },
            ),
            &["graph.initializer[0]", "declares 1e10 values", "4 bytes"],
        ),
        case(
            "an initialiser in another file",
            with_initializer(
                model(|_| {}),
                TensorProto {
                    dims: vec![1_000_000_000],
                    data_type: 1,
                    name: "w".into(),
                    data_location: 1,
                    external_data: vec![StringStringEntryProto { key: "location".into(), value: "w.bin".into() }],
                    ..Default::default()
                },
            ),
            &["graph.initializer[0]", "not in raw_data"],
        ),
        case(
            "a sparse initialiser",
            {
                let mut m = model(|_| {});
                m.graph.as_mut().unwrap().sparse_initializer.push(vec![0x0a, 0x00]);
                m
            },
            &["`graph`", "sparse initialisers"],
        ),
        case(
            "a model-local function",
            {
                let mut m = model(|_| {});
                m.functions.push(vec![0x0a, 0x01, b'f']);
                m
            },
            &["`graph`", "functions"],
        ),
        case(
            "another operator set",
            {
                let mut m = model(|_| {});
                m.opset_import[0].version = 11;
                m
            },
            &["`graph`", "ai.onnx:11", "ai.onnx:18 alone"],
        ),
        case(
            "metadata for a million actions",
            {
                let mut m = model(|_| {});
                m.metadata_props.iter_mut().find(|e| e.key == "riskrl.max_actions").unwrap().value = "1000000".into();
                m
            },
            &["`metadata`", "1000000 actions", "at most 256"],
        ),
    ]
}

/// The contract input the hostile nodes read.
const INPUT: &str = "grids";

#[test]
fn hostile_graphs_are_refused_before_onnx_runtime_builds_them() {
    let dir = common::scratch_dir("hostile-model");
    let cell = common::examples().join("workspace-sharing/cell.yaml");
    let mut slowest = (Duration::ZERO, "");
    for (i, c) in cases().iter().enumerate() {
        let file = format!("hostile-{i}.onnx");
        let path = dir.join(&file);
        std::fs::write(&path, c.model.encode_to_vec()).unwrap();
        let args = ["propose".as_ref(), cell.as_os_str(), "--model".as_ref(), path.as_os_str()];
        // No runtime where the child could find one: a refusal must come before it is needed.
        let no_runtime = [("RISKRL_ONNXRUNTIME", "/nonexistent/libonnxruntime.so")];
        let (code, stdout, stderr, took) = common::run_bounded_with_env(&args, &no_runtime, REFUSAL_LIMIT);
        let stdout = String::from_utf8_lossy(&stdout);
        let expect: Vec<&str> = c.expect.iter().copied().chain([file.as_str()]).collect();
        common::assert_refused(c.what, code, &stdout, &stderr, &expect);
        if took > slowest.0 {
            slowest = (took, c.what);
        }
    }
    eprintln!("slowest refusal: {} in {:?}", slowest.1, slowest.0);
}
