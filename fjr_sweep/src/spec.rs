//! The sweep spec: what to vary, over which values, from which base configuration.
//!
//! ```yaml
//! base:                                   # the configuration every run starts from
//!   params_files: [../config/paper.yaml]  # relative to the spec file's folder
//!   overrides: ["controller:gains.k_d:=[2.5, 2.5]"]   # -p NODE:NAME:=VALUE, optional
//! duration: 12.0                          # s, optional (12)
//! delay_periods: 0                        # optional, as `fjr sim --delay-periods`
//! design: grid                            # grid (every combination) | monte_carlo
//! # samples: 500                          # monte_carlo: number of runs
//! # seed: 1                               # monte_carlo: the draws depend on (seed, run) only
//! parameters:                             # one axis per entry, in this order
//!   all:model.stiffness:                  # NODE:NAME or NODE:NAME[i]; NODE = plant | controller | all
//!     scale: [0.5, 1.5]                   # × the base value (each element of an array)
//!     steps: 11                           # grid: values from the lower to the upper bound
//!   controller:gains.k_p:
//!     range: [5.0, 20.0]                  # absolute values (every element of an array)
//!     steps: 7
//!     spacing: log                        # linear (default) | log
//!   plant:model.link_mass[1]:
//!     values: [1.4, 2.0, 2.6]             # an explicit list (monte_carlo: drawn from it)
//! ```
//! Every problem is refused before anything runs, naming the field: an unknown key, a parameter
//! no node declares (or not a number), an empty or inverted range, a wrong type, zero steps or
//! samples, a value its parameter's rule refuses (checked at each bound, with the CLI's message).

use crate::params::{ConfigError, ParamInput};
use fjr_core::config::{ScenarioParams, CONTROLLER_PARAMS, PLANT_PARAMS};
use fjr_core::params::{ParamSet, ParamSources, ParamSpec, ParamType, ParamValue};
use fjr_core::sim::Scenario;
use std::fmt;
use std::path::Path;
use yaml_rust2::{Yaml, YamlLoader};

/// The most runs one sweep may have (a grid's product beyond is refused, not attempted).
pub const MAX_RUNS: usize = 100_000_000;

/// A refused spec: the field and what is wrong with it.
#[derive(Debug, Clone, PartialEq)]
pub struct SpecError {
    /// Where, e.g. `parameters.'plant:model.stiffness'.range`.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.field.is_empty() {
            f.write_str(&self.message)
        } else {
            write!(f, "{}: {}", self.field, self.message)
        }
    }
}

impl std::error::Error for SpecError {}

fn err(field: impl Into<String>, message: impl Into<String>) -> SpecError {
    SpecError {
        field: field.into(),
        message: message.into(),
    }
}

/// How the runs are laid out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Design {
    /// Every combination of the axes' values; the first axis varies slowest.
    Grid,
    /// `samples` runs, each axis drawn independently (uniform, or log-uniform with
    /// `spacing: log`; uniformly from a `values` list).
    MonteCarlo {
        /// Number of runs.
        samples: usize,
        /// Seed of the draws.
        seed: u64,
    },
}

/// Which node(s) an axis sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Node {
    Plant,
    Controller,
}

impl Node {
    fn prefix(self) -> &'static str {
        match self {
            Node::Plant => "plant",
            Node::Controller => "controller",
        }
    }
}

/// The values an axis takes.
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    /// An explicit list.
    List(Vec<f64>),
    /// A range \[lo, hi\]; `steps` grid points (grid design only), log spacing or not.
    Range {
        /// Lower bound.
        lo: f64,
        /// Upper bound (> lo).
        hi: f64,
        /// Grid points, lo and hi included (≥ 2); None in a Monte Carlo design.
        steps: Option<usize>,
        /// Log spacing / log-uniform draws.
        log: bool,
    },
}

/// One swept parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The key as written (`plant:model.stiffness[0]`): the name of its result column.
    pub key: String,
    nodes: Vec<Node>,
    name: String,
    index: Option<usize>,
    /// True: the value multiplies the base value (`scale`); false: it replaces it.
    pub scale: bool,
    /// Its values.
    pub values: Values,
}

impl Axis {
    /// How many grid values.
    fn len(&self) -> usize {
        match &self.values {
            Values::List(v) => v.len(),
            Values::Range { steps, .. } => steps.unwrap_or(0),
        }
    }

    /// The k-th grid value.
    fn grid_value(&self, k: usize) -> f64 {
        match &self.values {
            Values::List(v) => v[k],
            Values::Range { lo, hi, steps, log } => {
                let n = steps.unwrap_or(2);
                if k == 0 {
                    return *lo;
                }
                if k + 1 >= n {
                    return *hi;
                }
                let f = k as f64 / (n - 1) as f64;
                if *log {
                    (lo.ln() * (1.0 - f) + hi.ln() * f).exp()
                } else {
                    lo * (1.0 - f) + hi * f
                }
            }
        }
    }

    /// A draw from uniform `u` in \[0, 1).
    fn draw(&self, u: f64) -> f64 {
        match &self.values {
            Values::List(v) => v[((u * v.len() as f64) as usize).min(v.len() - 1)],
            Values::Range { lo, hi, log, .. } => {
                let x = if *log {
                    (lo.ln() * (1.0 - u) + hi.ln() * u).exp()
                } else {
                    lo * (1.0 - u) + hi * u
                };
                x.clamp(*lo, *hi)
            }
        }
    }

    /// The values the spec is checked at: the list, or the bounds.
    fn bounds(&self) -> Vec<f64> {
        match &self.values {
            Values::List(v) => v.clone(),
            Values::Range { lo, hi, .. } => vec![*lo, *hi],
        }
    }
}

/// A parsed, validated sweep.
#[derive(Debug, Clone)]
pub struct Spec {
    /// The base configuration (files read, overrides).
    pub base: ParamInput,
    /// Simulated duration of every run \[s\].
    pub duration: f64,
    /// Commands act this many periods late (as `fjr sim --delay-periods`).
    pub delay_periods: usize,
    /// Grid or Monte Carlo.
    pub design: Design,
    /// The swept parameters, in spec order.
    pub axes: Vec<Axis>,
    base_params: ScenarioParams,
    runs: usize,
}

/// SplitMix64's finaliser: a bijective mix of 64 bits.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Uniform in \[0, 1) from (seed, run, axis), independent of every other run.
fn uniform(seed: u64, run: usize, axis: usize) -> f64 {
    const GOLDEN: u64 = 0x9e37_79b9_7f4a_7c15;
    let z = mix(seed.wrapping_add(GOLDEN))
        ^ mix((run as u64)
            .wrapping_mul(GOLDEN)
            .wrapping_add(axis as u64 + 1));
    (mix(z) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A number in YAML: an integer or a float (not a string, not a bool).
fn number(y: &Yaml, field: &str) -> Result<f64, SpecError> {
    match y {
        Yaml::Integer(i) => Ok(*i as f64),
        Yaml::Real(_) => y
            .as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| err(field, format!("{} is not a finite number", show(y)))),
        other => Err(err(
            field,
            format!("expected a number, got {}", show(other)),
        )),
    }
}

fn integer(y: &Yaml, field: &str, min: i64) -> Result<i64, SpecError> {
    match y {
        Yaml::Integer(i) if *i >= min => Ok(*i),
        Yaml::Integer(i) => Err(err(field, format!("{i}: must be an integer >= {min}"))),
        other => Err(err(
            field,
            format!("expected an integer >= {min}, got {}", show(other)),
        )),
    }
}

fn string<'a>(y: &'a Yaml, field: &str) -> Result<&'a str, SpecError> {
    y.as_str()
        .ok_or_else(|| err(field, format!("expected a string, got {}", show(y))))
}

/// A YAML value as the user wrote it, roughly, for messages.
fn show(y: &Yaml) -> String {
    match y {
        Yaml::Real(s) => s.clone(),
        Yaml::Integer(i) => i.to_string(),
        Yaml::String(s) => format!("the string {s:?}"),
        Yaml::Boolean(b) => format!("the bool {b}"),
        Yaml::Array(_) => "a list".into(),
        Yaml::Hash(_) => "a mapping".into(),
        Yaml::Null => "nothing (null)".into(),
        _ => "an unsupported value".into(),
    }
}

fn fmt_num(x: f64) -> String {
    format!("{x:?}")
}

/// A mapping's entries, refusing keys outside `allowed`.
fn mapping<'a>(
    y: &'a Yaml,
    field: &str,
    allowed: &[&str],
) -> Result<Vec<(&'a str, &'a Yaml)>, SpecError> {
    let Yaml::Hash(h) = y else {
        return Err(err(field, format!("expected a mapping, got {}", show(y))));
    };
    let mut out = Vec::new();
    for (k, v) in h {
        let k = k
            .as_str()
            .ok_or_else(|| err(field, format!("key {} is not a name", show(k))))?;
        if !allowed.is_empty() && !allowed.contains(&k) {
            let at = if field.is_empty() {
                k.to_string()
            } else {
                format!("{field}.{k}")
            };
            return Err(err(
                at,
                format!("unknown key (expected one of: {})", allowed.join(", ")),
            ));
        }
        out.push((k, v));
    }
    Ok(out)
}

const TOP_KEYS: &[&str] = &[
    "base",
    "duration",
    "delay_periods",
    "design",
    "samples",
    "seed",
    "parameters",
];
const AXIS_KEYS: &[&str] = &["range", "scale", "values", "steps", "spacing"];

/// A swept parameter's declaration in `specs`, or the error naming it.
fn declared(specs: &'static [ParamSpec], name: &str, node: &str) -> Result<ParamSpec, String> {
    if let Some(s) = specs.iter().find(|s| s.name == name) {
        return Ok(*s);
    }
    // The parameters' own error, with its "did you mean" hint.
    let msg = ParamSet::defaults(specs)
        .set(name, &ParamValue::Double(0.0))
        .err()
        .map_or_else(|| format!("unknown parameter '{name}'"), |e| e.to_string());
    Err(format!("{msg} of {node}"))
}

impl Spec {
    /// Reads a spec file; `params_files` are relative to its folder.
    pub fn from_file(path: &Path) -> Result<Self, SpecError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| err("", format!("cannot read {}: {e}", path.display())))?;
        let dir = path.parent().unwrap_or(Path::new(""));
        Self::parse(&text, dir)
    }

    /// Parses and validates a spec's text; `params_files` are relative to `base_dir`.
    pub fn parse(text: &str, base_dir: &Path) -> Result<Self, SpecError> {
        Self::parse_with(text, base_dir, &|p: &Path| std::fs::read_to_string(p))
    }

    /// [`Spec::parse`] with the params files read by `read` (a Dask worker gets their texts
    /// from the client instead of a disk it may not share).
    pub fn parse_with(
        text: &str,
        base_dir: &Path,
        read: &dyn Fn(&Path) -> std::io::Result<String>,
    ) -> Result<Self, SpecError> {
        let docs =
            YamlLoader::load_from_str(text).map_err(|e| err("", format!("not valid YAML: {e}")))?;
        let root = match docs.as_slice() {
            [root] => root,
            [] => return Err(err("", "the spec is empty (it must be a mapping)")),
            _ => return Err(err("", "the spec holds more than one YAML document")),
        };
        let top = mapping(root, "", TOP_KEYS)?;
        let get = |k: &str| top.iter().find(|(n, _)| *n == k).map(|(_, v)| *v);

        // base
        let mut files = Vec::new();
        let mut overrides = Vec::new();
        match get("base") {
            None => return Err(err("base", "missing (base: {params_files: [...]})")),
            Some(b) => {
                for (k, v) in mapping(b, "base", &["params_files", "overrides"])? {
                    let field = format!("base.{k}");
                    let Yaml::Array(items) = v else {
                        return Err(err(field, format!("expected a list, got {}", show(v))));
                    };
                    for (i, item) in items.iter().enumerate() {
                        let s = string(item, &format!("{field}[{i}]"))?.to_string();
                        if k == "params_files" {
                            files.push(base_dir.join(s));
                        } else {
                            overrides.push(s);
                        }
                    }
                }
            }
        }
        if files.is_empty() {
            return Err(err(
                "base.params_files",
                "missing or empty: name at least one params file (e.g. config/paper.yaml)",
            ));
        }
        let mut texts = Vec::new();
        for p in &files {
            // As `fjr sim --params-file` words an unreadable file.
            let text = read(p).map_err(|e| {
                let e = fjr_core::params::ParamError::File {
                    file: p.display().to_string(),
                    message: format!("cannot read: {e}"),
                };
                err("base.params_files", e.to_string())
            })?;
            texts.push((p.display().to_string(), text));
        }
        let base = ParamInput {
            files: ParamSources {
                files: texts,
                overrides: Vec::new(),
            },
            overrides,
        };
        let base_params = base.resolve().map_err(|e| err("base", e.to_string()))?;

        let duration = match get("duration") {
            None => 12.0,
            Some(y) => {
                let d = number(y, "duration")?;
                if d <= 0.0 {
                    return Err(err("duration", format!("{d}: must be finite and > 0")));
                }
                d
            }
        };
        let delay_periods = match get("delay_periods") {
            None => 0,
            Some(y) => integer(y, "delay_periods", 0)? as usize,
        };

        let design_name = match get("design") {
            None => return Err(err("design", "missing (grid or monte_carlo)")),
            Some(y) => string(y, "design")?,
        };
        let design = match design_name {
            "grid" => {
                for k in ["samples", "seed"] {
                    if get(k).is_some() {
                        return Err(err(k, "only for design: monte_carlo"));
                    }
                }
                Design::Grid
            }
            "monte_carlo" => {
                let samples = match get("samples") {
                    None => return Err(err("samples", "missing (the number of runs, >= 1)")),
                    Some(y) => integer(y, "samples", 1)? as usize,
                };
                if samples > MAX_RUNS {
                    return Err(err("samples", format!("{samples}: at most {MAX_RUNS}")));
                }
                let seed = match get("seed") {
                    None => return Err(err("seed", "missing (an integer >= 0)")),
                    Some(y) => integer(y, "seed", 0)? as u64,
                };
                Design::MonteCarlo { samples, seed }
            }
            other => {
                return Err(err(
                    "design",
                    format!("{other:?}: must be one of grid, monte_carlo"),
                ))
            }
        };

        let params = get("parameters")
            .ok_or_else(|| err("parameters", "missing (at least one parameter to sweep)"))?;
        let entries = mapping(params, "parameters", &[])?;
        if entries.is_empty() {
            return Err(err(
                "parameters",
                "empty: name at least one parameter to sweep",
            ));
        }
        let mut axes: Vec<Axis> = Vec::new();
        for (key, body) in entries {
            let field = format!("parameters.'{key}'");
            let axis = parse_axis(key, body, &field, design, &base_params)?;
            if axes.iter().any(|a| a.key == axis.key) {
                return Err(err(field, "given twice"));
            }
            axes.push(axis);
        }
        let runs = match design {
            Design::MonteCarlo { samples, .. } => samples,
            Design::Grid => axes.iter().try_fold(1usize, |n, a| {
                n.checked_mul(a.len())
                    .filter(|&n| n <= MAX_RUNS)
                    .ok_or_else(|| {
                        err(
                            "parameters",
                            format!("the grid has more than {MAX_RUNS} runs"),
                        )
                    })
            })?,
        };
        let spec = Spec {
            base,
            duration,
            delay_periods,
            design,
            axes,
            base_params,
            runs,
        };
        // Every value the runs can take lies within what is checked here (the rules are
        // intervals): each axis at each bound, the others at their base values.
        for (j, a) in spec.axes.iter().enumerate() {
            for v in a.bounds() {
                let mut vals: Vec<Option<f64>> = vec![None; spec.axes.len()];
                vals[j] = Some(v);
                spec.scenario_of(&vals).map_err(|e| {
                    err(
                        format!("parameters.'{}'", a.key),
                        format!("at {}: {e}", fmt_num(v)),
                    )
                })?;
            }
        }
        Ok(spec)
    }

    /// Number of runs.
    pub fn runs(&self) -> usize {
        self.runs
    }

    /// The axes' values of run `i` (< [`Spec::runs`]), in axis order.
    pub fn values(&self, i: usize) -> Vec<f64> {
        match self.design {
            Design::Grid => {
                let mut rem = i;
                let mut out = vec![0.0; self.axes.len()];
                for (j, a) in self.axes.iter().enumerate().rev() {
                    let n = a.len();
                    out[j] = a.grid_value(rem % n);
                    rem /= n;
                }
                out
            }
            Design::MonteCarlo { seed, .. } => self
                .axes
                .iter()
                .enumerate()
                .map(|(j, a)| a.draw(uniform(seed, i, j)))
                .collect(),
        }
    }

    /// The values that set the axes to `values` (None: leave at base): (node, name, value), one
    /// per parameter touched, in the order of the axes that first touch them.
    fn assignments(&self, values: &[Option<f64>]) -> Vec<(Node, &str, ParamValue)> {
        let mut cur: Vec<(Node, &str, ParamValue)> = Vec::new();
        for (a, v) in self.axes.iter().zip(values) {
            let Some(v) = *v else { continue };
            for &node in &a.nodes {
                let set = match node {
                    Node::Plant => &self.base_params.plant,
                    Node::Controller => &self.base_params.controller,
                };
                let base = set.get(&a.name);
                let pos = match cur.iter().position(|(n, m, _)| *n == node && *m == a.name) {
                    Some(p) => p,
                    None => {
                        cur.push((node, &a.name, base.clone()));
                        cur.len() - 1
                    }
                };
                match (&mut cur[pos].2, base) {
                    (ParamValue::Double(x), ParamValue::Double(b)) => {
                        *x = if a.scale { b * v } else { v }
                    }
                    (ParamValue::Integer(x), ParamValue::Integer(_)) => *x = v as i64,
                    (ParamValue::DoubleArray(x), ParamValue::DoubleArray(b)) => {
                        for (k, e) in x.iter_mut().enumerate() {
                            if a.index.is_none() || a.index == Some(k) {
                                *e = if a.scale { b[k] * v } else { v };
                            }
                        }
                    }
                    _ => unreachable!(
                        "axes are numeric and keep their base's type (checked when parsed)"
                    ),
                }
            }
        }
        cur
    }

    /// The `NODE:NAME:=VALUE` overrides that set the axes to `values` (None: leave at base), as
    /// `fjr sim -p` would take them.
    pub fn overrides(&self, values: &[Option<f64>]) -> Vec<String> {
        self.assignments(values)
            .into_iter()
            .map(|(node, name, v)| {
                let text = match v {
                    ParamValue::Double(x) => fmt_num(x),
                    ParamValue::Integer(i) => i.to_string(),
                    ParamValue::DoubleArray(v) => {
                        let v: Vec<String> = v.into_iter().map(fmt_num).collect();
                        format!("[{}]", v.join(", "))
                    }
                    other => other.to_string(),
                };
                format!("{}:{name}:={text}", node.prefix())
            })
            .collect()
    }

    /// The scenario of the axes at `values` (None: base), resolved as `fjr sim` resolves the base
    /// files and overrides plus [`Spec::overrides`] (the CLI's errors, word for word).
    pub fn scenario_of(&self, values: &[Option<f64>]) -> Result<Scenario, ConfigError> {
        let p = self.base.resolve_with(&self.overrides(values))?;
        Ok(Scenario::from_params(&p, self.duration)?)
    }

    /// The same scenario as [`Spec::scenario_of`], without parsing the files again: the base's
    /// resolved parameters with the axes' values set (validated by the same rules). None when
    /// anything is refused (then [`Spec::scenario_of`] gives the error) or the nodes' shared
    /// values no longer agree.
    fn scenario_fast(&self, values: &[Option<f64>]) -> Option<Scenario> {
        let mut p = self.base_params.clone();
        for (node, name, v) in self.assignments(values) {
            let set = match node {
                Node::Plant => &mut p.plant,
                Node::Controller => &mut p.controller,
            };
            set.set(name, &v).ok()?;
        }
        for shared in ["control_rate", "clock_mode"] {
            if p.plant.get(shared) != p.controller.get(shared) {
                return None;
            }
        }
        p.plant_settings().ok()?;
        p.controller_settings().ok()?;
        Scenario::from_params(&p, self.duration).ok()
    }

    /// The scenario of run `i`.
    pub fn scenario(&self, i: usize) -> Result<Scenario, ConfigError> {
        let v: Vec<Option<f64>> = self.values(i).into_iter().map(Some).collect();
        match self.scenario_fast(&v) {
            Some(sc) => Ok(sc),
            None => self.scenario_of(&v),
        }
    }

    /// The base configuration's scenario (every axis at its base value).
    pub fn base_scenario(&self) -> Result<Scenario, ConfigError> {
        Ok(Scenario::from_params(&self.base_params, self.duration)?)
    }

    /// A fingerprint of everything that decides the rows (files' contents, overrides, duration,
    /// delay, design, axes, this crate's version): a resumed sweep must have the same.
    pub fn fingerprint(&self) -> String {
        let text = format!(
            "{} {:?} {:?} {} {} {:?} {:?}",
            env!("CARGO_PKG_VERSION"),
            self.base.files,
            self.base.overrides,
            fmt_num(self.duration),
            self.delay_periods,
            self.design,
            self.axes
        );
        // FNV-1a, 64 bits.
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in text.bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        format!("{h:016x}")
    }

    /// The base files as ParamSources (for callers that resolve their own variations).
    pub fn base_files(&self) -> &ParamSources {
        &self.base.files
    }
}

fn parse_axis(
    key: &str,
    body: &Yaml,
    field: &str,
    design: Design,
    base: &ScenarioParams,
) -> Result<Axis, SpecError> {
    let (node, rest) = key.split_once(':').ok_or_else(|| {
        err(
            field,
            "expected NODE:NAME or NODE:NAME[i] (NODE = plant, controller or all)",
        )
    })?;
    let nodes = match node {
        "plant" => vec![Node::Plant],
        "controller" => vec![Node::Controller],
        "all" => vec![Node::Plant, Node::Controller],
        other => {
            return Err(err(
                field,
                format!("unknown node '{other}' (plant, controller or all)"),
            ))
        }
    };
    let (name, index) = match rest.strip_suffix(']').and_then(|r| r.split_once('[')) {
        Some((n, i)) => {
            let i: usize = i
                .parse()
                .map_err(|_| err(field, format!("index [{i}] is not a non-negative integer")))?;
            (n, Some(i))
        }
        None => (rest, None),
    };
    let mut ty = None;
    for &n in &nodes {
        let (specs, node_name, set) = match n {
            Node::Plant => (PLANT_PARAMS, "fjr_plant_node", &base.plant),
            Node::Controller => (CONTROLLER_PARAMS, "fjr_controller_node", &base.controller),
        };
        let spec = declared(specs, name, node_name).map_err(|m| err(field, m))?;
        let kind = match (spec.ty, set.get(name)) {
            (ParamType::Double, _) => "double",
            (ParamType::Integer, _) => "integer",
            (ParamType::DoubleArray(_), ParamValue::DoubleArray(v)) => {
                if let Some(i) = index {
                    if i >= v.len() {
                        return Err(err(
                            field,
                            format!(
                                "index [{i}] is out of range: '{name}' of {node_name} has {} values",
                                v.len()
                            ),
                        ));
                    }
                } else if v.is_empty() {
                    return Err(err(field, format!("'{name}' of {node_name} is empty here")));
                }
                "array"
            }
            (t, _) => {
                return Err(err(
                    field,
                    format!(
                        "'{name}' is a {} parameter: only numbers (double, integer, double array) can be swept",
                        t.name()
                    ),
                ))
            }
        };
        if index.is_some() && kind != "array" {
            return Err(err(
                field,
                format!("'{name}' is a {kind}, not an array: no [i]"),
            ));
        }
        if ty.is_some_and(|t| t != kind) {
            return Err(err(field, "the nodes declare it with different types"));
        }
        ty = Some(kind);
    }
    let is_integer = ty == Some("integer");

    let entries = mapping(body, field, AXIS_KEYS)?;
    let get = |k: &str| entries.iter().find(|(n, _)| *n == k).map(|(_, v)| *v);
    let given: Vec<&str> = ["range", "scale", "values"]
        .into_iter()
        .filter(|k| get(k).is_some())
        .collect();
    let kind = match given.as_slice() {
        [k] => *k,
        [] => return Err(err(field, "give one of range, scale, values")),
        more => {
            return Err(err(
                field,
                format!(
                    "give only one of range, scale, values (got {})",
                    more.join(", ")
                ),
            ))
        }
    };
    let log = match get("spacing") {
        None => false,
        Some(y) => match string(y, &format!("{field}.spacing"))? {
            "linear" => false,
            "log" => true,
            other => {
                return Err(err(
                    format!("{field}.spacing"),
                    format!("{other:?}: must be one of linear, log"),
                ))
            }
        },
    };
    let sub = |k: &str| format!("{field}.{k}");
    let values = if kind == "values" {
        if get("steps").is_some() {
            return Err(err(sub("steps"), "only with range or scale"));
        }
        let y = get("values").unwrap_or(&Yaml::Null);
        let Yaml::Array(items) = y else {
            return Err(err(
                sub("values"),
                format!("expected a list, got {}", show(y)),
            ));
        };
        if items.is_empty() {
            return Err(err(sub("values"), "empty: give at least one value"));
        }
        let v: Vec<f64> = items
            .iter()
            .enumerate()
            .map(|(i, y)| number(y, &format!("{field}.values[{i}]")))
            .collect::<Result<_, _>>()?;
        if log && v.iter().any(|&x| x <= 0.0) {
            return Err(err(sub("spacing"), "log needs values > 0"));
        }
        Values::List(v)
    } else {
        let y = get(kind).unwrap_or(&Yaml::Null);
        let f = sub(kind);
        let (lo, hi) = match y {
            Yaml::Array(b) if b.len() == 2 => (
                number(&b[0], &format!("{f}[0]"))?,
                number(&b[1], &format!("{f}[1]"))?,
            ),
            Yaml::Array(b) => {
                return Err(err(
                    f,
                    format!("expected [lower, upper], got {} values", b.len()),
                ))
            }
            other => {
                return Err(err(
                    f,
                    format!("expected [lower, upper], got {}", show(other)),
                ))
            }
        };
        if lo == hi {
            return Err(err(
                f,
                format!(
                    "[{}, {}] is empty: the lower bound must be below the upper",
                    fmt_num(lo),
                    fmt_num(hi)
                ),
            ));
        }
        if lo > hi {
            return Err(err(
                f,
                format!(
                    "[{}, {}] is inverted: the lower bound must be below the upper",
                    fmt_num(lo),
                    fmt_num(hi)
                ),
            ));
        }
        if log && lo <= 0.0 {
            return Err(err(sub("spacing"), "log needs a lower bound > 0"));
        }
        let steps = match (design, get("steps")) {
            (Design::Grid, None) => return Err(err(sub("steps"), "missing (grid points, >= 2)")),
            (Design::Grid, Some(y)) => Some(integer(y, &sub("steps"), 2)? as usize),
            (Design::MonteCarlo { .. }, None) => None,
            (Design::MonteCarlo { .. }, Some(_)) => {
                return Err(err(
                    sub("steps"),
                    "only for design: grid (monte_carlo draws from the range)",
                ))
            }
        };
        if is_integer {
            return Err(err(
                f,
                format!("'{name}' is an integer parameter: give its values as a list"),
            ));
        }
        Values::Range { lo, hi, steps, log }
    };
    if is_integer {
        if let Values::List(v) = &values {
            if let Some(x) = v.iter().find(|x| x.fract() != 0.0) {
                return Err(err(
                    sub("values"),
                    format!("{x}: '{name}' is an integer parameter"),
                ));
            }
        }
        if kind == "scale" {
            return Err(err(field, "an integer parameter cannot be scaled"));
        }
    }
    Ok(Axis {
        key: key.to_string(),
        nodes,
        name: name.to_string(),
        index,
        scale: kind == "scale",
        values,
    })
}
