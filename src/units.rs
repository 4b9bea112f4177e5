//! Physical quantities written the way a rock-mechanics paper writes them
//! ("2.7 mm", "1.2 GPa", "31.0 1/mm"), converted to SI.
//!
//! Decimal unit prefixes are applied by shifting the decimal exponent of the
//! text before it is converted to binary, not by multiplying by `1e-3` and
//! friends afterwards. That way "2.7 mm" yields exactly the double nearest to
//! 0.0027 (the same bits as the literal `2.7e-3`), so values copied from a
//! paper compare equal to the SI literal and parameter files round-trip.

use std::fmt;

/// What kind of physical quantity a field holds. The SI unit each value is
/// returned in is given per variant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Dimension {
    /// m
    Length,
    /// Pa
    Pressure,
    /// Pa/m = N/m^3 (normal or shear stiffness per unit contact area)
    StiffnessPerArea,
    /// 1/m
    InverseLength,
    /// rad
    Angle,
    /// kg/m^3
    Density,
    /// plain number, no unit
    Dimensionless,
    /// m/s
    Velocity,
    /// 1/s
    StrainRate,
    /// s
    Time,
}

/// Every dimension, so that a unit that is not valid for the expected
/// dimension can be recognised as belonging to another one.
const ALL_DIMENSIONS: [Dimension; 10] = [
    Dimension::Length,
    Dimension::Pressure,
    Dimension::StiffnessPerArea,
    Dimension::InverseLength,
    Dimension::Angle,
    Dimension::Density,
    Dimension::Dimensionless,
    Dimension::Velocity,
    Dimension::StrainRate,
    Dimension::Time,
];

/// How a unit maps onto SI.
#[derive(Debug, Clone, Copy)]
enum Scale {
    /// Multiply by 10^n; applied on the decimal text so it is exact.
    Pow10(i32),
    /// Multiply by a factor that is not a power of ten (degrees).
    Factor(f64),
}

const DEG_TO_RAD: f64 = std::f64::consts::PI / 180.0;

const LENGTH_UNITS: &[(&str, Scale)] = &[
    ("m", Scale::Pow10(0)),
    ("cm", Scale::Pow10(-2)),
    ("mm", Scale::Pow10(-3)),
    ("um", Scale::Pow10(-6)),
    // Both the micro sign and the Greek mu appear in copied text.
    ("\u{b5}m", Scale::Pow10(-6)),
    ("\u{3bc}m", Scale::Pow10(-6)),
];
const PRESSURE_UNITS: &[(&str, Scale)] = &[
    ("Pa", Scale::Pow10(0)),
    ("kPa", Scale::Pow10(3)),
    ("MPa", Scale::Pow10(6)),
    ("GPa", Scale::Pow10(9)),
];
const STIFFNESS_PER_AREA_UNITS: &[(&str, Scale)] = &[
    ("Pa/m", Scale::Pow10(0)),
    ("kPa/m", Scale::Pow10(3)),
    ("MPa/m", Scale::Pow10(6)),
    ("GPa/m", Scale::Pow10(9)),
    ("N/m^3", Scale::Pow10(0)),
    ("N/m3", Scale::Pow10(0)),
    ("MPa/mm", Scale::Pow10(9)),
    ("GPa/mm", Scale::Pow10(12)),
];
const INVERSE_LENGTH_UNITS: &[(&str, Scale)] = &[
    ("1/m", Scale::Pow10(0)),
    ("/m", Scale::Pow10(0)),
    ("1/cm", Scale::Pow10(2)),
    ("/cm", Scale::Pow10(2)),
    ("1/mm", Scale::Pow10(3)),
    ("/mm", Scale::Pow10(3)),
];
const ANGLE_UNITS: &[(&str, Scale)] = &[
    ("deg", Scale::Factor(DEG_TO_RAD)),
    ("\u{b0}", Scale::Factor(DEG_TO_RAD)),
    ("rad", Scale::Pow10(0)),
];
const DENSITY_UNITS: &[(&str, Scale)] = &[
    ("kg/m^3", Scale::Pow10(0)),
    ("kg/m3", Scale::Pow10(0)),
    ("g/cm^3", Scale::Pow10(3)),
    ("g/cm3", Scale::Pow10(3)),
];
const VELOCITY_UNITS: &[(&str, Scale)] = &[("m/s", Scale::Pow10(0)), ("mm/s", Scale::Pow10(-3))];
const STRAIN_RATE_UNITS: &[(&str, Scale)] = &[("1/s", Scale::Pow10(0)), ("/s", Scale::Pow10(0))];
const TIME_UNITS: &[(&str, Scale)] = &[
    ("s", Scale::Pow10(0)),
    ("ms", Scale::Pow10(-3)),
    ("us", Scale::Pow10(-6)),
    ("\u{b5}s", Scale::Pow10(-6)),
    ("\u{3bc}s", Scale::Pow10(-6)),
];

impl Dimension {
    /// Name with its article, so messages read as English ("a length").
    pub fn describe(self) -> &'static str {
        match self {
            Dimension::Length => "a length",
            Dimension::Pressure => "a pressure",
            Dimension::StiffnessPerArea => "a stiffness per area",
            Dimension::InverseLength => "an inverse length",
            Dimension::Angle => "an angle",
            Dimension::Density => "a density",
            Dimension::Dimensionless => "a dimensionless number",
            Dimension::Velocity => "a velocity",
            Dimension::StrainRate => "a strain rate",
            Dimension::Time => "a time",
        }
    }

    /// The SI unit values of this dimension are returned in.
    pub fn si_unit(self) -> &'static str {
        match self {
            Dimension::Length => "m",
            Dimension::Pressure => "Pa",
            Dimension::StiffnessPerArea => "Pa/m",
            Dimension::InverseLength => "1/m",
            Dimension::Angle => "rad",
            Dimension::Density => "kg/m^3",
            Dimension::Dimensionless => "",
            Dimension::Velocity => "m/s",
            Dimension::StrainRate => "1/s",
            Dimension::Time => "s",
        }
    }

    /// A typical unit to suggest in messages; `None` for plain numbers.
    fn example(self) -> Option<&'static str> {
        match self {
            Dimension::Length => Some("mm"),
            Dimension::Pressure => Some("GPa"),
            Dimension::StiffnessPerArea => Some("GPa/m"),
            Dimension::InverseLength => Some("1/mm"),
            Dimension::Angle => Some("deg"),
            Dimension::Density => Some("kg/m^3"),
            Dimension::Dimensionless => None,
            Dimension::Velocity => Some("m/s"),
            Dimension::StrainRate => Some("1/s"),
            Dimension::Time => Some("ms"),
        }
    }

    fn units(self) -> &'static [(&'static str, Scale)] {
        match self {
            Dimension::Length => LENGTH_UNITS,
            Dimension::Pressure => PRESSURE_UNITS,
            Dimension::StiffnessPerArea => STIFFNESS_PER_AREA_UNITS,
            Dimension::InverseLength => INVERSE_LENGTH_UNITS,
            Dimension::Angle => ANGLE_UNITS,
            Dimension::Density => DENSITY_UNITS,
            Dimension::Dimensionless => &[],
            Dimension::Velocity => VELOCITY_UNITS,
            Dimension::StrainRate => STRAIN_RATE_UNITS,
            Dimension::Time => TIME_UNITS,
        }
    }

    /// Comma-separated list of the units accepted, for error messages.
    pub fn accepted_units(self) -> String {
        let units = self.units();
        if units.is_empty() {
            return "none (write a plain number)".to_string();
        }
        let names: Vec<&str> = units.iter().map(|(name, _)| *name).collect();
        names.join(", ")
    }

    fn lookup(self, unit: &str) -> Option<Scale> {
        self.units()
            .iter()
            .find(|(name, _)| *name == unit)
            .map(|(_, scale)| *scale)
    }
}

impl fmt::Display for Dimension {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.describe())
    }
}

/// What the "expected ..." part of a message says about a dimension.
fn expectation(dim: Dimension) -> String {
    match dim.example() {
        Some(example) => format!("{} such as '{example}'", dim.describe()),
        None => format!("{} (no unit)", dim.describe()),
    }
}

/// Why a quantity could not be read. Every variant names the field, because
/// a parameter file has dozens of quantities and "unknown unit" alone does
/// not tell the user which line to fix.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UnitError {
    #[error("{field}: '{text}' is not a number{hint}")]
    NotANumber {
        field: String,
        text: String,
        hint: String,
    },
    #[error("{field}: '{text}' is not a finite number (NaN and infinity are not allowed)")]
    NonFinite { field: String, text: String },
    #[error("{field}: unknown unit '{unit}' for {dim}; accepted units: {accepted}{suggestion}")]
    UnknownUnit {
        field: String,
        unit: String,
        dim: Dimension,
        accepted: String,
        suggestion: String,
    },
    #[error("{field}: unit '{unit}' is {found}, expected {}", expectation(*.expected))]
    WrongDimension {
        field: String,
        unit: String,
        found: Dimension,
        expected: Dimension,
    },
    #[error(
        "{field}: angle '{text}' has no unit; write it as '{text} deg' or '{text} rad' \
         (a bare number is ambiguous)"
    )]
    AngleWithoutUnit { field: String, text: String },
    #[error(
        "{field}: '{text}' is ambiguous: a '/' directly after the number may have taken a digit \
         of the unit (in '31.01/mm' the last '1' may belong to '1/mm'); put a space before the \
         unit, e.g. '{number} /{rest}'"
    )]
    AmbiguousSlash {
        field: String,
        text: String,
        number: String,
        rest: String,
    },
    #[error("{field}: expected a number or a string such as {example}, found a TOML {found}")]
    WrongType {
        field: String,
        found: &'static str,
        example: String,
    },
}

impl UnitError {
    /// The field the bad quantity belongs to.
    pub fn field(&self) -> &str {
        match self {
            UnitError::NotANumber { field, .. }
            | UnitError::NonFinite { field, .. }
            | UnitError::UnknownUnit { field, .. }
            | UnitError::WrongDimension { field, .. }
            | UnitError::AngleWithoutUnit { field, .. }
            | UnitError::AmbiguousSlash { field, .. }
            | UnitError::WrongType { field, .. } => field,
        }
    }
}

/// Length in bytes of the leading decimal number in `s` (sign, digits,
/// optional fraction, optional exponent), or 0 if there is none. Written by
/// hand rather than by trying prefixes with `str::parse`, because that would
/// also accept "inf"/"nan" and would eat the "1" of "31.0 1/mm" if the space
/// were missing.
fn number_prefix_len(s: &str) -> usize {
    let b = s.as_bytes();
    let mut i = 0;
    if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
        i += 1;
    }
    let int_start = i;
    while i < b.len() && b[i].is_ascii_digit() {
        i += 1;
    }
    let mut digits = i - int_start;
    if i < b.len() && b[i] == b'.' {
        i += 1;
        let frac_start = i;
        while i < b.len() && b[i].is_ascii_digit() {
            i += 1;
        }
        digits += i - frac_start;
    }
    if digits == 0 {
        return 0;
    }
    // The exponent is only taken if digits follow it, so "2e" stays "2" +
    // unit "e..." and is reported as an unknown unit rather than misread.
    if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
        let mut j = i + 1;
        if j < b.len() && (b[j] == b'+' || b[j] == b'-') {
            j += 1;
        }
        let exp_start = j;
        while j < b.len() && b[j].is_ascii_digit() {
            j += 1;
        }
        if j > exp_start {
            i = j;
        }
    }
    i
}

/// Converts validated decimal text to f64 after multiplying by 10^shift,
/// by rewriting the exponent so the only rounding is the final one.
fn decimal_with_shift(number: &str, shift: i32) -> Option<f64> {
    let (mantissa, exponent) = match number.find(['e', 'E']) {
        Some(pos) => (&number[..pos], &number[pos + 1..]),
        None => (number, "0"),
    };
    // The scanner only lets digits through, so a parse failure means the
    // exponent overflowed i64; any exponent that large is ±inf or 0 anyway.
    let exponent: i64 = exponent.parse().unwrap_or(if exponent.starts_with('-') {
        -100_000
    } else {
        100_000
    });
    let exponent = exponent.clamp(-100_000, 100_000) + i64::from(shift);
    format!("{mantissa}e{exponent}").parse().ok()
}

fn looks_non_finite(text: &str) -> bool {
    let lower = text.trim_start_matches(['+', '-']).to_ascii_lowercase();
    lower.starts_with("nan") || lower.starts_with("inf")
}

/// Closest accepted spelling, for unit typos that differ only in case
/// ("mpa", "Gpa"). Case matters for units (mPa vs MPa), so this only
/// suggests and never silently accepts.
fn unit_suggestion(dim: Dimension, unit: &str) -> String {
    dim.units()
        .iter()
        .find(|(name, _)| name.eq_ignore_ascii_case(unit))
        .map(|(name, _)| format!("; did you mean '{name}'?"))
        .unwrap_or_default()
}

/// Parses `text` (e.g. "1.2 GPa") as a quantity of dimension `dim` and
/// returns it in SI. `field` is only used to name the field in errors.
///
/// A number without a unit is taken as SI, except for angles: "30" could be
/// degrees or radians and a wrong guess silently changes the physics, so a
/// unit is required there.
pub fn parse_quantity(field: &str, text: &str, dim: Dimension) -> Result<f64, UnitError> {
    let trimmed = text.trim();
    if looks_non_finite(trimmed) {
        return Err(UnitError::NonFinite {
            field: field.to_string(),
            text: trimmed.to_string(),
        });
    }
    let len = number_prefix_len(trimmed);
    let not_a_number = |hint: &str| UnitError::NotANumber {
        field: field.to_string(),
        text: trimmed.to_string(),
        hint: hint.to_string(),
    };
    if len == 0 {
        let hint = if trimmed.is_empty() {
            " (the value is empty)"
        } else {
            " (a quantity starts with a number, e.g. '2.7 mm')"
        };
        return Err(not_a_number(hint));
    }
    let number = &trimmed[..len];
    let rest = &trimmed[len..];
    // "1.2.3 GPa" or "1,000 Pa": the number continues in a way we do not
    // understand; better to refuse than to read "1.2" and an odd unit.
    if rest.starts_with(|c: char| c.is_ascii_digit() || c == '.' || c == ',') {
        return Err(not_a_number(""));
    }
    if let Some(after) = rest.strip_prefix('/') {
        return Err(UnitError::AmbiguousSlash {
            field: field.to_string(),
            text: trimmed.to_string(),
            number: number.to_string(),
            rest: after.trim().to_string(),
        });
    }
    // No accepted unit has inner spaces, so "kg / m^3" can be read safely.
    let unit: String = rest.chars().filter(|c| !c.is_whitespace()).collect();

    let scale = if unit.is_empty() {
        if dim == Dimension::Angle {
            return Err(UnitError::AngleWithoutUnit {
                field: field.to_string(),
                text: trimmed.to_string(),
            });
        }
        Scale::Pow10(0)
    } else {
        match dim.lookup(&unit) {
            Some(scale) => scale,
            None => {
                if let Some(found) = ALL_DIMENSIONS
                    .iter()
                    .copied()
                    .find(|d| d.lookup(&unit).is_some())
                {
                    return Err(UnitError::WrongDimension {
                        field: field.to_string(),
                        unit,
                        found,
                        expected: dim,
                    });
                }
                return Err(UnitError::UnknownUnit {
                    field: field.to_string(),
                    suggestion: unit_suggestion(dim, &unit),
                    unit,
                    dim,
                    accepted: dim.accepted_units(),
                });
            }
        }
    };

    let value = match scale {
        Scale::Pow10(shift) => decimal_with_shift(number, shift),
        Scale::Factor(factor) => decimal_with_shift(number, 0).map(|v| v * factor),
    };
    match value {
        Some(v) if v.is_finite() => Ok(v),
        Some(_) => Err(UnitError::NonFinite {
            field: field.to_string(),
            text: trimmed.to_string(),
        }),
        None => Err(not_a_number("")),
    }
}

/// Reads a quantity from a TOML value: a string goes through
/// [`parse_quantity`]; a bare TOML float or integer is taken as SI.
///
/// Bare numbers for angles are rejected for the same reason as in
/// [`parse_quantity`]: TOML has no way to say which angle unit was meant.
pub fn quantity_from_toml(
    field: &str,
    value: &toml::Value,
    dim: Dimension,
) -> Result<f64, UnitError> {
    let number = match value {
        toml::Value::String(text) => return parse_quantity(field, text, dim),
        toml::Value::Float(f) => *f,
        // Integers beyond 2^53 lose precision here, which is irrelevant at
        // the magnitudes physical parameters have.
        toml::Value::Integer(i) => *i as f64,
        other => {
            let example = match dim.example() {
                Some(unit) => format!("\"1.0 {unit}\""),
                None => "1.0".to_string(),
            };
            return Err(UnitError::WrongType {
                field: field.to_string(),
                found: other.type_str(),
                example,
            });
        }
    };
    if !number.is_finite() {
        return Err(UnitError::NonFinite {
            field: field.to_string(),
            text: value.to_string(),
        });
    }
    if dim == Dimension::Angle {
        return Err(UnitError::AngleWithoutUnit {
            field: field.to_string(),
            text: value.to_string(),
        });
    }
    Ok(number)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(text: &str, dim: Dimension) -> f64 {
        parse_quantity("f", text, dim).unwrap()
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-15 * b.abs().max(1e-300)
    }

    #[test]
    fn lengths() {
        assert_eq!(p("2.7 mm", Dimension::Length), 2.7e-3);
        assert_eq!(p("50 mm", Dimension::Length), 50e-3);
        assert_eq!(p("100 mm", Dimension::Length), 0.1);
        assert_eq!(p("5 cm", Dimension::Length), 0.05);
        assert_eq!(p("1.5 m", Dimension::Length), 1.5);
        assert_eq!(p("20 um", Dimension::Length), 20e-6);
        assert_eq!(p("20 \u{b5}m", Dimension::Length), 20e-6);
        assert_eq!(p("0.0027", Dimension::Length), 0.0027);
        assert_eq!(p("2.7e-3 m", Dimension::Length), 2.7e-3);
        assert_eq!(p("2.7E0 mm", Dimension::Length), 2.7e-3);
        assert_eq!(p("  2.7mm ", Dimension::Length), 2.7e-3);
        assert_eq!(p("-1 mm", Dimension::Length), -1e-3);
        assert_eq!(p(".5 mm", Dimension::Length), 0.5e-3);
    }

    #[test]
    fn pressures() {
        assert_eq!(p("1.2 GPa", Dimension::Pressure), 1.2e9);
        assert_eq!(p("3.9 MPa", Dimension::Pressure), 3.9e6);
        assert_eq!(p("0.975MPa", Dimension::Pressure), 0.975e6);
        assert_eq!(p("0.975 MPa", Dimension::Pressure), 975_000.0);
        assert_eq!(p("250 kPa", Dimension::Pressure), 250e3);
        assert_eq!(p("101325 Pa", Dimension::Pressure), 101_325.0);
        assert_eq!(p("1e5", Dimension::Pressure), 1e5);
    }

    #[test]
    fn stiffness_per_area() {
        assert_eq!(p("4.0 GPa/m", Dimension::StiffnessPerArea), 4.0e9);
        assert_eq!(p("4.0 MPa/m", Dimension::StiffnessPerArea), 4.0e6);
        assert_eq!(p("4.0 kPa/m", Dimension::StiffnessPerArea), 4.0e3);
        assert_eq!(p("7 Pa/m", Dimension::StiffnessPerArea), 7.0);
        assert_eq!(p("7 N/m^3", Dimension::StiffnessPerArea), 7.0);
        assert_eq!(p("2 MPa/mm", Dimension::StiffnessPerArea), 2e9);
        assert_eq!(p("2 GPa/mm", Dimension::StiffnessPerArea), 2e12);
    }

    #[test]
    fn inverse_length() {
        assert_eq!(p("31.0 1/mm", Dimension::InverseLength), 31_000.0);
        assert_eq!(p("28.9 /mm", Dimension::InverseLength), 28_900.0);
        assert_eq!(p("2 1/cm", Dimension::InverseLength), 200.0);
        assert_eq!(p("3 1/m", Dimension::InverseLength), 3.0);
        assert_eq!(p("3 /m", Dimension::InverseLength), 3.0);
    }

    #[test]
    fn slash_right_after_number_is_refused() {
        // "31.01/mm" could be 31.01 per mm or 31.0 x 1/mm; a wrong guess is
        // a silent 3% error, so it must be written with a space.
        let err = parse_quantity("micro.k", "31.01/mm", Dimension::InverseLength).unwrap_err();
        assert!(matches!(err, UnitError::AmbiguousSlash { .. }), "{err}");
        assert_eq!(err.field(), "micro.k");
        assert!(err.to_string().contains("31.01 /mm"), "{err}");
    }

    #[test]
    fn angles() {
        assert!(close(
            p("27.5 deg", Dimension::Angle),
            27.5_f64.to_radians()
        ));
        assert!(close(
            p("27.5\u{b0}", Dimension::Angle),
            27.5_f64.to_radians()
        ));
        assert!(close(
            p("27.5 \u{b0}", Dimension::Angle),
            27.5_f64.to_radians()
        ));
        assert_eq!(p("0.5 rad", Dimension::Angle), 0.5);
        assert_eq!(p("0 deg", Dimension::Angle), 0.0);
        assert!(close(
            p("90 deg", Dimension::Angle),
            std::f64::consts::FRAC_PI_2
        ));
    }

    #[test]
    fn angle_without_unit_is_refused() {
        let err = parse_quantity("micro.friction_angle", "30", Dimension::Angle).unwrap_err();
        assert!(matches!(err, UnitError::AngleWithoutUnit { .. }));
        let msg = err.to_string();
        assert!(msg.starts_with("micro.friction_angle:"), "{msg}");
        assert!(msg.contains("deg") && msg.contains("rad"), "{msg}");
        let err = quantity_from_toml("a", &toml::Value::Float(0.5), Dimension::Angle).unwrap_err();
        assert!(matches!(err, UnitError::AngleWithoutUnit { .. }));
    }

    #[test]
    fn density_velocity_rate_time() {
        assert_eq!(p("2650 kg/m^3", Dimension::Density), 2650.0);
        assert_eq!(p("2.65 g/cm^3", Dimension::Density), 2650.0);
        assert_eq!(p("2.65 g/cm3", Dimension::Density), 2650.0);
        assert_eq!(p("0.1 m/s", Dimension::Velocity), 0.1);
        assert_eq!(p("5 mm/s", Dimension::Velocity), 5e-3);
        assert_eq!(p("1e-3 1/s", Dimension::StrainRate), 1e-3);
        assert_eq!(p("10 ms", Dimension::Time), 10e-3);
        assert_eq!(p("10 us", Dimension::Time), 10e-6);
        assert_eq!(p("2 s", Dimension::Time), 2.0);
        assert_eq!(p("1.66", Dimension::Dimensionless), 1.66);
    }

    #[test]
    fn wrong_dimension_names_field_and_both_dimensions() {
        let err = parse_quantity("E_c", "1.2 mm", Dimension::Pressure).unwrap_err();
        assert_eq!(err.field(), "E_c");
        assert_eq!(
            err.to_string(),
            "E_c: unit 'mm' is a length, expected a pressure such as 'GPa'"
        );
        let err = parse_quantity("m_r", "2 GPa", Dimension::Dimensionless).unwrap_err();
        assert_eq!(
            err.to_string(),
            "m_r: unit 'GPa' is a pressure, expected a dimensionless number (no unit)"
        );
    }

    #[test]
    fn unknown_unit_lists_accepted_units() {
        let err = parse_quantity("micro.E_c", "1.2 psi", Dimension::Pressure).unwrap_err();
        assert_eq!(err.field(), "micro.E_c");
        let msg = err.to_string();
        assert!(msg.contains("'psi'"), "{msg}");
        assert!(msg.contains("Pa, kPa, MPa, GPa"), "{msg}");
        // Case differs: suggest, never accept (mPa would be a milli-pascal).
        let err = parse_quantity("micro.E_c", "1.2 gpa", Dimension::Pressure).unwrap_err();
        assert!(err.to_string().contains("did you mean 'GPa'"), "{err}");
    }

    #[test]
    fn not_a_number_and_non_finite() {
        for text in ["", "GPa", "abc", "1.2.3 GPa", "1,000 Pa", "- mm"] {
            let err = parse_quantity("x.y", text, Dimension::Pressure).unwrap_err();
            assert!(matches!(err, UnitError::NotANumber { .. }), "{text}: {err}");
            assert_eq!(err.field(), "x.y");
        }
        for text in ["NaN", "nan GPa", "inf", "-inf MPa", "1e400 Pa", "1e300 GPa"] {
            let err = parse_quantity("x.y", text, Dimension::Pressure).unwrap_err();
            assert!(matches!(err, UnitError::NonFinite { .. }), "{text}: {err}");
            assert_eq!(err.field(), "x.y");
        }
    }

    #[test]
    fn toml_values() {
        let q = |v: toml::Value, d| quantity_from_toml("t.f", &v, d);
        assert_eq!(q(toml::Value::Float(2.5e9), Dimension::Pressure), Ok(2.5e9));
        assert_eq!(
            q(toml::Value::Integer(2650), Dimension::Density),
            Ok(2650.0)
        );
        assert_eq!(
            q(toml::Value::String("1.2 GPa".into()), Dimension::Pressure),
            Ok(1.2e9)
        );
        let err = q(toml::Value::Float(f64::NAN), Dimension::Pressure).unwrap_err();
        assert!(matches!(err, UnitError::NonFinite { .. }));
        assert_eq!(err.field(), "t.f");
        let err = q(toml::Value::Float(f64::INFINITY), Dimension::Pressure).unwrap_err();
        assert!(matches!(err, UnitError::NonFinite { .. }));
        let err = q(toml::Value::Boolean(true), Dimension::Pressure).unwrap_err();
        assert_eq!(
            err.to_string(),
            "t.f: expected a number or a string such as \"1.0 GPa\", found a TOML boolean"
        );
    }
}
