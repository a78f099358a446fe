//! ROS 2 parameters: values, declarations, params-file parsing and validation.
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

use std::collections::BTreeMap;
use std::fmt;
use yaml_rust2::{Yaml, YamlLoader};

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

    /// Parses a `-p name:=value` value the way ROS 2 does: as a YAML scalar or flow sequence.
    pub fn parse_cli(raw: &str) -> Result<ParamValue, String> {
        let docs = YamlLoader::load_from_str(raw).map_err(|e| format!("not valid YAML: {e}"))?;
        match docs.first() {
            None => Ok(ParamValue::String(String::new())),
            Some(y) => from_yaml(y),
        }
    }
}

/// Converts a YAML node to a parameter value (scalars and homogeneous flat sequences only).
fn from_yaml(y: &Yaml) -> Result<ParamValue, String> {
    Ok(match y {
        Yaml::Boolean(b) => ParamValue::Bool(*b),
        Yaml::Integer(i) => ParamValue::Integer(*i),
        Yaml::Real(_) => ParamValue::Double(y.as_f64().ok_or_else(|| format!("bad number {y:?}"))?),
        Yaml::String(s) => ParamValue::String(s.clone()),
        Yaml::Array(items) => {
            let vals: Vec<ParamValue> = items.iter().map(from_yaml).collect::<Result<_, _>>()?;
            if vals.is_empty() {
                // An empty list has no element type; it is typed by its declaration (see `coerce`).
                return Ok(ParamValue::DoubleArray(Vec::new()));
            }
            if vals.iter().all(|v| matches!(v, ParamValue::Bool(_))) {
                ParamValue::BoolArray(
                    vals.into_iter()
                        .map(|v| matches!(v, ParamValue::Bool(true)))
                        .collect(),
                )
            } else if vals.iter().all(|v| matches!(v, ParamValue::Integer(_))) {
                ParamValue::IntegerArray(
                    vals.into_iter()
                        .map(|v| if let ParamValue::Integer(i) = v { i } else { 0 })
                        .collect(),
                )
            } else if vals
                .iter()
                .all(|v| matches!(v, ParamValue::Integer(_) | ParamValue::Double(_)))
            {
                ParamValue::DoubleArray(
                    vals.into_iter()
                        .map(|v| match v {
                            ParamValue::Integer(i) => i as f64,
                            ParamValue::Double(d) => d,
                            _ => 0.0,
                        })
                        .collect(),
                )
            } else if vals.iter().all(|v| matches!(v, ParamValue::String(_))) {
                ParamValue::StringArray(
                    vals.into_iter()
                        .map(|v| {
                            if let ParamValue::String(s) = v {
                                s
                            } else {
                                String::new()
                            }
                        })
                        .collect(),
                )
            } else {
                return Err(
                    "a list must hold values of one type (bools, numbers or strings)".into(),
                );
            }
        }
        Yaml::Null => return Err("empty value (null) is not a parameter value".into()),
        Yaml::Hash(_) => return Err("a mapping is not a parameter value".into()),
        _ => return Err(format!("unsupported YAML value {y:?}")),
    })
}

/// The declared type of a parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamType {
    Bool,
    Integer,
    Double,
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
    Bool(bool),
    Integer(i64),
    Double(f64),
    Str(&'static str),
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
        name: String,
        value: String,
        rule: String,
    },
    /// A name no fjr node declares.
    #[error("unknown parameter '{name}'{hint}")]
    Unknown { name: String, hint: String },
    /// A structural parameter changed at runtime.
    #[error(
        "parameter '{name}' is read-only (it cannot be changed while the node runs): {reason}"
    )]
    ReadOnly { name: String, reason: String },
    /// The params file itself is malformed.
    #[error("{file}: {message}")]
    File { file: String, message: String },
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

/// Matches a params-file section key against a node's fully qualified name, as rcl does.
pub fn section_matches(key: &str, node_fqn: &str) -> bool {
    // A key without a leading slash is relative to the root namespace.
    let key = key.strip_prefix('/').unwrap_or(key);
    let pattern: Vec<&str> = key.split('/').filter(|t| !t.is_empty()).collect();
    let name: Vec<&str> = node_fqn.split('/').filter(|t| !t.is_empty()).collect();
    fn go(p: &[&str], n: &[&str]) -> bool {
        match p.first() {
            None => n.is_empty(),
            Some(&"**") => (0..=n.len()).any(|k| go(&p[1..], &n[k..])),
            Some(&tok) => !n.is_empty() && (tok == "*" || tok == n[0]) && go(&p[1..], &n[1..]),
        }
    }
    go(&pattern, &name)
}

/// One value as found in a file, with where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct RawParam {
    /// Dotted name.
    pub name: String,
    /// Value as written.
    pub value: ParamValue,
    /// True when it came from a section that matches every node (`/**`), not this node by name.
    pub shared: bool,
}

/// Reads the parameters a params file gives the node `node_fqn` (e.g. `/fjr_plant_node`), in file order.
pub fn parse_params_file(
    text: &str,
    file: &str,
    node_fqn: &str,
) -> Result<Vec<RawParam>, ParamError> {
    let err = |message: String| ParamError::File {
        file: file.to_string(),
        message,
    };
    let docs = YamlLoader::load_from_str(text).map_err(|e| err(format!("not valid YAML: {e}")))?;
    let mut out = Vec::new();
    let Some(root) = docs.first() else {
        return Ok(out);
    };
    let Yaml::Hash(sections) = root else {
        return Err(err(
            "a params file must be a mapping of node names to `ros__parameters`".into(),
        ));
    };
    for (key, body) in sections {
        let key = key
            .as_str()
            .ok_or_else(|| err(format!("section key {key:?} is not a node name")))?;
        if !section_matches(key, node_fqn) {
            continue;
        }
        // A section that matches an arbitrary node matches every node: it holds shared values.
        let shared = section_matches(key, "/__any__/__fjr_probe__");
        let Yaml::Hash(inner) = body else {
            return Err(err(format!(
                "section '{key}' must contain `ros__parameters:`"
            )));
        };
        for (k, v) in inner {
            if k.as_str() != Some("ros__parameters") {
                return Err(err(format!(
                    "section '{key}': unexpected key {k:?} (only `ros__parameters` is allowed)"
                )));
            }
            match v {
                Yaml::Hash(_) => flatten(v, "", &mut out, shared).map_err(err)?,
                Yaml::Null => {}
                _ => {
                    return Err(err(format!(
                        "section '{key}': `ros__parameters` must be a mapping"
                    )))
                }
            }
        }
    }
    Ok(out)
}

fn flatten(y: &Yaml, prefix: &str, out: &mut Vec<RawParam>, shared: bool) -> Result<(), String> {
    if let Yaml::Hash(h) = y {
        for (k, v) in h {
            let k = match k {
                Yaml::String(s) => s.clone(),
                Yaml::Integer(i) => i.to_string(),
                other => {
                    return Err(format!(
                        "parameter key {other:?} under '{prefix}' is not a name"
                    ))
                }
            };
            let name = if prefix.is_empty() {
                k
            } else {
                format!("{prefix}.{k}")
            };
            flatten(v, &name, out, shared)?;
        }
        Ok(())
    } else {
        let value = from_yaml(y).map_err(|e| format!("parameter '{prefix}': {e}"))?;
        out.push(RawParam {
            name: prefix.to_string(),
            value,
            shared,
        });
        Ok(())
    }
}

/// A node's complete, validated parameter values (every declared parameter has one).
#[derive(Debug, Clone, PartialEq)]
pub struct ParamSet {
    specs: &'static [ParamSpec],
    values: BTreeMap<&'static str, ParamValue>,
}

impl ParamSet {
    /// All defaults.
    pub fn defaults(specs: &'static [ParamSpec]) -> Self {
        Self {
            specs,
            values: specs.iter().map(|s| (s.name, s.default.value())).collect(),
        }
    }

    /// The declarations.
    pub fn specs(&self) -> &'static [ParamSpec] {
        self.specs
    }

    /// The declaration of `name`.
    pub fn spec(&self, name: &str) -> Option<&'static ParamSpec> {
        self.specs.iter().find(|s| s.name == name)
    }

    /// Sets one value after validation. `shared_names` are names other fjr nodes declare: a shared
    /// (`/**`) entry for one of those is not an error for this node, just not ours.
    pub fn set(&mut self, name: &str, value: &ParamValue) -> Result<(), ParamError> {
        let spec = self.spec(name).ok_or_else(|| ParamError::Unknown {
            name: name.into(),
            hint: self.hint(name),
        })?;
        let v = validate(spec, value)?;
        self.values.insert(spec.name, v);
        Ok(())
    }

    /// Applies raw file entries: names this node does not declare are errors, unless they come from a
    /// shared section and `other_nodes` declares them.
    pub fn apply(
        &mut self,
        raw: &[RawParam],
        other_nodes: &[&'static [ParamSpec]],
    ) -> Result<(), ParamError> {
        for r in raw {
            if self.spec(&r.name).is_none()
                && r.shared
                && other_nodes
                    .iter()
                    .any(|s| s.iter().any(|p| p.name == r.name))
            {
                continue;
            }
            self.set(&r.name, &r.value)?;
        }
        Ok(())
    }

    fn hint(&self, name: &str) -> String {
        let last = name.rsplit('.').next().unwrap_or(name);
        let near: Vec<&str> = self
            .specs
            .iter()
            .map(|s| s.name)
            .filter(|n| n.ends_with(last) || n.contains(name))
            .take(3)
            .collect();
        if near.is_empty() {
            String::new()
        } else {
            format!(" (did you mean {}?)", near.join(", "))
        }
    }

    /// A value (every declared name has one).
    pub fn get(&self, name: &str) -> &ParamValue {
        self.values
            .get(name)
            .unwrap_or_else(|| panic!("parameter '{name}' is not declared (programming error)"))
    }

    /// All (name, value) pairs in name order.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, &ParamValue)> {
        self.values.iter().map(|(k, v)| (*k, v))
    }

    /// A double parameter.
    pub fn f64(&self, name: &str) -> f64 {
        match self.get(name) {
            ParamValue::Double(d) => *d,
            v => panic!("parameter '{name}' is {v:?}, not a double (programming error)"),
        }
    }

    /// A double-array parameter.
    pub fn f64s(&self, name: &str) -> &[f64] {
        match self.get(name) {
            ParamValue::DoubleArray(d) => d,
            v => panic!("parameter '{name}' is {v:?}, not a double array (programming error)"),
        }
    }

    /// A 2-vector parameter.
    pub fn vec2(&self, name: &str) -> nalgebra::Vector2<f64> {
        nalgebra::Vector2::from_column_slice(self.f64s(name))
    }

    /// An integer parameter.
    pub fn i64(&self, name: &str) -> i64 {
        match self.get(name) {
            ParamValue::Integer(i) => *i,
            v => panic!("parameter '{name}' is {v:?}, not an integer (programming error)"),
        }
    }

    /// A bool parameter.
    pub fn bool(&self, name: &str) -> bool {
        match self.get(name) {
            ParamValue::Bool(b) => *b,
            v => panic!("parameter '{name}' is {v:?}, not a bool (programming error)"),
        }
    }

    /// A string parameter.
    pub fn str(&self, name: &str) -> &str {
        match self.get(name) {
            ParamValue::String(s) => s,
            v => panic!("parameter '{name}' is {v:?}, not a string (programming error)"),
        }
    }
}

/// Where a node's parameters come from, lowest precedence first.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParamSources {
    /// (file name, file contents), in the order given.
    pub files: Vec<(String, String)>,
    /// `-p name:=value` overrides with their raw values, in the order given; they beat every file.
    pub overrides: Vec<(String, String)>,
}

impl ParamSources {
    /// Reads the named files from disk.
    pub fn from_files(paths: &[std::path::PathBuf]) -> Result<Self, ParamError> {
        let mut files = Vec::new();
        for p in paths {
            let text = std::fs::read_to_string(p).map_err(|e| ParamError::File {
                file: p.display().to_string(),
                message: format!("cannot read: {e}"),
            })?;
            files.push((p.display().to_string(), text));
        }
        Ok(Self {
            files,
            overrides: Vec::new(),
        })
    }

    /// Resolves the parameters of node `node_fqn` declared by `specs`; `other_nodes` lists the other
    /// fjr nodes' declarations, so a shared `/**` value meant for them is not an error here.
    pub fn resolve(
        &self,
        specs: &'static [ParamSpec],
        node_fqn: &str,
        other_nodes: &[&'static [ParamSpec]],
    ) -> Result<ParamSet, ParamError> {
        let mut set = ParamSet::defaults(specs);
        for (name, text) in &self.files {
            let raw = parse_params_file(text, name, node_fqn)?;
            set.apply(&raw, other_nodes)?;
        }
        for (name, raw) in &self.overrides {
            let value = ParamValue::parse_cli(raw)
                .map_err(|e| ParamError::invalid(name.clone(), raw, e))?;
            set.set(name, &value)?;
        }
        Ok(set)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    static SPECS: &[ParamSpec] = &[
        ParamSpec {
            name: "gains.k_p",
            ty: ParamType::DoubleArray(Some(2)),
            default: DefaultValue::Doubles(&[10.0, 10.0]),
            rule: Rule::Positive,
            unit: "N·m",
            runtime: true,
            doc: "",
        },
        ParamSpec {
            name: "rate",
            ty: ParamType::Double,
            default: DefaultValue::Double(1000.0),
            rule: Rule::Positive,
            unit: "Hz",
            runtime: false,
            doc: "",
        },
        ParamSpec {
            name: "law",
            ty: ParamType::String,
            default: DefaultValue::Str("unified"),
            rule: Rule::OneOf(&["unified", "motor_pd"]),
            unit: "",
            runtime: false,
            doc: "",
        },
        ParamSpec {
            name: "substeps",
            ty: ParamType::Integer,
            default: DefaultValue::Integer(4),
            rule: Rule::AtLeast(1),
            unit: "",
            runtime: false,
            doc: "",
        },
        ParamSpec {
            name: "events",
            ty: ParamType::DoubleArray(None),
            default: DefaultValue::Doubles(&[]),
            rule: Rule::Finite,
            unit: "s",
            runtime: false,
            doc: "",
        },
    ];
    static OTHER: &[ParamSpec] = &[ParamSpec {
        name: "other_only",
        ty: ParamType::Bool,
        default: DefaultValue::Bool(false),
        rule: Rule::None,
        unit: "",
        runtime: false,
        doc: "",
    }];

    #[test]
    fn section_matching_follows_rcl() {
        assert!(section_matches("/**", "/fjr_plant_node"));
        assert!(section_matches("/**", "/robot1/fjr_plant_node"));
        assert!(section_matches("/**/fjr_plant_node", "/fjr_plant_node"));
        assert!(section_matches("/**/fjr_plant_node", "/a/b/fjr_plant_node"));
        assert!(section_matches("fjr_plant_node", "/fjr_plant_node"));
        assert!(!section_matches("fjr_plant_node", "/robot1/fjr_plant_node"));
        assert!(section_matches(
            "/robot1/fjr_plant_node",
            "/robot1/fjr_plant_node"
        ));
        assert!(section_matches(
            "/*/fjr_plant_node",
            "/robot1/fjr_plant_node"
        ));
        assert!(!section_matches("/*/fjr_plant_node", "/fjr_plant_node"));
        assert!(!section_matches(
            "/**/fjr_controller_node",
            "/fjr_plant_node"
        ));
    }

    fn resolve(files: &[&str], overrides: &[(&str, &str)]) -> Result<ParamSet, ParamError> {
        ParamSources {
            files: files
                .iter()
                .enumerate()
                .map(|(i, t)| (format!("f{i}.yaml"), t.to_string()))
                .collect(),
            overrides: overrides
                .iter()
                .map(|(a, b)| (a.to_string(), b.to_string()))
                .collect(),
        }
        .resolve(SPECS, "/n", &[OTHER])
    }

    #[test]
    fn nested_keys_become_dotted_names_and_later_files_win() {
        let a = "/**/n:\n  ros__parameters:\n    gains:\n      k_p: [1, 2]\n    rate: 500.0\n";
        let b = "/**:\n  ros__parameters:\n    rate: 250\n";
        let p = resolve(&[a, b], &[]).unwrap();
        assert_eq!(p.f64s("gains.k_p"), &[1.0, 2.0]);
        assert_eq!(p.f64("rate"), 250.0);
        let p = resolve(&[b, a], &[]).unwrap();
        assert_eq!(p.f64("rate"), 500.0);
    }

    #[test]
    fn cli_overrides_beat_every_file() {
        let a = "n:\n  ros__parameters:\n    rate: 500.0\n";
        let p = resolve(&[a], &[("rate", "100.0"), ("gains.k_p", "[3.0, 4]")]).unwrap();
        assert_eq!(p.f64("rate"), 100.0);
        assert_eq!(p.f64s("gains.k_p"), &[3.0, 4.0]);
    }

    #[test]
    fn bare_node_name_applies_only_in_root_namespace() {
        let a = "n:\n  ros__parameters:\n    rate: 500.0\n";
        let src = ParamSources {
            files: vec![("a".into(), a.into())],
            overrides: vec![],
        };
        assert_eq!(src.resolve(SPECS, "/n", &[]).unwrap().f64("rate"), 500.0);
        assert_eq!(
            src.resolve(SPECS, "/robot1/n", &[]).unwrap().f64("rate"),
            1000.0
        );
    }

    #[test]
    fn errors_name_parameter_value_and_rule() {
        let e = resolve(
            &["/**/n:\n  ros__parameters:\n    gains:\n      k_p: [10.0, -3.0]\n"],
            &[],
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "parameter 'gains.k_p[1]' = -3.0: must be finite and > 0"
        );
        let e = resolve(
            &["/**/n:\n  ros__parameters:\n    gains:\n      k_p: [1.0]\n"],
            &[],
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "parameter 'gains.k_p' = [1.0]: expected 2 values, got 1"
        );
        let e = resolve(&["/**/n:\n  ros__parameters:\n    rate: fast\n"], &[]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "parameter 'rate' = \"fast\": expected double, got string"
        );
        let e = resolve(&["/**/n:\n  ros__parameters:\n    rate: .nan\n"], &[]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "parameter 'rate' = NaN: must be finite and > 0"
        );
        let e = resolve(&["/**/n:\n  ros__parameters:\n    rat: 3.0\n"], &[]).unwrap_err();
        assert!(matches!(e, ParamError::Unknown { .. }), "{e}");
        let e = resolve(&[], &[("law", "magic")]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "parameter 'law' = \"magic\": must be one of unified, motor_pd"
        );
        let e = resolve(&[], &[("substeps", "0")]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "parameter 'substeps' = 0: must be an integer >= 1"
        );
        let e = resolve(&["/**/n:\n  params:\n    rate: 3.0\n"], &[]).unwrap_err();
        assert!(e.to_string().contains("only `ros__parameters`"), "{e}");
        let e = resolve(
            &["/**/n:\n  ros__parameters:\n    gains: {k_p: [1, true]}\n"],
            &[],
        )
        .unwrap_err();
        assert!(e.to_string().contains("gains.k_p"), "{e}");
    }

    #[test]
    fn shared_section_may_hold_other_nodes_parameters_but_named_section_may_not() {
        assert!(resolve(&["/**:\n  ros__parameters:\n    other_only: true\n"], &[]).is_ok());
        assert!(resolve(&["/**/n:\n  ros__parameters:\n    other_only: true\n"], &[]).is_err());
        assert!(resolve(&["/**:\n  ros__parameters:\n    nobody: true\n"], &[]).is_err());
    }

    #[test]
    fn empty_list_takes_declared_type() {
        let p = resolve(&["/**/n:\n  ros__parameters:\n    events: []\n"], &[]).unwrap();
        assert!(p.f64s("events").is_empty());
    }
}
