//! Typed access to parameters: the Rust types a parameter converts to ([`TypedParam`]), enums whose
//! parameter spellings are written once ([`Spelling`], `spelled_enum!`), and `declare_params!`, from
//! which one declaration per node gives its spec table, its typed struct and the struct's
//! construction from a [`ParamSet`].
//!
//! A declaration entry names, once: the struct field, the ROS name, the kind (the Rust type), the
//! default, the rule, the unit, the access ([`Access`]) and the description:
//! ```ignore
//! declare_params! {
//!     /// The plant's parameters.
//!     #[derive(Debug, Clone, PartialEq)]
//!     pub struct PlantParams {
//!         ..shared: SharedSettings;   // a group declared the same way; its specs come first
//!         model_link_length: vec2 = "model.link_length", [0.5, 0.5], Positive, "m", ReadOnly,
//!             "Link lengths l₁, l₂ (Table 1).";
//!         watchdog_action: choice<WatchdogAction> = "watchdog.action", WatchdogAction::Brake,
//!             OneOf, "", Runtime, "Safe action while the controller is silent.";
//!     }
//! }
//! ```
//! It emits the struct (one public field per entry, documented with the ROS name and description),
//! an associated `const` [`ParamSpec`] per entry named like its field (`PlantParams::model_link_length`),
//! `PlantParams::SPECS` (the groups' specs, then the entries', in order) and
//! `PlantParams::from_params(&ParamSet) -> Result<Self, ParamError>`.
//!
//! Kinds: `f64` (double), `i64` (integer), `bool`, `string` (String), `vec2`, `vec3`, `vec4` (double
//! arrays of that length, as nalgebra vectors; the default's length is checked at compile time),
//! `doubles` (a double array of any length, `Vec<f64>`), and `choice<E>` for an enum `E` made with
//! `spelled_enum!`, stored as a string whose rule is always `OneOf(E::NAMES)` — the macro writes it,
//! so the rule and the enum cannot disagree. A name that is not a kind, rule or access does not
//! compile; a name looked up in the set is always one the declaration wrote.

use super::{validate, ParamError, ParamSet, ParamSpec, ParamType, ParamValue};
use nalgebra::{Vector2, Vector3, Vector4};

/// A Rust type a parameter value converts to and from.
pub trait TypedParam: Sized {
    /// Reads a value of `spec`. A value of another type or length, or a string outside an enum's
    /// spelling list, is an error naming the parameter, the value and the rule.
    fn from_param(spec: &ParamSpec, value: &ParamValue) -> Result<Self, ParamError>;

    /// The parameter value of `self`.
    fn to_param(&self) -> ParamValue;
}

/// The error of a value of the wrong type, worded as [`validate`] words it.
fn mismatch(spec: &ParamSpec, value: &ParamValue) -> ParamError {
    ParamError::invalid(
        spec.name,
        value,
        format!("expected {}, got {}", spec.ty.name(), value.type_name()),
    )
}

macro_rules! scalar_param {
    ($t:ty, $variant:ident) => {
        impl TypedParam for $t {
            fn from_param(spec: &ParamSpec, value: &ParamValue) -> Result<Self, ParamError> {
                match value {
                    ParamValue::$variant(x) => Ok(x.clone()),
                    _ => Err(mismatch(spec, value)),
                }
            }

            fn to_param(&self) -> ParamValue {
                ParamValue::$variant(self.clone())
            }
        }
    };
}

scalar_param!(f64, Double);
scalar_param!(i64, Integer);
scalar_param!(bool, Bool);
scalar_param!(String, String);
scalar_param!(Vec<f64>, DoubleArray);

macro_rules! vector_param {
    ($t:ident, $n:literal) => {
        impl TypedParam for $t<f64> {
            fn from_param(spec: &ParamSpec, value: &ParamValue) -> Result<Self, ParamError> {
                match value {
                    ParamValue::DoubleArray(v) if v.len() == $n => Ok($t::from_column_slice(v)),
                    ParamValue::DoubleArray(v) => Err(ParamError::invalid(
                        spec.name,
                        value,
                        format!("expected {} values, got {}", $n, v.len()),
                    )),
                    _ => Err(mismatch(spec, value)),
                }
            }

            fn to_param(&self) -> ParamValue {
                ParamValue::DoubleArray(self.as_slice().to_vec())
            }
        }
    };
}

vector_param!(Vector2, 2);
vector_param!(Vector3, 3);
vector_param!(Vector4, 4);

/// An enum whose parameter (or topic) spellings are written once, by `spelled_enum!`.
pub trait Spelling: Copy + Eq + Sized + 'static {
    /// Every value, in declaration order.
    const ALL: &'static [Self];
    /// Their spellings, in the same order; a parameter's `Rule::OneOf` is this list.
    const NAMES: &'static [&'static str];
    /// The spelling of `self`.
    fn as_str(self) -> &'static str;
    /// The value spelled `s`, if any.
    fn parse(s: &str) -> Option<Self>;
}

/// Reads the field `spec` declares from `set`, validated against `spec` (so the typed value keeps
/// its declaration's rule whatever set it came from). Used by `declare_params!`.
pub(crate) fn typed_field<T: TypedParam>(
    set: &ParamSet,
    spec: &ParamSpec,
) -> Result<T, ParamError> {
    let raw = set.try_get(spec.name).ok_or_else(|| ParamError::Unknown {
        name: spec.name.into(),
        hint: " (the parameter set was declared for another node)".into(),
    })?;
    T::from_param(spec, &validate(spec, raw)?)
}

/// Concatenates declaration tables in a constant: `N` must be their total length (checked when
/// the constant is evaluated, so a wrong `N` does not compile). Used by `declare_params!`.
pub const fn concat_specs<const N: usize>(parts: &[&[ParamSpec]]) -> [ParamSpec; N] {
    const FILLER: ParamSpec = ParamSpec {
        name: "",
        ty: ParamType::Bool,
        default: super::DefaultValue::Bool(false),
        rule: super::Rule::None,
        unit: "",
        runtime: false,
        doc: "",
    };
    let mut out = [FILLER; N];
    let (mut n, mut i) = (0, 0);
    while i < parts.len() {
        let mut j = 0;
        while j < parts[i].len() {
            out[n] = parts[i][j];
            n += 1;
            j += 1;
        }
        i += 1;
    }
    assert!(n == N, "concat_specs: N is not the total length");
    out
}

/// Defines an enum with one spelling per variant, written once:
/// ```ignore
/// spelled_enum! {
///     /// Clock modes.
///     #[derive(Debug, Clone, Copy, PartialEq, Eq)]
///     pub enum ClockMode {
///         /// Wall-clock deadlines.
///         Realtime = "realtime",
///         /// Lockstep with the controller.
///         Lockstep = "lockstep",
///     }
/// }
/// ```
/// It adds `ALL`, `NAMES`, `const fn as_str`, `parse`, [`Spelling`], [`TypedParam`] (a string
/// parameter) and `Display` (the spelling). The derives must include `Clone, Copy, PartialEq, Eq`.
macro_rules! spelled_enum {
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident {
            $( $(#[$vmeta:meta])* $variant:ident = $spelling:literal ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        $vis enum $name {
            $( $(#[$vmeta])* $variant ),+
        }

        impl $name {
            /// Every value, in declaration order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];
            /// The spellings, in the order of `ALL`.
            pub const NAMES: &'static [&'static str] = &[$($spelling),+];

            /// The spelling (parameter value, topic string).
            pub const fn as_str(self) -> &'static str {
                match self {
                    $($name::$variant => $spelling),+
                }
            }

            /// The value spelled `s`, if any.
            pub fn parse(s: &str) -> Option<Self> {
                match s {
                    $($spelling => Some($name::$variant),)+
                    _ => None,
                }
            }
        }

        impl $crate::params::Spelling for $name {
            const ALL: &'static [Self] = $name::ALL;
            const NAMES: &'static [&'static str] = $name::NAMES;
            fn as_str(self) -> &'static str {
                $name::as_str(self)
            }
            fn parse(s: &str) -> Option<Self> {
                $name::parse(s)
            }
        }

        impl $crate::params::TypedParam for $name {
            fn from_param(
                spec: &$crate::params::ParamSpec,
                value: &$crate::params::ParamValue,
            ) -> Result<Self, $crate::params::ParamError> {
                let $crate::params::ParamValue::String(s) = value else {
                    return Err($crate::params::ParamError::invalid(
                        spec.name,
                        value,
                        format!("expected {}, got {}", spec.ty.name(), value.type_name()),
                    ));
                };
                $name::parse(s).ok_or_else(|| {
                    $crate::params::ParamError::invalid(
                        spec.name,
                        value,
                        $crate::params::Rule::OneOf($name::NAMES).describe(),
                    )
                })
            }

            fn to_param(&self) -> $crate::params::ParamValue {
                $crate::params::ParamValue::String(self.as_str().into())
            }
        }

        impl ::std::fmt::Display for $name {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str(self.as_str())
            }
        }
    };
}
pub(crate) use spelled_enum;

/// One declaration per node: the spec table, the typed struct and its construction (see the
/// module documentation for the entry syntax).
macro_rules! declare_params {
    // The Rust type of a kind.
    (@rust f64) => { f64 };
    (@rust i64) => { i64 };
    (@rust bool) => { bool };
    (@rust string) => { ::std::string::String };
    (@rust vec2) => { $crate::nalgebra::Vector2<f64> };
    (@rust vec3) => { $crate::nalgebra::Vector3<f64> };
    (@rust vec4) => { $crate::nalgebra::Vector4<f64> };
    (@rust doubles) => { ::std::vec::Vec<f64> };
    (@rust choice $t:ty) => { $t };

    // The declared ROS type of a kind.
    (@ty f64) => { $crate::params::ParamType::Double };
    (@ty i64) => { $crate::params::ParamType::Integer };
    (@ty bool) => { $crate::params::ParamType::Bool };
    (@ty string) => { $crate::params::ParamType::String };
    (@ty vec2) => { $crate::params::ParamType::DoubleArray(Some(2)) };
    (@ty vec3) => { $crate::params::ParamType::DoubleArray(Some(3)) };
    (@ty vec4) => { $crate::params::ParamType::DoubleArray(Some(4)) };
    (@ty doubles) => { $crate::params::ParamType::DoubleArray(None) };
    (@ty choice $t:ty) => { $crate::params::ParamType::String };

    // The default of a kind, as a constant.
    (@default [f64] $d:expr) => { $crate::params::DefaultValue::Double($d) };
    (@default [i64] $d:expr) => { $crate::params::DefaultValue::Integer($d) };
    (@default [bool] $d:expr) => { $crate::params::DefaultValue::Bool($d) };
    (@default [string] $d:expr) => { $crate::params::DefaultValue::Str($d) };
    (@default [vec2] $d:expr) => { $crate::params::DefaultValue::Doubles({ const D: [f64; 2] = $d; &D }) };
    (@default [vec3] $d:expr) => { $crate::params::DefaultValue::Doubles({ const D: [f64; 3] = $d; &D }) };
    (@default [vec4] $d:expr) => { $crate::params::DefaultValue::Doubles({ const D: [f64; 4] = $d; &D }) };
    (@default [doubles] $d:expr) => { $crate::params::DefaultValue::Doubles(&$d) };
    (@default [choice $t:ty] $d:expr) => { $crate::params::DefaultValue::Str(<$t>::as_str($d)) };

    // The rule: a choice's is always its spelling list.
    (@rule [choice $t:ty] OneOf) => { $crate::params::Rule::OneOf(<$t>::NAMES) };
    (@rule [choice $t:ty] $($other:tt)*) => {
        compile_error!("the rule of a choice parameter is `OneOf` (its enum's spelling list)")
    };
    (@rule [$($kind:tt)*] $rule:ident $($args:tt)*) => { $crate::params::Rule::$rule $($args)* };

    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            $( ..$group:ident : $gty:ty ; )*
            $(
                $field:ident : $kind:ident $(<$cty:ty>)? = $pname:literal, $default:expr,
                $rule:ident $(($($rarg:expr),* $(,)?))?, $unit:literal, $access:ident, $doc:literal;
            )*
        }
    ) => {
        $(#[$meta])*
        // The descriptions cite references as "[5]": text, not links.
        #[allow(rustdoc::broken_intra_doc_links)]
        $vis struct $name {
            $(
                #[doc = concat!("The parameters of [`", stringify!($gty), "`].")]
                pub $group: $gty,
            )*
            $(
                #[doc = concat!("`", $pname, "`: ", $doc)]
                pub $field: $crate::params::declare_params!(@rust $kind $($cty)?),
            )*
        }

        #[allow(non_upper_case_globals)]
        impl $name {
            $(
                #[doc = concat!("The declaration of `", $pname, "`.")]
                pub const $field: $crate::params::ParamSpec = $crate::params::ParamSpec {
                    name: $pname,
                    ty: $crate::params::declare_params!(@ty $kind $($cty)?),
                    default: $crate::params::declare_params!(@default [$kind $($cty)?] $default),
                    rule: $crate::params::declare_params!(
                        @rule [$kind $($cty)?] $rule $(($($rarg),*))?
                    ),
                    unit: $unit,
                    runtime: $crate::params::Access::$access.is_runtime(),
                    doc: $doc,
                };
            )*

            /// Every declaration: the groups' first, then this struct's, in order.
            pub const SPECS: &'static [$crate::params::ParamSpec] = {
                const OWN: &[$crate::params::ParamSpec] = &[$($name::$field),*];
                const N: usize = 0 $(+ <$gty>::SPECS.len())* + OWN.len();
                const ALL: [$crate::params::ParamSpec; N] =
                    $crate::params::concat_specs::<N>(&[$(<$gty>::SPECS,)* OWN]);
                &ALL
            };

            /// The typed values of a parameter set that declares these parameters.
            pub fn from_params(
                set: &$crate::params::ParamSet,
            ) -> Result<Self, $crate::params::ParamError> {
                Ok(Self {
                    $( $group: <$gty>::from_params(set)?, )*
                    $( $field: $crate::params::typed_field(set, &$name::$field)?, )*
                })
            }
        }
    };
}
pub(crate) use declare_params;
