//! A tiny ONNX model writer (protobuf by hand): graphs of a few standard nodes with float and
//! int64 constants. It writes the reference detectors, test doubles and `hri-bench intent
//! export`'s GRU graph; not a general exporter.

/// Protobuf message under construction.
#[derive(Debug, Default, Clone)]
pub struct Proto(pub Vec<u8>);

impl Proto {
    fn varint(&mut self, mut v: u64) {
        loop {
            let byte = (v & 0x7f) as u8;
            v >>= 7;
            if v == 0 {
                self.0.push(byte);
                break;
            }
            self.0.push(byte | 0x80);
        }
    }

    /// A varint field.
    #[must_use]
    pub fn int(mut self, field: u32, v: u64) -> Self {
        self.varint(u64::from(field) << 3);
        self.varint(v);
        self
    }

    /// A length-delimited field.
    #[must_use]
    pub fn bytes(mut self, field: u32, data: &[u8]) -> Self {
        self.varint((u64::from(field) << 3) | 2);
        self.varint(data.len() as u64);
        self.0.extend_from_slice(data);
        self
    }

    /// A nested message field.
    #[must_use]
    pub fn msg(self, field: u32, inner: Proto) -> Self {
        self.bytes(field, &inner.0)
    }
}

/// `ValueInfoProto` of a float tensor; a dimension of 0 is written as the symbolic `"N"`.
#[must_use]
pub fn value_info(name: &str, dims: &[u64]) -> Proto {
    let mut shape = Proto::default();
    for &d in dims {
        shape = shape.msg(
            1,
            if d == 0 {
                Proto::default().bytes(2, b"N")
            } else {
                Proto::default().int(1, d)
            },
        );
    }
    let tensor_type = Proto::default().int(1, 1).msg(2, shape);
    Proto::default()
        .bytes(1, name.as_bytes())
        .msg(2, Proto::default().msg(1, tensor_type))
}

/// A `TensorProto` of ONNX data type `data_type` with `raw` little-endian data.
fn raw_tensor(name: &str, dims: &[u64], data_type: u64, raw: &[u8]) -> Proto {
    let mut t = Proto::default();
    for &d in dims {
        t = t.int(1, d);
    }
    t.int(2, data_type).bytes(8, name.as_bytes()).bytes(9, raw)
}

/// A float `TensorProto` with raw little-endian data.
#[must_use]
pub fn tensor(name: &str, dims: &[u64], values: &[f32]) -> Proto {
    let raw: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    raw_tensor(name, dims, 1, &raw)
}

/// An int64 `TensorProto` with raw little-endian data (axes, indices, shapes).
#[must_use]
pub fn int64_tensor(name: &str, dims: &[u64], values: &[i64]) -> Proto {
    let raw: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    raw_tensor(name, dims, 7, &raw)
}

/// A `NodeProto`; `attributes` are already-built `AttributeProto`s.
#[must_use]
pub fn node(op: &str, inputs: &[&str], outputs: &[&str], attributes: Vec<Proto>) -> Proto {
    let mut n = Proto::default();
    for i in inputs {
        n = n.bytes(1, i.as_bytes());
    }
    for o in outputs {
        n = n.bytes(2, o.as_bytes());
    }
    n = n
        .bytes(
            3,
            format!("{op}-{}", outputs.first().unwrap_or(&"out")).as_bytes(),
        )
        .bytes(4, op.as_bytes());
    for a in attributes {
        n = n.msg(5, a);
    }
    n
}

/// An `AttributeProto` holding a tensor.
#[must_use]
pub fn tensor_attribute(name: &str, value: Proto) -> Proto {
    Proto::default()
        .bytes(1, name.as_bytes())
        .msg(5, value)
        .int(20, 4)
}

/// An `AttributeProto` holding a list of ints.
#[must_use]
pub fn ints_attribute(name: &str, values: &[i64]) -> Proto {
    let mut a = Proto::default().bytes(1, name.as_bytes());
    for &v in values {
        a = a.int(8, v as u64);
    }
    a.int(20, 7)
}

/// An `AttributeProto` holding one int.
#[must_use]
pub fn int_attribute(name: &str, value: i64) -> Proto {
    Proto::default()
        .bytes(1, name.as_bytes())
        .int(3, value as u64)
        .int(20, 2)
}

/// A whole model (IR 8, opset 17) from nodes and graph inputs/outputs.
#[must_use]
pub fn model(nodes: Vec<Proto>, inputs: Vec<Proto>, outputs: Vec<Proto>) -> Vec<u8> {
    let mut graph = Proto::default();
    for n in nodes {
        graph = graph.msg(1, n);
    }
    graph = graph.bytes(2, b"hri-bench-fixture");
    for i in inputs {
        graph = graph.msg(11, i);
    }
    for o in outputs {
        graph = graph.msg(12, o);
    }
    Proto::default()
        .int(1, 8)
        .bytes(2, b"hri-bench")
        .msg(7, graph)
        .msg(8, Proto::default().bytes(1, b"").int(2, 17))
        .0
}
