//! Conversions between fjr_core's parameter values and ros2-client's (the wire types of the
//! parameter services, [`crate::param_server`]).

use fjr_core::params::ParamValue;
use ros2_client::ParameterValue;

/// Converts a core value to ros2-client's.
pub fn to_ros_value(v: &ParamValue) -> ParameterValue {
    match v {
        ParamValue::Bool(b) => ParameterValue::Boolean(*b),
        ParamValue::Integer(i) => ParameterValue::Integer(*i),
        ParamValue::Double(d) => ParameterValue::Double(*d),
        ParamValue::String(s) => ParameterValue::String(s.clone()),
        ParamValue::BoolArray(a) => ParameterValue::BooleanArray(a.clone()),
        ParamValue::IntegerArray(a) => ParameterValue::IntegerArray(a.clone()),
        ParamValue::DoubleArray(a) => ParameterValue::DoubleArray(a.clone()),
        ParamValue::StringArray(a) => ParameterValue::StringArray(a.clone()),
    }
}

/// Converts ros2-client's value to the core's. `NotSet` (a deletion request) and byte arrays
/// have no core counterpart and are refused with a reason fit for a `SetParametersResult`.
pub fn from_ros_value(v: &ParameterValue) -> Result<ParamValue, String> {
    Ok(match v {
        ParameterValue::Boolean(b) => ParamValue::Bool(*b),
        ParameterValue::Integer(i) => ParamValue::Integer(*i),
        ParameterValue::Double(d) => ParamValue::Double(*d),
        ParameterValue::String(s) => ParamValue::String(s.clone()),
        ParameterValue::BooleanArray(a) => ParamValue::BoolArray(a.clone()),
        ParameterValue::IntegerArray(a) => ParamValue::IntegerArray(a.clone()),
        ParameterValue::DoubleArray(a) => ParamValue::DoubleArray(a.clone()),
        ParameterValue::StringArray(a) => ParamValue::StringArray(a.clone()),
        ParameterValue::NotSet => {
            return Err("parameters of this node cannot be unset or deleted".into())
        }
        ParameterValue::ByteArray(_) => {
            return Err("byte array parameters are not supported".into())
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_round_trip() {
        let all = [
            ParamValue::Bool(true),
            ParamValue::Integer(-3),
            ParamValue::Double(1.5),
            ParamValue::String("ü".into()),
            ParamValue::BoolArray(vec![true, false]),
            ParamValue::IntegerArray(vec![1, 2]),
            ParamValue::DoubleArray(vec![0.5, f64::MAX]),
            ParamValue::StringArray(vec!["a".into()]),
        ];
        for v in all {
            assert_eq!(from_ros_value(&to_ros_value(&v)).unwrap(), v);
        }
        assert!(from_ros_value(&ParameterValue::NotSet).is_err());
        assert!(from_ros_value(&ParameterValue::ByteArray(vec![1])).is_err());
    }
}
