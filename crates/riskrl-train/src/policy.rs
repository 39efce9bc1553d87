//! The policy (docs/training.md, "Policy network"): a CNN shared across frames (with two coordinate channels,
//! since the policy must place things), an MLP for each frame's TCP row, one token per
//! frame (their concatenation projected, plus a learned frame embedding), one token per
//! executed action (plus a learned position), a learned [QUERY] token and a small
//! pre-LN transformer encoder (Xiong et al. 2020). The query's output feeds the actor
//! (masked type logits, per-type Gaussian parameter means, state-independent log-std);
//! the mean of the frame tokens' outputs feeds the critic.

use tch::{Kind, Tensor, nn, nn::Module};

use super::EnvShape;
use super::mlp::orthogonal;
use super::ppo::{ActorCritic, Heads, ObsBatch};
use super::risk_env::RiskVecEnv;

/// The first layers that turn a frame's grids into a vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum FrameEncoder {
    /// Three 3 × 3 stride-2 convolutions (16, 32, 32 channels), as in the paper.
    Strided,
    /// A `patch` × `patch` stride-`patch` convolution (32 channels) and one 3 × 3:
    /// far fewer multiply-adds at full resolution.
    Patches { patch: usize },
    /// The same with 16 channels in both convolutions: about 2.3 times fewer
    /// multiply-adds per frame, for the generalist's training rate (docs/training.md).
    NarrowPatches { patch: usize },
}

impl FrameEncoder {
    /// The patch size of a patch encoder.
    pub fn patch(&self) -> Option<usize> {
        match *self {
            FrameEncoder::Strided => None,
            FrameEncoder::Patches { patch } | FrameEncoder::NarrowPatches { patch } => Some(patch),
        }
    }
}

/// Network sizes (configuration, saved with checkpoints).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PolicyConfig {
    pub d_model: usize,
    pub heads: usize,
    pub layers: usize,
    pub ffn: usize,
    pub encoder: FrameEncoder,
    /// Initial standard deviation of every parameter, in the [-1, 1] action scale:
    /// large, so that early episodes try measures all over the cell.
    pub init_std: f64,
}

impl Default for PolicyConfig {
    fn default() -> Self {
        PolicyConfig {
            d_model: 64,
            heads: 4,
            layers: 2,
            ffn: 128,
            encoder: FrameEncoder::Patches { patch: 8 },
            init_std: 1.0,
        }
    }
}

/// The observation's layout, from the environment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ObsDims {
    pub frames: usize,
    pub channels: usize,
    pub rows: usize,
    pub cols: usize,
    pub tcp_width: usize,
    pub max_actions: usize,
    pub action_token: usize,
    /// K.
    pub types: usize,
    /// P.
    pub params: usize,
}

impl ObsDims {
    pub fn grid_len(&self) -> usize {
        self.frames * self.channels * self.rows * self.cols
    }
    pub fn obs_len(&self) -> usize {
        self.grid_len() + self.frames * self.tcp_width + self.max_actions * self.action_token
    }
    /// The parts of the risk environment's rows of this layout.
    pub fn env_shape(&self) -> EnvShape {
        RiskVecEnv::shape_of([
            self.grid_len(),
            self.frames * self.tcp_width,
            self.max_actions * self.action_token,
            self.types,
        ])
    }
}

/// The frame encoder's convolutions as (out channels, kernel, stride, padding).
pub(crate) fn encoder_layers(encoder: FrameEncoder) -> Vec<(usize, usize, usize, usize)> {
    match encoder {
        FrameEncoder::Strided => vec![(16, 3, 2, 1), (32, 3, 2, 1), (32, 3, 2, 1)],
        FrameEncoder::Patches { patch } => vec![(32, patch, patch, 0), (32, 3, 1, 1)],
        FrameEncoder::NarrowPatches { patch } => vec![(16, patch, patch, 0), (16, 3, 1, 1)],
    }
}

/// The number of parameters [`RiskPolicy::new`] creates for these sizes, worked out
/// without creating them (a checkpoint's sizes are checked with it before the network
/// is built). Saturates rather than overflows.
pub fn parameter_count(dims: &ObsDims, config: &PolicyConfig) -> u64 {
    let u = |v: usize| v as u64;
    let linear = |i: u64, o: u64| i.saturating_mul(o).saturating_add(o);
    let d = u(config.d_model);
    let (mut channels, mut h, mut w) = (u(dims.channels) + 2, dims.rows, dims.cols);
    let mut total = 0u64;
    for (out, k, s, p) in encoder_layers(config.encoder) {
        total = total.saturating_add(linear(channels * u(k * k), u(out)));
        channels = u(out);
        (h, w) = (conv_out(h, k, s, p), conv_out(w, k, s, p));
    }
    let (types, params) = (u(dims.types), u(dims.params));
    let layer = [linear(d, 3 * d), linear(d, d), linear(d, u(config.ffn)), linear(u(config.ffn), d), 4 * d];
    let parts = [
        linear(channels.saturating_mul(u(h * w)), d),
        linear(u(dims.tcp_width), d) + linear(d, d),
        linear(2 * d, d),
        u(dims.frames) * d,
        linear(u(dims.action_token), d),
        u(dims.max_actions) * d,
        d,
        layer.iter().fold(0u64, |a, b| a.saturating_add(*b)).saturating_mul(u(config.layers)),
        2 * d,
        linear(d, types) + linear(d, types * params) + types * params + linear(d, 1),
    ];
    parts.iter().fold(total, |a, b| a.saturating_add(*b))
}

fn conv(vs: &nn::Path, name: &str, i: usize, o: usize, k: usize, stride: usize, padding: usize) -> nn::Conv2D {
    // tch's orthogonal init returns a flattened 2-D tensor for a 4-D weight, which the
    // convolution then refuses: keep its default (Kaiming-uniform) for convolutions.
    let config = nn::ConvConfig { stride: stride as i64, padding: padding as i64, ..Default::default() };
    nn::conv2d(vs / name, i as i64, o as i64, k as i64, config)
}

fn layer_norm(vs: &nn::Path, name: &str, d: usize) -> nn::LayerNorm {
    nn::layer_norm(vs / name, vec![d as i64], Default::default())
}

/// Output size of a k × k convolution with padding p and stride s.
fn conv_out(n: usize, k: usize, s: usize, p: usize) -> usize {
    (n + 2 * p - k) / s + 1
}

/// The frame encoder: its first convolution, kept apart so that the forward pass can
/// apply it to the grids and the coordinate channels separately, and the layers after.
struct FrameLayers {
    first: nn::Conv2D,
    stride: i64,
    padding: i64,
    rest: nn::Sequential,
}

fn frame_encoder(vs: &nn::Path, dims: &ObsDims, config: &PolicyConfig) -> FrameLayers {
    let c = dims.channels + 2;
    let (mut h, mut w) = (dims.rows, dims.cols);
    let layers = encoder_layers(config.encoder);
    let (out, k, s, p) = layers[0];
    let first = conv(vs, "conv0", c, out, k, s, p);
    let mut rest = nn::seq().add_fn(|x| x.relu());
    let mut channels = out;
    (h, w) = (conv_out(h, k, s, p), conv_out(w, k, s, p));
    for (i, &(out, k, s, p)) in layers.iter().enumerate().skip(1) {
        rest = rest.add(conv(vs, &format!("conv{i}"), channels, out, k, s, p)).add_fn(|x| x.relu());
        channels = out;
        h = conv_out(h, k, s, p);
        w = conv_out(w, k, s, p);
    }
    let rest = rest
        .add_fn(|x| x.flatten(1, -1))
        .add(orthogonal(vs, "proj", channels * h * w, config.d_model, std::f64::consts::SQRT_2))
        .add_fn(|x| x.relu());
    FrameLayers { first, stride: s as i64, padding: p as i64, rest }
}

impl FrameLayers {
    /// `grids [B·T, C, H, W]` with the coordinate channels `coords [1, 2, H, W]`: the
    /// first convolution of their concatenation is the convolution of the grids plus
    /// that of the coordinates (zero padding pads both alike), and the second term is
    /// the same for every frame: worked out once and broadcast, so that no copy of the
    /// grids with two more channels is made (the ONNX graph concatenates, with the
    /// same result).
    fn forward(&self, grids: &Tensor, coords: &Tensor) -> Tensor {
        let c = grids.size()[1];
        let w = &self.first.ws;
        let (s, p) = ([self.stride, self.stride], [self.padding, self.padding]);
        let x = grids.conv2d(&w.narrow(1, 0, c), self.first.bs.as_ref(), s, p, [1, 1], 1)
            + coords.conv2d(&w.narrow(1, c, 2), None::<Tensor>, s, p, [1, 1], 1);
        self.rest.forward(&x)
    }
}

struct EncoderLayer {
    ln1: nn::LayerNorm,
    qkv: nn::Linear,
    out: nn::Linear,
    ln2: nn::LayerNorm,
    ff1: nn::Linear,
    ff2: nn::Linear,
    heads: i64,
}

impl EncoderLayer {
    fn new(vs: &nn::Path, config: &PolicyConfig) -> EncoderLayer {
        let d = config.d_model;
        EncoderLayer {
            ln1: layer_norm(vs, "ln1", d),
            qkv: orthogonal(vs, "qkv", d, 3 * d, 1.0),
            out: orthogonal(vs, "out", d, d, 1.0),
            ln2: layer_norm(vs, "ln2", d),
            ff1: orthogonal(vs, "ff1", d, config.ffn, std::f64::consts::SQRT_2),
            ff2: orthogonal(vs, "ff2", config.ffn, d, 1.0),
            heads: config.heads as i64,
        }
    }

    /// `x [B, S, d]`; `ignore [B, 1, 1, S]` is true for padding keys.
    fn forward(&self, x: &Tensor, ignore: &Tensor) -> Tensor {
        let (b, s, d) = x.size3().expect("tokens");
        let dh = d / self.heads;
        let qkv = self.qkv.forward(&self.ln1.forward(x)).view([b, s, 3, self.heads, dh]).permute([2, 0, 3, 1, 4]);
        let (q, k, v) = (qkv.get(0), qkv.get(1), qkv.get(2));
        let scores = q.matmul(&k.transpose(-2, -1)) / (dh as f64).sqrt();
        let attention = scores.masked_fill(ignore, -1e9).softmax(-1, Kind::Float);
        let mixed = attention.matmul(&v).transpose(1, 2).contiguous().view([b, s, d]);
        let x = x + self.out.forward(&mixed);
        let ff = self.ff2.forward(&self.ff1.forward(&self.ln2.forward(&x)).gelu("none"));
        x + ff
    }
}

pub struct RiskPolicy {
    dims: ObsDims,
    config: PolicyConfig,
    d: i64,
    coords: Tensor,
    frames: FrameLayers,
    tcp: nn::Sequential,
    frame_proj: nn::Linear,
    frame_embedding: Tensor,
    action_proj: nn::Linear,
    action_position: Tensor,
    query: Tensor,
    layers: Vec<EncoderLayer>,
    final_norm: nn::LayerNorm,
    type_head: nn::Linear,
    param_head: nn::Linear,
    log_std: Tensor,
    value_head: nn::Linear,
}

impl RiskPolicy {
    pub fn new(vs: &nn::Path, dims: ObsDims, config: PolicyConfig) -> RiskPolicy {
        let d = config.d_model;
        let sqrt2 = std::f64::consts::SQRT_2;
        let small = nn::Init::Randn { mean: 0.0, stdev: 0.02 };
        let (h, w) = (dims.rows as i64, dims.cols as i64);
        let ys =
            Tensor::linspace(-1.0, 1.0, h, (Kind::Float, vs.device())).view([1, 1, h, 1]).expand([1, 1, h, w], false);
        let xs =
            Tensor::linspace(-1.0, 1.0, w, (Kind::Float, vs.device())).view([1, 1, 1, w]).expand([1, 1, h, w], false);
        let tcp = nn::seq()
            .add(orthogonal(&(vs / "tcp"), "l1", dims.tcp_width, d, sqrt2))
            .add_fn(|x| x.relu())
            .add(orthogonal(&(vs / "tcp"), "l2", d, d, sqrt2))
            .add_fn(|x| x.relu());
        RiskPolicy {
            coords: Tensor::cat(&[xs, ys], 1),
            frames: frame_encoder(&(vs / "cnn"), &dims, &config),
            tcp,
            frame_proj: orthogonal(vs, "frame_proj", 2 * d, d, 1.0),
            frame_embedding: vs.var("frame_embedding", &[dims.frames as i64, d as i64], small),
            action_proj: orthogonal(vs, "action_proj", dims.action_token, d, 1.0),
            action_position: vs.var("action_position", &[dims.max_actions as i64, d as i64], small),
            query: vs.var("query", &[1, 1, d as i64], small),
            layers: (0..config.layers).map(|i| EncoderLayer::new(&(vs / format!("layer{i}")), &config)).collect(),
            final_norm: layer_norm(vs, "final_norm", d),
            // Gain 0.01: near-uniform types and parameter means near the centre.
            type_head: orthogonal(vs, "type_head", d, dims.types, 0.01),
            param_head: orthogonal(vs, "param_head", d, dims.types * dims.params, 0.01),
            log_std: vs.var("log_std", &[dims.types as i64, dims.params as i64], nn::Init::Const(config.init_std.ln())),
            value_head: orthogonal(vs, "value_head", d, 1, 1.0),
            dims,
            config,
            d: d as i64,
        }
    }

    /// The layout of the observations this network reads.
    pub fn dims(&self) -> &ObsDims {
        &self.dims
    }

    pub fn config(&self) -> &PolicyConfig {
        &self.config
    }
}

impl ActorCritic for RiskPolicy {
    /// The grids are the observation's levels; its floats are the TCP rows, then the
    /// action tokens.
    fn forward(&self, obs: &ObsBatch) -> Heads {
        let o = &self.dims;
        let b = obs.levels.size()[0];
        let (t, c, h, w) = (o.frames as i64, o.channels as i64, o.rows as i64, o.cols as i64);
        let (n, a) = (o.max_actions as i64, o.action_token as i64);
        let tcp_len = t * o.tcp_width as i64;
        let grids = obs.levels.view([b * t, c, h, w]);
        // Column slices of the float rows are strided: reshape copies (a few KB) where
        // view cannot.
        let tcp = obs.floats.narrow(1, 0, tcp_len).reshape([b * t, o.tcp_width as i64]);
        let actions = obs.floats.narrow(1, tcp_len, n * a).reshape([b, n, a]);
        let frame = Tensor::cat(&[self.frames.forward(&grids, &self.coords), self.tcp.forward(&tcp)], 1);
        let frame_tokens = self.frame_proj.forward(&frame).view([b, t, self.d]) + &self.frame_embedding;
        let action_tokens = self.action_proj.forward(&actions) + &self.action_position;
        // A padding action row has no type set.
        let padding = actions.narrow(2, 0, o.types as i64).abs().sum_dim_intlist(-1, false, Kind::Float).eq(0.0);
        let ignore = Tensor::cat(&[Tensor::zeros([b, 1 + t], (Kind::Bool, obs.levels.device())), padding], 1).view([
            b,
            1,
            1,
            1 + t + n,
        ]);
        let mut x = Tensor::cat(&[self.query.expand([b, 1, self.d], false), frame_tokens, action_tokens], 1);
        for layer in &self.layers {
            x = layer.forward(&x, &ignore);
        }
        let x = self.final_norm.forward(&x);
        let z_a = x.select(1, 0);
        let z_s = x.narrow(1, 1, t).mean_dim(1, false, Kind::Float);
        Heads {
            logits: self.type_head.forward(&z_a),
            param_mean: self.param_head.forward(&z_a).view([b, o.types as i64, o.params as i64]),
            param_log_std: self.log_std.shallow_clone(),
            value: self.value_head.forward(&z_s).squeeze_dim(1),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Whole observation rows `[B, obs_len]` of [`dims`] as the network's batch.
    fn batch(rows: &Tensor) -> ObsBatch {
        let values = Vec::<f32>::try_from(rows.flatten(0, -1)).unwrap();
        ObsBatch::from_rows(&dims().env_shape(), &values, tch::Device::Cpu)
    }

    fn dims() -> ObsDims {
        ObsDims {
            frames: 4,
            channels: 8,
            rows: 16,
            cols: 16,
            tcp_width: 9,
            max_actions: 6,
            action_token: 8,
            types: 5,
            params: 3,
        }
    }

    #[test]
    fn heads_have_the_shapes_of_the_contract_and_start_uniform_and_centred() {
        tch::manual_seed(1);
        for encoder in [FrameEncoder::Strided, FrameEncoder::Patches { patch: 4 }] {
            let vs = nn::VarStore::new(tch::Device::Cpu);
            let config = PolicyConfig { encoder, ..Default::default() };
            let net = RiskPolicy::new(&vs.root(), dims(), config);
            let obs = Tensor::rand([3, dims().obs_len() as i64], (Kind::Float, tch::Device::Cpu));
            let h = net.forward(&batch(&obs));
            assert_eq!(h.logits.size(), [3, 5]);
            assert_eq!(h.param_mean.size(), [3, 5, 3]);
            assert_eq!(h.param_log_std.size(), [5, 3]);
            assert_eq!(h.value.size(), [3]);
            let p = h.logits.softmax(-1, Kind::Float);
            assert!(f64::try_from((p - 0.2).abs().max()).unwrap() < 0.02, "types start near uniform");
            assert!(f64::try_from(h.param_mean.abs().max()).unwrap() < 0.1, "means start near the centre");
        }
    }

    #[test]
    fn the_parameter_count_is_that_of_the_built_network() {
        for config in [
            PolicyConfig::default(),
            PolicyConfig { encoder: FrameEncoder::Strided, d_model: 32, heads: 2, layers: 3, ffn: 40, init_std: 1.0 },
        ] {
            let vs = nn::VarStore::new(tch::Device::Cpu);
            let _net = RiskPolicy::new(&vs.root(), dims(), config);
            let built: i64 = vs.variables().values().map(|t| t.numel() as i64).sum();
            assert_eq!(parameter_count(&dims(), &config), built as u64, "{config:?}");
        }
    }

    #[test]
    fn padding_actions_do_not_change_the_output() {
        tch::manual_seed(2);
        let vs = nn::VarStore::new(tch::Device::Cpu);
        let d = dims();
        let net = RiskPolicy::new(&vs.root(), d, PolicyConfig::default());
        let obs = Tensor::rand([1, d.obs_len() as i64], (Kind::Float, tch::Device::Cpu));
        // Only the first action token is real; the others are zero rows.
        let at = (d.grid_len() + d.frames * d.tcp_width) as i64;
        let _ = obs.narrow(1, at, (d.max_actions * d.action_token) as i64).zero_();
        let _ = obs.narrow(1, at, 1).fill_(1.0);
        let a = net.forward(&batch(&obs)).logits;
        // Parameters in a padding row without a type are ignored.
        let _ = obs.narrow(1, at + 8 + 5, 3).fill_(0.7);
        let b = net.forward(&batch(&obs)).logits;
        assert_eq!(f64::try_from((a - b).abs().max()).unwrap(), 0.0);
    }
}
