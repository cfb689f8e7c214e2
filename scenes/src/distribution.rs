//! A number drawn per sample: the value type of every randomised recipe field.
//!
//! Scene files write a distribution in one of these forms:
//!
//! ```json
//! 1.5                                   // fixed (a plain number)
//! {"fixed": 1.5}
//! {"uniform": [0, 360]}                 // min, max (min <= max)
//! {"normal": {"mean": 0, "std": 2}}     // optional "min"/"max" clamp the draw
//! {"choice": [10, 20, 40]}              // one of the listed values, equally likely
//! ```
//!
//! This crate only describes and checks distributions; drawing (from a per-sample seeded RNG)
//! is the dataset crate's job, so that the scene model carries no RNG.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A distribution of one real number.
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    /// Always this value.
    Fixed(f64),
    /// Uniform on `[min, max]`.
    Uniform {
        /// Smallest value.
        min: f64,
        /// Largest value.
        max: f64,
    },
    /// Normal with this mean and standard deviation, clamped to `[min, max]` (each bound
    /// optional).
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (>= 0).
        std: f64,
        /// Draws below are raised to this.
        min: Option<f64>,
        /// Draws above are lowered to this.
        max: Option<f64>,
    },
    /// One of these values, each equally likely.
    Choice(Vec<f64>),
}

impl Default for Distribution {
    fn default() -> Self {
        Distribution::Fixed(0.0)
    }
}

impl Distribution {
    /// The smallest interval that holds every possible draw.
    pub fn support(&self) -> (f64, f64) {
        match self {
            Distribution::Fixed(v) => (*v, *v),
            Distribution::Uniform { min, max } => (*min, *max),
            Distribution::Normal { min, max, .. } => (
                min.unwrap_or(f64::NEG_INFINITY),
                max.unwrap_or(f64::INFINITY),
            ),
            Distribution::Choice(values) => values
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(*v), hi.max(*v))
                }),
        }
    }

    /// True when every draw gives the same value.
    pub fn is_fixed(&self) -> bool {
        let (lo, hi) = self.support();
        lo == hi
    }

    /// Check the parameters; `field` names the recipe field in the message.
    pub fn validate(&self, field: &str) -> Result<(), String> {
        let finite = |v: f64| v.is_finite();
        match self {
            Distribution::Fixed(v) if !finite(*v) => {
                Err(format!("{field} must be a finite number, got {v}"))
            }
            Distribution::Uniform { min, max } if !(finite(*min) && finite(*max) && min <= max) => {
                Err(format!(
                    "{field}.uniform must be [min, max] with finite min <= max, got [{min}, {max}]"
                ))
            }
            Distribution::Normal {
                mean,
                std,
                min,
                max,
            } => {
                if !(finite(*mean) && finite(*std) && *std >= 0.0) {
                    return Err(format!(
                        "{field}.normal needs a finite mean and std >= 0, got {mean} and {std}"
                    ));
                }
                if min.is_some_and(|v| !finite(v)) || max.is_some_and(|v| !finite(v)) {
                    return Err(format!("{field}.normal min and max must be finite"));
                }
                if let (Some(lo), Some(hi)) = (min, max)
                    && lo > hi
                {
                    return Err(format!(
                        "{field}.normal needs min <= max, got {lo} and {hi}"
                    ));
                }
                Ok(())
            }
            Distribution::Choice(values) if values.is_empty() => {
                Err(format!("{field}.choice must list at least one value"))
            }
            Distribution::Choice(values) if !values.iter().all(|v| finite(*v)) => {
                Err(format!("{field}.choice values must be finite numbers"))
            }
            _ => Ok(()),
        }
    }

    /// Check the parameters and that every draw lies in `[lo, hi]`.
    pub fn validate_within(&self, field: &str, lo: f64, hi: f64) -> Result<(), String> {
        self.validate(field)?;
        let (a, b) = self.support();
        if a < lo || b > hi {
            return Err(format!(
                "{field} must stay within [{lo}, {hi}], but its draws span [{a}, {b}]"
            ));
        }
        Ok(())
    }
}

/// The JSON shapes of a distribution (see the module docs).
#[derive(Serialize, Deserialize)]
#[serde(untagged)]
enum Form {
    Number(f64),
    Tagged(Tagged),
}

#[derive(Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
enum Tagged {
    Fixed(f64),
    Uniform([f64; 2]),
    Normal(NormalForm),
    Choice(Vec<f64>),
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct NormalForm {
    mean: f64,
    std: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    min: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    max: Option<f64>,
}

impl<'de> Deserialize<'de> for Distribution {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        // Untagged enums lose serde's message; replace it with one that lists the forms.
        let form = Form::deserialize(deserializer).map_err(|_| {
            serde::de::Error::custom(
                "expected a distribution: a number, {\"fixed\": v}, {\"uniform\": [min, max]}, \
                 {\"normal\": {\"mean\": m, \"std\": s}} or {\"choice\": [v, ...]}",
            )
        })?;
        Ok(match form {
            Form::Number(v) | Form::Tagged(Tagged::Fixed(v)) => Distribution::Fixed(v),
            Form::Tagged(Tagged::Uniform([min, max])) => Distribution::Uniform { min, max },
            Form::Tagged(Tagged::Normal(NormalForm {
                mean,
                std,
                min,
                max,
            })) => Distribution::Normal {
                mean,
                std,
                min,
                max,
            },
            Form::Tagged(Tagged::Choice(values)) => Distribution::Choice(values),
        })
    }
}

impl Serialize for Distribution {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let form = match self {
            Distribution::Fixed(v) => Form::Number(*v),
            Distribution::Uniform { min, max } => Form::Tagged(Tagged::Uniform([*min, *max])),
            Distribution::Normal {
                mean,
                std,
                min,
                max,
            } => Form::Tagged(Tagged::Normal(NormalForm {
                mean: *mean,
                std: *std,
                min: *min,
                max: *max,
            })),
            Distribution::Choice(values) => Form::Tagged(Tagged::Choice(values.clone())),
        };
        form.serialize(serializer)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Distribution, String> {
        serde_json::from_str(text).map_err(|e| e.to_string())
    }

    #[test]
    fn every_form_parses_and_round_trips() {
        let cases = [
            ("1.5", Distribution::Fixed(1.5)),
            (r#"{"fixed": 2}"#, Distribution::Fixed(2.0)),
            (
                r#"{"uniform": [0, 360]}"#,
                Distribution::Uniform {
                    min: 0.0,
                    max: 360.0,
                },
            ),
            (
                r#"{"normal": {"mean": 1, "std": 0.5, "max": 2}}"#,
                Distribution::Normal {
                    mean: 1.0,
                    std: 0.5,
                    min: None,
                    max: Some(2.0),
                },
            ),
            (
                r#"{"choice": [10, 20]}"#,
                Distribution::Choice(vec![10.0, 20.0]),
            ),
        ];
        for (text, want) in cases {
            let got = parse(text).unwrap();
            assert_eq!(got, want, "{text}");
            let again = parse(&serde_json::to_string(&got).unwrap()).unwrap();
            assert_eq!(again, want, "round trip of {text}");
        }
    }

    #[test]
    fn bad_shapes_get_a_message_listing_the_forms() {
        for text in [
            r#""big""#,
            r#"{"uniform": [1]}"#,
            r#"{"gauss": 1}"#,
            r#"{"normal": {"mean": 1}}"#,
        ] {
            let err = parse(text).unwrap_err();
            assert!(err.contains("expected a distribution"), "{text}: {err}");
        }
    }

    #[test]
    fn support_and_validation() {
        assert_eq!(
            Distribution::Choice(vec![3.0, -1.0, 2.0]).support(),
            (-1.0, 3.0)
        );
        assert!(Distribution::Fixed(4.0).is_fixed());
        assert!(!Distribution::Uniform { min: 0.0, max: 1.0 }.is_fixed());
        let reversed = Distribution::Uniform { min: 2.0, max: 1.0 };
        assert!(
            reversed
                .validate("recipe.x")
                .unwrap_err()
                .contains("recipe.x.uniform")
        );
        let negative_std = Distribution::Normal {
            mean: 0.0,
            std: -1.0,
            min: None,
            max: None,
        };
        assert!(negative_std.validate("s").is_err());
        assert!(Distribution::Choice(vec![]).validate("c").is_err());
        let wide = Distribution::Uniform {
            min: -10.0,
            max: 100.0,
        };
        assert!(
            wide.validate_within("elevation", 0.0, 90.0)
                .unwrap_err()
                .contains("[-10, 100]")
        );
        let unclamped = Distribution::Normal {
            mean: 45.0,
            std: 5.0,
            min: None,
            max: None,
        };
        assert!(unclamped.validate_within("elevation", 0.0, 90.0).is_err());
        let clamped = Distribution::Normal {
            mean: 45.0,
            std: 5.0,
            min: Some(0.0),
            max: Some(90.0),
        };
        assert!(clamped.validate_within("elevation", 0.0, 90.0).is_ok());
    }
}
