//! Least-squares fits used when reading macro-properties off simulated
//! tests: the Mohr–Coulomb envelope from triaxial peaks, and exponential
//! trends.
//!
//! Both reduce to a straight-line fit. It is solved from centred sums
//! (Σ(x-x̄)(y-ȳ) / Σ(x-x̄)²) rather than the textbook Σxy - n x̄ ȳ form,
//! because confining stresses are ~1e6..1e8 Pa with comparatively small
//! spreads, and the uncentred form then cancels most significant digits.

/// Why a fit could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    #[error("{x_name} has {x_len} values but {y_name} has {y_len}")]
    LengthMismatch {
        x_name: &'static str,
        x_len: usize,
        y_name: &'static str,
        y_len: usize,
    },
    #[error("{name}[{index}] = {value} is not finite")]
    NonFinite {
        name: &'static str,
        index: usize,
        value: f64,
    },
    #[error(
        "need at least 2 distinct {name} values to fit a line, got {distinct} distinct among {len}"
    )]
    TooFewDistinct {
        name: &'static str,
        distinct: usize,
        len: usize,
    },
    #[error("{name}[{index}] = {value}: must be > 0 to take its logarithm")]
    NonPositive {
        name: &'static str,
        index: usize,
        value: f64,
    },
    #[error(
        "fitted slope d(sigma_1)/d(sigma_3) = {b} is below 1, so there is no non-negative \
         friction angle; check that peaks rise with confinement"
    )]
    NoFriction { b: f64 },
    #[error("fitted intercept sigma_c = {a} Pa is negative, so the cohesion would be negative")]
    NegativeCohesion { a: f64 },
}

/// Straight line y = intercept + slope x with its coefficient of
/// determination.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    pub intercept: f64,
    pub slope: f64,
    pub r2: f64,
}

/// Mohr–Coulomb envelope fitted to triaxial peaks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MohrCoulomb {
    /// Friction angle phi (rad).
    pub friction_angle: f64,
    /// Cohesion c (Pa).
    pub cohesion: f64,
    /// Intercept of sigma_1 = a + b sigma_3: the fitted UCS (Pa).
    pub a: f64,
    /// Slope of sigma_1 = a + b sigma_3: (1 + sin phi) / (1 - sin phi).
    pub b: f64,
    /// Coefficient of determination of the sigma_1 line.
    pub r2: f64,
}

/// Mean with one correction pass: the second sum of residuals recovers the
/// rounding error of the first, which matters when values share a large
/// offset.
fn mean(v: &[f64]) -> f64 {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    m + v.iter().map(|x| x - m).sum::<f64>() / n
}

fn check_finite(name: &'static str, v: &[f64]) -> Result<(), FitError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(FitError::NonFinite {
            name,
            index,
            value: v[index],
        }),
        None => Ok(()),
    }
}

/// Ordinary least-squares line through (x, y). `x_name` / `y_name` only
/// label errors.
pub fn linear_fit(
    x_name: &'static str,
    x: &[f64],
    y_name: &'static str,
    y: &[f64],
) -> Result<Line, FitError> {
    if x.len() != y.len() {
        return Err(FitError::LengthMismatch {
            x_name,
            x_len: x.len(),
            y_name,
            y_len: y.len(),
        });
    }
    check_finite(x_name, x)?;
    check_finite(y_name, y)?;
    // Exact comparison is right here: any two different values make the
    // slope determined; near-equal ones are a conditioning issue, not a
    // singularity, and the centred sums handle them.
    let mut distinct: Vec<f64> = x.to_vec();
    distinct.sort_by(f64::total_cmp);
    distinct.dedup();
    if distinct.len() < 2 {
        return Err(FitError::TooFewDistinct {
            name: x_name,
            distinct: distinct.len(),
            len: x.len(),
        });
    }

    let mx = mean(x);
    let my = mean(y);
    let mut sxx = 0.0;
    let mut sxy = 0.0;
    let mut syy = 0.0;
    for (&xi, &yi) in x.iter().zip(y) {
        let dx = xi - mx;
        let dy = yi - my;
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;

    let ss_res: f64 = x
        .iter()
        .zip(y)
        .map(|(&xi, &yi)| {
            let r = yi - (intercept + slope * xi);
            r * r
        })
        .sum();
    // With constant y the line y = ȳ is exact and R² = 0/0; report a
    // perfect fit rather than NaN so callers can compare it.
    let r2 = if syy > 0.0 { 1.0 - ss_res / syy } else { 1.0 };
    Ok(Line {
        intercept,
        slope,
        r2,
    })
}

/// Fits the Mohr–Coulomb envelope sigma_1 = a + b sigma_3 to triaxial peak
/// stresses (compression positive) and converts it to (phi, c).
pub fn mohr_coulomb_from_peaks(confining: &[f64], peak: &[f64]) -> Result<MohrCoulomb, FitError> {
    let line = linear_fit("confining", confining, "peak", peak)?;
    let (a, b) = (line.intercept, line.slope);
    if b < 1.0 {
        return Err(FitError::NoFriction { b });
    }
    if a < 0.0 {
        return Err(FitError::NegativeCohesion { a });
    }
    // b = (1+sin phi)/(1-sin phi) gives sin phi = (b-1)/(b+1) and
    // cos phi = 2 sqrt(b)/(b+1). Using atan2 of those and c = a/(2 sqrt b)
    // (equal to a (1 - sin phi)/(2 cos phi)) avoids asin's loss of accuracy
    // as phi approaches 90 deg and the round trip through sin and cos.
    let root_b = b.sqrt();
    let friction_angle = (b - 1.0).atan2(2.0 * root_b);
    let cohesion = a / (2.0 * root_b);
    Ok(MohrCoulomb {
        friction_angle,
        cohesion,
        a,
        b,
        r2: line.r2,
    })
}

/// Fits y = A exp(B x) by a straight line through (x, ln y). Returns
/// (A, B, R²), with R² that of the log-linear fit, which is the one the
/// parameters minimise.
pub fn exp_fit(x: &[f64], y: &[f64]) -> Result<(f64, f64, f64), FitError> {
    check_finite("y", y)?;
    if let Some(index) = y.iter().position(|&v| v <= 0.0) {
        return Err(FitError::NonPositive {
            name: "y",
            index,
            value: y[index],
        });
    }
    let ln_y: Vec<f64> = y.iter().map(|v| v.ln()).collect();
    let line = linear_fit("x", x, "y", &ln_y)?;
    Ok((line.intercept.exp(), line.slope, line.r2))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        ((a - b) / b).abs()
    }

    #[test]
    fn mohr_coulomb_recovers_phi_and_c() {
        let phi = 30f64.to_radians();
        let c = 2.0e6;
        let s = phi.sin();
        let b = (1.0 + s) / (1.0 - s);
        let a = 2.0 * c * phi.cos() / (1.0 - s);
        let confining = [0.0, 5.0e6, 10.0e6, 20.0e6];
        let peak: Vec<f64> = confining.iter().map(|s3| a + b * s3).collect();
        let mc = mohr_coulomb_from_peaks(&confining, &peak).unwrap();
        assert!(rel(mc.friction_angle, phi) < 1e-12, "{mc:?}");
        assert!(rel(mc.cohesion, c) < 1e-12, "{mc:?}");
        assert!(rel(mc.a, a) < 1e-12 && rel(mc.b, b) < 1e-12, "{mc:?}");
        assert!((mc.r2 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn mohr_coulomb_is_stable_with_large_offset() {
        // Confining stresses clustered far from zero are where uncentred
        // sums lose their digits.
        let (a, b) = (50.0e6, 4.0);
        let confining = [100.0e6, 100.001e6, 100.002e6, 100.003e6];
        let peak: Vec<f64> = confining.iter().map(|s3| a + b * s3).collect();
        let mc = mohr_coulomb_from_peaks(&confining, &peak).unwrap();
        assert!(rel(mc.b, b) < 1e-7, "{mc:?}");
    }

    #[test]
    fn mohr_coulomb_r2_below_one_for_scatter() {
        let confining = [0.0, 5.0e6, 10.0e6, 20.0e6];
        let peak = [60.0e6, 76.0e6, 88.0e6, 122.0e6];
        let mc = mohr_coulomb_from_peaks(&confining, &peak).unwrap();
        assert!(mc.r2 > 0.9 && mc.r2 < 1.0, "{mc:?}");
        assert!(mc.friction_angle > 0.0 && mc.cohesion > 0.0);
    }

    #[test]
    fn mohr_coulomb_errors() {
        assert!(matches!(
            mohr_coulomb_from_peaks(&[5e6, 5e6, 5e6], &[1e7, 2e7, 3e7]),
            Err(FitError::TooFewDistinct { distinct: 1, .. })
        ));
        assert!(matches!(
            mohr_coulomb_from_peaks(&[1e6], &[1e7]),
            Err(FitError::TooFewDistinct { .. })
        ));
        assert!(matches!(
            mohr_coulomb_from_peaks(&[0.0, 1e6], &[1e7]),
            Err(FitError::LengthMismatch { .. })
        ));
        assert!(matches!(
            mohr_coulomb_from_peaks(&[0.0, 1e7], &[5e7, 5.5e7]),
            Err(FitError::NoFriction { .. })
        ));
        let err = mohr_coulomb_from_peaks(&[0.0, 1e7], &[5e7, f64::NAN]).unwrap_err();
        assert!(
            matches!(
                err,
                FitError::NonFinite {
                    name: "peak",
                    index: 1,
                    ..
                }
            ),
            "{err}"
        );
        assert!(matches!(
            mohr_coulomb_from_peaks(&[0.0, 1e7], &[-1e7, 3e7]),
            Err(FitError::NegativeCohesion { .. })
        ));
    }

    #[test]
    fn exp_fit_recovers_a_and_b() {
        let (a, b) = (2.5, -0.3);
        let x: Vec<f64> = (0..6).map(f64::from).collect();
        let y: Vec<f64> = x.iter().map(|xi| a * (b * xi).exp()).collect();
        let (fa, fb, r2) = exp_fit(&x, &y).unwrap();
        assert!(rel(fa, a) < 1e-12, "{fa}");
        assert!(rel(fb, b) < 1e-12, "{fb}");
        assert!((r2 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn exp_fit_rejects_non_positive_naming_index() {
        let err = exp_fit(&[0.0, 1.0, 2.0], &[1.0, 0.0, 2.0]).unwrap_err();
        assert_eq!(
            err,
            FitError::NonPositive {
                name: "y",
                index: 1,
                value: 0.0
            }
        );
        assert!(err.to_string().contains("y[1]"));
        let err = exp_fit(&[0.0, 1.0, 2.0], &[1.0, 2.0, -3.0]).unwrap_err();
        assert!(matches!(err, FitError::NonPositive { index: 2, .. }));
    }
}
