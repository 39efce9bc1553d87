//! Policy files in ONNX (docs/training.md, "The ONNX
//! contract"): the protobuf messages, a graph builder and the contract between a
//! trained policy and `riskrl propose`. The export of the trained network itself
//! needs libtorch and lives in `learn::export`.

pub mod audit;
pub mod contract;
pub mod graph;
pub mod proto;
pub mod runtime;
pub mod training_set;
