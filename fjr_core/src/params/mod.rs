//! ROS 2 parameters: values, declarations, params-file parsing, validation and typed access.
//!
//! A node's parameters are flat dotted names (`gains.k_p`) with ROS 2 types. They come from, in order
//! of increasing precedence: the declared defaults, each `--params-file` in the order given (later files
//! override earlier ones, as in ROS 2), and `-p name:=value` overrides (which always win — rclcpp lets
//! a later params file beat an earlier `-p`, a known complaint; we do not).
//!
//! Params files use the ROS 2 format:
//! ```yaml
//! /**:                      # every node
//!   ros__parameters:
//!     control_rate: 1000.0
//! /**/fjr_controller_node:  # this node name in any namespace
//!   ros__parameters:
//!     gains:
//!       k_p: [10.0, 10.0]   # nested keys become the dotted name gains.k_p
//! ```
//! Section keys are matched against the node's fully qualified name the way rcl does: `/**` matches
//! any number of namespace tokens, `*` one token, and a key without a leading `/` is absolute, so a bare
//! `fjr_plant_node:` matches only the node in the root namespace.
//!
//! - this module: values, types, rules, declarations ([`ParamSpec`]), errors and [`validate`];
//! - `file`: params files and `-p` values ([`parse_params_file`], [`ParamSources`]);
//! - `set`: a node's validated values ([`ParamSet`]);
//! - `typed`: typed access — [`TypedParam`], enums spelled once ([`Spelling`]) and the
//!   `declare_params!` macro from which the nodes' declarations, typed structs and their
//!   construction come (see [`crate::config`]).

mod file;
mod set;
mod typed;

#[cfg(test)]
mod tests;

pub use file::{parse_params_file, section_matches, ParamSources, RawParam};
pub use set::ParamSet;
pub(crate) use typed::typed_field;
pub use typed::{concat_specs, Spelling, TypedParam};
pub(crate) use typed::{declare_params, spelled_enum};

use std::fmt;

/// A ROS 2 parameter value (rcl_interfaces/msg/ParameterValue without NOT_SET and byte arrays).
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    /// `bool`.
    Bool(bool),
    /// `integer` (int64).
    Integer(i64),
    /// `double`.
    Double(f64),
    /// `string`.
    String(String),
    /// `bool array`.
    BoolArray(Vec<bool>),
    /// `integer array`.
    IntegerArray(Vec<i64>),
    /// `double array`.
    DoubleArray(Vec<f64>),
    /// `string array`.
    StringArray(Vec<String>),
}

impl fmt::Display for ParamValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fn list<T: fmt::Display>(f: &mut fmt::Formatter<'_>, v: &[T]) -> fmt::Result {
            write!(f, "[")?;
            for (i, x) in v.iter().enumerate() {
                if i > 0 {
                    write!(f, ", ")?;
                }
                write!(f, "{x}")?;
            }
            write!(f, "]")
        }
        match self {
            ParamValue::Bool(b) => write!(f, "{b}"),
            ParamValue::Integer(i) => write!(f, "{i}"),
            ParamValue::Double(d) => write!(f, "{d:?}"),
            ParamValue::String(s) => write!(f, "{s:?}"),
            ParamValue::BoolArray(v) => list(f, v),
            ParamValue::IntegerArray(v) => list(f, v),
            ParamValue::DoubleArray(v) => {
                let v: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
                list(f, &v)
            }
            ParamValue::StringArray(v) => {
                let v: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
                list(f, &v)
            }
        }
    }
}

impl ParamValue {
    /// The ROS type name of this value.
    pub fn type_name(&self) -> &'static str {
        match self {
            ParamValue::Bool(_) => "bool",
            ParamValue::Integer(_) => "integer",
            ParamValue::Double(_) => "double",
            ParamValue::String(_) => "string",
            ParamValue::BoolArray(_) => "bool array",
            ParamValue::IntegerArray(_) => "integer array",
            ParamValue::DoubleArray(_) => "double array",
            ParamValue::StringArray(_) => "string array",
        }
    }
}

/// The declared type of a parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamType {
    /// `bool`.
    Bool,
    /// `integer`.
    Integer,
    /// `double` (integers are accepted and converted).
    Double,
    /// `string`.
    String,
    /// A double array; `Some(n)` fixes its length.
    DoubleArray(Option<usize>),
}

impl ParamType {
    /// Human-readable type name.
    pub fn name(&self) -> String {
        match self {
            ParamType::Bool => "bool".into(),
            ParamType::Integer => "integer".into(),
            ParamType::Double => "double".into(),
            ParamType::String => "string".into(),
            ParamType::DoubleArray(None) => "double array".into(),
            ParamType::DoubleArray(Some(n)) => format!("double array of length {n}"),
        }
    }
}

/// The value rule of a parameter, checked on every element of an array.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rule {
    /// Any finite value.
    Finite,
    /// Finite and > 0.
    Positive,
    /// Finite and ≥ 0.
    NonNegative,
    /// Finite and within \[min, max\].
    Range(f64, f64),
    /// Integer ≥ the bound.
    AtLeast(i64),
    /// One of the listed strings.
    OneOf(&'static [&'static str]),
    /// No rule (bools).
    None,
}

impl Rule {
    /// The rule in words, as error messages give it.
    pub fn describe(&self) -> String {
        match self {
            Rule::Finite => "must be finite".into(),
            Rule::Positive => "must be finite and > 0".into(),
            Rule::NonNegative => "must be finite and >= 0".into(),
            Rule::Range(a, b) => format!("must be within [{a}, {b}]"),
            Rule::AtLeast(n) => format!("must be an integer >= {n}"),
            Rule::OneOf(v) => format!("must be one of {}", v.join(", ")),
            Rule::None => String::new(),
        }
    }

    fn check_f64(&self, x: f64) -> bool {
        match *self {
            Rule::Finite => x.is_finite(),
            Rule::Positive => x.is_finite() && x > 0.0,
            Rule::NonNegative => x.is_finite() && x >= 0.0,
            Rule::Range(a, b) => x.is_finite() && x >= a && x <= b,
            _ => true,
        }
    }
}

/// A parameter's default, in a form usable in `const` tables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DefaultValue {
    /// A bool.
    Bool(bool),
    /// An integer.
    Integer(i64),
    /// A double.
    Double(f64),
    /// A string.
    Str(&'static str),
    /// A double array.
    Doubles(&'static [f64]),
}

impl DefaultValue {
    fn value(&self) -> ParamValue {
        match *self {
            DefaultValue::Bool(b) => ParamValue::Bool(b),
            DefaultValue::Integer(i) => ParamValue::Integer(i),
            DefaultValue::Double(d) => ParamValue::Double(d),
            DefaultValue::Str(s) => ParamValue::String(s.into()),
            DefaultValue::Doubles(v) => ParamValue::DoubleArray(v.to_vec()),
        }
    }
}

/// Whether a parameter may be changed while its node runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// Settable at runtime through the parameter services, validated like a file value.
    Runtime,
    /// Structural: fixed at start-up; a runtime change is refused.
    ReadOnly,
}

impl Access {
    /// True for [`Access::Runtime`].
    pub const fn is_runtime(self) -> bool {
        matches!(self, Access::Runtime)
    }
}

/// A parameter declaration: the single source of truth for validation, the parameter services'
/// descriptions and the README's parameter reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamSpec {
    /// Dotted name relative to the node.
    pub name: &'static str,
    /// Declared type.
    pub ty: ParamType,
    /// Default value.
    pub default: DefaultValue,
    /// Value rule.
    pub rule: Rule,
    /// Unit (SI), or "" for dimensionless.
    pub unit: &'static str,
    /// True when the parameter may be changed while the node runs.
    pub runtime: bool,
    /// One-line description, citing the paper's equation where there is one.
    pub doc: &'static str,
}

/// An error that names the parameter, the value and the rule.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// A value breaks its declaration's type or rule.
    #[error("parameter '{name}' = {value}: {rule}")]
    Invalid {
        /// The parameter (with `[i]` for an array element).
        name: String,
        /// The value as given.
        value: String,
        /// The rule it breaks, in words.
        rule: String,
    },
    /// A name no fjr node declares (shown escaped, so the message stays on one line).
    #[error("unknown parameter '{}'{hint}", name.escape_debug())]
    Unknown {
        /// The name.
        name: String,
        /// Empty, or ` (did you mean …?)`.
        hint: String,
    },
    /// A structural parameter changed at runtime.
    #[error(
        "parameter '{name}' is read-only (it cannot be changed while the node runs): {reason}"
    )]
    ReadOnly {
        /// The parameter.
        name: String,
        /// Why it is fixed.
        reason: String,
    },
    /// The params file itself is malformed.
    #[error("{file}: {message}")]
    File {
        /// The file.
        file: String,
        /// What is wrong with it.
        message: String,
    },
    /// An error of one node's parameters, tagged with the node's fully qualified name.
    #[error("{node}: {source}")]
    Node {
        /// The node, e.g. `/robot1/fjr_plant_node`.
        node: String,
        /// The error.
        source: Box<ParamError>,
    },
}

impl ParamSpec {
    /// Whether the parameter may change while the node runs.
    pub const fn access(&self) -> Access {
        if self.runtime {
            Access::Runtime
        } else {
            Access::ReadOnly
        }
    }
}

impl ParamError {
    /// A cross-parameter rule violation.
    pub fn invalid(
        name: impl Into<String>,
        value: impl fmt::Display,
        rule: impl Into<String>,
    ) -> Self {
        ParamError::Invalid {
            name: name.into(),
            value: value.to_string(),
            rule: rule.into(),
        }
    }
}

/// Checks a value against a declaration, coercing integers to doubles and an empty list to the
/// declared array type (users write `k_p: [10, 10]`; a strict ROS 2 node would refuse integers).
pub fn validate(spec: &ParamSpec, value: &ParamValue) -> Result<ParamValue, ParamError> {
    let bad = |rule: String| ParamError::invalid(spec.name, value, rule);
    let type_rule = || format!("expected {}, got {}", spec.ty.name(), value.type_name());
    let v = match (spec.ty, value) {
        (ParamType::Bool, ParamValue::Bool(b)) => ParamValue::Bool(*b),
        (ParamType::Integer, ParamValue::Integer(i)) => ParamValue::Integer(*i),
        (ParamType::Double, ParamValue::Double(d)) => ParamValue::Double(*d),
        (ParamType::Double, ParamValue::Integer(i)) => ParamValue::Double(*i as f64),
        (ParamType::String, ParamValue::String(s)) => ParamValue::String(s.clone()),
        (ParamType::DoubleArray(_), ParamValue::DoubleArray(v)) => {
            ParamValue::DoubleArray(v.clone())
        }
        (ParamType::DoubleArray(_), ParamValue::IntegerArray(v)) => {
            ParamValue::DoubleArray(v.iter().map(|&i| i as f64).collect())
        }
        _ => return Err(bad(type_rule())),
    };
    match (&v, spec.rule) {
        (ParamValue::Double(d), r) if !r.check_f64(*d) => return Err(bad(r.describe())),
        (ParamValue::DoubleArray(a), r) => {
            if let ParamType::DoubleArray(Some(n)) = spec.ty {
                if a.len() != n {
                    return Err(bad(format!("expected {n} values, got {}", a.len())));
                }
            }
            if let Some((i, x)) = a.iter().enumerate().find(|(_, x)| !r.check_f64(**x)) {
                return Err(ParamError::invalid(
                    format!("{}[{i}]", spec.name),
                    format!("{x:?}"),
                    r.describe(),
                ));
            }
        }
        (ParamValue::Integer(i), r @ Rule::Range(..)) if !r.check_f64(*i as f64) => {
            return Err(bad(r.describe()))
        }
        (ParamValue::Integer(i), Rule::AtLeast(n)) if *i < n => {
            return Err(bad(Rule::AtLeast(n).describe()))
        }
        (ParamValue::String(s), Rule::OneOf(opts)) if !opts.contains(&s.as_str()) => {
            return Err(bad(Rule::OneOf(opts).describe()))
        }
        _ => {}
    }
    Ok(v)
}
