//! `std_msgs`: [`Header`], [`StringMsg`] and the `Float64MultiArray` family.

use serde::{Deserialize, Serialize};

use crate::{builtin_interfaces::Time, ros_message};

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Header {
    /// Acquisition time of the data.
    pub stamp: Time,
    /// Coordinate frame the data is expressed in ("" when not spatial).
    pub frame_id: String,
}

ros_message!(
    Header,
    HEADER,
    "std_msgs",
    "Header",
    text: "builtin_interfaces/Time stamp\nstring frame_id\n",
    uses: [Time],
    hash: "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01",
);

impl Header {
    /// A header with the given stamp and frame.
    pub fn new(stamp: Time, frame_id: impl Into<String>) -> Self {
        Header {
            stamp,
            frame_id: frame_id.into(),
        }
    }
}

/// `std_msgs/msg/String` (named `StringMsg` so it does not shadow [`String`]).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct StringMsg {
    /// The text.
    pub data: String,
}

ros_message!(
    StringMsg,
    STRING,
    "std_msgs",
    "String",
    text: "string data\n",
    uses: [],
    hash: "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18",
);

impl From<&str> for StringMsg {
    fn from(s: &str) -> Self {
        StringMsg { data: s.to_owned() }
    }
}

/// `std_msgs/msg/MultiArrayDimension`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    /// Label of this dimension.
    pub label: String,
    /// Number of elements along this dimension.
    pub size: u32,
    /// Stride of this dimension (see [`Float64MultiArray::labelled`] for fjr's convention).
    pub stride: u32,
}

ros_message!(
    MultiArrayDimension,
    MULTI_ARRAY_DIMENSION,
    "std_msgs",
    "MultiArrayDimension",
    text: "string label\nuint32 size\nuint32 stride\n",
    uses: [],
    hash: "RIHS01_5e773a60a4c7fc8a54985f307c7837aa2994252a126c301957a24e31282c9cbe",
);

/// `std_msgs/msg/MultiArrayLayout`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    /// Dimensions, outermost first.
    pub dim: Vec<MultiArrayDimension>,
    /// Padding elements at the front of `data`.
    pub data_offset: u32,
}

ros_message!(
    MultiArrayLayout,
    MULTI_ARRAY_LAYOUT,
    "std_msgs",
    "MultiArrayLayout",
    text: "std_msgs/MultiArrayDimension[] dim\nuint32 data_offset\n",
    uses: [MultiArrayDimension],
    hash: "RIHS01_4c66e6f78e740ac103a94cf63259f968e48c617e7699e829b63c21a5cb50dac6",
);

/// `std_msgs/msg/Float64MultiArray`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Float64MultiArray {
    /// How `data` is organised.
    pub layout: MultiArrayLayout,
    /// The values.
    pub data: Vec<f64>,
}

ros_message!(
    Float64MultiArray,
    FLOAT64_MULTI_ARRAY,
    "std_msgs",
    "Float64MultiArray",
    text: "std_msgs/MultiArrayLayout layout\nfloat64[] data\n",
    uses: [MultiArrayLayout],
    hash: "RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f",
);

/// Why a [`Float64MultiArray`] does not follow the labelled convention.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LabelledLayoutError {
    /// `data_offset` is not 0.
    #[error("labelled Float64MultiArray: data_offset is {0}, expected 0")]
    DataOffset(u32),
    /// A dimension's stride differs from its size.
    #[error("labelled Float64MultiArray: dim '{label}' has size {size} but stride {stride} (expected stride = size)")]
    Stride {
        /// The dimension's label.
        label: String,
        /// Its size.
        size: u32,
        /// Its stride.
        stride: u32,
    },
    /// The sizes do not add up to the length of `data`.
    #[error("labelled Float64MultiArray: dim sizes add up to {sum} but data has {len} values")]
    Length {
        /// Sum of the dimension sizes.
        sum: u64,
        /// `data.len()`.
        len: usize,
    },
}

impl Float64MultiArray {
    /// Builds a self-describing array of named fields.
    ///
    /// # fjr's labelled convention
    /// `data` is the concatenation of the fields' values, in the order given. `layout.dim` has one
    /// entry per field, in the same order, with `label` = the field's name, `size` = its number of
    /// values and `stride` = `size`; `data_offset` = 0. So
    /// `labelled([("omega", [1.0, 2.0]), ("s", [3.0])])` echoes as
    ///
    /// ```text
    /// layout:
    ///   dim:
    ///   - {label: omega, size: 2, stride: 2}
    ///   - {label: s, size: 1, stride: 1}
    ///   data_offset: 0
    /// data: [1.0, 2.0, 3.0]
    /// ```
    ///
    /// and a reader finds field *i* at `data[Σ_{j<i} dim[j].size ..][.. dim[i].size]`. This is *not*
    /// the row-major N-D convention of `MultiArrayLayout.msg` (there `dim` are nested axes): fields
    /// of different lengths (a 2-vector next to a scalar) cannot form a rectangular array, and a
    /// label per field is what someone plotting the topic needs. `stride = size` marks each dim as
    /// a self-contained 1-D segment. Use [`Float64MultiArray::labelled_fields`] to read it back.
    pub fn labelled<I, L, V>(fields: I) -> Self
    where
        I: IntoIterator<Item = (L, V)>,
        L: Into<String>,
        V: AsRef<[f64]>,
    {
        let mut out = Float64MultiArray::default();
        for (label, values) in fields {
            let values = values.as_ref();
            let n = u32::try_from(values.len()).unwrap_or(u32::MAX);
            out.layout.dim.push(MultiArrayDimension {
                label: label.into(),
                size: n,
                stride: n,
            });
            out.data.extend_from_slice(values);
        }
        out
    }

    /// Reads an array built by [`Float64MultiArray::labelled`] back into `(label, values)` pairs,
    /// checking that it follows the convention.
    pub fn labelled_fields(&self) -> Result<Vec<(&str, &[f64])>, LabelledLayoutError> {
        if self.layout.data_offset != 0 {
            return Err(LabelledLayoutError::DataOffset(self.layout.data_offset));
        }
        let mut sum: u64 = 0;
        for d in &self.layout.dim {
            if d.stride != d.size {
                return Err(LabelledLayoutError::Stride {
                    label: d.label.clone(),
                    size: d.size,
                    stride: d.stride,
                });
            }
            sum += d.size as u64;
        }
        if sum != self.data.len() as u64 {
            return Err(LabelledLayoutError::Length {
                sum,
                len: self.data.len(),
            });
        }
        let mut start = 0usize;
        Ok(self
            .layout
            .dim
            .iter()
            .map(|d| {
                let end = start + d.size as usize;
                let field = (d.label.as_str(), &self.data[start..end]);
                start = end;
                field
            })
            .collect())
    }

    /// The values of the first field named `label`, if the array follows the labelled convention.
    pub fn labelled_field(&self, label: &str) -> Option<&[f64]> {
        self.labelled_fields()
            .ok()?
            .into_iter()
            .find(|(l, _)| *l == label)
            .map(|(_, v)| v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labelled_layout_is_self_describing() {
        let m = Float64MultiArray::labelled([
            ("omega", &[1.0, 2.0][..]),
            ("s", &[3.0][..]),
            ("none", &[][..]),
        ]);
        assert_eq!(m.data, vec![1.0, 2.0, 3.0]);
        assert_eq!(m.layout.data_offset, 0);
        assert_eq!(
            m.layout.dim,
            vec![
                MultiArrayDimension {
                    label: "omega".into(),
                    size: 2,
                    stride: 2
                },
                MultiArrayDimension {
                    label: "s".into(),
                    size: 1,
                    stride: 1
                },
                MultiArrayDimension {
                    label: "none".into(),
                    size: 0,
                    stride: 0
                },
            ]
        );
        let f = m.labelled_fields().unwrap();
        assert_eq!(
            f,
            vec![
                ("omega", &[1.0, 2.0][..]),
                ("s", &[3.0][..]),
                ("none", &[][..])
            ]
        );
        assert_eq!(m.labelled_field("s"), Some(&[3.0][..]));
        assert_eq!(m.labelled_field("nope"), None);
    }

    #[test]
    fn labelled_accepts_vecs_and_strings() {
        let v = vec![
            ("a".to_string(), vec![1.0]),
            ("b".to_string(), vec![2.0, 3.0]),
        ];
        let m = Float64MultiArray::labelled(v);
        assert_eq!(m.labelled_field("b"), Some(&[2.0, 3.0][..]));
    }

    #[test]
    fn labelled_fields_rejects_foreign_layouts() {
        let mut m = Float64MultiArray::labelled([("a", [1.0, 2.0])]);
        m.data.push(9.0);
        assert_eq!(
            m.labelled_fields(),
            Err(LabelledLayoutError::Length { sum: 2, len: 3 })
        );
        // A standard row-major 2x2 layout: dim[0].stride = 4 ≠ size 2.
        let rm = Float64MultiArray {
            layout: MultiArrayLayout {
                dim: vec![
                    MultiArrayDimension {
                        label: "rows".into(),
                        size: 2,
                        stride: 4,
                    },
                    MultiArrayDimension {
                        label: "cols".into(),
                        size: 2,
                        stride: 2,
                    },
                ],
                data_offset: 0,
            },
            data: vec![0.0; 4],
        };
        assert!(matches!(
            rm.labelled_fields(),
            Err(LabelledLayoutError::Stride { .. })
        ));
        let msg = rm.labelled_fields().unwrap_err().to_string();
        assert!(msg.contains("'rows'"), "{msg}");
    }

    #[test]
    fn field_order_matches_msg() {
        let m = Float64MultiArray::labelled([("x", [1.5])]);
        assert_eq!(
            serde_json::to_string(&m).unwrap(),
            r#"{"layout":{"dim":[{"label":"x","size":1,"stride":1}],"data_offset":0},"data":[1.5]}"#
        );
        let h = Header::new(Time { sec: 3, nanosec: 4 }, "base");
        assert_eq!(
            serde_json::to_string(&h).unwrap(),
            r#"{"stamp":{"sec":3,"nanosec":4},"frame_id":"base"}"#
        );
    }
}
