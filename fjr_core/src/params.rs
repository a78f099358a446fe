//! ROS 2 parameters: values, declarations, params-file parsing and validation.

/// A ROS 2 parameter value (rcl_interfaces/msg/ParameterValue without NOT_SET and byte arrays).
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    Bool(bool),
    Integer(i64),
    Double(f64),
    String(String),
    BoolArray(Vec<bool>),
    IntegerArray(Vec<i64>),
    DoubleArray(Vec<f64>),
    StringArray(Vec<String>),
}
