//! The trained policy as an ONNX graph (the contract of `onnx::contract`): the same
//! computation as [`RiskPolicy`]'s forward pass, written operator by operator from the
//! network's weights, with the action-type mask applied to the logits.

use std::collections::HashMap;

use tch::{Kind, Tensor, nn};

use super::policy::{ObsDims, PolicyConfig, encoder_layers};
use riskrl_advise::onnx::contract::{
    INPUT_ACTIONS, INPUT_GRIDS, INPUT_MASK, INPUT_TCP, MASKED_LOGIT, OUTPUT_PARAM_LOG_STD, OUTPUT_PARAM_MEAN,
    OUTPUT_TYPE_LOGITS, OUTPUT_VALUE, PolicyMetadata, TrainingSummary,
};
use riskrl_advise::onnx::graph::{Attr, Dim, GraphBuilder};
use riskrl_advise::onnx::proto::ModelProto;

/// tch's layer-norm epsilon (`nn::LayerNormConfig::default`).
const LAYER_NORM_EPS: f32 = 1e-5;

/// The metadata of a network of these sizes.
pub fn metadata(dims: &ObsDims, env: riskrl_advise::env::EnvConfig, training: TrainingSummary) -> PolicyMetadata {
    PolicyMetadata::new(env, dims.tcp_width, dims.max_actions, training)
}

/// The network's variables by name, as f32 on the CPU.
struct Weights {
    vars: HashMap<String, Tensor>,
}

impl Weights {
    fn tensor(&self, name: &str) -> Tensor {
        self.vars
            .get(name)
            .unwrap_or_else(|| panic!("the policy has no variable {name}: export and policy differ"))
            .to_device(tch::Device::Cpu)
            .to_kind(Kind::Float)
            .contiguous()
    }

    /// The variable as an initialiser of the same shape.
    fn init(&self, g: &mut GraphBuilder, name: &str) -> String {
        self.init_tensor(g, name, &self.tensor(name))
    }

    /// A linear layer's weight `[out, in]` transposed to `[in, out]`, for MatMul.
    fn init_transposed(&self, g: &mut GraphBuilder, name: &str) -> String {
        let t = self.tensor(name).tr().contiguous();
        self.init_tensor(g, &format!("{name}_t"), &t)
    }

    fn init_tensor(&self, g: &mut GraphBuilder, name: &str, t: &Tensor) -> String {
        let dims: Vec<usize> = t.size().iter().map(|&d| d as usize).collect();
        let values = Vec::<f32>::try_from(t.flatten(0, -1)).expect("f32 weights");
        g.init_f32(name, &dims, &values)
    }

    /// `y = x Wᵀ + b` on the last axis of `x` (any rank).
    fn linear(&self, g: &mut GraphBuilder, x: &str, name: &str) -> String {
        let w = self.init_transposed(g, &format!("{name}.weight"));
        let b = self.init(g, &format!("{name}.bias"));
        let y = g.op("MatMul", &[x, &w], &[]);
        g.op("Add", &[&y, &b], &[])
    }

    /// `y = x Wᵀ + b` for a matrix `x` (Gemm with transB, as torch exports Linear).
    fn gemm(&self, g: &mut GraphBuilder, x: &str, name: &str) -> String {
        let w = self.init(g, &format!("{name}.weight"));
        let b = self.init(g, &format!("{name}.bias"));
        g.op("Gemm", &[x, &w, &b], &[("transB", Attr::Int(1))])
    }

    fn layer_norm(&self, g: &mut GraphBuilder, x: &str, name: &str) -> String {
        let w = self.init(g, &format!("{name}.weight"));
        let b = self.init(g, &format!("{name}.bias"));
        g.op("LayerNormalization", &[x, &w, &b], &[("axis", Attr::Int(-1)), ("epsilon", Attr::Float(LAYER_NORM_EPS))])
    }
}

/// The first `n` entries of `x`'s shape, as a 1-D i64 tensor (for run-time shapes
/// that start with the batch).
fn leading_dims(g: &mut GraphBuilder, x: &str, n: i64) -> String {
    let shape = g.op("Shape", &[x], &[]);
    let (s, e) = (g.ints("lead_start", &[0]), g.ints("lead_end", &[n]));
    g.op("Slice", &[&shape, &s, &e], &[])
}

/// The policy graph with the trained weights of `vs` and the given metadata.
pub fn policy_model(vs: &nn::VarStore, dims: &ObsDims, config: &PolicyConfig, meta: &PolicyMetadata) -> ModelProto {
    let w = Weights { vars: vs.variables() };
    let mut g = GraphBuilder::new("riskrl_policy");
    let (t, c, h, wd) = (dims.frames, dims.channels, dims.rows, dims.cols);
    let (n, a, k, p) = (dims.max_actions, dims.action_token, dims.types, dims.params);
    let d = config.d_model;
    let batch = Dim::Named("batch");
    let fixed = Dim::Fixed;
    let grids = g.input(INPUT_GRIDS, &[batch.clone(), fixed(t), fixed(c), fixed(h), fixed(wd)]);
    let tcp = g.input(INPUT_TCP, &[batch.clone(), fixed(t), fixed(dims.tcp_width)]);
    let actions = g.input(INPUT_ACTIONS, &[batch.clone(), fixed(n), fixed(a)]);
    let mask = g.input(INPUT_MASK, &[batch.clone(), fixed(k)]);

    // Frames: the grids of every frame with two coordinate channels, through the CNN.
    let shape = g.ints("frames_shape", &[-1, c as i64, h as i64, wd as i64]);
    let frames = g.op("Reshape", &[&grids, &shape], &[]);
    let coords = coordinate_channels(h, wd);
    let coords = g.init_f32("coords", &[1, 2, h, wd], &coords);
    let bt = leading_dims(&mut g, &frames, 1);
    let rest = g.ints("coords_rest", &[2, h as i64, wd as i64]);
    let coords_shape = g.op("Concat", &[&bt, &rest], &[("axis", Attr::Int(0))]);
    let coords = g.op("Expand", &[&coords, &coords_shape], &[]);
    let mut x = g.op("Concat", &[&frames, &coords], &[("axis", Attr::Int(1))]);
    for (i, (_, kernel, stride, pad)) in encoder_layers(config.encoder).into_iter().enumerate() {
        let wt = w.init(&mut g, &format!("cnn.conv{i}.weight"));
        let bs = w.init(&mut g, &format!("cnn.conv{i}.bias"));
        let (kernel, stride, pad) = (kernel as i64, stride as i64, pad as i64);
        let conv = g.op(
            "Conv",
            &[&x, &wt, &bs],
            &[
                ("kernel_shape", Attr::Ints(vec![kernel, kernel])),
                ("strides", Attr::Ints(vec![stride, stride])),
                ("pads", Attr::Ints(vec![pad; 4])),
            ],
        );
        x = g.op("Relu", &[&conv], &[]);
    }
    let flat = g.op("Flatten", &[&x], &[("axis", Attr::Int(1))]);
    let proj = w.gemm(&mut g, &flat, "cnn.proj");
    let cnn = g.op("Relu", &[&proj], &[]);
    // The TCP rows through their MLP.
    let tcp_shape = g.ints("tcp_shape", &[-1, dims.tcp_width as i64]);
    let rows = g.op("Reshape", &[&tcp, &tcp_shape], &[]);
    let l1 = w.gemm(&mut g, &rows, "tcp.l1");
    let l1 = g.op("Relu", &[&l1], &[]);
    let l2 = w.gemm(&mut g, &l1, "tcp.l2");
    let tcp_vec = g.op("Relu", &[&l2], &[]);
    // Frame tokens.
    let both = g.op("Concat", &[&cnn, &tcp_vec], &[("axis", Attr::Int(1))]);
    let frame = w.gemm(&mut g, &both, "frame_proj");
    let token_shape = g.ints("frame_tokens_shape", &[-1, t as i64, d as i64]);
    let frame = g.op("Reshape", &[&frame, &token_shape], &[]);
    let embedding = w.init(&mut g, "frame_embedding");
    let frame_tokens = g.op("Add", &[&frame, &embedding], &[]);
    // Action tokens, and the attention bias that hides padding rows (no type set).
    let act = w.linear(&mut g, &actions, "action_proj");
    let position = w.init(&mut g, "action_position");
    let action_tokens = g.op("Add", &[&act, &position], &[]);
    let (zero, types_end, axis2) = (g.ints("zero", &[0]), g.ints("types_end", &[k as i64]), g.ints("axis2", &[2]));
    let onehot = g.op("Slice", &[&actions, &zero, &types_end, &axis2], &[]);
    let magnitude = g.op("Abs", &[&onehot], &[]);
    let summed = g.op("ReduceSum", &[&magnitude, &axis2], &[("keepdims", Attr::Int(0))]);
    let zero_f = g.scalar("zero_f", 0.0);
    let padding = g.op("Equal", &[&summed, &zero_f], &[]);
    let padding = g.op("Cast", &[&padding], &[("to", Attr::Int(riskrl_advise::onnx::proto::DATA_TYPE_FLOAT as i64))]);
    let masked = g.scalar("masked_logit", MASKED_LOGIT);
    let padding = g.op("Mul", &[&padding, &masked], &[]);
    let pads = g.ints("attention_pads", &[0, 1 + t as i64, 0, 0]);
    let bias = g.op("Pad", &[&padding, &pads], &[]);
    let axes12 = g.ints("axes12", &[1, 2]);
    let bias = g.op("Unsqueeze", &[&bias, &axes12], &[]);
    // The [QUERY] token, expanded over the batch.
    let query = w.init(&mut g, "query");
    let b = leading_dims(&mut g, &actions, 1);
    let qd = g.ints("query_rest", &[1, d as i64]);
    let query_shape = g.op("Concat", &[&b, &qd], &[("axis", Attr::Int(0))]);
    let query = g.op("Expand", &[&query, &query_shape], &[]);
    let mut x = g.op("Concat", &[&query, &frame_tokens, &action_tokens], &[("axis", Attr::Int(1))]);
    for layer in 0..config.layers {
        x = encoder_layer(&mut g, &w, &x, &bias, &format!("layer{layer}"), d, config.heads);
    }
    let x = w.layer_norm(&mut g, &x, "final_norm");
    let first = g.index("first", 0);
    let z_a = g.op("Gather", &[&x, &first], &[("axis", Attr::Int(1))]);
    let (one, frames_end, axis1) = (g.ints("one", &[1]), g.ints("frames_end", &[1 + t as i64]), g.ints("axis1", &[1]));
    let states = g.op("Slice", &[&x, &one, &frames_end, &axis1], &[]);
    let z_s = g.op("ReduceMean", &[&states, &axis1], &[("keepdims", Attr::Int(0))]);
    // Heads.
    let logits = w.gemm(&mut g, &z_a, "type_head");
    let half = g.scalar("half", 0.5);
    let invalid = g.op("Less", &[&mask, &half], &[]);
    let logits = g.op("Where", &[&invalid, &masked, &logits], &[]);
    let means = w.gemm(&mut g, &z_a, "param_head");
    let means_shape = g.ints("param_mean_shape", &[-1, k as i64, p as i64]);
    let means = g.op("Reshape", &[&means, &means_shape], &[]);
    let log_std = w.init(&mut g, "log_std");
    let value = w.gemm(&mut g, &z_s, "value_head");
    let flat_shape = g.ints("value_shape", &[-1]);
    let value = g.op("Reshape", &[&value, &flat_shape], &[]);
    g.output(OUTPUT_TYPE_LOGITS, &logits, &[batch.clone(), fixed(k)]);
    g.output(OUTPUT_PARAM_MEAN, &means, &[batch.clone(), fixed(k), fixed(p)]);
    g.output(OUTPUT_PARAM_LOG_STD, &log_std, &[fixed(k), fixed(p)]);
    g.output(OUTPUT_VALUE, &value, &[batch]);
    g.finish("riskrl prevention-measure policy (docs/training.md, \"The ONNX contract\")", &meta.to_props())
}

/// One pre-LN encoder layer, as `policy::EncoderLayer::forward`.
fn encoder_layer(g: &mut GraphBuilder, w: &Weights, x: &str, bias: &str, name: &str, d: usize, heads: usize) -> String {
    let dh = d / heads;
    let h = w.layer_norm(g, x, &format!("{name}.ln1"));
    let qkv = w.linear(g, &h, &format!("{name}.qkv"));
    let split = g.ints(&format!("{name}.qkv_shape"), &[0, 0, 3, heads as i64, dh as i64]);
    let qkv = g.op("Reshape", &[&qkv, &split], &[]);
    let qkv = g.op("Transpose", &[&qkv], &[("perm", Attr::Ints(vec![2, 0, 3, 1, 4]))]);
    let pick = |g: &mut GraphBuilder, i: i64| {
        let index = g.index(&format!("{name}.pick"), i);
        g.op("Gather", &[&qkv, &index], &[("axis", Attr::Int(0))])
    };
    let (q, k, v) = (pick(g, 0), pick(g, 1), pick(g, 2));
    let kt = g.op("Transpose", &[&k], &[("perm", Attr::Ints(vec![0, 1, 3, 2]))]);
    let scores = g.op("MatMul", &[&q, &kt], &[]);
    let scale = g.scalar(&format!("{name}.sqrt_dh"), (dh as f32).sqrt());
    let scores = g.op("Div", &[&scores, &scale], &[]);
    let scores = g.op("Add", &[&scores, bias], &[]);
    let attention = g.op("Softmax", &[&scores], &[("axis", Attr::Int(-1))]);
    let mixed = g.op("MatMul", &[&attention, &v], &[]);
    let mixed = g.op("Transpose", &[&mixed], &[("perm", Attr::Ints(vec![0, 2, 1, 3]))]);
    let merged = g.ints(&format!("{name}.merged_shape"), &[0, 0, d as i64]);
    let mixed = g.op("Reshape", &[&mixed, &merged], &[]);
    let out = w.linear(g, &mixed, &format!("{name}.out"));
    let x = g.op("Add", &[x, &out], &[]);
    let h = w.layer_norm(g, &x, &format!("{name}.ln2"));
    let h = w.linear(g, &h, &format!("{name}.ff1"));
    let h = gelu(g, &h, name);
    let h = w.linear(g, &h, &format!("{name}.ff2"));
    g.op("Add", &[&x, &h], &[])
}

/// The exact (erf) GELU, x · ½ · (1 + erf(x / √2)): opset 18 has no Gelu operator.
fn gelu(g: &mut GraphBuilder, x: &str, name: &str) -> String {
    let sqrt2 = g.scalar(&format!("{name}.sqrt2"), std::f32::consts::SQRT_2);
    let (half, one) = (g.scalar(&format!("{name}.gelu_half"), 0.5), g.scalar(&format!("{name}.gelu_one"), 1.0));
    let scaled = g.op("Div", &[x, &sqrt2], &[]);
    let erf = g.op("Erf", &[&scaled], &[]);
    let erf = g.op("Add", &[&erf, &one], &[]);
    let y = g.op("Mul", &[x, &erf], &[]);
    g.op("Mul", &[&y, &half], &[])
}

/// The policy's coordinate channels (x then y, each from −1 to 1 across the grid),
/// as `RiskPolicy::new` builds them with `linspace`.
fn coordinate_channels(h: usize, w: usize) -> Vec<f32> {
    let xs = Vec::<f32>::try_from(Tensor::linspace(-1.0, 1.0, w as i64, (Kind::Float, tch::Device::Cpu))).expect("xs");
    let ys = Vec::<f32>::try_from(Tensor::linspace(-1.0, 1.0, h as i64, (Kind::Float, tch::Device::Cpu))).expect("ys");
    let mut out = Vec::with_capacity(2 * h * w);
    for _ in 0..h {
        out.extend_from_slice(&xs);
    }
    for y in &ys {
        out.extend(std::iter::repeat_n(*y, w));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::{FrameEncoder, RiskPolicy};
    use crate::ppo::{ActorCritic, ObsBatch};
    use riskrl_advise::env::CHANNELS;

    fn dims() -> ObsDims {
        ObsDims {
            frames: 3,
            channels: CHANNELS.len(),
            rows: 16,
            cols: 12,
            tcp_width: 9,
            max_actions: 5,
            action_token: 8,
            types: 5,
            params: 3,
        }
    }

    /// A network whose every weight is random (biases and norms included), so that
    /// an exporter that drops or transposes any of them is caught.
    fn random_policy(dims: ObsDims, config: PolicyConfig) -> (nn::VarStore, RiskPolicy) {
        let vs = nn::VarStore::new(tch::Device::Cpu);
        let net = RiskPolicy::new(&vs.root(), dims, config);
        tch::no_grad(|| {
            for (_, mut v) in vs.variables() {
                let noise = v.randn_like() * 0.3;
                let _ = v.g_add_(&noise);
            }
        });
        (vs, net)
    }

    /// The export read back as `propose` reads it (`onnx::runtime::Policy`, through
    /// ONNX Runtime) gives the tch forward pass, masked, within 1e-4.
    #[test]
    fn onnx_runtime_gives_the_tch_forward_pass_within_1e_4() {
        tch::manual_seed(7);
        let d = dims();
        let path = std::env::temp_dir().join(format!("riskrl-parity-{}.onnx", std::process::id()));
        for encoder in
            [FrameEncoder::Patches { patch: 4 }, FrameEncoder::NarrowPatches { patch: 4 }, FrameEncoder::Strided]
        {
            let config = PolicyConfig { encoder, d_model: 32, heads: 4, ffn: 48, ..Default::default() };
            let (vs, net) = random_policy(d, config);
            let training = TrainingSummary { cells: vec![], steps: 0, seed: 7, envs: 1, wall_s: 0.0, set: None };
            let env_config =
                riskrl_advise::env::EnvConfig { frames: d.frames, rows: d.rows, cols: d.cols, surface_points: 50 };
            let model = policy_model(&vs, &d, &config, &metadata(&d, env_config, training));
            std::fs::write(&path, riskrl_advise::onnx::graph::encode(&model)).unwrap();
            let mut policy =
                riskrl_advise::onnx::runtime::Policy::load(&path).expect("the export loads (scripts/setup-ort.sh)");
            for batch in [1usize, 4] {
                let b = batch as i64;
                let cpu = (Kind::Float, tch::Device::Cpu);
                // Grids of levels k/5, TCP rows, and action tokens of which the last are padding.
                let grids = Tensor::randint(6, [b, d.grid_len() as i64], cpu) / 5.0;
                let tcp = Tensor::randn([b, (d.frames * d.tcp_width) as i64], cpu);
                let actions = Tensor::randn([b, d.max_actions as i64, d.action_token as i64], cpu);
                let _ = actions.narrow(1, 2, d.max_actions as i64 - 2).zero_();
                let mask = Tensor::from_slice(&[1f32, 0.0, 1.0, 1.0, 0.0]).view([1, 5]).repeat([b, 1]);
                let heads = net.forward(&ObsBatch {
                    levels: grids.shallow_clone(),
                    floats: Tensor::cat(&[&tcp, &actions.view([b, -1])], 1),
                });
                let logits = heads.logits.masked_fill(&mask.eq(0.0), MASKED_LOGIT as f64);
                let v = |t: &Tensor| Vec::<f32>::try_from(t.to_kind(Kind::Float).flatten(0, -1).contiguous()).unwrap();
                let got = policy.run(batch, &v(&grids), &v(&tcp), &v(&actions), &v(&mask)).unwrap();
                for (name, got, want) in [
                    (OUTPUT_TYPE_LOGITS, &got.type_logits, v(&logits)),
                    (OUTPUT_PARAM_MEAN, &got.param_mean, v(&heads.param_mean)),
                    (OUTPUT_PARAM_LOG_STD, &got.param_log_std, v(&heads.param_log_std)),
                    (OUTPUT_VALUE, &got.value, v(&heads.value)),
                ] {
                    assert_eq!(got.len(), want.len(), "{name}");
                    let worst = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0f32, f32::max);
                    assert!(worst <= 1e-4, "{name}: max |ONNX − tch| = {worst} ({encoder:?}, batch {batch})");
                }
            }
        }
        std::fs::remove_file(&path).unwrap();
    }
}

#[cfg(test)]
mod checker {
    use super::*;
    use crate::policy::RiskPolicy;
    use riskrl_advise::env::CHANNELS;

    /// `onnx.checker.check_model(full_check=True)` from the Python `onnx` package that
    /// the training set-up installs beside torch (scripts/setup-train.sh).
    #[test]
    fn the_export_passes_the_onnx_checker_with_full_check() {
        let python =
            std::path::PathBuf::from(std::env::var_os("VIRTUAL_ENV").expect("VIRTUAL_ENV: run scripts/test.sh"))
                .join("bin/python");
        tch::manual_seed(3);
        let d = ObsDims {
            frames: 4,
            channels: CHANNELS.len(),
            rows: 32,
            cols: 32,
            tcp_width: 15,
            max_actions: 16,
            action_token: 8,
            types: 5,
            params: 3,
        };
        let config = PolicyConfig::default();
        let vs = nn::VarStore::new(tch::Device::Cpu);
        let _net = RiskPolicy::new(&vs.root(), d, config);
        let env = riskrl_advise::env::EnvConfig { frames: 4, rows: 32, cols: 32, surface_points: 200 };
        let training = TrainingSummary { cells: vec![], steps: 0, seed: 3, envs: 1, wall_s: 0.0, set: None };
        let bytes = riskrl_advise::onnx::graph::encode(&policy_model(&vs, &d, &config, &metadata(&d, env, training)));
        let path = std::env::temp_dir().join(format!("riskrl-checker-{}.onnx", std::process::id()));
        std::fs::write(&path, bytes).unwrap();
        let script = "import onnx, sys\nm = onnx.load(sys.argv[1])\nonnx.checker.check_model(m, full_check=True)\n\
                      print(m.opset_import[0].version, len(m.graph.node))";
        let out = std::process::Command::new(&python).args(["-c", script]).arg(&path).output().expect("python runs");
        std::fs::remove_file(&path).unwrap();
        assert!(out.status.success(), "onnx.checker: {}", String::from_utf8_lossy(&out.stderr));
        let printed = String::from_utf8_lossy(&out.stdout);
        assert!(printed.starts_with(&format!("{} ", riskrl_advise::onnx::graph::OPSET)), "{printed}");
    }
}
