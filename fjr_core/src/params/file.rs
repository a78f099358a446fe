//! Params files and `-p` values: YAML to [`ParamValue`], section matching as rcl does it, and
//! [`ParamSources`], which resolves a node's [`ParamSet`] from defaults, files and overrides.

use super::{ParamError, ParamSet, ParamSpec, ParamValue};
use yaml_rust2::{Yaml, YamlLoader};

impl ParamValue {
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
    // An empty file (or one of comments only) is refused rather than read as "no parameters": it
    // is nearly always a wrong or truncated file, and a node started on defaults by mistake moves.
    // A second document would be ignored silently, so it is refused too.
    let root = match docs.as_slice() {
        [root] => root,
        [] => {
            let m = "the file is empty (no YAML document): a params file must be a mapping of \
                     node names to `ros__parameters`";
            return Err(err(m.into()));
        }
        more => {
            let n = more.len();
            let m =
                format!("the file holds {n} YAML documents (separated by `---`); it must hold one");
            return Err(err(m));
        }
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
        // Messages stay on one line whatever the key holds (a quoted key may hold a newline).
        let shown = key.escape_debug();
        // Every section's shape is checked, not only this node's (as rcl parses the whole file):
        // parameters written without a node section (`control_rate: 500.0` at the top) would
        // otherwise be a section for a node named `control_rate`, silently ignored.
        let Yaml::Hash(inner) = body else {
            return Err(err(format!(
                "section '{shown}' must contain `ros__parameters:` (parameters go under a node \
                 name, e.g. `/**:` then `ros__parameters:`)"
            )));
        };
        let mut params = Vec::new();
        for (k, v) in inner {
            if k.as_str() != Some("ros__parameters") {
                return Err(err(format!(
                    "section '{shown}': unexpected key {k:?} (only `ros__parameters` is allowed)"
                )));
            }
            match v {
                Yaml::Hash(_) => params.push(v),
                Yaml::Null => {}
                _ => {
                    return Err(err(format!(
                        "section '{shown}': `ros__parameters` must be a mapping"
                    )))
                }
            }
        }
        if !section_matches(key, node_fqn) {
            continue;
        }
        // A section that matches an arbitrary node matches every node: it holds shared values.
        let shared = section_matches(key, "/__any__/__fjr_probe__");
        for v in params {
            flatten(v, "", &mut out, shared).map_err(err)?;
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
                other if prefix.is_empty() => {
                    return Err(format!(
                        "parameter key {other:?} under `ros__parameters` is not a name"
                    ))
                }
                other => {
                    return Err(format!(
                        "parameter key {other:?} under '{}' is not a name",
                        prefix.escape_debug()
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
        let value =
            from_yaml(y).map_err(|e| format!("parameter '{}': {e}", prefix.escape_debug()))?;
        out.push(RawParam {
            name: prefix.to_string(),
            value,
            shared,
        });
        Ok(())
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
            // An unknown name is reported as such, even when its value is not valid YAML either.
            set.declared(name)?;
            let value = ParamValue::parse_cli(raw)
                .map_err(|e| ParamError::invalid(name.clone(), raw.escape_debug(), e))?;
            set.set(name, &value)?;
        }
        Ok(set)
    }
}
