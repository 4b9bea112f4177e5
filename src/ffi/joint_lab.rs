//! The joint tests behind `rd_test_closure` and `rd_test_direct_shear` (Mehranpour & Kulatilake 2017, section
//! 5): a specimen from `rd_specimen_generate` cut by one horizontal smooth joint, closed normally or sheared.
//! As for the strength tests, the numbers come back in versioned `#[repr(C)]` structs of scalars. A curve's
//! length is known only once its test has run, and part of the closure curve only after the intact specimen's
//! run, so curves are handed whole to an optional callback of the options (what it is handed lives for the
//! call), rather than into a caller buffer that would have to be sized by a guess; direct shear's per-run
//! records, one per normal stress the caller gave, go into a caller array of that length, like
//! rd_test_triaxial's peaks.

use std::ffi::c_void;
use std::mem::MaybeUninit;

use super::joint::{joint_params, joint_rule, rd_joint_params, rd_joint_rule};
use super::lab::{rd_progress_fn, rd_specimen, reporter, specimen_ref, AnySpecimen};
use super::{
    array_in, array_out, dispatch, guard, rd_status, struct_size, versioned_in, versioned_slot,
    write, FfiError, FfiResult, Versioned,
};
use crate::error::positive;
use crate::lab::closure::{ClosureFit, ClosurePoint};
use crate::lab::shear::{ShearPoint, ShearRun};
use crate::lab::{
    closure, direct_shear, ClosureOptions, ClosureResult, LoadingOptions, ShearOptions, ShearResult,
};

// ---- closure ------------------------------------------------------------------------------------------------

/// One recorded point of the jointed specimen's closure test.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct rd_closure_point {
    /// Steps since the loading started.
    pub step: u64,
    /// Axial stress [Pa].
    pub stress: f64,
    /// Shortening of the jointed specimen [m].
    pub deformation: f64,
    /// Mean closure of the joint's contacts that carry load [m].
    pub contact_closure: f64,
    /// The jointed minus the intact specimen's shortening at this stress [m], as the lab measures closure.
    pub lab_closure: f64,
}

impl From<&ClosurePoint> for rd_closure_point {
    fn from(p: &ClosurePoint) -> Self {
        rd_closure_point {
            step: p.step,
            stress: p.stress,
            deformation: p.deformation,
            contact_closure: p.contact_closure,
            lab_closure: p.lab_closure,
        }
    }
}

/// Called once, after the test, with the whole curve of the jointed specimen (`count` points in the order
/// recorded, valid only during the call), on the calling thread; `user` is rd_closure_options.curve_user. It
/// must return normally (no longjmp, no C++ exception).
pub type rd_closure_curve_fn =
    Option<unsafe extern "C" fn(points: *const rd_closure_point, count: usize, user: *mut c_void)>;

/// How the joint is closed: the specimen cut at mid-height by a horizontal joint (Joint Sides Checking), and
/// the same specimen intact, each compressed between frictionless platens to `max_stress`.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct rd_closure_options {
    /// sizeof(rd_closure_options), set by rd_closure_options_default.
    pub struct_size: u32,
    /// Each specimen is loaded until the axial stress reaches this [Pa]; one that fails first is an error.
    pub max_stress: f64,
    /// The fits use the points above this fraction of max_stress, in [0, 1).
    pub fit_from: f64,
    /// Axial strain rate of the platens [1/s].
    pub strain_rate: f64,
    /// Steps between two recorded points.
    pub record_every: u64,
    /// Optional (NULL = none): receives the curve.
    pub curve: rd_closure_curve_fn,
    pub curve_user: *mut c_void,
    /// Optional (NULL = none): every recorded point of the jointed, then of the intact specimen, as it is
    /// reached (`step` starts again at the intact run).
    pub progress: rd_progress_fn,
    pub progress_user: *mut c_void,
    /// Density scaling, as rd_loading_options.density_scaling (0.9 by default, 0 for the true inertia).
    pub density_scaling: f64,
}

impl Versioned for rd_closure_options {}

fn closure_defaults() -> rd_closure_options {
    let d = ClosureOptions::default();
    rd_closure_options {
        struct_size: struct_size::<rd_closure_options>(),
        max_stress: d.max_stress,
        fit_from: d.fit_from,
        strain_rate: d.loading.strain_rate,
        record_every: d.loading.record_every,
        curve: None,
        curve_user: std::ptr::null_mut(),
        progress: None,
        progress_user: std::ptr::null_mut(),
        density_scaling: super::lab::density_scaling_out(d.loading.density_scaling),
    }
}

/// Fills `out` with the kernel's closure defaults (to 2 MPa, fits above a tenth of it, strain rate 0.2 /s, a
/// point every 50 steps, no callbacks, density scaling to the 0.9 quantile) and its struct_size.
#[no_mangle]
pub extern "C" fn rd_closure_options_default(out: *mut rd_closure_options) -> rd_status {
    guard(|| write(out, "out", closure_defaults()))
}

/// `sigma = a exp(b D)` fitted by least squares on `ln sigma` against the closure D, and a straight line
/// `sigma = linear_stiffness D + c` through the same points: the SJCM closes linearly, the MSJCM
/// exponentially.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct rd_closure_fit {
    /// [Pa].
    pub a: f64,
    /// [1/m]: the MSJCM's B^J for a joint that follows it.
    pub b: f64,
    /// Coefficient of determination of `ln sigma` against D.
    pub r2: f64,
    /// Slope of the straight line [Pa/m].
    pub linear_stiffness: f64,
    pub linear_r2: f64,
    /// Points the fits used.
    pub points: u64,
}

impl From<&ClosureFit> for rd_closure_fit {
    fn from(f: &ClosureFit) -> Self {
        rd_closure_fit {
            a: f.a,
            b: f.b,
            r2: f.r2,
            linear_stiffness: f.linear_stiffness,
            linear_r2: f.linear_r2,
            points: f.points as u64,
        }
    }
}

/// Joint normal closure, read two ways and fitted each: from the joint's contacts (what the model integrates)
/// and as the lab measures it (jointed minus intact shortening at equal stress).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct rd_closure_result {
    /// Set to sizeof(rd_closure_result) before the call.
    pub struct_size: u32,
    /// The fits of the contacts' mean closure.
    pub contact_fit: rd_closure_fit,
    /// The fits of the lab's closure.
    pub lab_fit: rd_closure_fit,
    /// Nominal cross-section [m^2] (2D: m per unit thickness).
    pub area: f64,
    /// Smooth-joint contacts when the joint was installed.
    pub joint_contacts: u64,
    /// Bonds broken in the jointed specimen, by mode.
    pub breaks_tension: u64,
    pub breaks_shear: u64,
    pub balls: u64,
    /// Points of the curve handed to rd_closure_options.curve.
    pub curve_points: u64,
    /// Steps of both runs.
    pub steps: u64,
    pub wall_s: f64,
}

impl Versioned for rd_closure_result {}

impl From<&ClosureResult> for rd_closure_result {
    fn from(r: &ClosureResult) -> Self {
        rd_closure_result {
            struct_size: struct_size::<Self>(),
            contact_fit: (&r.contact_fit).into(),
            lab_fit: (&r.lab_fit).into(),
            area: r.area,
            joint_contacts: r.joint_contacts as u64,
            breaks_tension: r.breaks.tension as u64,
            breaks_shear: r.breaks.shear as u64,
            balls: r.balls as u64,
            curve_points: r.curve.len() as u64,
            steps: r.steps,
            wall_s: r.wall_s,
        }
    }
}

/// Closes the joint `joint` (with the MSJCM's B^J > 0, or the SJCM's B^J = 0) at the mid-height of a copy of
/// the specimen, and compresses an intact copy for the lab's reading; `options` NULL takes the defaults of
/// rd_closure_options_default. Bad options or joint parameters are RD_INVALID_ARGUMENT naming the field
/// (`max_stress`, `joint.kn_min`); a specimen that fails or reaches the strain limit before max_stress is
/// RD_INVALID_ARGUMENT naming max_stress; RD_UNSTABLE if the loading could not advance.
#[no_mangle]
pub extern "C" fn rd_test_closure(
    specimen: *const rd_specimen,
    joint: *const rd_joint_params,
    options: *const rd_closure_options,
    out: *mut rd_closure_result,
) -> rd_status {
    guard(|| {
        let s = specimen_ref(specimen, "specimen")?;
        let joint = joint_params(versioned_in(joint, "joint")?)?;
        let o = if options.is_null() {
            closure_defaults()
        } else {
            *versioned_in(options, "options")?
        };
        let kernel = ClosureOptions {
            max_stress: o.max_stress,
            fit_from: o.fit_from,
            loading: LoadingOptions {
                strain_rate: o.strain_rate,
                record_every: o.record_every,
                density_scaling: super::lab::density_scaling_in(o.density_scaling),
                ..ClosureOptions::default().loading
            },
        };
        let mut progress = reporter(o.progress, o.progress_user);
        let slot = versioned_slot(out, "out")?;
        let r = dispatch!(AnySpecimen, s, s => closure(s, &joint, &kernel, &mut progress)?);
        if let Some(f) = o.curve {
            let points: Vec<rd_closure_point> = r.curve.iter().map(Into::into).collect();
            // SAFETY: header contract: a non-NULL curve is a function of this type, and it returns normally;
            // `points` lives across the call, `curve_user` is the caller's own.
            unsafe { f(points.as_ptr(), points.len(), o.curve_user) };
        }
        slot.write((&r).into());
        Ok(())
    })
}

// ---- direct shear -------------------------------------------------------------------------------------------

/// One recorded point of a direct-shear run.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct rd_shear_point {
    /// Steps since shearing began.
    pub step: u64,
    /// Displacement of the upper box [m].
    pub shear_displacement: f64,
    /// The upper box's force along the shear over the nominal joint area [Pa].
    pub shear_stress: f64,
    /// The lid's rise since shearing began [m], dilation positive.
    pub normal_displacement: f64,
    /// The normal stress the lid carries [Pa].
    pub normal_stress: f64,
    /// The joint's own stresses: its contacts' forces on the upper side over the nominal area [Pa], the shear
    /// stress as resistance to the upper box's motion.
    pub joint_normal_stress: f64,
    pub joint_shear_stress: f64,
}

impl From<&ShearPoint> for rd_shear_point {
    fn from(p: &ShearPoint) -> Self {
        rd_shear_point {
            step: p.step,
            shear_displacement: p.shear_displacement,
            shear_stress: p.shear_stress,
            normal_displacement: p.normal_displacement,
            normal_stress: p.normal_stress,
            joint_normal_stress: p.joint_normal_stress,
            joint_shear_stress: p.joint_shear_stress,
        }
    }
}

/// What one run of direct shear, at one normal stress, gave.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct rd_shear_run {
    /// The normal stress the lid held [Pa].
    pub normal_stress: f64,
    /// How far the run sheared [m]: see rd_shear_options.slip_multiple.
    pub shear_displacement: f64,
    /// Initial slope of shear stress against shear displacement (secant to half the peak) [Pa/m].
    pub shear_stiffness: f64,
    /// Peak shear stress [Pa].
    pub peak_shear: f64,
    /// Mean shear stress over the last fifth of the shear displacement [Pa].
    pub residual_shear: f64,
    /// The same mean of the joint's own shear stress [Pa]. The walls' measure (residual_shear) also carries
    /// the drag of local damping on the moving upper half, so it reads higher the faster the box moves; the
    /// joint's own does not.
    pub joint_residual_shear: f64,
    /// Bonds broken during the run, by mode.
    pub breaks_tension: u64,
    pub breaks_shear: u64,
    /// Bond breaks within one largest ball diameter of the joint.
    pub breaks_near_joint: u64,
    /// Smooth-joint contacts when the joint was installed.
    pub joint_contacts: u64,
    /// Points of the run's curve handed to rd_shear_options.curve.
    pub curve_points: u64,
    pub steps: u64,
}

impl From<&ShearRun> for rd_shear_run {
    fn from(r: &ShearRun) -> Self {
        rd_shear_run {
            normal_stress: r.normal_stress,
            shear_displacement: r.shear_displacement,
            shear_stiffness: r.shear_stiffness,
            peak_shear: r.peak_shear,
            residual_shear: r.residual_shear,
            joint_residual_shear: r.joint_residual_shear,
            breaks_tension: r.breaks.tension as u64,
            breaks_shear: r.breaks.shear as u64,
            breaks_near_joint: r.breaks_near_joint as u64,
            joint_contacts: r.joint_contacts as u64,
            curve_points: r.curve.len() as u64,
            steps: r.steps,
        }
    }
}

/// Called once per run, after the test and in the order of the normal stresses (`run` indexes
/// rd_shear_options.normal_stresses), with the run's whole curve (`count` points in the order recorded, valid
/// only during the call), on the calling thread; `user` is rd_shear_options.curve_user. It must return
/// normally (no longjmp, no C++ exception).
pub type rd_shear_curve_fn = Option<
    unsafe extern "C" fn(
        run: usize,
        points: *const rd_shear_point,
        count: usize,
        user: *mut c_void,
    ),
>;

/// How the joint is sheared: one run per normal stress, each on a copy of the specimen cut by a horizontal
/// joint and held in a shear box of walls split at the joint, the upper box moving along x while the lid's
/// servo holds the normal stress.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct rd_shear_options {
    /// sizeof(rd_shear_options), set by rd_shear_options_default.
    pub struct_size: u32,
    /// The normal stresses [Pa], one run each, positive and none twice; two or more give the friction
    /// angles. The default points to the library's own array holding 1 MPa.
    pub normal_stresses: *const f64,
    /// Elements of normal_stresses, at least 1.
    pub normal_stress_count: usize,
    /// Each run shears at least this far [m], and on to slip_multiple mu^J sigma_n / k_s^J where that is
    /// longer (rd_shear_run.shear_displacement says how far it went).
    pub shear_displacement: f64,
    /// Velocity of the upper box [m/s], reached after a ramp.
    pub shear_velocity: f64,
    /// Steps between two recorded points.
    pub record_every: u64,
    /// An rd_joint_rule: which contacts the joint makes smooth joints.
    pub rule: u32,
    /// Height of the joint (and of the split between the box halves) above the specimen's mid-height [m]; it
    /// must stay a tenth of the height away from the top and the bottom.
    pub joint_offset: f64,
    /// Optional (NULL = not wanted): an array of normal_stress_count elements that receives each run's record,
    /// in the order of normal_stresses.
    pub runs_out: *mut rd_shear_run,
    /// Optional (NULL = none): receives each run's curve.
    pub curve: rd_shear_curve_fn,
    pub curve_user: *mut c_void,
    /// Optional (NULL = none): every recorded point as it is reached, with the shear displacement [m] in
    /// `axial_strain` and the shear stress in `stress` (`step` starts again at each run).
    pub progress: rd_progress_fn,
    pub progress_user: *mut c_void,
    /// How many times mu^J sigma_n / k_s^J, the displacement at which the joint's contacts slide, each run
    /// shears at least, so that its residual lies past the elastic rise: 4 by default, 0 to stop at
    /// shear_displacement.
    pub slip_multiple: f64,
    /// Density scaling, as rd_loading_options.density_scaling (0 by default: the true inertia; scaled, the
    /// box drags its upper half harder and the walls read above mu sigma).
    pub density_scaling: f64,
}

impl Versioned for rd_shear_options {}

/// The normal stresses of rd_shear_options_default, which points to them: the kernel's default, 1 MPa.
static DEFAULT_NORMAL_STRESSES: [f64; 1] = [1e6];

fn shear_defaults() -> rd_shear_options {
    let d = ShearOptions::default();
    rd_shear_options {
        struct_size: struct_size::<rd_shear_options>(),
        normal_stresses: DEFAULT_NORMAL_STRESSES.as_ptr(),
        normal_stress_count: DEFAULT_NORMAL_STRESSES.len(),
        shear_displacement: d.shear_displacement,
        shear_velocity: d.shear_velocity,
        record_every: d.record_every,
        rule: rd_joint_rule::RD_JOINT_JSC as u32,
        joint_offset: d.joint_offset,
        runs_out: std::ptr::null_mut(),
        curve: None,
        curve_user: std::ptr::null_mut(),
        progress: None,
        progress_user: std::ptr::null_mut(),
        slip_multiple: d.slip_multiple,
        density_scaling: super::lab::density_scaling_out(d.density_scaling),
    }
}

/// Fills `out` with the kernel's direct-shear defaults (one run at 1 MPa, to 3 mm at 0.1 m/s, a point every
/// 100 steps, RD_JOINT_JSC, the joint at mid-height, no run records, no callbacks, the true inertia) and its
/// struct_size.
#[no_mangle]
pub extern "C" fn rd_shear_options_default(out: *mut rd_shear_options) -> rd_status {
    guard(|| write(out, "out", shear_defaults()))
}

/// The normal stresses, each positive and none twice (a repeated one would only show up as a failed friction
/// fit after every run had been made).
fn normal_stresses(o: &rd_shear_options) -> FfiResult<Vec<f64>> {
    if o.normal_stress_count == 0 {
        return Err(FfiError::invalid(
            "normal_stress_count is 0; give at least one normal stress",
        ));
    }
    let stresses = array_in(o.normal_stresses, o.normal_stress_count, "normal_stresses")?;
    for (k, &s) in stresses.iter().enumerate() {
        let at = format!("normal_stresses[{k}]");
        positive(&at, s)?;
        if stresses[..k].contains(&s) {
            return Err(FfiError::invalid(format!("{at} is {s} Pa, given twice")));
        }
    }
    Ok(stresses.to_vec())
}

/// What direct shear gave over all its runs; the fits over the normal stresses are NaN with a single one.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct rd_shear_result {
    /// Set to sizeof(rd_shear_result) before the call.
    pub struct_size: u32,
    /// Friction angle [rad] and cohesion [Pa] of the least-squares line through the residual shear stresses
    /// (the walls' measure) against the normal stress, and its coefficient of determination.
    pub friction_angle_rad: f64,
    pub cohesion: f64,
    pub r2: f64,
    /// The same angle [rad] from the peak shear stresses.
    pub peak_friction_angle_rad: f64,
    /// The same angle [rad] from the joint's own residual shear stresses.
    pub joint_friction_angle_rad: f64,
    /// Nominal joint area [m^2] (2D: m per unit thickness).
    pub area: f64,
    /// Runs made, one per normal stress.
    pub runs: u64,
    /// Bonds broken over all runs, by mode.
    pub breaks_tension: u64,
    pub breaks_shear: u64,
    pub balls: u64,
    /// Steps over all runs.
    pub steps: u64,
    pub wall_s: f64,
}

impl Versioned for rd_shear_result {}

impl From<&ShearResult> for rd_shear_result {
    fn from(r: &ShearResult) -> Self {
        let nan = |x: Option<f64>| x.unwrap_or(f64::NAN);
        rd_shear_result {
            struct_size: struct_size::<Self>(),
            friction_angle_rad: nan(r.friction_angle),
            cohesion: nan(r.cohesion),
            r2: nan(r.r2),
            peak_friction_angle_rad: nan(r.peak_friction_angle),
            joint_friction_angle_rad: nan(r.joint_friction_angle),
            area: r.area,
            runs: r.runs.len() as u64,
            breaks_tension: r.runs.iter().map(|run| run.breaks.tension as u64).sum(),
            breaks_shear: r.runs.iter().map(|run| run.breaks.shear as u64).sum(),
            balls: r.balls as u64,
            steps: r.steps,
            wall_s: r.wall_s,
        }
    }
}

/// Shears the joint `joint` in a copy of the specimen (a rectangle in 2D, a prism in 3D; a 3D cylinder or a
/// disc is refused naming specimen.shape) once per normal stress; `options` NULL takes the defaults of
/// rd_shear_options_default. Bad options or joint parameters are RD_INVALID_ARGUMENT naming the field
/// (`shear_velocity`, `normal_stresses[1]`, `rule`, `joint.ks`); a lid that cannot reach its normal stress is
/// RD_INVALID_ARGUMENT naming normal_stress; RD_UNSTABLE if the shearing could not advance.
#[no_mangle]
pub extern "C" fn rd_test_direct_shear(
    specimen: *const rd_specimen,
    joint: *const rd_joint_params,
    options: *const rd_shear_options,
    out: *mut rd_shear_result,
) -> rd_status {
    guard(|| {
        let s = specimen_ref(specimen, "specimen")?;
        let joint = joint_params(versioned_in(joint, "joint")?)?;
        let o = if options.is_null() {
            shear_defaults()
        } else {
            *versioned_in(options, "options")?
        };
        let kernel = ShearOptions {
            normal_stresses: normal_stresses(&o)?,
            shear_displacement: o.shear_displacement,
            shear_velocity: o.shear_velocity,
            record_every: o.record_every,
            rule: joint_rule(o.rule, "rule")?,
            joint_offset: o.joint_offset,
            slip_multiple: o.slip_multiple,
            density_scaling: super::lab::density_scaling_in(o.density_scaling),
        };
        let runs_out: Option<&mut [MaybeUninit<rd_shear_run>]> = if o.runs_out.is_null() {
            None
        } else {
            Some(array_out(o.runs_out, o.normal_stress_count, "runs_out")?)
        };
        let mut progress = reporter(o.progress, o.progress_user);
        let slot = versioned_slot(out, "out")?;
        let r = dispatch!(AnySpecimen, s, s => direct_shear(s, &joint, &kernel, &mut progress)?);
        for (slot, run) in runs_out.into_iter().flatten().zip(&r.runs) {
            slot.write(run.into());
        }
        if let Some(f) = o.curve {
            for (k, run) in r.runs.iter().enumerate() {
                let points: Vec<rd_shear_point> = run.curve.iter().map(Into::into).collect();
                // SAFETY: header contract: a non-NULL curve is a function of this type, and it returns
                // normally; `points` lives across the call, `curve_user` is the caller's own.
                unsafe { f(k, points.as_ptr(), points.len(), o.curve_user) };
            }
        }
        slot.write((&r).into());
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_options_are_the_kernels() {
        let (c, k) = (closure_defaults(), ClosureOptions::default());
        assert_eq!(
            (c.max_stress, c.fit_from, c.strain_rate, c.record_every),
            (
                k.max_stress,
                k.fit_from,
                k.loading.strain_rate,
                k.loading.record_every
            )
        );
        let (s, k) = (shear_defaults(), ShearOptions::default());
        assert_eq!(normal_stresses(&s).unwrap(), k.normal_stresses);
        assert_eq!(joint_rule(s.rule, "rule").unwrap(), k.rule);
        assert_eq!(
            (
                s.shear_displacement,
                s.shear_velocity,
                s.record_every,
                s.joint_offset
            ),
            (
                k.shear_displacement,
                k.shear_velocity,
                k.record_every,
                k.joint_offset
            )
        );
    }
}
