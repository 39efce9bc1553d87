//! A small builder for one ONNX graph: named f32 and i64 initialisers, nodes with
//! integer and float attributes, typed inputs and outputs with a symbolic batch
//! dimension, and the model around it (opset, IR version, metadata).

use prost::Message;

use super::proto::{
    ATTRIBUTE_FLOAT, ATTRIBUTE_INT, ATTRIBUTE_INTS, AttributeProto, DATA_TYPE_FLOAT, DATA_TYPE_INT64, Dimension,
    DimensionValue, GraphProto, ModelProto, NodeProto, OperatorSetIdProto, StringStringEntryProto, TensorProto,
    TensorShapeProto, TensorTypeProto, TypeProto, ValueInfoProto,
};

/// The default ONNX operator set version written: 18 has LayerNormalization (17) and
/// takes `axes` of the Reduce operators as an input.
pub const OPSET: i64 = 18;
/// IR version 8 (ONNX 1.10 on) is read by every ONNX Runtime release since 1.10.
pub const IR_VERSION: i64 = 8;

/// One dimension of a declared input or output.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Dim {
    Fixed(usize),
    /// A size chosen at run time, such as the batch.
    Named(&'static str),
}

/// An attribute value.
#[derive(Debug, Clone, PartialEq)]
pub enum Attr {
    Int(i64),
    Ints(Vec<i64>),
    Float(f32),
}

/// A graph under construction. Node outputs get fresh names from the node's name.
#[derive(Default)]
pub struct GraphBuilder {
    graph: GraphProto,
    counter: usize,
}

impl GraphBuilder {
    pub fn new(name: &str) -> GraphBuilder {
        GraphBuilder { graph: GraphProto { name: name.into(), ..Default::default() }, counter: 0 }
    }

    /// Declares an f32 input.
    pub fn input(&mut self, name: &str, dims: &[Dim]) -> String {
        self.graph.input.push(value_info(name, dims));
        name.into()
    }

    /// Declares `value` as the f32 output `name` (through an Identity, so that any
    /// node's result, or an initialiser, can be an output).
    pub fn output(&mut self, name: &str, value: &str, dims: &[Dim]) {
        self.graph.node.push(NodeProto {
            input: vec![value.into()],
            output: vec![name.into()],
            name: format!("output_{name}"),
            op_type: "Identity".into(),
            ..Default::default()
        });
        self.graph.output.push(value_info(name, dims));
    }

    /// An f32 initialiser of the given shape (row-major values).
    pub fn init_f32(&mut self, name: &str, dims: &[usize], values: &[f32]) -> String {
        assert_eq!(dims.iter().product::<usize>(), values.len(), "initialiser {name}: shape and values differ");
        let raw_data = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.push_init(name, dims, DATA_TYPE_FLOAT, raw_data)
    }

    /// An i64 initialiser (shapes, axes, indices).
    pub fn init_i64(&mut self, name: &str, dims: &[usize], values: &[i64]) -> String {
        assert_eq!(dims.iter().product::<usize>(), values.len(), "initialiser {name}: shape and values differ");
        let raw_data = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.push_init(name, dims, DATA_TYPE_INT64, raw_data)
    }

    fn push_init(&mut self, name: &str, dims: &[usize], data_type: i32, raw_data: Vec<u8>) -> String {
        self.graph.initializer.push(TensorProto {
            dims: dims.iter().map(|&d| d as i64).collect(),
            data_type,
            name: name.into(),
            raw_data,
            ..Default::default()
        });
        name.into()
    }

    /// A one-dimensional i64 constant (shapes, axes); `hint` starts its fresh name.
    pub fn ints(&mut self, hint: &str, values: &[i64]) -> String {
        let name = self.fresh(hint);
        self.init_i64(&name, &[values.len()], values)
    }

    /// A scalar i64 constant (an index).
    pub fn index(&mut self, hint: &str, value: i64) -> String {
        let name = self.fresh(hint);
        self.init_i64(&name, &[], &[value])
    }

    /// A scalar f32 constant.
    pub fn scalar(&mut self, hint: &str, value: f32) -> String {
        let name = self.fresh(hint);
        self.init_f32(&name, &[], &[value])
    }

    /// A name no other value of the graph has.
    fn fresh(&mut self, hint: &str) -> String {
        self.counter += 1;
        format!("{hint}_{}", self.counter)
    }

    /// A node with one output; returns the output's name.
    pub fn op(&mut self, op_type: &str, inputs: &[&str], attrs: &[(&str, Attr)]) -> String {
        let name = self.fresh(&op_type.to_lowercase());
        let output = format!("{name}_out");
        self.graph.node.push(NodeProto {
            input: inputs.iter().map(|s| s.to_string()).collect(),
            output: vec![output.clone()],
            name,
            op_type: op_type.into(),
            domain: String::new(),
            attribute: attrs.iter().map(|(n, a)| attribute(n, a)).collect(),
        });
        output
    }

    /// The model: this graph, the default opset, producer and metadata.
    pub fn finish(self, doc: &str, metadata: &[(String, String)]) -> ModelProto {
        ModelProto {
            ir_version: IR_VERSION,
            opset_import: vec![OperatorSetIdProto { domain: String::new(), version: OPSET }],
            producer_name: "riskrl".into(),
            producer_version: env!("CARGO_PKG_VERSION").into(),
            domain: String::new(),
            model_version: 1,
            doc_string: doc.into(),
            graph: Some(self.graph),
            metadata_props: metadata
                .iter()
                .map(|(key, value)| StringStringEntryProto { key: key.clone(), value: value.clone() })
                .collect(),
            ..Default::default()
        }
    }
}

/// The model's protobuf bytes.
pub fn encode(model: &ModelProto) -> Vec<u8> {
    model.encode_to_vec()
}

fn value_info(name: &str, dims: &[Dim]) -> ValueInfoProto {
    let dim = dims
        .iter()
        .map(|d| Dimension {
            value: Some(match d {
                Dim::Fixed(n) => DimensionValue::DimValue(*n as i64),
                Dim::Named(s) => DimensionValue::DimParam(s.to_string()),
            }),
        })
        .collect();
    ValueInfoProto {
        name: name.into(),
        r#type: Some(TypeProto {
            tensor_type: Some(TensorTypeProto { elem_type: DATA_TYPE_FLOAT, shape: Some(TensorShapeProto { dim }) }),
        }),
    }
}

fn attribute(name: &str, value: &Attr) -> AttributeProto {
    let mut a = AttributeProto { name: name.into(), ..Default::default() };
    match value {
        Attr::Int(i) => {
            a.r#type = ATTRIBUTE_INT;
            a.i = *i;
        }
        Attr::Ints(v) => {
            a.r#type = ATTRIBUTE_INTS;
            a.ints = v.clone();
        }
        Attr::Float(f) => {
            a.r#type = ATTRIBUTE_FLOAT;
            a.f = *f;
        }
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_model_encodes_and_decodes_with_its_graph_and_metadata() {
        let mut g = GraphBuilder::new("t");
        let x = g.input("x", &[Dim::Named("batch"), Dim::Fixed(3)]);
        let w = g.init_f32("w", &[3], &[1.0, 2.0, 3.0]);
        let y = g.op("Mul", &[&x, &w], &[]);
        g.output("y", &y, &[Dim::Named("batch"), Dim::Fixed(3)]);
        let model = g.finish("test", &[("k".into(), "v".into())]);
        let bytes = encode(&model);
        let back = ModelProto::decode(bytes.as_slice()).unwrap();
        assert_eq!(back, model);
        let graph = back.graph.unwrap();
        assert_eq!(
            graph.initializer[0].raw_data,
            [1f32, 2.0, 3.0].iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<_>>()
        );
        assert_eq!(graph.node.len(), 2);
        assert_eq!(back.metadata_props[0].value, "v");
        assert_eq!(back.opset_import[0].version, OPSET);
    }
}
