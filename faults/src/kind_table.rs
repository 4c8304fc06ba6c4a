//! `fault_kinds!`: the generator behind the kind table in [`crate::fault_kind`]. One entry
//! declares a kind once (its variant, name, group, parameters with type, unit, default,
//! help and range check, its cross-parameter and scenario checks, and an example SPEC), and
//! the macro writes everything that used to be a parallel match with an arm per kind:
//!
//! - the [`FaultKind`](crate::FaultKind) enum, its variant docs taken from the summary and
//!   its field docs from the help line and unit;
//! - `CATALOGUE`, the [`KindInfo`](crate::KindInfo) of every kind in table order, which
//!   [`crate::catalogue`] serves (with `known_kinds`, which the table's file defines);
//! - `FaultKind::info`, `FaultKind::params`, `FaultKind::from_params` (the one reader
//!   behind the TOML and SPEC forms), `FaultKind::check_params` and
//!   `FaultKind::check_scenario`.
//!
//! # Entry grammar
//!
//! ```text
//! Variant = "kebab-name", Group, windowed|instantaneous {
//!     summary: "one line for `bikeloop faults`",
//!     params: {                                       // left out for no parameters
//!         field: Type ["unit"] = required|"default", "help line", check function;
//!     },
//!     check_all: expression over the fields,          // optional, after the per-field checks
//!     scenario: |facts| expression over facts and the fields,   // optional
//!     example: "KIND@START..END:k=v",
//! }
//! ```
//!
//! The field's name is the parameter's key; its Rust type says how it is read and printed
//! ([`crate::params::ParamType`]); `["unit"]` is left out for words (unit `""`); a
//! `check` is `fn(&'static str, T) -> Result<(), Violation>` and is left out when any
//! value of the type is fine; `check_all` and `scenario` evaluate to
//! `Result<(), Violation>`. Only the generator lives here: which kinds exist, and their
//! rules, are the table's.

/// Writes the kind table's enum, catalogue and per-kind functions (see the module doc).
macro_rules! fault_kinds {
    (
        $(#[$meta:meta])*
        pub enum FaultKind {
            $(
                $variant:ident = $name:literal, $group:ident, $when:ident {
                    summary: $summary:literal,
                    $(params: {
                        $(
                            $field:ident: $ty:ty $([$unit:literal])? = $default:tt, $help:literal
                            $(, check $check:path)?;
                        )+
                    },)?
                    $(check_all: $check_all:expr,)?
                    $(scenario: |$facts:ident| $scenario:expr,)?
                    example: $example:literal $(,)?
                }
            ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        pub enum FaultKind {
            $(
                #[doc = concat!("`", $name, "`: ", $summary, ".")]
                $variant $({
                    $(
                        #[doc = concat!($help $(, " \\[", $unit, "\\]")?, ".")]
                        $field: $ty,
                    )+
                })?,
            )+
        }

        /// Every kind's catalogue entry, in table order (slip, sensor, bus, process).
        pub(crate) static CATALOGUE: &[$crate::kind_info::KindInfo] = &[
            $(
                $crate::kind_info::KindInfo {
                    name: $name,
                    group: $crate::kind_info::FaultGroup::$group,
                    instantaneous: $crate::kind_table::fault_kinds!(@instantaneous $when),
                    summary: $summary,
                    params: &[$($(
                        $crate::kind_info::ParamInfo {
                            name: stringify!($field),
                            unit: $crate::kind_table::fault_kinds!(@unit $($unit)?),
                            default: $crate::kind_table::fault_kinds!(@default $default),
                            help: $help,
                        },
                    )+)?],
                    example_spec: $example,
                },
            )+
        ];

        /// A kind's position in [`CATALOGUE`].
        #[repr(usize)]
        enum Slot {
            $($variant,)+
        }

        impl FaultKind {
            /// The kind's catalogue entry (name, group, parameters, defaults, example).
            pub fn info(&self) -> &'static $crate::kind_info::KindInfo {
                let slot = match self {
                    $(FaultKind::$variant { .. } => Slot::$variant,)+
                };
                &CATALOGUE[slot as usize]
            }

            /// The parameters with their values, in catalogue order.
            pub fn params(&self) -> Vec<(&'static str, $crate::params::ParamValue)> {
                match *self {
                    $(
                        FaultKind::$variant { $($($field),+)? } => vec![$($(
                            (stringify!($field), $crate::params::ParamType::value($field)),
                        )+)?],
                    )+
                }
            }

            /// The kind `info` with its parameters read from `params` (defaults filled
            /// in), parameter by parameter in catalogue order: the first missing or
            /// ill-typed one is the error.
            pub(crate) fn from_params(
                info: &'static $crate::kind_info::KindInfo,
                params: &$crate::params::Params,
            ) -> Result<Self, $crate::fault_error::FaultError> {
                match info.name {
                    $(
                        $name => Ok(FaultKind::$variant { $($(
                            $field: $crate::params::ParamType::read(params, stringify!($field))?,
                        )+)? }),
                    )+
                    // Only reachable with a `KindInfo` from outside the table.
                    other => Err($crate::fault_error::FaultError::UnknownKind {
                        kind: other.to_owned(),
                        known: known_kinds(),
                    }),
                }
            }

            /// Checks each parameter's range on its own (finite, probabilities, no-op
            /// values), in catalogue order, then the kind's cross-parameter check.
            pub(crate) fn check_params(&self) -> Result<(), $crate::param_checks::Violation> {
                match *self {
                    $(
                        #[allow(unused_variables)]
                        FaultKind::$variant { $($($field),+)? } => {
                            $($($( $check(stringify!($field), $field)?; )?)+)?
                            $crate::kind_table::fault_kinds!(@or_ok $({ $check_all })?)
                        }
                    )+
                }
            }

            /// The kind's checks against the scenario (landmark ids, sensors with noise,
            /// process mode); the window's are [`crate::FaultSchedule::validate`]'s.
            pub(crate) fn check_scenario(
                &self,
                facts: &$crate::scenario_facts::ScenarioFacts,
            ) -> Result<(), $crate::param_checks::Violation> {
                match *self {
                    $(
                        #[allow(unused_variables)]
                        FaultKind::$variant { $($($field),+)? } => {
                            $crate::kind_table::fault_kinds!(
                                @or_ok $({ let $facts = facts; $scenario })?
                            )
                        }
                    )+
                }
            }
        }
    };
    (@instantaneous windowed) => { false };
    (@instantaneous instantaneous) => { true };
    (@unit) => { "" };
    (@unit $unit:literal) => { $unit };
    (@default required) => { None };
    (@default $default:literal) => { Some($default) };
    (@or_ok) => { Ok(()) };
    (@or_ok $check:block) => { $check };
}

pub(crate) use fault_kinds;
