//! Helpers the lab tests in 2D and 3D share.

use rockdem::lab::TriaxialResult;
use rockdem::micro::MicroParams;

pub fn table2() -> MicroParams {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("calib/examples/table2.toml");
    MicroParams::from_path(&path).unwrap()
}

/// `m` with every modulus (contact, bond, packing), strength and the density doubled: with genesis's
/// isotropic stress doubled too, the same history with every force doubled (see the tests that use it).
pub fn doubled(m: &MicroParams) -> MicroParams {
    MicroParams {
        e_c: 2.0 * m.e_c,
        ebar_c: 2.0 * m.ebar_c,
        genesis_modulus: m.genesis_modulus.map(|e| 2.0 * e),
        bond_tensile_mean: 2.0 * m.bond_tensile_mean,
        bond_tensile_std: 2.0 * m.bond_tensile_std,
        bond_cohesion_mean: 2.0 * m.bond_cohesion_mean,
        bond_cohesion_std: 2.0 * m.bond_cohesion_std,
        density: 2.0 * m.density,
        ..m.clone()
    }
}

/// The fit of a triaxial (biaxial) test is the Mohr-Coulomb line through its peaks, computed here: the
/// least-squares `sigma_1 = C0 + q sigma_3`, `sin phi = (q - 1) / (q + 1)`, `c = C0 (1 - sin phi) / (2 cos phi)`,
/// and its R^2.
pub fn assert_fit_is_mohr_coulomb(r: &TriaxialResult) {
    let x: Vec<f64> = r.runs.iter().map(|run| run.confining).collect();
    let y: Vec<f64> = r.runs.iter().map(|run| run.peak).collect();
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let q = sxy / sxx;
    let c0 = my - q * mx;
    let residual: f64 = x
        .iter()
        .zip(&y)
        .map(|(a, b)| (b - c0 - q * a).powi(2))
        .sum();
    let r2 = 1.0 - residual / y.iter().map(|b| (b - my).powi(2)).sum::<f64>();
    let sin_phi = (q - 1.0) / (q + 1.0);
    let phi = sin_phi.asin();
    let cohesion = c0 * (1.0 - sin_phi) / (2.0 * phi.cos());
    println!(
        "fit: phi {:.3} deg (by hand {:.3}), c {:.4e} Pa (by hand {cohesion:.4e}), R^2 {:.5} (by hand {r2:.5})",
        r.friction_angle.to_degrees(),
        phi.to_degrees(),
        r.cohesion,
        r.r2
    );
    assert!((r.friction_angle - phi).abs() < 1e-9);
    assert!((r.cohesion / cohesion - 1.0).abs() < 1e-9);
    assert!((r.r2 - r2).abs() < 1e-9);
}
