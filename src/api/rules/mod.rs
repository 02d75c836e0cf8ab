//! The rules of the request fields, stated once: each numeric field's range, unit and default,
//! and each list's length. Validation checks values against them ([`Rule::check`],
//! [`Count::check`]); the service stamps the OpenAPI document with them
//! (`crate::service::stamp`),
//! from the running configuration where a bound is a configurable limit, so that the document
//! `/openapi.json` serves says what this service accepts; the committed `openapi/openapi.json`
//! is the same stamped with the default limits. Defaults are the model's own `Default`s.
//!
//! A rule that spans fields is stated in the schema where JSON Schema can say it
//! (`crate::service::stamp`'s `cross_field`: a coefficient exactly with class `custom`, a rise time exactly with a rising
//! gust, bisection only on a smooth road, a gust reading within 80 m/s in its unit); the
//! request is shaped so that no other is needed (a grid is a bottom, a step and a count, or a
//! bottom and a span). What remains is the cost budget, one documented refusal.
//!
//! This file holds what a rule is ([`Rule`], [`Count`]); `model_fields` states the rule of
//! every model block's field, `fields` every other's and the lists of them all.

use super::FieldError;
use super::limits::Limits;
use crate::model::accident::{Criteria, SpeedGrid};
use crate::model::aero::Aero;
use crate::model::crossing::Sampling;
use crate::model::integrator::WilsonSettings;
use crate::model::risk::GustGrid;
use crate::model::road::RoadSpec;
use crate::model::simulate::DEFAULT_RUN_IN_M;

/// An upper bound: a number, or a configurable limit.
#[derive(Debug, Clone, Copy)]
pub enum Max {
    Fixed(f64),
    Limit(fn(&Limits) -> f64),
}

impl Max {
    /// The bound under `limits`.
    pub fn value(self, limits: &Limits) -> f64 {
        match self {
            Max::Fixed(v) => v,
            Max::Limit(f) => f(limits),
        }
    }
}

/// A numeric field's rule.
#[derive(Debug, Clone, Copy)]
pub struct Rule {
    /// The field as errors name it (dotted from the request's root).
    pub field: &'static str,
    /// Where the document states it: (schema, property), or (schema, "") for a schema of its own.
    pub at: &'static [(&'static str, &'static str)],
    pub min: f64,
    /// Whether `min` itself is refused.
    pub min_exclusive: bool,
    pub max: Max,
    pub unit: &'static str,
    /// A count: whole numbers only.
    pub integer: bool,
    /// The default when the field is left out (the model's own), if it has one.
    pub default: Option<fn() -> f64>,
}

impl Rule {
    /// The allowed range as errors state it, e.g. `(0, 10] s`.
    pub fn allowed(&self, limits: &Limits) -> String {
        self.allowed_up_to(self.max.value(limits))
    }

    fn allowed_up_to(&self, max: f64) -> String {
        let open = if self.min_exclusive { "(" } else { "[" };
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        format!("{open}{}, {max}]{unit}", self.min)
    }

    /// `value` if it is finite and within the rule, else the error naming `self.field`.
    pub fn check(&self, value: f64, limits: &Limits) -> Result<f64, FieldError> {
        self.check_as(self.field, value, limits)
    }

    /// As [`Rule::check`], naming `field` (an item of a list, or the field under another name).
    pub fn check_as(&self, field: &str, value: f64, limits: &Limits) -> Result<f64, FieldError> {
        self.check_up_to(field, value, self.max.value(limits))
    }

    fn check_up_to(&self, field: &str, value: f64, max: f64) -> Result<f64, FieldError> {
        let above = if self.min_exclusive {
            value > self.min
        } else {
            value >= self.min
        };
        if value.is_finite() && above && value <= max {
            Ok(value)
        } else {
            Err(FieldError::range(field, value, self.allowed_up_to(max)))
        }
    }

    /// The upper bound in force.
    pub fn max_value(&self, limits: &Limits) -> f64 {
        self.max.value(limits)
    }

    /// The value given, or the default, checked.
    /// A field without a default must be given.
    pub fn resolve(&self, value: Option<f64>, limits: &Limits) -> Result<f64, FieldError> {
        self.resolve_as(self.field, value, limits)
    }

    /// As [`Rule::resolve`], naming `field` (the field under another block's name).
    pub fn resolve_as(&self, field: &str, value: Option<f64>, limits: &Limits) -> Result<f64, FieldError> {
        self.resolve_up_to(field, value, self.max.value(limits))
    }

    fn resolve_up_to(&self, field: &str, value: Option<f64>, max: f64) -> Result<f64, FieldError> {
        match value.or_else(|| self.default.map(|d| d())) {
            Some(v) => self.check_up_to(field, v, max),
            None => Err(FieldError::new(field, "is required", Some(self.allowed_up_to(max)))),
        }
    }

    /// A count given, or the default, checked.
    pub fn resolve_count(&self, value: Option<usize>, limits: &Limits) -> Result<usize, FieldError> {
        self.resolve(value.map(|v| v as f64), limits).map(|v| v as usize)
    }

    /// Whether no configuration changes the rule's bounds: such a rule is checked without the
    /// limits ([`Rule::check_fixed`]). Callers state it at compile time
    /// (`const _: () = assert!(RULE.is_fixed());`), so a rule that becomes configurable fails
    /// to build where it is checked without them.
    pub const fn is_fixed(&self) -> bool {
        matches!(self.max, Max::Fixed(_))
    }

    /// The upper bound of a rule no configuration changes ([`Rule::is_fixed`]).
    pub fn max_fixed(&self) -> f64 {
        match self.max {
            Max::Fixed(v) => v,
            // Ruled out at compile time where a fixed check is made (`is_fixed`).
            Max::Limit(_) => f64::NAN,
        }
    }

    /// As [`Rule::check_as`] for a rule no configuration changes ([`Rule::is_fixed`]).
    pub fn check_fixed(&self, field: &str, value: f64) -> Result<f64, FieldError> {
        self.check_up_to(field, value, self.max_fixed())
    }

    /// As [`Rule::resolve_as`] for a rule no configuration changes ([`Rule::is_fixed`]).
    pub fn resolve_fixed(&self, field: &str, value: Option<f64>) -> Result<f64, FieldError> {
        self.resolve_up_to(field, value, self.max_fixed())
    }

    /// As [`Rule::allowed`] for a rule no configuration changes ([`Rule::is_fixed`]).
    pub fn allowed_fixed(&self) -> String {
        self.allowed_up_to(self.max_fixed())
    }
}

/// A list's length rule.
#[derive(Debug, Clone, Copy)]
pub struct Count {
    pub field: &'static str,
    pub at: &'static [(&'static str, &'static str)],
    pub min: usize,
    /// `None`: no bound of its own (a product of lists is bounded by the cost budget).
    pub max: Option<Max>,
}

impl Count {
    /// `n` if within the rule, else the error naming the list.
    pub fn check(&self, n: usize, limits: &Limits) -> Result<usize, FieldError> {
        self.check_as(self.field, n, limits)
    }

    /// As [`Count::check`], naming `field` (the list under another name).
    pub fn check_as(&self, field: &str, n: usize, limits: &Limits) -> Result<usize, FieldError> {
        let max = self.max.map(|m| m.value(limits));
        if n >= self.min && max.is_none_or(|m| n as f64 <= m) {
            return Ok(n);
        }
        let allowed = match max {
            Some(m) => format!("{} to {m} items", self.min),
            None => format!("at least {} item", self.min),
        };
        Err(FieldError::range(field, n as f64, allowed))
    }
}

const fn fixed(v: f64) -> Max {
    Max::Fixed(v)
}

mod fields;
mod model_fields;

pub use fields::*;
pub use model_fields::*;

#[cfg(test)]
mod tests {
    use super::*;

    /// The `field` of every `pub const NAME: {kind} = {kind} {` in the source of `fields.rs`
    /// and `model_fields.rs`.
    fn defined_fields(kind: &str) -> Vec<String> {
        let source = [include_str!("fields.rs"), include_str!("model_fields.rs")].concat();
        let opening = format!(": {kind} = {kind} {{");
        source
            .split("pub const ")
            .filter(|definition| definition.lines().next().is_some_and(|l| l.ends_with(&opening)))
            .map(|definition| {
                let field = definition
                    .lines()
                    .find_map(|l| l.trim().strip_prefix("field: \""))
                    .unwrap();
                field[..field.find('"').unwrap()].to_string()
            })
            .collect()
    }

    fn sorted(mut v: Vec<&str>) -> Vec<&str> {
        v.sort_unstable();
        v
    }

    #[test]
    fn every_rule_is_in_the_list() {
        // A rule defined and left out of `RULES` or `COUNTS` would be checked but not documented.
        let rules = defined_fields("Rule");
        let counts = defined_fields("Count");
        // The source was read: every block has its rules.
        assert!(
            rules.len() > 40 && counts.len() > 5,
            "{} rules, {} counts",
            rules.len(),
            counts.len()
        );
        // As sorted lists: a rule missing or listed twice shows (the list's order is the
        // document's, not the files').
        let listed = sorted(RULES.iter().map(|r| r.field).collect());
        assert_eq!(listed, sorted(rules.iter().map(String::as_str).collect()));
        let listed = sorted(COUNTS.iter().map(|c| c.field).collect());
        assert_eq!(listed, sorted(counts.iter().map(String::as_str).collect()));
    }

    #[test]
    fn bounds_are_inclusive_or_exclusive_as_stated() {
        let l = Limits::default();
        assert_eq!(GUST_SPEED_MS.check(80.0, &l), Ok(80.0));
        assert!(GUST_SPEED_MS.check(80.000001, &l).is_err());
        assert!(GUST_SPEED_MS.check(f64::NAN, &l).is_err());
        assert!(RISE_TIME_S.check(0.0, &l).is_err(), "(0, 10]");
        assert_eq!(RISE_TIME_S.allowed(&l), "(0, 10] s");
        let e = WINDOW_S.check(11.0, &l).unwrap_err();
        assert_eq!(
            (e.field.as_str(), e.allowed.as_deref()),
            ("criteria.window_s", Some("(0, 10] s"))
        );
    }

    #[test]
    fn a_configured_limit_moves_the_bound() {
        let l = Limits {
            max_seeds: 7,
            ..Limits::default()
        };
        assert_eq!(SEEDS.check(7.0, &l), Ok(7.0));
        assert!(SEEDS.check(8.0, &l).is_err());
        assert_eq!(SEEDS.allowed(&l), "[1, 7]");
    }

    #[test]
    fn defaults_are_the_models_own() {
        let l = Limits::default();
        assert_eq!(DT_S.resolve(None, &l), Ok(WilsonSettings::default().dt_s));
        assert_eq!(WINDOW_S.resolve(None, &l), Ok(Criteria::default().window_s));
        assert_eq!(MIN_SPEED_KMH.resolve(None, &l), Ok(SpeedGrid::default().min_speed_kmh));
    }

    #[test]
    fn a_fixed_rule_checks_alike_with_or_without_the_limits() {
        // Limits far from the defaults: a fixed rule does not see them.
        let odd = Limits {
            max_window_s: 1.0,
            max_grid_points: 3,
            max_seeds: 2,
            ..Limits::default()
        };
        for rule in RULES.iter().filter(|r| r.is_fixed()) {
            for value in [
                rule.min - 1.0,
                rule.min,
                rule.min + 0.5,
                rule.max_fixed(),
                rule.max_fixed() + 1.0,
                f64::NAN,
            ] {
                assert_eq!(
                    rule.check_fixed(rule.field, value),
                    rule.check(value, &odd),
                    "{} at {value}",
                    rule.field
                );
            }
            assert_eq!(rule.allowed_fixed(), rule.allowed(&odd));
        }
        // A rule a limit bounds is never passed by the fixed check.
        let configurable = RULES.iter().find(|r| !r.is_fixed()).expect("some rule is configurable");
        assert!(configurable.check_fixed(configurable.field, configurable.min).is_err());
    }
}
