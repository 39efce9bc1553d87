//! The graph of a policy file checked against what riskrl's exporter writes
//! (`learn::export`), before ONNX Runtime builds anything from it: a valid ONNX file
//! can still declare an initialiser of a trillion values, or build one at run time
//! with `Expand` or a `Conv` padded by a billion cells, and the 64 MB cap on the
//! file bounds none of that.
//!
//! The graph's inputs and outputs must be declared as the metadata promise. The
//! check then walks the nodes in file order with the shapes `propose` will feed (the
//! metadata's sizes at the largest batch, [`MAX_BATCH`]) and works out every value's
//! shape, as ONNX's operator specifications (opset 18) define them. It refuses:
//! an operator the exporter does not write (a whitelist), another operator set or
//! domain, model-local functions, training information, sparse or external
//! initialisers, an initialiser whose bytes are not its declared shape, attributes
//! other than numbers, a shape that is not fixed by the graph's constants and its
//! inputs' sizes, and any value, the values of all nodes together or the
//! multiply-adds of one evaluation over their budgets below.

use std::collections::HashMap;

use super::contract::PolicyMetadata;
use super::graph::OPSET;
use super::proto::{
    ATTRIBUTE_FLOAT, ATTRIBUTE_INT, ATTRIBUTE_INTS, AttributeProto, DATA_TYPE_FLOAT, DATA_TYPE_INT64, DimensionValue,
    ModelProto, NodeProto, TensorProto, ValueInfoProto,
};

/// The most observation rows evaluated at once: `propose`'s deterministic rollout and
/// its 64 samples (`propose::policy::MAX_SAMPLES`).
pub const MAX_BATCH: usize = 65;
/// Most nodes of a policy graph: the shipped policy, with 2 encoder layers, has 113,
/// and each further layer adds 36.
pub const MAX_NODES: usize = 20_000;
/// Most values of one tensor at [`MAX_BATCH`] rows: 1 GiB of f32. The largest in a
/// policy at the largest resolution accepted (2^20 grid values a row) is the grids
/// with their coordinate channels, 65 × 1.25 · 2^20 values.
pub const MAX_TENSOR_VALUES: u64 = 1 << 28;
/// Most values of all node outputs together at [`MAX_BATCH`] rows (4 GiB of f32): a
/// bound on what the runtime may hold at once, whatever order it runs the nodes in.
pub const MAX_GRAPH_VALUES: u64 = 1 << 30;
/// Most multiply-adds of the convolutions and matrix products of one evaluation at
/// [`MAX_BATCH`] rows: about a minute on two cores. The shipped policy takes 0.70 G of
/// them, 1 % (the test `the_shipped_policy_passes_within_its_budgets` prints its figures).
pub const MAX_GRAPH_MACS: u64 = 1 << 36;
/// Int64 tensors up to this many values are followed through the graph as numbers
/// (shapes, axes, indices); larger ones are data.
const MAX_TRACKED_INTS: u64 = 64;

/// What the check found: the figures its budgets bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GraphFigures {
    pub nodes: usize,
    pub largest_tensor_values: u64,
    pub graph_values: u64,
    pub macs: u64,
}

/// The operators `learn::export` writes, each with the attributes it may carry.
const OPERATORS: [(&str, &[&str]); 28] = [
    ("Abs", &[]),
    ("Add", &[]),
    ("Cast", &["to"]),
    ("Concat", &["axis"]),
    ("Conv", &["kernel_shape", "strides", "pads", "dilations", "group"]),
    ("Div", &[]),
    ("Equal", &[]),
    ("Erf", &[]),
    ("Expand", &[]),
    ("Flatten", &["axis"]),
    ("Gather", &["axis"]),
    ("Gemm", &["transA", "transB", "alpha", "beta"]),
    ("Identity", &[]),
    ("LayerNormalization", &["axis", "epsilon", "stash_type"]),
    ("Less", &[]),
    ("MatMul", &[]),
    ("Mul", &[]),
    ("Pad", &[]),
    ("ReduceMean", &["keepdims"]),
    ("ReduceSum", &["keepdims"]),
    ("Relu", &[]),
    ("Reshape", &[]),
    ("Shape", &[]),
    ("Slice", &[]),
    ("Softmax", &["axis"]),
    ("Transpose", &["perm"]),
    ("Unsqueeze", &[]),
    ("Where", &[]),
];

/// A value of the graph: its shape and, for a small int64 tensor whose entries the
/// graph fixes (a shape, axes), those entries.
#[derive(Debug, Clone, PartialEq)]
struct Value {
    dims: Vec<u64>,
    ints: Option<Vec<i64>>,
}

impl Value {
    fn of(dims: Vec<u64>) -> Value {
        Value { dims, ints: None }
    }
}

/// Checks the graph of `model` against the exporter's and the budgets, for inputs of
/// the sizes `metadata` promises. The error is (key, what is wrong): `graph` or
/// `graph.node[i]`, `graph.initializer[i]`.
pub fn audit(model: &ModelProto, metadata: &PolicyMetadata) -> Result<GraphFigures, (String, String)> {
    let whole = |m: String| ("graph".to_string(), m);
    let opsets: Vec<(&str, i64)> = model.opset_import.iter().map(|o| (o.domain.as_str(), o.version)).collect();
    if !matches!(opsets.as_slice(), [("" | "ai.onnx", v)] if *v == OPSET) {
        let shown: Vec<String> =
            opsets.iter().map(|(d, v)| format!("{}:{v}", if d.is_empty() { "ai.onnx" } else { d })).collect();
        return Err(whole(format!(
            "the model imports operator sets {}; riskrl's policies use ai.onnx:{OPSET} alone",
            riskrl_core::files::clip(&shown.join(", "))
        )));
    }
    if !model.functions.is_empty() || !model.training_info.is_empty() {
        return Err(whole(
            "the model carries functions or training information; riskrl's policies have neither".into(),
        ));
    }
    let Some(graph) = &model.graph else {
        return Err(whole("the model holds no graph".into()));
    };
    if !graph.sparse_initializer.is_empty() {
        return Err(whole("the graph has sparse initialisers; riskrl's policies have none".into()));
    }
    if graph.node.len() > MAX_NODES {
        return Err(whole(format!("the graph has {} nodes, over the {MAX_NODES} a policy may have", graph.node.len())));
    }
    let mut values: HashMap<&str, Value> = HashMap::new();
    let signature = super::contract::signature(metadata);
    let (inputs, outputs) = signature.split_at(4);
    for &(name, ref dims) in inputs {
        declared(&graph.input, "input", name, dims).map_err(whole)?;
        // `propose` feeds this shape, the batch at its largest.
        let fed = dims.iter().map(|d| d.unwrap_or(MAX_BATCH) as u64).collect();
        values.insert(name, Value::of(fed));
    }
    if let Some(other) = graph.input.iter().find(|i| !values.contains_key(i.name.as_str())) {
        return Err(whole(format!(
            "the graph has an input `{}` riskrl does not feed; a policy reads grids, tcp, actions and mask",
            riskrl_core::text::quote(&other.name)
        )));
    }
    let mut figures = GraphFigures { nodes: graph.node.len(), largest_tensor_values: 0, graph_values: 0, macs: 0 };
    for (i, t) in graph.initializer.iter().enumerate() {
        let key = || format!("graph.initializer[{i}]");
        let value = initializer(t).map_err(|m| (key(), format!("`{}`: {m}", riskrl_core::text::quote(&t.name))))?;
        if values.insert(t.name.as_str(), value).is_some() {
            return Err((key(), format!("the name `{}` is given twice", riskrl_core::text::quote(&t.name))));
        }
    }
    for (i, node) in graph.node.iter().enumerate() {
        let key = || format!("graph.node[{i}]");
        let said = |m: String| (key(), format!("{} `{}`: {m}", node.op_type, riskrl_core::text::quote(&node.name)));
        let inputs = node_inputs(node, &values).map_err(said)?;
        let (value, macs) = infer(node, &inputs).map_err(said)?;
        let size = count(&value.dims).map_err(said)?;
        if size > MAX_TENSOR_VALUES {
            return Err(said(format!(
                "its output of {} values at {MAX_BATCH} rows is over the budget of {MAX_TENSOR_VALUES}",
                riskrl_core::text::number(size as f64)
            )));
        }
        figures.largest_tensor_values = figures.largest_tensor_values.max(size);
        figures.graph_values = figures.graph_values.saturating_add(size);
        figures.macs = figures.macs.saturating_add(macs);
        if figures.graph_values > MAX_GRAPH_VALUES {
            return Err(said(format!(
                "the nodes up to this one output more than {MAX_GRAPH_VALUES} values at {MAX_BATCH} rows together"
            )));
        }
        if figures.macs > MAX_GRAPH_MACS {
            return Err(said(format!(
                "the nodes up to this one take more than {MAX_GRAPH_MACS} multiply-adds at {MAX_BATCH} rows"
            )));
        }
        let [output] = node.output.as_slice() else {
            return Err(said(format!("it has {} outputs; riskrl's nodes have one", node.output.len())));
        };
        if output.is_empty() || values.insert(output.as_str(), value).is_some() {
            return Err(said(format!(
                "its output name `{}` is empty or given twice",
                riskrl_core::text::quote(output)
            )));
        }
    }
    for &(name, ref dims) in outputs {
        declared(&graph.output, "output", name, dims).map_err(whole)?;
    }
    if let Some(o) = graph.output.iter().find(|o| !values.contains_key(o.name.as_str())) {
        return Err(whole(format!("the graph output `{}` is computed by no node", riskrl_core::text::quote(&o.name))));
    }
    Ok(figures)
}

/// Refuses a graph whose inputs (or outputs) lack `name`, or declare it of another
/// element type than f32 or of other fixed sizes than `dims` (`None`: the batch).
fn declared(list: &[ValueInfoProto], side: &str, name: &str, dims: &[Option<usize>]) -> Result<(), String> {
    let Some(v) = list.iter().find(|v| v.name == name) else {
        let names: Vec<&str> = list.iter().map(|v| v.name.as_str()).collect();
        return Err(format!(
            "the graph has no {side} `{name}` (its {side}s: {}); not a riskrl policy of this contract",
            riskrl_core::files::clip(&names.join(", "))
        ));
    };
    let tensor = v.r#type.as_ref().and_then(|t| t.tensor_type.as_ref());
    if tensor.is_none_or(|t| t.elem_type != DATA_TYPE_FLOAT) {
        return Err(format!("{side} `{name}` is not declared a tensor of 32-bit floats"));
    }
    let shape: Vec<i64> = tensor
        .and_then(|t| t.shape.as_ref())
        .map(|s| {
            s.dim.iter().map(|d| match d.value {
                Some(DimensionValue::DimValue(n)) => n,
                _ => -1,
            })
        })
        .into_iter()
        .flatten()
        .collect();
    super::contract::check_declared(side, name, &shape, dims)
}

/// Values of a shape, checked for overflow.
fn count(dims: &[u64]) -> Result<u64, String> {
    dims.iter().try_fold(1u64, |acc, d| acc.checked_mul(*d)).ok_or_else(|| "its sizes overflow".to_string())
}

/// An initialiser's shape (and its entries, when it is a small int64 tensor): its
/// values must be its `raw_data`, exactly as many bytes as its shape declares.
fn initializer(t: &TensorProto) -> Result<Value, String> {
    let elsewhere = !t.float_data.is_empty()
        || !t.int32_data.is_empty()
        || !t.string_data.is_empty()
        || !t.int64_data.is_empty()
        || !t.double_data.is_empty()
        || !t.uint64_data.is_empty()
        || !t.external_data.is_empty()
        || t.data_location != 0;
    if elsewhere {
        return Err("its values are not in raw_data (riskrl writes them there, never in another file)".into());
    }
    let width: u64 = match t.data_type {
        DATA_TYPE_FLOAT => 4,
        DATA_TYPE_INT64 => 8,
        other => return Err(format!("its element type {other} is neither float (1) nor int64 (7)")),
    };
    let dims: Vec<u64> = t
        .dims
        .iter()
        .map(|&d| u64::try_from(d).map_err(|_| format!("a dimension of {d}")))
        .collect::<Result<_, _>>()?;
    let values = count(&dims)?;
    if values.checked_mul(width) != Some(t.raw_data.len() as u64) {
        return Err(format!(
            "it declares {} values but holds {} bytes",
            riskrl_core::text::number(values as f64),
            t.raw_data.len()
        ));
    }
    let ints = (t.data_type == DATA_TYPE_INT64 && values <= MAX_TRACKED_INTS)
        .then(|| t.raw_data.chunks_exact(8).map(|b| i64::from_le_bytes(b.try_into().expect("8 bytes"))).collect());
    Ok(Value { dims, ints })
}

/// The node's inputs (None for an optional one left out), once its operator, domain
/// and attributes are ones the exporter writes.
fn node_inputs<'a>(node: &NodeProto, values: &'a HashMap<&str, Value>) -> Result<Vec<Option<&'a Value>>, String> {
    if !(node.domain.is_empty() || node.domain == "ai.onnx") {
        return Err(format!("its domain `{}` is not ai.onnx", riskrl_core::text::quote(&node.domain)));
    }
    let Some((_, allowed)) = OPERATORS.iter().find(|(op, _)| *op == node.op_type) else {
        return Err("the operator is not one riskrl's exporter writes".into());
    };
    for a in &node.attribute {
        if !allowed.contains(&a.name.as_str()) {
            return Err(format!("the attribute `{}` is not one riskrl writes here", riskrl_core::text::quote(&a.name)));
        }
        if ![ATTRIBUTE_FLOAT, ATTRIBUTE_INT, ATTRIBUTE_INTS].contains(&a.r#type) {
            return Err(format!("the attribute `{}` is not a number or a list of whole numbers", a.name));
        }
    }
    node.input
        .iter()
        .map(|name| {
            if name.is_empty() {
                return Ok(None);
            }
            values
                .get(name.as_str())
                .map(Some)
                .ok_or_else(|| format!("its input `{}` is not computed before it", riskrl_core::text::quote(name)))
        })
        .collect()
}

fn attribute<'a>(node: &'a NodeProto, name: &str) -> Option<&'a AttributeProto> {
    node.attribute.iter().find(|a| a.name == name)
}

fn int_attribute(node: &NodeProto, name: &str, default: i64) -> i64 {
    attribute(node, name).map_or(default, |a| a.i)
}

fn ints_attribute(node: &NodeProto, name: &str) -> Option<Vec<i64>> {
    attribute(node, name).map(|a| a.ints.clone())
}

/// `axis` of a tensor of rank `rank` (negative counts from the end); `extra` widens
/// the range by one for axes that may point past the last (Flatten, Unsqueeze).
fn axis(a: i64, rank: usize, extra: usize) -> Result<usize, String> {
    let r = (rank + extra) as i64;
    let shifted = if a < 0 { a + r } else { a };
    if (0..r).contains(&shifted) { Ok(shifted as usize) } else { Err(format!("axis {a} of a rank-{rank} value")) }
}

/// Multidirectional (numpy) broadcasting of shapes.
fn broadcast(shapes: &[&[u64]]) -> Result<Vec<u64>, String> {
    let rank = shapes.iter().map(|s| s.len()).max().unwrap_or(0);
    (0..rank)
        .map(|i| {
            let dims = shapes.iter().filter_map(|s| (i + s.len()).checked_sub(rank).map(|j| s[j]));
            dims.filter(|&d| d != 1).try_fold(1u64, |acc, d| {
                if acc == 1 || acc == d { Ok(d) } else { Err(format!("sizes {acc} and {d} do not broadcast")) }
            })
        })
        .collect()
}

/// Input `i`, which the operator requires.
fn required<'a>(inputs: &[Option<&'a Value>], i: usize) -> Result<&'a Value, String> {
    inputs.get(i).copied().flatten().ok_or_else(|| format!("it lacks input {i}"))
}

/// The entries of input `i`, which must be fixed by the graph (a constant, or sizes
/// taken from other values).
fn fixed_ints(inputs: &[Option<&Value>], i: usize) -> Result<Vec<i64>, String> {
    required(inputs, i)?
        .ints
        .clone()
        .ok_or_else(|| format!("its input {i} is not fixed by the graph; riskrl's policies fix every shape and axis"))
}

fn to_dim(v: i64) -> Result<u64, String> {
    u64::try_from(v).map_err(|_| format!("a size of {v}"))
}

/// The output of one node and the multiply-adds it takes.
fn infer(node: &NodeProto, inputs: &[Option<&Value>]) -> Result<(Value, u64), String> {
    let x = required(inputs, 0)?;
    let same = |ints: Option<Vec<i64>>| Ok((Value { dims: x.dims.clone(), ints }, 0));
    match node.op_type.as_str() {
        "Identity" => same(x.ints.clone()),
        "Relu" | "Abs" | "Erf" => same(None),
        "Softmax" | "LayerNormalization" => {
            axis(int_attribute(node, "axis", -1), x.dims.len(), 0)?;
            same(None)
        }
        "Cast" => {
            // Only to float: an int64 made from data could be a size no check saw.
            if int_attribute(node, "to", 0) != DATA_TYPE_FLOAT as i64 {
                return Err("it casts to another type than float".into());
            }
            same(None)
        }
        "Add" | "Mul" | "Div" | "Equal" | "Less" | "Where" => {
            let shapes: Vec<&[u64]> =
                (0..inputs.len()).map(|i| required(inputs, i).map(|v| v.dims.as_slice())).collect::<Result<_, _>>()?;
            let arity = if node.op_type == "Where" { 3 } else { 2 };
            if shapes.len() != arity {
                return Err(format!("it has {} inputs, not {arity}", shapes.len()));
            }
            Ok((Value::of(broadcast(&shapes)?), 0))
        }
        "MatMul" => {
            let w = required(inputs, 1)?;
            let (a, b) = (&x.dims, &w.dims);
            if a.len() < 2 || b.len() < 2 {
                return Err("it multiplies a vector; riskrl's products are of matrices".into());
            }
            let (m, k) = (a[a.len() - 2], a[a.len() - 1]);
            let (k2, n) = (b[b.len() - 2], b[b.len() - 1]);
            if k != k2 {
                return Err(format!("inner sizes {k} and {k2} differ"));
            }
            let mut dims = broadcast(&[&a[..a.len() - 2], &b[..b.len() - 2]])?;
            dims.extend([m, n]);
            let macs = count(&dims)?.saturating_mul(k);
            Ok((Value::of(dims), macs))
        }
        "Gemm" => {
            let w = required(inputs, 1)?;
            let ([a0, a1], [b0, b1]) = (x.dims.as_slice(), w.dims.as_slice()) else {
                return Err("its inputs are not matrices".into());
            };
            let (m, k) = if int_attribute(node, "transA", 0) != 0 { (*a1, *a0) } else { (*a0, *a1) };
            let (k2, n) = if int_attribute(node, "transB", 0) != 0 { (*b1, *b0) } else { (*b0, *b1) };
            if k != k2 {
                return Err(format!("inner sizes {k} and {k2} differ"));
            }
            if let Some(c) = inputs.get(2).copied().flatten()
                && broadcast(&[&c.dims, &[m, n]])? != [m, n]
            {
                return Err("its bias does not broadcast to the product".into());
            }
            Ok((Value::of(vec![m, n]), m.saturating_mul(n).saturating_mul(k)))
        }
        "Conv" => conv(node, x, required(inputs, 1)?),
        "Flatten" => {
            let a = axis(int_attribute(node, "axis", 1), x.dims.len(), 1)?;
            Ok((Value::of(vec![count(&x.dims[..a])?, count(&x.dims[a..])?]), 0))
        }
        "Reshape" => Ok((Value::of(reshape(&x.dims, &fixed_ints(inputs, 1)?)?), 0)),
        "Shape" => {
            let ints = x.dims.iter().map(|&d| i64::try_from(d).map_err(|_| "a size over 2^63".to_string()));
            Ok((Value { dims: vec![x.dims.len() as u64], ints: Some(ints.collect::<Result<_, _>>()?) }, 0))
        }
        "Slice" => slice(x, inputs),
        "Concat" => concat(node, inputs),
        "Expand" => {
            let shape: Vec<u64> = fixed_ints(inputs, 1)?.into_iter().map(to_dim).collect::<Result<_, _>>()?;
            Ok((Value::of(broadcast(&[&x.dims, &shape])?), 0))
        }
        "Pad" => {
            if inputs.len() > 3 {
                return Err("it pads chosen axes; riskrl pads all".into());
            }
            let pads = fixed_ints(inputs, 1)?;
            let r = x.dims.len();
            if pads.len() != 2 * r {
                return Err(format!("{} pads for a rank-{r} value", pads.len()));
            }
            let dims = (0..r)
                .map(|i| {
                    let d = x.dims[i] as i128 + pads[i] as i128 + pads[i + r] as i128;
                    u64::try_from(d).map_err(|_| format!("padded size {d}"))
                })
                .collect::<Result<_, _>>()?;
            Ok((Value::of(dims), 0))
        }
        "Unsqueeze" => {
            let axes = fixed_ints(inputs, 1)?;
            let rank = x.dims.len() + axes.len();
            let mut at: Vec<usize> = axes.iter().map(|&a| axis(a, rank, 0)).collect::<Result<_, _>>()?;
            at.sort_unstable();
            at.dedup();
            if at.len() != axes.len() {
                return Err("an axis is given twice".into());
            }
            let mut rest = x.dims.iter();
            let dims = (0..rank).map(|i| if at.contains(&i) { 1 } else { *rest.next().expect("rank") }).collect();
            Ok((Value::of(dims), 0))
        }
        "ReduceSum" | "ReduceMean" => {
            let r = x.dims.len();
            let axes = match inputs.get(1).copied().flatten() {
                Some(_) => fixed_ints(inputs, 1)?.iter().map(|&a| axis(a, r, 0)).collect::<Result<Vec<_>, _>>()?,
                None => (0..r).collect(),
            };
            let keep = int_attribute(node, "keepdims", 1) != 0;
            let dims = (0..r)
                .filter_map(|i| match (axes.contains(&i), keep) {
                    (false, _) => Some(x.dims[i]),
                    (true, true) => Some(1),
                    (true, false) => None,
                })
                .collect();
            Ok((Value::of(dims), 0))
        }
        "Gather" => {
            let indices = required(inputs, 1)?;
            let a = axis(int_attribute(node, "axis", 0), x.dims.len(), 0)?;
            let mut dims = x.dims[..a].to_vec();
            dims.extend(&indices.dims);
            dims.extend(&x.dims[a + 1..]);
            Ok((Value::of(dims), 0))
        }
        "Transpose" => {
            let r = x.dims.len();
            let perm = ints_attribute(node, "perm").unwrap_or_else(|| (0..r as i64).rev().collect());
            let mut sorted = perm.clone();
            sorted.sort_unstable();
            if sorted != (0..r as i64).collect::<Vec<_>>() {
                return Err(format!("perm {perm:?} is no permutation of {r} axes"));
            }
            Ok((Value::of(perm.iter().map(|&p| x.dims[p as usize]).collect()), 0))
        }
        _ => Err("the operator is not one riskrl's exporter writes".into()),
    }
}

/// A 2-D convolution (ONNX Conv, `auto_pad` NOTSET).
fn conv(node: &NodeProto, x: &Value, w: &Value) -> Result<(Value, u64), String> {
    let ([n, c, h, wd], [m, cg, kh, kw]) = (x.dims.as_slice(), w.dims.as_slice()) else {
        return Err("it is not a 2-D convolution of an image batch".into());
    };
    let group = int_attribute(node, "group", 1);
    let group = u64::try_from(group).ok().filter(|g| *g >= 1).ok_or(format!("group {group}"))?;
    if cg.checked_mul(group) != Some(*c) || *m % group != 0 {
        return Err(format!("{c} channels in, {m} out and weights for {cg} do not fit {group} groups"));
    }
    if ints_attribute(node, "kernel_shape").is_some_and(|k| k != [*kh as i64, *kw as i64]) {
        return Err("its kernel_shape differs from its weights".into());
    }
    let pair = |name: &str, default: i64| -> Result<[u64; 2], String> {
        let v = ints_attribute(node, name).unwrap_or(vec![default; 2]);
        match v.as_slice() {
            [a, b] if *a >= 1 && *b >= 1 => Ok([*a as u64, *b as u64]),
            _ => Err(format!("{name} {v:?}")),
        }
    };
    let (strides, dilations) = (pair("strides", 1)?, pair("dilations", 1)?);
    let pads = ints_attribute(node, "pads").unwrap_or(vec![0; 4]);
    let [p0, p1, p2, p3] = pads.as_slice() else { return Err(format!("pads {pads:?}")) };
    let side = |size: u64, begin: i64, end: i64, k: u64, s: u64, d: u64| -> Result<u64, String> {
        let padded = size as i128 + begin as i128 + end as i128;
        let span = d as i128 * (k as i128 - 1) + 1;
        if begin < 0 || end < 0 || padded < span {
            return Err(format!("pads {pads:?} leave no room for its kernel"));
        }
        u64::try_from((padded - span) / s as i128 + 1).map_err(|_| "its output overflows".to_string())
    };
    let oh = side(*h, *p0, *p2, *kh, strides[0], dilations[0])?;
    let ow = side(*wd, *p1, *p3, *kw, strides[1], dilations[1])?;
    let dims = vec![*n, *m, oh, ow];
    let macs = count(&dims)?.saturating_mul(cg.saturating_mul(*kh).saturating_mul(*kw));
    Ok((Value::of(dims), macs))
}

/// ONNX Reshape (`allowzero` 0): 0 copies the input's size, one −1 takes the rest.
fn reshape(dims: &[u64], shape: &[i64]) -> Result<Vec<u64>, String> {
    let total = count(dims)?;
    let mut out = Vec::with_capacity(shape.len());
    let mut unknown = None;
    for (i, &s) in shape.iter().enumerate() {
        match s {
            0 => out.push(*dims.get(i).ok_or("a 0 past the input's rank")?),
            -1 if unknown.is_none() => {
                unknown = Some(i);
                out.push(1);
            }
            s => out.push(to_dim(s)?),
        }
    }
    let known = count(&out)?;
    if let Some(i) = unknown {
        if known == 0 || total % known != 0 {
            return Err(format!("{total} values do not fill the shape {shape:?}"));
        }
        out[i] = total / known;
    } else if known != total {
        return Err(format!("{total} values do not fill the shape {shape:?}"));
    }
    Ok(out)
}

/// ONNX Slice with fixed starts, ends, axes and steps; the entries of a tracked int64
/// vector are sliced too.
fn slice(x: &Value, inputs: &[Option<&Value>]) -> Result<(Value, u64), String> {
    let (starts, ends) = (fixed_ints(inputs, 1)?, fixed_ints(inputs, 2)?);
    let r = x.dims.len();
    let axes = match inputs.get(3).copied().flatten() {
        Some(_) => fixed_ints(inputs, 3)?,
        None => (0..starts.len() as i64).collect(),
    };
    let steps = match inputs.get(4).copied().flatten() {
        Some(_) => fixed_ints(inputs, 4)?,
        None => vec![1; starts.len()],
    };
    if ends.len() != starts.len() || axes.len() != starts.len() || steps.len() != starts.len() {
        return Err("its starts, ends, axes and steps differ in length".into());
    }
    let mut dims = x.dims.clone();
    let mut picked: Vec<std::ops::Range<i128>> = dims.iter().map(|&d| 0..d as i128).collect();
    for j in 0..starts.len() {
        let a = axis(axes[j], r, 0)?;
        if steps[j] != 1 {
            return Err("it slices with a step; riskrl's slices take every entry".into());
        }
        let d = x.dims[a] as i128;
        let clamp = |v: i64| {
            let v = v as i128;
            (if v < 0 { v + d } else { v }).clamp(0, d)
        };
        let (s, e) = (clamp(starts[j]), clamp(ends[j]));
        dims[a] = (e - s).max(0) as u64;
        picked[a] = s..e.max(s);
    }
    let ints = match (&x.ints, r) {
        (Some(v), 1) => Some(v[picked[0].start as usize..picked[0].end as usize].to_vec()),
        _ => None,
    };
    Ok((Value { dims, ints }, 0))
}

/// ONNX Concat; the entries of tracked int64 vectors are joined too.
fn concat(node: &NodeProto, inputs: &[Option<&Value>]) -> Result<(Value, u64), String> {
    let parts: Vec<&Value> = (0..inputs.len()).map(|i| required(inputs, i)).collect::<Result<_, _>>()?;
    let first = parts[0];
    let a = axis(int_attribute(node, "axis", 0), first.dims.len(), 0)?;
    let mut dims = first.dims.clone();
    dims[a] = 0;
    for p in &parts {
        let fits = p.dims.len() == first.dims.len() && (0..dims.len()).all(|i| i == a || p.dims[i] == first.dims[i]);
        if !fits {
            return Err("its inputs differ in shape off the joined axis".into());
        }
        dims[a] = dims[a].checked_add(p.dims[a]).ok_or("its sizes overflow")?;
    }
    let ints = parts.iter().map(|p| p.ints.clone()).collect::<Option<Vec<_>>>().filter(|_| dims.len() == 1);
    Ok((Value { dims, ints: ints.map(|v| v.concat()) }, 0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use prost::Message;

    fn shipped() -> (ModelProto, PolicyMetadata) {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/policy.onnx");
        let model = ModelProto::decode(std::fs::read(path).unwrap().as_slice()).unwrap();
        let props = model.metadata_props.iter().map(|e| (e.key.clone(), e.value.clone())).collect();
        let metadata = PolicyMetadata::from_props(&props).unwrap();
        (model, metadata)
    }

    #[test]
    fn the_shipped_policy_passes_within_its_budgets() {
        let (model, metadata) = shipped();
        let f = audit(&model, &metadata).unwrap();
        eprintln!("shipped policy at {MAX_BATCH} rows: {f:?}");
        assert_eq!(f.nodes, model.graph.as_ref().unwrap().node.len());
        assert!(f.macs < MAX_GRAPH_MACS / 50 && f.graph_values < MAX_GRAPH_VALUES / 10, "{f:?}");
        // The grids with their coordinate channels: 65 rows × frames × 10 × rows × cols.
        let e = metadata.env;
        assert_eq!(f.largest_tensor_values, 65 * (e.frames * 10 * e.rows * e.cols) as u64);
    }

    #[test]
    fn shapes_follow_the_operator_specifications() {
        // Reshape: 0 copies, −1 takes the rest (ONNX Reshape, opset 18).
        assert_eq!(reshape(&[4, 6, 5], &[0, -1]).unwrap(), [4, 30]);
        assert!(reshape(&[4, 6], &[5, -1]).is_err());
        assert!(reshape(&[4, 6], &[1_000_000, 1_000_000]).is_err(), "a reshape never grows");
        // Broadcasting as numpy: [2, 1, 3] with [4, 1] is [2, 4, 3].
        assert_eq!(broadcast(&[&[2, 1, 3], &[4, 1]]).unwrap(), [2, 4, 3]);
        assert!(broadcast(&[&[2, 3], &[4, 3]]).is_err());
        // A 10 × 10 image, 3 × 3 kernel, stride 2, pads 1: (10 + 2 − 3) / 2 + 1 = 5.
        let node = NodeProto {
            op_type: "Conv".into(),
            attribute: vec![
                AttributeProto {
                    name: "strides".into(),
                    r#type: ATTRIBUTE_INTS,
                    ints: vec![2, 2],
                    ..Default::default()
                },
                AttributeProto { name: "pads".into(), r#type: ATTRIBUTE_INTS, ints: vec![1; 4], ..Default::default() },
            ],
            ..Default::default()
        };
        let (out, macs) = conv(&node, &Value::of(vec![1, 4, 10, 10]), &Value::of(vec![8, 4, 3, 3])).unwrap();
        assert_eq!(out.dims, [1, 8, 5, 5]);
        assert_eq!(macs, 8 * 25 * 4 * 9);
        // Slice of a shape vector: Shape → Slice(0, 1) keeps the batch as a number.
        let shape = Value { dims: vec![3], ints: Some(vec![65, 16, 8]) };
        let (s, e) = (Value { dims: vec![1], ints: Some(vec![0]) }, Value { dims: vec![1], ints: Some(vec![1]) });
        let (v, _) = slice(&shape, &[Some(&shape), Some(&s), Some(&e)]).unwrap();
        assert_eq!((v.dims, v.ints), (vec![1], Some(vec![65])));
    }
}
