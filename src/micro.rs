//! The micro-parameter file: the bonded-particle parameters a paper lists
//! in its calibration table (e.g. Mehranpour & Kulatilake 2017, Table 2)
//! plus the specimen geometry.
//!
//! The TOML is parsed into a `toml::Table` and walked by hand instead of
//! through `serde::Deserialize`, so that every error (unknown key, missing
//! key, bad unit, out-of-range value) names the field as `micro.E_c` and
//! quantities can be written with units.

use std::f64::consts::FRAC_PI_2;
use std::path::{Path, PathBuf};

use crate::units::{quantity_from_toml, Dimension, UnitError};

const DEFAULT_LAMBDA: f64 = 1.0;
const DEFAULT_LOCAL_DAMPING: f64 = 0.7;
const DEFAULT_POROSITY: f64 = 0.36;

const TOP_KEYS: &[&str] = &["micro", "specimen"];
const MICRO_KEYS: &[&str] = &[
    "D_min",
    "m_r",
    "E_c",
    "k_r",
    "Ebar_c",
    "kbar_r",
    "mu",
    "tensile_strength_mean",
    "tensile_strength_std",
    "cohesion_mean",
    "cohesion_std",
    "friction_angle",
    "lambda",
    "density",
    "local_damping",
    "porosity",
    "seed",
];
const SPECIMEN_KEYS: &[&str] = &["shape", "diameter", "width", "depth", "height"];

/// Specimen geometry family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    /// 3D cylinder: needs `diameter` and `height`.
    Cylinder,
    /// 3D rectangular prism: needs `width`, `depth` and `height`.
    Prism,
    /// 2D rectangle: needs `width` and `height`.
    Rectangle,
}

impl Shape {
    pub fn as_str(self) -> &'static str {
        match self {
            Shape::Cylinder => "cylinder",
            Shape::Prism => "prism",
            Shape::Rectangle => "rectangle",
        }
    }

    fn parse(text: &str) -> Option<Shape> {
        match text {
            "cylinder" => Some(Shape::Cylinder),
            "prism" => Some(Shape::Prism),
            "rectangle" => Some(Shape::Rectangle),
            _ => None,
        }
    }
}

/// Specimen dimensions in metres. Which of `diameter`, `width` and `depth`
/// are present is fixed by `shape` and enforced on parsing.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Specimen {
    pub shape: Shape,
    pub diameter: Option<f64>,
    pub width: Option<f64>,
    pub depth: Option<f64>,
    pub height: f64,
}

/// Bonded-particle micro-parameters, all SI.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MicroParams {
    /// Minimum ball diameter (m).
    pub d_min: f64,
    /// D_max / D_min (>= 1).
    pub m_r: f64,
    /// Contact effective modulus (Pa).
    pub e_c: f64,
    /// Contact normal-to-shear stiffness ratio.
    pub k_r: f64,
    /// Bond effective modulus (Pa).
    pub ebar_c: f64,
    /// Bond normal-to-shear stiffness ratio.
    pub kbar_r: f64,
    /// Ball friction coefficient.
    pub mu: f64,
    /// Bond tensile strength, mean and standard deviation (Pa).
    pub bond_tensile_mean: f64,
    pub bond_tensile_std: f64,
    /// Bond cohesion, mean and standard deviation (Pa).
    pub bond_cohesion_mean: f64,
    pub bond_cohesion_std: f64,
    /// Bond friction angle (rad).
    pub bond_friction_angle: f64,
    /// Bond radius multiplier.
    pub lambda: f64,
    /// Ball density (kg/m^3).
    pub density: f64,
    /// Local (non-viscous) damping coefficient.
    pub local_damping: f64,
    /// Target porosity of the packed assembly.
    pub porosity: f64,
    /// Seed for packing and strength sampling.
    pub seed: u64,
    pub specimen: Specimen,
}

/// Why a micro-parameter file was rejected.
#[derive(Debug, thiserror::Error)]
pub enum MicroError {
    #[error("cannot read {}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("TOML syntax error{}: {message}", location_text(*.line_column))]
    Syntax {
        /// 1-based line and column, when toml could locate the error.
        line_column: Option<(usize, usize)>,
        message: String,
    },
    #[error("unknown key '{field}'{}", suggestion_text(.suggestion))]
    UnknownKey {
        field: String,
        suggestion: Option<String>,
    },
    #[error("missing required key '{field}'{hint}")]
    MissingKey { field: String, hint: String },
    #[error("{field}: expected {expected}, found a TOML {found}")]
    WrongType {
        field: String,
        expected: &'static str,
        found: &'static str,
    },
    #[error(transparent)]
    Unit(#[from] UnitError),
    #[error("{field} = {value}: {requirement}")]
    OutOfRange {
        field: String,
        value: String,
        requirement: String,
    },
    #[error("{field}: unknown shape '{value}'; expected one of cylinder, prism, rectangle")]
    UnknownShape { field: String, value: String },
    #[error("{field}: a {shape} specimen has no {what}; remove it{hint}")]
    NotApplicable {
        field: String,
        shape: &'static str,
        what: &'static str,
        hint: &'static str,
    },
}

fn location_text(line_column: Option<(usize, usize)>) -> String {
    match line_column {
        Some((line, column)) => format!(" at line {line}, column {column}"),
        None => String::new(),
    }
}

fn suggestion_text(suggestion: &Option<String>) -> String {
    match suggestion {
        Some(s) => format!("; did you mean '{s}'?"),
        None => String::new(),
    }
}

impl MicroError {
    /// The dotted field name (`micro.E_c`, `specimen.height`) the error is
    /// about, or `None` for I/O and syntax errors.
    pub fn field(&self) -> Option<&str> {
        match self {
            MicroError::Io { .. } | MicroError::Syntax { .. } => None,
            MicroError::Unit(e) => Some(e.field()),
            MicroError::UnknownKey { field, .. }
            | MicroError::MissingKey { field, .. }
            | MicroError::WrongType { field, .. }
            | MicroError::OutOfRange { field, .. }
            | MicroError::UnknownShape { field, .. }
            | MicroError::NotApplicable { field, .. } => Some(field),
        }
    }
}

/// 1-based (line, column) of a byte offset, columns counted in characters
/// so that they match what an editor shows.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before[line_start..].chars().count() + 1;
    (line, column)
}

fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().flat_map(char::to_lowercase).collect();
    let b: Vec<char> = b.chars().flat_map(char::to_lowercase).collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.iter().enumerate() {
        cur[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let substitution = prev[j] + usize::from(ca != cb);
            cur[j + 1] = substitution.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// The known key nearest to a misspelt one, if it is near enough to be a
/// plausible typo (case is ignored: "e_c" for "E_c" is the common slip).
fn closest_key(unknown: &str, known: &[&str]) -> Option<String> {
    let limit = if unknown.chars().count() <= 3 { 1 } else { 2 };
    known
        .iter()
        .map(|k| (edit_distance(unknown, k), *k))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, _)| *d)
        .map(|(_, k)| k.to_string())
}

/// One `[table]` of the file, with its name for building dotted field names.
struct Section<'a> {
    name: &'static str,
    table: &'a toml::Table,
}

impl<'a> Section<'a> {
    fn field(&self, key: &str) -> String {
        format!("{}.{key}", self.name)
    }

    fn reject_unknown(&self, known: &[&str]) -> Result<(), MicroError> {
        for key in self.table.keys() {
            if !known.contains(&key.as_str()) {
                return Err(MicroError::UnknownKey {
                    field: self.field(key),
                    suggestion: closest_key(key, known).map(|k| self.field(&k)),
                });
            }
        }
        Ok(())
    }

    fn missing(&self, key: &str) -> MicroError {
        MicroError::MissingKey {
            field: self.field(key),
            hint: String::new(),
        }
    }

    fn optional(&self, key: &str, dim: Dimension) -> Result<Option<f64>, MicroError> {
        match self.table.get(key) {
            Some(value) => Ok(Some(quantity_from_toml(&self.field(key), value, dim)?)),
            None => Ok(None),
        }
    }

    fn required(&self, key: &str, dim: Dimension) -> Result<f64, MicroError> {
        self.optional(key, dim)?.ok_or_else(|| self.missing(key))
    }

    fn or_default(&self, key: &str, dim: Dimension, default: f64) -> Result<f64, MicroError> {
        Ok(self.optional(key, dim)?.unwrap_or(default))
    }

    fn string(&self, key: &str) -> Result<&'a str, MicroError> {
        match self.table.get(key) {
            Some(toml::Value::String(s)) => Ok(s),
            Some(other) => Err(MicroError::WrongType {
                field: self.field(key),
                expected: "a string",
                found: other.type_str(),
            }),
            None => Err(self.missing(key)),
        }
    }

    /// TOML integers are i64, so a u64 seed above i64::MAX is accepted as a
    /// decimal string; `to_toml_string` writes it that way.
    fn seed(&self, key: &str) -> Result<u64, MicroError> {
        let field = self.field(key);
        let bad = |value: String| MicroError::OutOfRange {
            field: field.clone(),
            value,
            requirement: "the seed must be an integer in 0..=18446744073709551615".to_string(),
        };
        match self.table.get(key) {
            Some(toml::Value::Integer(i)) => u64::try_from(*i).map_err(|_| bad(i.to_string())),
            Some(toml::Value::String(s)) => s.trim().parse().map_err(|_| bad(format!("{s:?}"))),
            Some(other) => Err(MicroError::WrongType {
                field,
                expected: "an integer",
                found: other.type_str(),
            }),
            None => Err(self.missing(key)),
        }
    }
}

fn sub_table<'a>(root: &'a toml::Table, name: &'static str) -> Result<Section<'a>, MicroError> {
    match root.get(name) {
        Some(toml::Value::Table(table)) => Ok(Section { name, table }),
        Some(other) => Err(MicroError::WrongType {
            field: name.to_string(),
            expected: "a table",
            found: other.type_str(),
        }),
        None => Err(MicroError::MissingKey {
            field: name.to_string(),
            hint: format!(" (the file needs a [{name}] table)"),
        }),
    }
}

/// Range checks. `shown` is the value as the user should read it back in
/// the message (e.g. degrees for angles).
fn require(ok: bool, field: &str, shown: String, requirement: &str) -> Result<(), MicroError> {
    if ok {
        Ok(())
    } else {
        Err(MicroError::OutOfRange {
            field: field.to_string(),
            value: shown,
            requirement: requirement.to_string(),
        })
    }
}

fn positive(field: &str, value: f64, unit: &str) -> Result<(), MicroError> {
    require(value > 0.0, field, with_unit(value, unit), "must be > 0")
}

fn non_negative(field: &str, value: f64, unit: &str) -> Result<(), MicroError> {
    require(value >= 0.0, field, with_unit(value, unit), "must be >= 0")
}

fn fraction(field: &str, value: f64) -> Result<(), MicroError> {
    require(
        (0.0..1.0).contains(&value),
        field,
        value.to_string(),
        "must satisfy 0 <= value < 1",
    )
}

fn with_unit(value: f64, unit: &str) -> String {
    if unit.is_empty() {
        value.to_string()
    } else {
        format!("{value} {unit}")
    }
}

impl MicroParams {
    /// Parses and validates a micro-parameter file's text.
    pub fn from_toml_str(text: &str) -> Result<MicroParams, MicroError> {
        let root: toml::Table = toml::from_str(text).map_err(|e| MicroError::Syntax {
            line_column: e.span().map(|span| line_column(text, span.start)),
            message: e.message().trim().to_string(),
        })?;

        // Unknown keys are reported before missing ones: a typo such as
        // "E_C" would otherwise surface as "missing micro.E_c", which hides
        // the line that is actually wrong.
        for key in root.keys() {
            if !TOP_KEYS.contains(&key.as_str()) {
                return Err(MicroError::UnknownKey {
                    field: key.clone(),
                    suggestion: closest_key(key, TOP_KEYS),
                });
            }
        }
        let micro = sub_table(&root, "micro")?;
        let spec = sub_table(&root, "specimen")?;
        micro.reject_unknown(MICRO_KEYS)?;
        spec.reject_unknown(SPECIMEN_KEYS)?;

        use Dimension::{Angle, Density, Dimensionless, Length, Pressure};
        let params = MicroParams {
            d_min: micro.required("D_min", Length)?,
            m_r: micro.required("m_r", Dimensionless)?,
            e_c: micro.required("E_c", Pressure)?,
            k_r: micro.required("k_r", Dimensionless)?,
            ebar_c: micro.required("Ebar_c", Pressure)?,
            kbar_r: micro.required("kbar_r", Dimensionless)?,
            mu: micro.required("mu", Dimensionless)?,
            bond_tensile_mean: micro.required("tensile_strength_mean", Pressure)?,
            bond_tensile_std: micro.required("tensile_strength_std", Pressure)?,
            bond_cohesion_mean: micro.required("cohesion_mean", Pressure)?,
            bond_cohesion_std: micro.required("cohesion_std", Pressure)?,
            bond_friction_angle: micro.required("friction_angle", Angle)?,
            lambda: micro.or_default("lambda", Dimensionless, DEFAULT_LAMBDA)?,
            density: micro.required("density", Density)?,
            local_damping: micro.or_default(
                "local_damping",
                Dimensionless,
                DEFAULT_LOCAL_DAMPING,
            )?,
            porosity: micro.or_default("porosity", Dimensionless, DEFAULT_POROSITY)?,
            seed: micro.seed("seed")?,
            specimen: parse_specimen(&spec)?,
        };
        params.validate()?;
        Ok(params)
    }

    /// Reads and parses a micro-parameter file.
    pub fn from_path(path: &Path) -> Result<MicroParams, MicroError> {
        let text = std::fs::read_to_string(path).map_err(|source| MicroError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text)
    }

    /// Checks every physical constraint. Public so that parameters built in
    /// code (e.g. by a calibration loop) go through the same gate as files.
    pub fn validate(&self) -> Result<(), MicroError> {
        positive("micro.D_min", self.d_min, "m")?;
        require(
            self.m_r >= 1.0,
            "micro.m_r",
            self.m_r.to_string(),
            "must be >= 1 (it is D_max/D_min)",
        )?;
        positive("micro.E_c", self.e_c, "Pa")?;
        positive("micro.k_r", self.k_r, "")?;
        positive("micro.Ebar_c", self.ebar_c, "Pa")?;
        positive("micro.kbar_r", self.kbar_r, "")?;
        non_negative("micro.mu", self.mu, "")?;
        non_negative("micro.tensile_strength_mean", self.bond_tensile_mean, "Pa")?;
        non_negative("micro.tensile_strength_std", self.bond_tensile_std, "Pa")?;
        non_negative("micro.cohesion_mean", self.bond_cohesion_mean, "Pa")?;
        non_negative("micro.cohesion_std", self.bond_cohesion_std, "Pa")?;
        // 90 deg exactly would make tan(phi) infinite in the bond shear
        // strength, so the upper bound is open.
        require(
            (0.0..FRAC_PI_2).contains(&self.bond_friction_angle),
            "micro.friction_angle",
            format!("{} deg", self.bond_friction_angle.to_degrees()),
            "must satisfy 0 deg <= angle < 90 deg",
        )?;
        positive("micro.lambda", self.lambda, "")?;
        positive("micro.density", self.density, "kg/m^3")?;
        fraction("micro.local_damping", self.local_damping)?;
        fraction("micro.porosity", self.porosity)?;

        let s = &self.specimen;
        positive("specimen.height", s.height, "m")?;
        for (key, value) in [
            ("specimen.diameter", s.diameter),
            ("specimen.width", s.width),
            ("specimen.depth", s.depth),
        ] {
            if let Some(v) = value {
                positive(key, v, "m")?;
            }
        }
        // Struct literals can bypass parse_specimen, so the shape rules are
        // checked again here.
        check_shape_fields(s.shape, |key| s_field(s, key).is_some())?;
        Ok(())
    }

    /// Serialises to the file format with plain SI numbers (angles as
    /// "<x> rad", since bare angles are refused on input). Parsing the
    /// result gives back an equal struct: floats are written in shortest
    /// round-trip form.
    pub fn to_toml_string(&self) -> String {
        let num = |v: f64| toml::Value::Float(v).to_string();
        let mut out = String::new();
        out.push_str("# rockdem micro-parameters, SI units\n[micro]\n");
        let mut line = |key: &str, value: String| {
            out.push_str(key);
            out.push_str(" = ");
            out.push_str(&value);
            out.push('\n');
        };
        line("D_min", num(self.d_min));
        line("m_r", num(self.m_r));
        line("E_c", num(self.e_c));
        line("k_r", num(self.k_r));
        line("Ebar_c", num(self.ebar_c));
        line("kbar_r", num(self.kbar_r));
        line("mu", num(self.mu));
        line("tensile_strength_mean", num(self.bond_tensile_mean));
        line("tensile_strength_std", num(self.bond_tensile_std));
        line("cohesion_mean", num(self.bond_cohesion_mean));
        line("cohesion_std", num(self.bond_cohesion_std));
        line(
            "friction_angle",
            toml::Value::String(format!("{} rad", self.bond_friction_angle)).to_string(),
        );
        line("lambda", num(self.lambda));
        line("density", num(self.density));
        line("local_damping", num(self.local_damping));
        line("porosity", num(self.porosity));
        let seed = match i64::try_from(self.seed) {
            Ok(i) => toml::Value::Integer(i).to_string(),
            Err(_) => toml::Value::String(self.seed.to_string()).to_string(),
        };
        line("seed", seed);

        let s = &self.specimen;
        out.push_str("\n[specimen]\n");
        let mut line = |key: &str, value: String| {
            out.push_str(key);
            out.push_str(" = ");
            out.push_str(&value);
            out.push('\n');
        };
        line(
            "shape",
            toml::Value::String(s.shape.as_str().to_string()).to_string(),
        );
        for (key, value) in [
            ("diameter", s.diameter),
            ("width", s.width),
            ("depth", s.depth),
        ] {
            if let Some(v) = value {
                line(key, num(v));
            }
        }
        line("height", num(s.height));
        out
    }
}

fn s_field(s: &Specimen, key: &str) -> Option<f64> {
    match key {
        "diameter" => s.diameter,
        "width" => s.width,
        "depth" => s.depth,
        _ => None,
    }
}

/// Which of the optional dimensions each shape needs: true = required,
/// false = must be absent. Giving a dimension the shape does not use is an
/// error rather than ignored, because the user evidently expects it to
/// matter (e.g. a "width" on a cylinder).
fn shape_rules(shape: Shape) -> [(&'static str, bool); 3] {
    match shape {
        Shape::Cylinder => [("diameter", true), ("width", false), ("depth", false)],
        Shape::Prism => [("diameter", false), ("width", true), ("depth", true)],
        Shape::Rectangle => [("diameter", false), ("width", true), ("depth", false)],
    }
}

fn check_shape_fields(shape: Shape, present: impl Fn(&str) -> bool) -> Result<(), MicroError> {
    let name = shape.as_str();
    for (key, needed) in shape_rules(shape) {
        let field = format!("specimen.{key}");
        match (needed, present(key)) {
            (true, false) => {
                return Err(MicroError::MissingKey {
                    field,
                    hint: format!(" (a {name} specimen needs it)"),
                })
            }
            (false, true) => {
                return Err(MicroError::NotApplicable {
                    field,
                    shape: name,
                    what: key,
                    hint: match (shape, key) {
                        (Shape::Cylinder, _) => " (a cylinder is sized by diameter and height)",
                        (_, "diameter") => " (use width)",
                        (Shape::Rectangle, "depth") => {
                            " (a rectangle is 2D; use shape = \"prism\" for a 3D box)"
                        }
                        _ => "",
                    },
                })
            }
            _ => {}
        }
    }
    Ok(())
}

fn parse_specimen(spec: &Section<'_>) -> Result<Specimen, MicroError> {
    let shape_text = spec.string("shape")?;
    let shape = Shape::parse(shape_text).ok_or_else(|| MicroError::UnknownShape {
        field: spec.field("shape"),
        value: shape_text.to_string(),
    })?;
    let specimen = Specimen {
        shape,
        diameter: spec.optional("diameter", Dimension::Length)?,
        width: spec.optional("width", Dimension::Length)?,
        depth: spec.optional("depth", Dimension::Length)?,
        height: spec.required("height", Dimension::Length)?,
    };
    check_shape_fields(shape, |key| spec.table.contains_key(key))?;
    Ok(specimen)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TABLE2: &str = include_str!("../calib/examples/table2.toml");

    /// table2.toml with one line replaced (or removed when `new` is empty).
    fn edited(old_prefix: &str, new: &str) -> String {
        let mut found = false;
        let lines: Vec<String> = TABLE2
            .lines()
            .filter_map(|l| {
                if l.starts_with(old_prefix) {
                    found = true;
                    (!new.is_empty()).then(|| new.to_string())
                } else {
                    Some(l.to_string())
                }
            })
            .collect();
        assert!(found, "no line starts with {old_prefix}");
        lines.join("\n")
    }

    fn err_of(text: &str) -> MicroError {
        MicroParams::from_toml_str(text).unwrap_err()
    }

    #[test]
    fn table2_parses_to_exact_si() {
        let p = MicroParams::from_toml_str(TABLE2).unwrap();
        assert_eq!(p.d_min, 2.7e-3);
        assert_eq!(p.m_r, 1.66);
        assert_eq!(p.e_c, 1.2e9);
        assert_eq!(p.k_r, 2.5);
        assert_eq!(p.ebar_c, 1.2e9);
        assert_eq!(p.kbar_r, 2.5);
        assert_eq!(p.mu, 0.55);
        assert_eq!(p.bond_tensile_mean, 3.9e6);
        assert_eq!(p.bond_tensile_std, 0.975e6);
        assert_eq!(p.bond_cohesion_mean, 3.9e6);
        assert_eq!(p.bond_cohesion_std, 0.975e6);
        assert_eq!(p.bond_friction_angle, 0.0);
        assert_eq!(p.lambda, 1.0);
        assert_eq!(p.density, 2650.0);
        assert_eq!(p.local_damping, 0.7);
        assert_eq!(p.porosity, 0.36);
        assert_eq!(p.seed, 1);
        assert_eq!(
            p.specimen,
            Specimen {
                shape: Shape::Cylinder,
                diameter: Some(0.05),
                width: None,
                depth: None,
                height: 0.1,
            }
        );
    }

    #[test]
    fn from_path_reads_shipped_file() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("calib/examples/table2.toml");
        let p = MicroParams::from_path(&path).unwrap();
        assert_eq!(p, MicroParams::from_toml_str(TABLE2).unwrap());
        let err = MicroParams::from_path(Path::new("/nonexistent/micro.toml")).unwrap_err();
        assert!(matches!(err, MicroError::Io { .. }));
        assert_eq!(err.field(), None);
    }

    #[test]
    fn defaults_apply_when_optional_keys_absent() {
        let text = edited("lambda", "");
        let text = text
            .replace("local_damping = 0.7", "")
            .replace("porosity = 0.36", "");
        let p = MicroParams::from_toml_str(&text).unwrap();
        assert_eq!((p.lambda, p.local_damping, p.porosity), (1.0, 0.7, 0.36));
    }

    #[test]
    fn missing_key_is_named() {
        let err = err_of(&edited("E_c", ""));
        assert!(matches!(err, MicroError::MissingKey { .. }), "{err}");
        assert_eq!(err.field(), Some("micro.E_c"));
        assert!(err.to_string().contains("micro.E_c"), "{err}");

        let err = err_of(&edited("height", ""));
        assert_eq!(err.field(), Some("specimen.height"));

        let err = err_of(&edited("seed", ""));
        assert_eq!(err.field(), Some("micro.seed"));

        let err = err_of("[micro]\n");
        assert_eq!(err.field(), Some("specimen"), "{err}");
    }

    #[test]
    fn unknown_key_is_named_with_suggestion() {
        let err = err_of(&edited("E_c", "E_C = \"1.2 GPa\""));
        assert_eq!(err.field(), Some("micro.E_C"));
        assert_eq!(
            err.to_string(),
            "unknown key 'micro.E_C'; did you mean 'micro.E_c'?"
        );

        let err = err_of(&edited("height", "hieght = \"100 mm\""));
        assert_eq!(err.field(), Some("specimen.hieght"));
        assert!(err.to_string().contains("did you mean 'specimen.height'"));

        let err = err_of(&format!("{TABLE2}\ncolour = \"grey\"\n"));
        assert_eq!(err.field(), Some("specimen.colour"));
        assert!(!err.to_string().contains("did you mean"), "{err}");

        let err = err_of(&TABLE2.replace("[specimen]", "[speciment]"));
        assert_eq!(err.field(), Some("speciment"));
        assert!(err.to_string().contains("did you mean 'specimen'"), "{err}");
    }

    #[test]
    fn wrong_unit_is_named() {
        let err = err_of(&edited("E_c", "E_c = \"1.2 mm\""));
        assert_eq!(err.field(), Some("micro.E_c"));
        assert_eq!(
            err.to_string(),
            "micro.E_c: unit 'mm' is a length, expected a pressure such as 'GPa'"
        );

        let err = err_of(&edited("D_min", "D_min = \"2.7 furlong\""));
        assert_eq!(err.field(), Some("micro.D_min"));
        assert!(err.to_string().contains("m, cm, mm, um"), "{err}");

        let err = err_of(&edited("friction_angle", "friction_angle = 0"));
        assert_eq!(err.field(), Some("micro.friction_angle"));
    }

    #[test]
    fn nan_is_named() {
        let err = err_of(&edited("E_c", "E_c = nan"));
        assert!(
            matches!(err, MicroError::Unit(UnitError::NonFinite { .. })),
            "{err}"
        );
        assert_eq!(err.field(), Some("micro.E_c"));

        let err = err_of(&edited("mu", "mu = \"NaN\""));
        assert_eq!(err.field(), Some("micro.mu"));

        let err = err_of(&edited("height", "height = inf"));
        assert_eq!(err.field(), Some("specimen.height"));
    }

    #[test]
    fn wrong_toml_type_is_named() {
        let err = err_of(&edited("seed", "seed = 1.5"));
        assert_eq!(err.field(), Some("micro.seed"));
        let err = err_of(&edited("seed", "seed = -1"));
        assert_eq!(err.field(), Some("micro.seed"));
        let err = err_of(&edited("shape", "shape = 3"));
        assert_eq!(err.field(), Some("specimen.shape"));
        let err = err_of(&edited("mu", "mu = true"));
        assert_eq!(err.field(), Some("micro.mu"));
        let err = err_of(&TABLE2.replace("[micro]", "micro = 3\n[micro_]"));
        assert!(err.field().is_some(), "{err}");
    }

    #[test]
    fn syntax_error_has_line_and_column() {
        let err = err_of("[micro]\nD_min = \"2.7 mm\nm_r = 1.66\n");
        match &err {
            MicroError::Syntax { line_column, .. } => {
                assert_eq!(line_column.map(|(l, _)| l), Some(2), "{err}")
            }
            other => panic!("expected a syntax error, got {other}"),
        }
        assert!(err.to_string().contains("line 2, column"), "{err}");
        assert_eq!(err.field(), None);
    }

    #[test]
    fn ranges_are_enforced() {
        let cases = [
            ("D_min", "D_min = \"0 mm\"", "micro.D_min"),
            ("D_min", "D_min = \"-2.7 mm\"", "micro.D_min"),
            ("m_r", "m_r = 0.9", "micro.m_r"),
            ("E_c", "E_c = \"0 GPa\"", "micro.E_c"),
            ("Ebar_c", "Ebar_c = \"-1 GPa\"", "micro.Ebar_c"),
            ("k_r", "k_r = 0", "micro.k_r"),
            ("mu", "mu = -0.1", "micro.mu"),
            (
                "tensile_strength_std",
                "tensile_strength_std = \"-1 MPa\"",
                "micro.tensile_strength_std",
            ),
            (
                "cohesion_std",
                "cohesion_std = \"-1 MPa\"",
                "micro.cohesion_std",
            ),
            (
                "friction_angle",
                "friction_angle = \"90 deg\"",
                "micro.friction_angle",
            ),
            (
                "friction_angle",
                "friction_angle = \"-1 deg\"",
                "micro.friction_angle",
            ),
            ("porosity", "porosity = 1.0", "micro.porosity"),
            ("porosity", "porosity = -0.1", "micro.porosity"),
            ("local_damping", "local_damping = 1", "micro.local_damping"),
            ("density", "density = 0", "micro.density"),
            ("lambda", "lambda = 0", "micro.lambda"),
            ("height", "height = \"0 mm\"", "specimen.height"),
            ("diameter", "diameter = \"-50 mm\"", "specimen.diameter"),
        ];
        for (key, line, field) in cases {
            let err = err_of(&edited(key, line));
            assert!(
                matches!(err, MicroError::OutOfRange { .. }),
                "{line}: {err}"
            );
            assert_eq!(err.field(), Some(field), "{line}: {err}");
        }
        // Boundary values that are allowed.
        for (key, line) in [
            ("m_r", "m_r = 1"),
            ("porosity", "porosity = 0"),
            ("local_damping", "local_damping = 0"),
            ("friction_angle", "friction_angle = \"89.9 deg\""),
            ("mu", "mu = 0"),
        ] {
            MicroParams::from_toml_str(&edited(key, line)).unwrap();
        }
    }

    #[test]
    fn shape_specific_dimensions() {
        let spec = |body: &str| {
            let micro = &TABLE2[..TABLE2.find("[specimen]").unwrap()];
            format!("{micro}[specimen]\n{body}\n")
        };
        let err = err_of(&spec("shape = \"cylinder\"\nheight = 0.1"));
        assert_eq!(err.field(), Some("specimen.diameter"), "{err}");
        let err = err_of(&spec(
            "shape = \"cylinder\"\ndiameter = 0.05\nwidth = 0.05\nheight = 0.1",
        ));
        assert_eq!(err.field(), Some("specimen.width"), "{err}");
        let err = err_of(&spec("shape = \"prism\"\nwidth = 0.05\nheight = 0.1"));
        assert_eq!(err.field(), Some("specimen.depth"), "{err}");
        let err = err_of(&spec("shape = \"rectangle\"\nheight = 0.1"));
        assert_eq!(err.field(), Some("specimen.width"), "{err}");
        let err = err_of(&spec(
            "shape = \"rectangle\"\nwidth = 0.05\ndepth = 0.05\nheight = 0.1",
        ));
        assert_eq!(err.field(), Some("specimen.depth"), "{err}");
        let err = err_of(&spec("shape = \"cube\"\nwidth = 0.05\nheight = 0.1"));
        assert!(matches!(err, MicroError::UnknownShape { .. }), "{err}");
        assert_eq!(err.field(), Some("specimen.shape"));

        let p = MicroParams::from_toml_str(&spec(
            "shape = \"prism\"\nwidth = \"50 mm\"\ndepth = \"25 mm\"\nheight = \"100 mm\"",
        ))
        .unwrap();
        assert_eq!(p.specimen.shape, Shape::Prism);
        assert_eq!(
            (p.specimen.width, p.specimen.depth),
            (Some(0.05), Some(0.025))
        );
        let p = MicroParams::from_toml_str(&spec(
            "shape = \"rectangle\"\nwidth = \"50 mm\"\nheight = \"100 mm\"",
        ))
        .unwrap();
        assert_eq!(p.specimen.shape, Shape::Rectangle);
    }

    #[test]
    fn round_trip() {
        let p = MicroParams::from_toml_str(TABLE2).unwrap();
        let text = p.to_toml_string();
        assert_eq!(MicroParams::from_toml_str(&text).unwrap(), p, "{text}");

        // Values with no short decimal form, a non-zero angle, a seed that
        // TOML integers cannot hold, and the other shapes.
        let mut q = p.clone();
        q.d_min = 1.0 / 3.0 * 1e-3;
        q.e_c = std::f64::consts::PI * 1e9;
        q.bond_friction_angle = 27.5f64.to_radians();
        q.porosity = 1e-7;
        q.seed = u64::MAX;
        q.specimen = Specimen {
            shape: Shape::Prism,
            diameter: None,
            width: Some(0.05),
            depth: Some(0.025),
            height: 0.1,
        };
        q.validate().unwrap();
        let text = q.to_toml_string();
        assert_eq!(MicroParams::from_toml_str(&text).unwrap(), q, "{text}");
    }

    #[test]
    fn validate_catches_struct_built_in_code() {
        let mut p = MicroParams::from_toml_str(TABLE2).unwrap();
        p.e_c = f64::NAN;
        assert_eq!(p.validate().unwrap_err().field(), Some("micro.E_c"));
        let mut p = MicroParams::from_toml_str(TABLE2).unwrap();
        p.specimen.diameter = None;
        assert_eq!(p.validate().unwrap_err().field(), Some("specimen.diameter"));
    }
}
