//! Definition machinery of the parameter tables: one entry per parameter holds its name, unit,
//! default, accepted range, description and owning component; everything else is derived.
//!
//! Two tables use it: the walking controller's (`walking_parameters`, crate `controller/parameters`)
//! and the simulator's (`icub_dynamics::parameters`); the FMU composes both. From an entry come:
//! - the struct defaults (`ENTRY.default`) and every validation ([`Real::check`] and the others,
//!   through [`Field`]s), with one error text, [`Invalid`], naming the parameter, range and unit;
//! - the parsing of a textual value ([`Parameter::parse`]: command lines, `--set NAME=VALUE`);
//! - the generated TOML ([`default_toml`]) and Markdown tables ([`markdown_table`]);
//! - the FMU's variables (start, min, max, unit, description) and enumerations.
//!
//! A table is written with [`parameter_table!`]: modules of entries, and the list of all of them.
//!
//! Bounds: [`Bound::Inclusive`] or [`Bound::Exclusive`]. FMI min/max are inclusive, so an
//! exclusive bound is declared as the nearest representable `f64` inside the range
//! ([`Range::declared_min`]: `> 1` is declared min = 1.0000000000000002), which is exactly the
//! smallest value validation accepts. Non-finite values are refused by every real range.

use std::fmt::Write as _;
use std::path::PathBuf;

/// Physical constants shared by the controller's model and controllers and the simulator.
pub mod physics {
    /// Standard gravity g [m/s²] (magnitude; the world's gravity is (0, 0, −g)).
    pub const GRAVITY: f64 = 9.81;
}

/// One end of a [`Range`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bound {
    /// No bound on this side.
    Unbounded,
    /// The value itself is accepted.
    Inclusive(f64),
    /// The value itself is refused.
    Exclusive(f64),
}

/// Accepted values of a real parameter: finite and within both bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    pub min: Bound,
    pub max: Bound,
}

/// `[min, max]`.
pub const fn closed(min: f64, max: f64) -> Range {
    Range {
        min: Bound::Inclusive(min),
        max: Bound::Inclusive(max),
    }
}

/// Nearest `f64` above `x` (finite `x`).
pub fn next_up(x: f64) -> f64 {
    if x == 0.0 {
        f64::from_bits(1)
    } else if x > 0.0 {
        f64::from_bits(x.to_bits() + 1)
    } else {
        f64::from_bits(x.to_bits() - 1)
    }
}

/// Nearest `f64` below `x` (finite `x`).
pub fn next_down(x: f64) -> f64 {
    -next_up(-x)
}

impl Range {
    /// Whether `v` is finite and within both bounds.
    pub fn contains(&self, v: f64) -> bool {
        let lo = match self.min {
            Bound::Unbounded => true,
            Bound::Inclusive(m) => v >= m,
            Bound::Exclusive(m) => v > m,
        };
        let hi = match self.max {
            Bound::Unbounded => true,
            Bound::Inclusive(m) => v <= m,
            Bound::Exclusive(m) => v < m,
        };
        v.is_finite() && lo && hi
    }

    /// The smallest accepted value, as FMI `min` (inclusive); None: unbounded.
    pub fn declared_min(&self) -> Option<f64> {
        match self.min {
            Bound::Unbounded => None,
            Bound::Inclusive(m) => Some(m),
            Bound::Exclusive(m) => Some(next_up(m)),
        }
    }

    /// The largest accepted value, as FMI `max` (inclusive); None: unbounded.
    pub fn declared_max(&self) -> Option<f64> {
        match self.max {
            Bound::Unbounded => None,
            Bound::Inclusive(m) => Some(m),
            Bound::Exclusive(m) => Some(next_down(m)),
        }
    }

    /// The upper bound's value (inclusive or not); None: unbounded. Usable in constants.
    pub const fn upper(&self) -> Option<f64> {
        match self.max {
            Bound::Unbounded => None,
            Bound::Inclusive(m) | Bound::Exclusive(m) => Some(m),
        }
    }

    /// The lower bound's value (inclusive or not); None: unbounded. Usable in constants.
    pub const fn lower(&self) -> Option<f64> {
        match self.min {
            Bound::Unbounded => None,
            Bound::Inclusive(m) | Bound::Exclusive(m) => Some(m),
        }
    }

    /// Whether a bound is exclusive.
    pub fn has_exclusive_bound(&self) -> bool {
        matches!(self.min, Bound::Exclusive(_)) || matches!(self.max, Bound::Exclusive(_))
    }
}

impl std::fmt::Display for Range {
    /// `[0, 0.16]`, `(1, 10]`, `>= 0`, `< 1`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.min, self.max) {
            (Bound::Unbounded, Bound::Unbounded) => write!(f, "any finite value"),
            (Bound::Inclusive(a), Bound::Unbounded) => write!(f, ">= {a}"),
            (Bound::Exclusive(a), Bound::Unbounded) => write!(f, "> {a}"),
            (Bound::Unbounded, Bound::Inclusive(b)) => write!(f, "<= {b}"),
            (Bound::Unbounded, Bound::Exclusive(b)) => write!(f, "< {b}"),
            (lo, hi) => {
                let (l, a) = match lo {
                    Bound::Inclusive(a) => ('[', a),
                    Bound::Exclusive(a) => ('(', a),
                    Bound::Unbounded => ('(', f64::NEG_INFINITY),
                };
                let (h, b) = match hi {
                    Bound::Inclusive(b) => (']', b),
                    Bound::Exclusive(b) => (')', b),
                    Bound::Unbounded => (')', f64::INFINITY),
                };
                write!(f, "{l}{a}, {b}{h}")
            }
        }
    }
}

/// A value refused by its table entry: the one error text of every door (TOML, command line,
/// FMU, orchestration), e.g. "gait.step_duration must be in [0.4, 10] s (got 0.1)".
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{parameter} must be {expected} (got {got})")]
pub struct Invalid {
    /// Dotted parameter name, e.g. `gait.step_duration`.
    pub parameter: &'static str,
    /// What is accepted, with the unit, e.g. `in [0.4, 10] s`.
    pub expected: String,
    /// The refused value, as text.
    pub got: String,
}

/// A real parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Real {
    pub name: &'static str,
    /// Unit, FMI style (`m`, `s`, `1/s2`, `1` for dimensionless).
    pub unit: &'static str,
    pub default: f64,
    pub range: Range,
    pub description: &'static str,
    /// The component that uses it (crate::module).
    pub owner: &'static str,
}

impl Real {
    /// What the range accepts, with the unit (`in [0.4, 10] s`, `>= 0 m`).
    pub fn expected(&self) -> String {
        let unit = match self.unit {
            "1" | "" => String::new(),
            u => format!(" {u}"),
        };
        match (self.range.min, self.range.max) {
            (Bound::Unbounded, _) | (_, Bound::Unbounded) => format!("{}{unit}", self.range),
            _ => format!("in {}{unit}", self.range),
        }
    }

    /// `Ok` when `v` is in the range; else the error names the parameter, range and unit.
    pub fn check(&self, v: f64) -> Result<(), Invalid> {
        if self.range.contains(v) {
            return Ok(());
        }
        Err(Invalid {
            parameter: self.name,
            expected: self.expected(),
            got: format!("{v}"),
        })
    }
}

/// An integer parameter, range `[min, max]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Integer {
    pub name: &'static str,
    pub default: i32,
    pub min: i32,
    pub max: i32,
    pub description: &'static str,
    pub owner: &'static str,
}

impl Integer {
    /// `Ok` when `v` is in `[min, max]`; else the error names the parameter.
    pub fn check(&self, v: i64) -> Result<(), Invalid> {
        if v >= i64::from(self.min) && v <= i64::from(self.max) {
            return Ok(());
        }
        Err(Invalid {
            parameter: self.name,
            expected: format!("in {}..={}", self.min, self.max),
            got: format!("{v}"),
        })
    }

    /// The default as an unsigned count (the table's defaults are never negative).
    pub const fn default_count(&self) -> u32 {
        self.default.unsigned_abs()
    }
}

/// A boolean parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Boolean {
    pub name: &'static str,
    pub default: bool,
    pub description: &'static str,
    pub owner: &'static str,
}

/// What a text parameter accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TextRule {
    /// Any text.
    Any,
    /// Not empty (nor only blanks).
    NonEmpty,
    /// Starts with one of these prefixes.
    Prefix(&'static [&'static str]),
}

/// A text parameter (`default` None: unset, e.g. the URDF path).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Text {
    pub name: &'static str,
    pub default: Option<&'static str>,
    pub rule: TextRule,
    pub description: &'static str,
    pub owner: &'static str,
}

impl Text {
    /// `Ok` when `v` satisfies the rule; else the error names the parameter.
    pub fn check(&self, v: &str) -> Result<(), Invalid> {
        let refuse = |expected: String| Invalid {
            parameter: self.name,
            expected,
            got: format!("'{v}'"),
        };
        match self.rule {
            TextRule::Any => Ok(()),
            TextRule::NonEmpty if v.trim().is_empty() => Err(refuse("non-empty text".to_owned())),
            TextRule::NonEmpty => Ok(()),
            TextRule::Prefix(p) if p.iter().any(|p| v.starts_with(p)) => Ok(()),
            TextRule::Prefix(p) => Err(refuse(format!("text starting with {}", p.join(" or ")))),
        }
    }
}

/// A choice among named items (TOML string, FMU enumeration of items 1, 2, ...).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Choice {
    pub name: &'static str,
    /// Name of the FMU enumeration type (`PathType`).
    pub type_name: &'static str,
    /// Index into `items`.
    pub default: usize,
    /// (item name, description).
    pub items: &'static [(&'static str, &'static str)],
    pub description: &'static str,
    pub owner: &'static str,
}

impl Choice {
    /// The index of item `s`; else the error names the parameter and the items.
    pub fn index_of(&self, s: &str) -> Result<usize, Invalid> {
        self.items
            .iter()
            .position(|i| i.0 == s)
            .ok_or_else(|| self.refuse(format!("'{s}'")))
    }

    /// The index of the FMU enumeration value `v` (items are 1, 2, ...); else the error names
    /// the parameter and the items.
    pub fn index_of_value(&self, v: i64) -> Result<usize, Invalid> {
        match usize::try_from(v) {
            Ok(i) if (1..=self.items.len()).contains(&i) => Ok(i - 1),
            _ => Err(self.refuse(format!("{v}"))),
        }
    }

    /// The FMU enumeration value of item `index` (1-based).
    pub const fn value(index: usize) -> i32 {
        index as i32 + 1
    }

    /// The default item's name.
    pub fn default_item(&self) -> &'static str {
        self.items.get(self.default).map_or("", |i| i.0)
    }

    fn refuse(&self, got: String) -> Invalid {
        let items: Vec<String> = self
            .items
            .iter()
            .enumerate()
            .map(|(i, it)| format!("{} ({})", it.0, Self::value(i)))
            .collect();
        Invalid {
            parameter: self.name,
            expected: format!("one of {}", items.join(", ")),
            got,
        }
    }
}

/// `Real` of `name`, `unit`, `default`, `range`, `description` (owner set by [`parameter_table!`]).
pub const fn real(
    name: &'static str,
    unit: &'static str,
    default: f64,
    range: Range,
    description: &'static str,
) -> Real {
    Real {
        name,
        unit,
        default,
        range,
        description,
        owner: "",
    }
}

/// `Integer` in `[min, max]` (owner set by [`parameter_table!`]).
pub const fn integer(
    name: &'static str,
    default: i32,
    min: i32,
    max: i32,
    description: &'static str,
) -> Integer {
    Integer {
        name,
        default,
        min,
        max,
        description,
        owner: "",
    }
}

/// `Boolean` (owner set by [`parameter_table!`]).
pub const fn boolean(name: &'static str, default: bool, description: &'static str) -> Boolean {
    Boolean {
        name,
        default,
        description,
        owner: "",
    }
}

/// `Text` (owner set by [`parameter_table!`]).
pub const fn text(
    name: &'static str,
    default: Option<&'static str>,
    rule: TextRule,
    description: &'static str,
) -> Text {
    Text {
        name,
        default,
        rule,
        description,
        owner: "",
    }
}

/// `Choice` (owner set by [`parameter_table!`]).
pub const fn choice(
    name: &'static str,
    type_name: &'static str,
    default: usize,
    items: &'static [(&'static str, &'static str)],
    description: &'static str,
) -> Choice {
    Choice {
        name,
        type_name,
        default,
        items,
        description,
        owner: "",
    }
}

/// One entry of a table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Parameter {
    Real(&'static Real),
    Integer(&'static Integer),
    Boolean(&'static Boolean),
    Text(&'static Text),
    Choice(&'static Choice),
}

/// A typed parameter value.
#[derive(Debug, Clone, PartialEq)]
pub enum ParameterValue {
    Real(f64),
    Integer(i64),
    Boolean(bool),
    /// Text, a path, or the item name of a choice (`gait.path = "circle"`).
    Text(String),
}

impl Parameter {
    pub fn name(&self) -> &'static str {
        match self {
            Parameter::Real(p) => p.name,
            Parameter::Integer(p) => p.name,
            Parameter::Boolean(p) => p.name,
            Parameter::Text(p) => p.name,
            Parameter::Choice(p) => p.name,
        }
    }

    pub fn description(&self) -> &'static str {
        match self {
            Parameter::Real(p) => p.description,
            Parameter::Integer(p) => p.description,
            Parameter::Boolean(p) => p.description,
            Parameter::Text(p) => p.description,
            Parameter::Choice(p) => p.description,
        }
    }

    /// The component that uses it.
    pub fn owner(&self) -> &'static str {
        match self {
            Parameter::Real(p) => p.owner,
            Parameter::Integer(p) => p.owner,
            Parameter::Boolean(p) => p.owner,
            Parameter::Text(p) => p.owner,
            Parameter::Choice(p) => p.owner,
        }
    }

    /// Unit (`""` for non-real parameters).
    pub fn unit(&self) -> &'static str {
        match self {
            Parameter::Real(p) => p.unit,
            _ => "",
        }
    }

    /// The default (None: unset).
    pub fn default_value(&self) -> Option<ParameterValue> {
        Some(match self {
            Parameter::Real(p) => ParameterValue::Real(p.default),
            Parameter::Integer(p) => ParameterValue::Integer(p.default.into()),
            Parameter::Boolean(p) => ParameterValue::Boolean(p.default),
            Parameter::Text(p) => ParameterValue::Text(p.default?.to_owned()),
            Parameter::Choice(p) => ParameterValue::Text(p.items.get(p.default)?.0.to_owned()),
        })
    }

    /// The default as a TOML value (None: unset).
    pub fn default_toml(&self) -> Option<String> {
        Some(match self {
            Parameter::Real(p) => format!("{:?}", p.default),
            Parameter::Integer(p) => format!("{}", p.default),
            Parameter::Boolean(p) => format!("{}", p.default),
            Parameter::Text(p) => format!("\"{}\"", p.default?),
            Parameter::Choice(p) => format!("\"{}\"", p.items.get(p.default)?.0),
        })
    }

    /// The accepted values, as text (`[0, 0.16]`, `1..=1000`, `straight, circle`).
    pub fn range_text(&self) -> String {
        match self {
            Parameter::Real(p) => format!("{}", p.range),
            Parameter::Integer(p) => format!("{}..={}", p.min, p.max),
            Parameter::Boolean(_) => "true, false".to_owned(),
            Parameter::Text(p) => match p.rule {
                TextRule::Any => "any".to_owned(),
                TextRule::NonEmpty => "non-empty".to_owned(),
                TextRule::Prefix(v) => format!("{}…", v.join("…, ")),
            },
            Parameter::Choice(p) => p.items.iter().map(|i| i.0).collect::<Vec<_>>().join(", "),
        }
    }

    /// Checks a typed value against the entry (a choice takes its item name).
    pub fn check(&self, v: &ParameterValue) -> Result<(), Invalid> {
        let mistyped = |what: &str| Invalid {
            parameter: self.name(),
            expected: what.to_owned(),
            got: format!("{v:?}"),
        };
        match (self, v) {
            (Parameter::Real(p), ParameterValue::Real(x)) => p.check(*x),
            (Parameter::Real(p), ParameterValue::Integer(i)) => p.check(*i as f64),
            (Parameter::Integer(p), ParameterValue::Integer(i)) => p.check(*i),
            (Parameter::Boolean(_), ParameterValue::Boolean(_)) => Ok(()),
            (Parameter::Text(p), ParameterValue::Text(s)) => p.check(s),
            (Parameter::Choice(p), ParameterValue::Text(s)) => p.index_of(s).map(|_| ()),
            (Parameter::Real(_), _) => Err(mistyped("a number")),
            (Parameter::Integer(_), _) => Err(mistyped("an integer")),
            (Parameter::Boolean(_), _) => Err(mistyped("true or false")),
            (Parameter::Text(_) | Parameter::Choice(_), _) => Err(mistyped("text")),
        }
    }

    /// Parses `s` as a value of this entry and checks it: the command lines' `NAME=VALUE`.
    pub fn parse(&self, s: &str) -> Result<ParameterValue, Invalid> {
        let unreadable = |what: &str| Invalid {
            parameter: self.name(),
            expected: what.to_owned(),
            got: format!("'{s}'"),
        };
        let v = match self {
            Parameter::Real(_) => {
                ParameterValue::Real(s.trim().parse().map_err(|_| unreadable("a number"))?)
            }
            Parameter::Integer(_) => {
                ParameterValue::Integer(s.trim().parse().map_err(|_| unreadable("an integer"))?)
            }
            Parameter::Boolean(_) => match s.trim() {
                "true" => ParameterValue::Boolean(true),
                "false" => ParameterValue::Boolean(false),
                _ => return Err(unreadable("true or false")),
            },
            Parameter::Text(_) | Parameter::Choice(_) => ParameterValue::Text(s.to_owned()),
        };
        self.check(&v)?;
        Ok(v)
    }
}

/// The entry called `name` in `table`.
pub fn find_in(table: &[Parameter], name: &str) -> Option<Parameter> {
    table.iter().copied().find(|p| p.name() == name)
}

/// A configuration enum whose values are the items of a table [`Choice`], in its order.
pub trait ChoiceValue: Copy + PartialEq + Sized + 'static {
    /// Every value, in the order of the table entry's items.
    const ALL: &'static [Self];
    /// The table entry.
    const ENTRY: &'static Choice;

    /// The item name (e.g. `straight`).
    fn name(self) -> &'static str {
        let i = Self::ALL
            .iter()
            .position(|v| *v == self)
            .unwrap_or_default();
        Self::ENTRY.items.get(i).map_or("", |item| item.0)
    }

    /// The value of the item named `s`.
    fn from_name(s: &str) -> Option<Self> {
        let i = Self::ENTRY.items.iter().position(|item| item.0 == s)?;
        Self::ALL.get(i).copied()
    }

    /// The table default.
    fn table_default() -> Self {
        Self::ALL[Self::ENTRY.default.min(Self::ALL.len() - 1)]
    }
}

/// A choice field seen through its item names ([`Field::Choice`]).
pub trait ChoiceField {
    /// The current item name.
    fn item(&self) -> &'static str;
    /// Sets the value to item `s`; false when `s` is not an item.
    fn set_item(&mut self, s: &str) -> bool;
}

impl<T: ChoiceValue> ChoiceField for T {
    fn item(&self) -> &'static str {
        self.name()
    }
    fn set_item(&mut self, s: &str) -> bool {
        T::from_name(s).map(|v| *self = v).is_some()
    }
}

/// A struct field bound to its table entry: what validation, assignment by name and the drift
/// tests go through.
pub enum Field<'a> {
    Real(&'a mut f64, &'static Real),
    Count(&'a mut u32, &'static Integer),
    Size(&'a mut usize, &'static Integer),
    Boolean(&'a mut bool, &'static Boolean),
    Text(&'a mut String, &'static Text),
    Path(&'a mut Option<PathBuf>, &'static Text),
    Choice(&'a mut dyn ChoiceField, &'static Choice),
}

impl Field<'_> {
    /// The table entry.
    pub fn entry(&self) -> Parameter {
        match self {
            Field::Real(_, p) => Parameter::Real(p),
            Field::Count(_, p) | Field::Size(_, p) => Parameter::Integer(p),
            Field::Boolean(_, p) => Parameter::Boolean(p),
            Field::Text(_, p) | Field::Path(_, p) => Parameter::Text(p),
            Field::Choice(_, p) => Parameter::Choice(p),
        }
    }

    /// Name of the table entry.
    pub fn name(&self) -> &'static str {
        self.entry().name()
    }

    /// Checks the field's value against its table entry.
    pub fn check(&self) -> Result<(), Invalid> {
        match self {
            Field::Real(v, p) => p.check(**v),
            Field::Count(v, p) => p.check(i64::from(**v)),
            Field::Size(v, p) => p.check(i64::try_from(**v).unwrap_or(i64::MAX)),
            Field::Text(v, p) => p.check(v),
            Field::Boolean(..) | Field::Path(..) | Field::Choice(..) => Ok(()),
        }
    }

    /// The field's value.
    pub fn value(&self) -> Option<ParameterValue> {
        Some(match self {
            Field::Real(v, _) => ParameterValue::Real(**v),
            Field::Count(v, _) => ParameterValue::Integer(i64::from(**v)),
            Field::Size(v, _) => ParameterValue::Integer(i64::try_from(**v).unwrap_or(i64::MAX)),
            Field::Boolean(v, _) => ParameterValue::Boolean(**v),
            Field::Text(v, _) => ParameterValue::Text((*v).clone()),
            Field::Path(v, _) => ParameterValue::Text(v.as_ref()?.display().to_string()),
            Field::Choice(v, _) => ParameterValue::Text(v.item().to_owned()),
        })
    }

    /// Assigns `value` (type checked; the range is checked by [`Field::check`]). Err: the
    /// reason (a value of another type, a negative count, not an item).
    pub fn assign(self, value: ParameterValue) -> Result<(), String> {
        use ParameterValue as V;
        match (self, value) {
            (Field::Real(f, _), V::Real(x)) => *f = x,
            (Field::Real(f, _), V::Integer(i)) => *f = i as f64,
            (Field::Count(f, _), V::Integer(i)) => {
                *f = u32::try_from(i).map_err(|_| format!("{i} is not a count"))?;
            }
            (Field::Size(f, _), V::Integer(i)) => {
                *f = usize::try_from(i).map_err(|_| format!("{i} is not a count"))?;
            }
            (Field::Boolean(f, _), V::Boolean(b)) => *f = b,
            (Field::Text(f, _), V::Text(s)) => *f = s,
            (Field::Path(f, _), V::Text(s)) => *f = (!s.is_empty()).then(|| PathBuf::from(s)),
            (Field::Choice(f, p), V::Text(s)) => {
                if !f.set_item(&s) {
                    return Err(p
                        .index_of(&s)
                        .err()
                        .map_or_else(String::new, |e| e.to_string()));
                }
            }
            (field, v) => {
                return Err(format!(
                    "a value of type {} cannot take {v:?}",
                    match field {
                        Field::Real(..) => "real",
                        Field::Count(..) | Field::Size(..) => "integer",
                        Field::Boolean(..) => "boolean",
                        Field::Text(..) | Field::Path(..) => "text",
                        Field::Choice(..) => "choice (item name)",
                    }
                ))
            }
        }
        Ok(())
    }
}

/// Checks every field against its entry; the error names the first bad parameter.
pub fn check_fields<'a>(fields: impl IntoIterator<Item = Field<'a>>) -> Result<(), Invalid> {
    fields.into_iter().try_for_each(|f| f.check())
}

/// A table: modules of entries (each `[owner] NAME: Kind = constructor;`, the owner being the
/// component that uses it) and the static list of all of them in order.
///
/// ```
/// parameter_table::parameter_table! {
///     /// Every parameter.
///     pub static PARAMETERS;
///     /// `[gait]`.
///     mod gait {
///         ["planner"] STEP_DURATION: Real = real("gait.step_duration", "s", 0.8,
///             closed(0.4, 10.0), "Duration of one step");
///     }
/// }
/// # use parameter_table::*;
/// assert_eq!(gait::STEP_DURATION.owner, "planner");
/// assert_eq!(PARAMETERS.len(), 1);
/// ```
#[macro_export]
macro_rules! parameter_table {
    (
        $(#[$listdoc:meta])*
        $vis:vis static $list:ident;
        $(
            $(#[$mdoc:meta])*
            mod $m:ident {
                $(
                    $(#[$doc:meta])*
                    [$owner:literal] $konst:ident : $kind:ident = $init:expr;
                )*
            }
        )*
    ) => {
        $(
            $(#[$mdoc])*
            pub mod $m {
                #[allow(unused_imports)]
                use super::*;
                #[allow(unused_imports)]
                use $crate::*;
                $(
                    $(#[$doc])*
                    pub const $konst: $crate::$kind = $crate::$kind { owner: $owner, ..$init };
                )*
            }
        )*
        $(#[$listdoc])*
        $vis static $list: &[$crate::Parameter] = &[
            $( $( $crate::Parameter::$kind(&$m::$konst), )* )*
        ];
    };
}

/// A TOML file of every entry of `table` at its default, with unit, range and description as
/// comments, after the `header` lines.
pub fn default_toml(table: &[Parameter], header: &str) -> String {
    let mut s = String::from(header);
    let mut section = "";
    for p in table {
        let (sec, key) = p.name().rsplit_once('.').unwrap_or(("", p.name()));
        if sec != section {
            let _ = write!(s, "\n[{sec}]\n");
            section = sec;
        }
        let unit = match p.unit() {
            "" | "1" => "-".to_owned(),
            u => u.to_owned(),
        };
        let comment = format!("[{unit}] {}; {}", p.range_text(), p.description());
        match p.default_toml() {
            Some(v) => {
                let kv = format!("{key} = {v}");
                let _ = writeln!(s, "{kv:<40} # {comment}");
            }
            None => {
                let _ = writeln!(s, "# {key} = ...  {comment}");
            }
        }
    }
    s
}

/// A Markdown table (name | unit | default | range | owner | description) of the entries of
/// `table` that satisfy `select`.
pub fn markdown_table(table: &[Parameter], select: &dyn Fn(&Parameter) -> bool) -> String {
    let mut s = String::from(
        "| name | unit | default | range | owner | description |\n|---|---|---|---|---|---|\n",
    );
    for p in table.iter().filter(|p| select(p)) {
        let default = p.default_toml().unwrap_or_else(|| "unset".to_owned());
        let unit = match p.unit() {
            "" | "1" => "–",
            u => u,
        };
        let _ = writeln!(
            s,
            "| `{}` | {unit} | {} | {} | `{}` | {} |",
            p.name(),
            default.trim_matches('"'),
            p.range_text().replace('|', "\\|"),
            p.owner(),
            p.description().replace('|', "\\|")
        );
    }
    s
}

/// Begin/end markers of a generated table in a README; `BEGIN` is followed by a tag.
pub const README_BEGIN: &str = "<!-- parameter table (generated from controller/parameters): ";
pub const README_END: &str = "<!-- end of parameter table -->";

/// Replaces the generated tables of `readme` (between [`README_BEGIN`]`TAG -->` and
/// [`README_END`]) with `table(TAG)`. Err: a marker without its end.
pub fn fill_readme(readme: &str, table: &dyn Fn(&str) -> String) -> Result<String, String> {
    let mut out = String::new();
    let mut rest = readme;
    while let Some(i) = rest.find(README_BEGIN) {
        let after = &rest[i + README_BEGIN.len()..];
        let tag_end = after
            .find("-->")
            .ok_or("a parameter-table marker has no closing -->")?;
        let tag = after[..tag_end].trim();
        let body = &after[tag_end + 3..];
        let end = body
            .find(README_END)
            .ok_or_else(|| format!("parameter table `{tag}` has no end marker"))?;
        out.push_str(&rest[..i + README_BEGIN.len() + tag_end + 3]);
        out.push('\n');
        out.push_str(&table(tag));
        rest = &body[end..];
    }
    out.push_str(rest);
    Ok(out)
}

/// Drift checks for the tests of the crates whose structs hold table parameters. They panic
/// with the parameter's name on the first difference.
pub mod testing {
    use super::*;

    /// Values at the ends of an entry's range and just outside: (accepted, refused) pairs.
    /// Empty for booleans, texts and choices.
    pub fn bound_cases(p: &Parameter) -> Vec<(ParameterValue, ParameterValue)> {
        use ParameterValue as V;
        match p {
            Parameter::Real(r) => {
                let (lo, hi) = (r.range.declared_min(), r.range.declared_max());
                let mut v = Vec::new();
                if let Some(lo) = lo {
                    v.push((V::Real(lo), V::Real(next_down(lo))));
                }
                if let Some(hi) = hi {
                    v.push((V::Real(hi), V::Real(next_up(hi))));
                }
                v.push((V::Real(r.default), V::Real(f64::NAN)));
                v
            }
            Parameter::Integer(i) => vec![
                (V::Integer(i.min.into()), V::Integer(i64::from(i.min) - 1)),
                (V::Integer(i.max.into()), V::Integer(i64::from(i.max) + 1)),
            ],
            _ => Vec::new(),
        }
    }

    /// Every field of `value` (listed by `fields`) holds its entry's default.
    pub fn assert_defaults<T>(mut value: T, fields: impl Fn(&mut T) -> Vec<Field<'_>>) {
        for f in fields(&mut value) {
            let entry = f.entry();
            let same = match (&f, entry.default_value()) {
                (Field::Path(v, _), None) => v.is_none(),
                (_, expected) => f.value() == expected,
            };
            assert!(
                same,
                "{}: the default {:?} differs from the table's {:?}",
                entry.name(),
                f.value(),
                entry.default_value()
            );
        }
    }

    /// `validate` accepts every field at its entry's range ends (the others at their defaults)
    /// and refuses it just outside, naming the entry. Returns the number of cases.
    pub fn assert_validation_is_the_table<T: Clone, E: std::fmt::Display>(
        base: &T,
        fields: impl Fn(&mut T) -> Vec<Field<'_>>,
        validate: impl Fn(&T) -> Result<(), E>,
    ) -> usize {
        let mut scratch = base.clone();
        let entries: Vec<Parameter> = fields(&mut scratch).iter().map(|f| f.entry()).collect();
        let mut n = 0;
        for (k, entry) in entries.iter().enumerate() {
            for (ok, bad) in bound_cases(entry) {
                // None: the field's type cannot hold the value (a negative count).
                let with = |v: &ParameterValue| {
                    let mut t = base.clone();
                    let field = fields(&mut t).into_iter().nth(k)?;
                    field.assign(v.clone()).ok()?;
                    Some(t)
                };
                match with(&ok).map(|t| validate(&t)) {
                    Some(Ok(())) => {}
                    Some(Err(e)) => panic!("{} = {ok:?} refused: {e}", entry.name()),
                    None => panic!("{} = {ok:?} cannot be assigned", entry.name()),
                }
                match with(&bad).map(|t| validate(&t)) {
                    None => {}
                    Some(Ok(())) => panic!("{} = {bad:?} accepted", entry.name()),
                    Some(Err(e)) => assert!(
                        e.to_string().contains(entry.name()),
                        "{} = {bad:?}: the error does not name it: {e}",
                        entry.name()
                    ),
                }
                n += 1;
            }
        }
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    parameter_table! {
        static TABLE;
        mod t {
            ["a"] GAIN: Real = real("t.gain", "1", 4.0,
                Range { min: Bound::Exclusive(1.0), max: Bound::Inclusive(10.0) }, "gain; 1 exclusive");
            ["b"] LEN: Real = real("t.len", "m", 0.1, closed(0.0, 0.16), "length");
            ["b"] N: Integer = integer("t.n", 5, 1, 10, "count");
            ["c"] PATH: Choice = choice("t.path", "PathType", 0, &[("straight", "s"), ("circle", "c")], "path");
        }
    }

    #[test]
    fn owners_and_the_list_come_from_the_macro() {
        assert_eq!(TABLE.len(), 4);
        assert_eq!(t::GAIN.owner, "a");
        assert_eq!(find_in(TABLE, "t.n").map(|p| p.owner()), Some("b"));
    }

    #[test]
    fn errors_name_parameter_range_and_unit() {
        assert_eq!(
            t::LEN.check(0.2).unwrap_err().to_string(),
            "t.len must be in [0, 0.16] m (got 0.2)"
        );
        assert_eq!(t::GAIN.range.declared_min(), Some(1.0000000000000002));
        assert!(t::GAIN
            .check(1.0)
            .unwrap_err()
            .to_string()
            .starts_with("t.gain must be in (1, 10]"));
        assert!(t::LEN.check(f64::NAN).is_err());
        let e = Parameter::Choice(&t::PATH).parse("zigzag").unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.path must be one of straight (1), circle (2) (got 'zigzag')"
        );
        assert_eq!(t::PATH.index_of_value(2), Ok(1));
        assert!(t::PATH.index_of_value(3).is_err());
        assert_eq!(
            Parameter::Real(&t::LEN).parse("x").unwrap_err().to_string(),
            "t.len must be a number (got 'x')"
        );
        assert_eq!(
            Parameter::Integer(&t::N)
                .parse("11")
                .unwrap_err()
                .to_string(),
            "t.n must be in 1..=10 (got 11)"
        );
    }

    #[test]
    fn bound_cases_are_the_extreme_accepted_values() {
        for p in TABLE {
            for (ok, bad) in testing::bound_cases(p) {
                assert!(p.check(&ok).is_ok(), "{} {ok:?}", p.name());
                assert!(p.check(&bad).is_err(), "{} {bad:?}", p.name());
            }
        }
    }

    #[derive(Clone)]
    struct S {
        len: f64,
        n: u32,
    }

    fn fields(s: &mut S) -> Vec<Field<'_>> {
        vec![
            Field::Real(&mut s.len, &t::LEN),
            Field::Count(&mut s.n, &t::N),
        ]
    }

    #[test]
    fn drift_checks_find_a_restated_range() {
        let s = S { len: 0.1, n: 5 };
        testing::assert_defaults(s.clone(), fields);
        let by_table = |s: &S| check_fields(fields(&mut s.clone()));
        assert_eq!(
            testing::assert_validation_is_the_table(&s, fields, by_table),
            5
        );
        let restated = |s: &S| {
            if (0.0..=0.2).contains(&s.len) {
                Ok(())
            } else {
                Err("len out of range".to_owned())
            }
        };
        let drifted = std::panic::catch_unwind(|| {
            testing::assert_validation_is_the_table(&s, fields, restated)
        });
        assert!(drifted.is_err());
    }

    #[test]
    fn readme_tables_are_replaced() {
        let doc = format!("a\n{README_BEGIN}x -->\nold\n{README_END}\nb\n");
        let new = fill_readme(&doc, &|tag| format!("T({tag})\n")).unwrap();
        assert_eq!(
            new,
            format!("a\n{README_BEGIN}x -->\nT(x)\n{README_END}\nb\n")
        );
        assert!(fill_readme(&format!("{README_BEGIN}x -->\n"), &|_| String::new()).is_err());
    }
}
