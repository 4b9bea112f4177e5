//! Micro-parameter files, specimen genesis and the virtual lab tests behind `rd_micro`, `rd_specimen` and
//! `rd_test_*` (the joint tests, closure and direct shear, are in `joint_lab.rs`). Results come back as
//! `#[repr(C)]` structs of scalars; a host that wants the stress-strain curve records it from the progress
//! callback, which sees every recorded point.

use std::ffi::{c_char, c_void};

use super::world::{checkpoint_bytes, io_error, rd_world, AnyWorld};
use super::{
    array_in, array_out, borrow, c_str, dispatch, free_handle, guard, new_handle, rd_status,
    struct_size, versioned_in, versioned_out, versioned_slot, FfiResult, Versioned,
};
use crate::genesis::{generate, GenesisOptions, GenesisReport, Material, Specimen, SpecimenShape};
use crate::lab::{
    brazilian, triaxial, uniaxial, BrazilianResult, LoadingOptions, Progress, TriaxialResult,
    UniaxialResult,
};
use crate::micro::MicroParams;
use crate::space::{Space, D2, D3};

/// A parsed and checked micro-parameter file (the format of `calibrate measure`).
pub struct rd_micro {
    inner: MicroParams,
}

/// A bonded specimen released from its vessel, ready for the virtual tests (which run on copies of it).
pub struct rd_specimen {
    inner: AnySpecimen,
}

pub(crate) enum AnySpecimen {
    D2(Specimen<D2>),
    D3(Specimen<D3>),
}

/// Reads a micro-parameter TOML file. RD_IO when it cannot be read, RD_INVALID_ARGUMENT naming the field
/// (`micro.E_c`, `specimen.height`) when it is wrong.
#[no_mangle]
pub extern "C" fn rd_micro_load(path: *const c_char, out: *mut *mut rd_micro) -> rd_status {
    guard(|| {
        let path = c_str(path, "path")?;
        new_handle(out, || {
            let inner = MicroParams::from_path(std::path::Path::new(path))?;
            Ok(rd_micro { inner })
        })
    })
}

/// Parses micro parameters from TOML text, as rd_micro_load does a file.
#[no_mangle]
pub extern "C" fn rd_micro_parse(toml: *const c_char, out: *mut *mut rd_micro) -> rd_status {
    guard(|| {
        let text = c_str(toml, "toml")?;
        new_handle(out, || {
            let inner = MicroParams::from_toml_str(text)?;
            Ok(rd_micro { inner })
        })
    })
}

/// Frees micro parameters; NULL is a no-op.
#[no_mangle]
pub extern "C" fn rd_micro_free(micro: *mut rd_micro) {
    free_handle(micro)
}

fn specimen_of<S: Space>(
    material: &Material,
    shape: SpecimenShape,
    threads: usize,
) -> FfiResult<Specimen<S>> {
    let options = GenesisOptions {
        threads,
        ..GenesisOptions::default()
    };
    Ok(generate::<S>(material, shape, &options)?)
}

/// Genesis of the specimen the micro file describes, or of the Brazilian disc cut from it.
fn generate_specimen(
    micro: *const rd_micro,
    dim: u32,
    threads: usize,
    disc: bool,
    out: *mut *mut rd_specimen,
) -> FfiResult<()> {
    let micro = &borrow(micro, "micro")?.inner;
    new_handle(out, || {
        let shape = SpecimenShape::from_micro(micro, dim as usize)?;
        let shape = if disc { shape.brazilian_disc() } else { shape };
        let material = Material::from_micro(micro);
        // from_micro has refused any dimension but 2 and 3.
        let inner = match dim {
            2 => AnySpecimen::D2(specimen_of(&material, shape, threads)?),
            _ => AnySpecimen::D3(specimen_of(&material, shape, threads)?),
        };
        Ok(rd_specimen { inner })
    })
}

/// Generates the bonded specimen of a micro file in `dim` = 2 or 3 dimensions (a 3D cylinder becomes its axial
/// section in 2D), with P&C 2004's genesis and the file's seed; `threads` as in rd_world_new. The same file
/// and seed give the same specimen, bit for bit, for any thread count, as `calibrate measure` does.
#[no_mangle]
pub extern "C" fn rd_specimen_generate(
    micro: *const rd_micro,
    dim: u32,
    threads: usize,
    out: *mut *mut rd_specimen,
) -> rd_status {
    guard(|| generate_specimen(micro, dim, threads, false, out))
}

/// Generates the Brazilian disc cut from the micro file's specimen (its diameter, half as thick), for
/// rd_test_brazilian.
#[no_mangle]
pub extern "C" fn rd_specimen_generate_disc(
    micro: *const rd_micro,
    dim: u32,
    threads: usize,
    out: *mut *mut rd_specimen,
) -> rd_status {
    guard(|| generate_specimen(micro, dim, threads, true, out))
}

/// Saves the specimen (its world, genesis report and shape) to a checkpoint file at `path`, so a host or a
/// calibration that tests one specimen many times makes it once. RD_IO when the file cannot be written.
#[no_mangle]
pub extern "C" fn rd_specimen_save(specimen: *const rd_specimen, path: *const c_char) -> rd_status {
    guard(|| {
        let path = std::path::Path::new(c_str(path, "path")?);
        dispatch!(AnySpecimen, specimen_ref(specimen, "specimen")?, s => s.save(path))
            .map_err(io_error)
    })
}

/// Creates a specimen from a file rd_specimen_save wrote, with `threads` as in rd_world_new; its tests give
/// the same results, bit for bit, as the saved specimen's. RD_IO when the file cannot be read;
/// RD_INVALID_ARGUMENT naming `checkpoint` when it is no specimen checkpoint (a world's, say), from another
/// format version, truncated or damaged. `*out` is NULL on failure.
#[no_mangle]
pub extern "C" fn rd_specimen_load(
    path: *const c_char,
    threads: usize,
    out: *mut *mut rd_specimen,
) -> rd_status {
    guard(|| {
        new_handle(out, || {
            let bytes = checkpoint_bytes(path)?;
            let inner = match crate::checkpoint::dimension::<Specimen<D2>>(&bytes)? {
                2 => AnySpecimen::D2(loaded(&bytes, threads)?),
                _ => AnySpecimen::D3(loaded(&bytes, threads)?),
            };
            Ok(rd_specimen { inner })
        })
    })
}

fn loaded<S: Space>(bytes: &[u8], threads: usize) -> crate::Result<Specimen<S>> {
    let mut s: Specimen<S> = crate::checkpoint::decode(bytes, S::DIM)?;
    s.world.set_threads(threads)?;
    Ok(s)
}

/// Frees a specimen; NULL is a no-op.
#[no_mangle]
pub extern "C" fn rd_specimen_free(specimen: *mut rd_specimen) {
    free_handle(specimen)
}

pub(crate) fn specimen_ref<'a>(s: *const rd_specimen, name: &str) -> FfiResult<&'a AnySpecimen> {
    Ok(&borrow(s, name)?.inner)
}

/// What genesis measured on the way.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct rd_genesis_report {
    /// Set to sizeof(rd_genesis_report) before the call.
    pub struct_size: u32,
    pub balls: u64,
    pub porosity: f64,
    /// Mean ball-ball contacts per ball before release.
    pub coordination: f64,
    /// Floaters that grew until held, and those removed because growing did not hold them.
    pub floaters_grown: u64,
    pub floaters_removed: u64,
    /// Mean stress on the vessel when the bonds were installed [Pa].
    pub isotropic_stress: f64,
    pub bonds: u64,
    pub steps: u64,
    /// Wall-clock time of genesis [s].
    pub wall_s: f64,
}

impl Versioned for rd_genesis_report {}

impl From<&GenesisReport> for rd_genesis_report {
    fn from(r: &GenesisReport) -> Self {
        rd_genesis_report {
            struct_size: struct_size::<Self>(),
            balls: r.balls as u64,
            porosity: r.porosity,
            coordination: r.coordination,
            floaters_grown: r.floaters_grown as u64,
            floaters_removed: r.floaters_removed as u64,
            isotropic_stress: r.isotropic_stress,
            bonds: r.bonds as u64,
            steps: r.steps,
            wall_s: r.wall_s,
        }
    }
}

/// What genesis measured (`out->struct_size` set by the caller).
#[no_mangle]
pub extern "C" fn rd_specimen_report(
    specimen: *const rd_specimen,
    out: *mut rd_genesis_report,
) -> rd_status {
    guard(|| {
        let report = dispatch!(AnySpecimen, specimen_ref(specimen, "specimen")?, s => s.report);
        versioned_out(out, "out", (&report).into())
    })
}

/// A copy of the specimen's world as a new rd_world, for a host's own loading or coupling; free it with
/// rd_world_free.
#[no_mangle]
pub extern "C" fn rd_specimen_world(
    specimen: *const rd_specimen,
    out: *mut *mut rd_world,
) -> rd_status {
    guard(|| {
        let s = specimen_ref(specimen, "specimen")?;
        new_handle(out, || {
            let inner = match s {
                AnySpecimen::D2(s) => AnyWorld::D2(s.world.clone()),
                AnySpecimen::D3(s) => AnyWorld::D3(s.world.clone()),
            };
            Ok(rd_world::new(inner))
        })
    })
}

// ---- loading ------------------------------------------------------------------------------------------------

/// One recorded point of a test, as it is reached.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct rd_progress {
    /// Steps since the loading started (triaxial: since this confining stress's run started, so it falls back
    /// when the next run begins).
    pub step: u64,
    /// Axial strain, compression positive.
    pub axial_strain: f64,
    /// Axial stress [Pa] (Brazilian: the tensile stress 2F / (pi D t)).
    pub stress: f64,
    /// Peak stress so far [Pa].
    pub peak_stress: f64,
}

/// Called at every recorded point on the calling thread; `user` is rd_loading_options.progress_user. It must
/// return normally (no longjmp, no C++ exception).
pub type rd_progress_fn =
    Option<unsafe extern "C" fn(progress: *const rd_progress, user: *mut c_void)>;

/// How a specimen is loaded (strain-controlled platens).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct rd_loading_options {
    /// sizeof(rd_loading_options), set by rd_loading_options_default.
    pub struct_size: u32,
    /// Axial strain rate of the platens [1/s].
    pub strain_rate: f64,
    /// The test stops at this axial strain if the stress has not fallen to stop_fraction of the peak before.
    pub max_strain: f64,
    /// The test stops once the stress has fallen to this fraction of the peak, in [0, 1).
    pub stop_fraction: f64,
    /// Steps between two recorded points.
    pub record_every: u64,
    /// Optional (NULL = none).
    pub progress: rd_progress_fn,
    pub progress_user: *mut c_void,
    /// Density scaling for these quasi-static tests: the balls whose own critical timestep is below this
    /// quantile of all the balls' are loaded as if heavy enough to reach it, so they no longer set the
    /// timestep; in [0, 1], 0 loads every ball with its true inertia.
    pub density_scaling: f64,
}

impl Versioned for rd_loading_options {}

/// Fills `out` with the kernel's loading defaults (strain rate 0.2 /s, max strain 0.05, stop at 0.7 of the
/// peak, a point every 50 steps, no progress callback, density scaling to the 0.9 quantile) and its
/// struct_size.
#[no_mangle]
pub extern "C" fn rd_loading_options_default(out: *mut rd_loading_options) -> rd_status {
    guard(|| {
        let d = LoadingOptions::default();
        let o = rd_loading_options {
            struct_size: struct_size::<rd_loading_options>(),
            strain_rate: d.strain_rate,
            max_strain: d.max_strain,
            stop_fraction: d.stop_fraction,
            record_every: d.record_every,
            progress: None,
            progress_user: std::ptr::null_mut(),
            density_scaling: density_scaling_out(d.density_scaling),
        };
        super::write(out, "out", o)
    })
}

/// The loading options and the progress callback they carry.
fn loading(
    options: *const rd_loading_options,
) -> FfiResult<(LoadingOptions, impl FnMut(Progress))> {
    let o = *versioned_in(options, "options")?;
    let kernel = LoadingOptions {
        strain_rate: o.strain_rate,
        max_strain: o.max_strain,
        stop_fraction: o.stop_fraction,
        record_every: o.record_every,
        density_scaling: density_scaling_in(o.density_scaling),
    };
    Ok((kernel, reporter(o.progress, o.progress_user)))
}

/// A C density-scaling quantile, 0 for none (NaN and out-of-range values are left to the kernel's check).
pub(crate) fn density_scaling_in(quantile: f64) -> Option<f64> {
    (quantile != 0.0).then_some(quantile)
}

pub(crate) fn density_scaling_out(quantile: Option<f64>) -> f64 {
    quantile.unwrap_or(0.0)
}

/// The kernel's progress handed to a C progress callback (none when `progress` is NULL).
pub(crate) fn reporter(progress: rd_progress_fn, user: *mut c_void) -> impl FnMut(Progress) {
    move |p: Progress| {
        if let Some(f) = progress {
            let point = rd_progress {
                step: p.step,
                axial_strain: p.strain,
                stress: p.stress,
                peak_stress: p.peak,
            };
            // SAFETY: header contract: a non-NULL progress is a function of this type, and it returns
            // normally; `point` lives across the call, `user` is the caller's own.
            unsafe { f(&point, user) };
        }
    }
}

/// Uniaxial compression: E is the secant modulus at 50% of the peak, nu the lateral over the axial strain
/// there, UCS the peak stress.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct rd_uniaxial_result {
    /// Set to sizeof(rd_uniaxial_result) before the call.
    pub struct_size: u32,
    /// Young's modulus E [Pa].
    pub young_modulus: f64,
    pub poisson_ratio: f64,
    /// Uniaxial compressive strength [Pa].
    pub ucs: f64,
    /// Axial strain at the peak.
    pub peak_strain: f64,
    /// Nominal cross-section [m^2] (2D: m per unit thickness).
    pub area: f64,
    /// Bonds broken during the test, by mode.
    pub breaks_tension: u64,
    pub breaks_shear: u64,
    pub balls: u64,
    /// Touching ball-ball contacts at the end.
    pub contacts: u64,
    /// Intact bonds at the start.
    pub bonds: u64,
    pub steps: u64,
    pub wall_s: f64,
}

impl Versioned for rd_uniaxial_result {}

impl From<&UniaxialResult> for rd_uniaxial_result {
    fn from(r: &UniaxialResult) -> Self {
        rd_uniaxial_result {
            struct_size: struct_size::<Self>(),
            young_modulus: r.young_modulus,
            poisson_ratio: r.poisson_ratio,
            ucs: r.ucs,
            peak_strain: r.peak_strain,
            area: r.area,
            breaks_tension: r.breaks.tension as u64,
            breaks_shear: r.breaks.shear as u64,
            balls: r.balls as u64,
            contacts: r.contacts as u64,
            bonds: r.bonds as u64,
            steps: r.steps,
            wall_s: r.wall_s,
        }
    }
}

/// Runs the uniaxial test on a copy of the specimen, which stays as it was for further tests (so do the other
/// tests). RD_UNSTABLE if the loading could not advance.
#[no_mangle]
pub extern "C" fn rd_test_uniaxial(
    specimen: *const rd_specimen,
    options: *const rd_loading_options,
    out: *mut rd_uniaxial_result,
) -> rd_status {
    guard(|| {
        let s = specimen_ref(specimen, "specimen")?;
        let (options, mut progress) = loading(options)?;
        let slot = versioned_slot(out, "out")?;
        let r = dispatch!(AnySpecimen, s, s => uniaxial(s, &options, &mut progress)?);
        slot.write((&r).into());
        Ok(())
    })
}

/// Triaxial (3D) or biaxial (2D) compression at several confining stresses, and the Mohr-Coulomb fit of the
/// peaks.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct rd_triaxial_result {
    /// Set to sizeof(rd_triaxial_result) before the call.
    pub struct_size: u32,
    /// Mohr-Coulomb friction angle [rad].
    pub friction_angle_rad: f64,
    /// Mohr-Coulomb cohesion [Pa].
    pub cohesion: f64,
    /// Coefficient of determination of the fit of sigma_1 against sigma_3.
    pub r2: f64,
    pub area: f64,
    /// Bonds broken over all runs, by mode.
    pub breaks_tension: u64,
    pub breaks_shear: u64,
    pub balls: u64,
    pub bonds: u64,
    /// Steps over all runs.
    pub steps: u64,
    pub wall_s: f64,
}

impl Versioned for rd_triaxial_result {}

impl From<&TriaxialResult> for rd_triaxial_result {
    fn from(r: &TriaxialResult) -> Self {
        rd_triaxial_result {
            struct_size: struct_size::<Self>(),
            friction_angle_rad: r.friction_angle,
            cohesion: r.cohesion,
            r2: r.r2,
            area: r.area,
            breaks_tension: r.runs.iter().map(|run| run.breaks.tension as u64).sum(),
            breaks_shear: r.runs.iter().map(|run| run.breaks.shear as u64).sum(),
            balls: r.balls as u64,
            bonds: r.bonds as u64,
            steps: r.steps,
            wall_s: r.wall_s,
        }
    }
}

/// Runs one test per confining stress (`n` >= 3 of them, distinct, `confining` [Pa]); `peaks_out` receives the `n`
/// peak axial stresses sigma_1 [Pa]. `calibrate measure triaxial` sets options.density_scaling to 0: scaled
/// inertia lets the confining walls overshoot for a moment at the peak.
#[no_mangle]
pub extern "C" fn rd_test_triaxial(
    specimen: *const rd_specimen,
    confining: *const f64,
    n: usize,
    options: *const rd_loading_options,
    peaks_out: *mut f64,
    out: *mut rd_triaxial_result,
) -> rd_status {
    guard(|| {
        let s = specimen_ref(specimen, "specimen")?;
        let confining = array_in(confining, n, "confining")?;
        let peaks = array_out(peaks_out, n, "peaks_out")?;
        let (options, mut progress) = loading(options)?;
        let slot = versioned_slot(out, "out")?;
        let r = dispatch!(AnySpecimen, s, s => triaxial(s, confining, &options, &mut progress)?);
        for (slot, run) in peaks.iter_mut().zip(&r.runs) {
            slot.write(run.peak);
        }
        slot.write((&r).into());
        Ok(())
    })
}

/// Brazilian test: the disc compressed across a diameter; sigma_t = 2 F / (pi D t) at the peak force
/// (t = 1 m in 2D).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct rd_brazilian_result {
    /// Set to sizeof(rd_brazilian_result) before the call.
    pub struct_size: u32,
    /// Tensile strength [Pa].
    pub tensile_strength: f64,
    /// Peak platen force [N] (2D: per unit thickness).
    pub peak_force: f64,
    pub breaks_tension: u64,
    pub breaks_shear: u64,
    pub balls: u64,
    pub contacts: u64,
    pub bonds: u64,
    pub steps: u64,
    pub wall_s: f64,
}

impl Versioned for rd_brazilian_result {}

impl From<&BrazilianResult> for rd_brazilian_result {
    fn from(r: &BrazilianResult) -> Self {
        rd_brazilian_result {
            struct_size: struct_size::<Self>(),
            tensile_strength: r.tensile_strength,
            peak_force: r.peak_force,
            breaks_tension: r.breaks.tension as u64,
            breaks_shear: r.breaks.shear as u64,
            balls: r.balls as u64,
            contacts: r.contacts as u64,
            bonds: r.bonds as u64,
            steps: r.steps,
            wall_s: r.wall_s,
        }
    }
}

/// Needs a disc from rd_specimen_generate_disc (RD_INVALID_ARGUMENT otherwise).
#[no_mangle]
pub extern "C" fn rd_test_brazilian(
    disc: *const rd_specimen,
    options: *const rd_loading_options,
    out: *mut rd_brazilian_result,
) -> rd_status {
    guard(|| {
        let s = specimen_ref(disc, "disc")?;
        let (options, mut progress) = loading(options)?;
        let slot = versioned_slot(out, "out")?;
        let r = dispatch!(AnySpecimen, s, s => brazilian(s, &options, &mut progress)?);
        slot.write((&r).into());
        Ok(())
    })
}
