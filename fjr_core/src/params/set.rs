//! A node's complete, validated parameter values: the generic, name-keyed view the parameter
//! services and params files work with. Typed views are built from it by `declare_params!`.

use super::{validate, ParamError, ParamSpec, ParamValue, RawParam};
use std::collections::BTreeMap;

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
        let spec = self.declared(name)?;
        let v = validate(spec, value)?;
        self.values.insert(spec.name, v);
        Ok(())
    }

    /// The declaration of `name`, or the error naming it as unknown (with a hint).
    pub(crate) fn declared(&self, name: &str) -> Result<&'static ParamSpec, ParamError> {
        self.spec(name).ok_or_else(|| ParamError::Unknown {
            name: name.into(),
            hint: self.hint(name),
        })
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

    /// A value, or None when this node does not declare `name`.
    pub fn try_get(&self, name: &str) -> Option<&ParamValue> {
        self.values.get(name)
    }

    /// All (name, value) pairs in name order.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, &ParamValue)> {
        self.values.iter().map(|(k, v)| (*k, v))
    }

    // The typed accessors by name below panic on a name or type the set does not have. Production
    // code reads the typed structs of `crate::config` (built once, errors as values); these remain
    // for tests and quick scripts.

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
