//! The C examples in `c_examples/`, compiled against `include/rockdem.h` with `-Wall -Wextra -Werror -pedantic`
//! (the C files as C99 and again as C++17, `coupling.cpp` as C++17), linked with the libraries cargo built
//! next to this test, run, and checked: against the closed form (restitution, uniform field, the MSJCM joint
//! stress) and against the Rust API (the uniaxial test in 2D and 3D, the biaxial, Brazilian and direct-shear
//! tests give the same numbers to the last bit). When valgrind is on PATH every example also runs under it, on
//! small inputs, and must show no error and no leak; `ROCKDEM_REQUIRE_VALGRIND=1` (set by `.ci/run`) makes a
//! missing valgrind a failure.
//! Also: the libraries link nothing of the optimizer, and export every function the header declares.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use rockdem::genesis::{generate, GenesisOptions, Material, Specimen, SpecimenShape};
use rockdem::lab::{brazilian, direct_shear, triaxial, uniaxial, LoadingOptions, ShearOptions};
use rockdem::micro::MicroParams;
use rockdem::{JointParams, JointRule, D2, D3};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// `target/<profile>/deps`, where this test runs from and where cargo builds librockdem.a and librockdem.so
/// with it. (`target/<profile>` holds copies only after a `cargo build`, so they may be stale under
/// `cargo test`.)
fn lib_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test knows its path");
    exe.parent()
        .expect("the test binary is in a directory")
        .to_path_buf()
}

/// Where the examples are built, one directory per profile so that a debug and a release run do not meet.
fn work_dir() -> PathBuf {
    let profile = lib_dir()
        .parent()
        .and_then(Path::file_name)
        .map_or("profile".into(), |p| p.to_string_lossy().into_owned());
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("c_abi_examples")
        .join(profile);
    std::fs::create_dir_all(&dir).expect("the cargo temp dir is writable");
    dir
}

/// Writes a file in one step (a temporary file renamed into place), so that an example another test is
/// running never reads it half written.
fn write_file(path: &Path, text: &str) {
    let tmp = path.with_extension(format!("tmp-{:?}", std::thread::current().id()));
    std::fs::write(&tmp, text).unwrap();
    std::fs::rename(&tmp, path).unwrap();
}

fn command_output(cmd: &mut Command) -> Output {
    cmd.output()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"))
}

/// Runs a command that must succeed and returns what it printed; on failure the message shows everything.
fn succeed(cmd: &mut Command) -> String {
    let out = command_output(cmd);
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{cmd:?} exited with {}:\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// rustc of the toolchain that runs this test: the one beside `$CARGO`, else the one on PATH.
fn rustc() -> PathBuf {
    std::env::var_os("CARGO")
        .map(|cargo| PathBuf::from(cargo).with_file_name("rustc"))
        .filter(|p| p.exists())
        .unwrap_or_else(|| "rustc".into())
}

/// The system libraries a Rust static library needs on this target, as rustc prints them for an empty one:
/// rockdem's own dependencies are pure Rust, so what std needs is the whole list.
fn native_static_libs() -> &'static [String] {
    static LIBS: OnceLock<Vec<String>> = OnceLock::new();
    LIBS.get_or_init(|| {
        let dir = work_dir();
        let source = dir.join("probe.rs");
        std::fs::write(&source, "").unwrap();
        let out = command_output(
            Command::new(rustc())
                .args(["--crate-type", "staticlib", "--crate-name", "probe"])
                .args(["--print", "native-static-libs", "-o"])
                .arg(dir.join("libprobe.a"))
                .arg(&source),
        );
        let text = String::from_utf8_lossy(&out.stderr) + String::from_utf8_lossy(&out.stdout);
        let line = text
            .lines()
            .find_map(|l| l.split_once("native-static-libs:"))
            .unwrap_or_else(|| panic!("rustc printed no native-static-libs:\n{text}"))
            .1;
        line.split_whitespace().map(String::from).collect()
    })
}

#[derive(Clone, Copy, PartialEq)]
enum Lang {
    C99,
    Cxx17,
}

#[derive(Clone, Copy, PartialEq)]
enum Link {
    Static,
    Shared,
}

/// Compiles one example of `c_examples/` (a `.c` file may be compiled as C++17) and returns the executable.
fn build(source: &str, lang: Lang, link: Link) -> PathBuf {
    build_file(&root().join("c_examples").join(source), lang, link)
}

fn build_file(path: &Path, lang: Lang, link: Link) -> PathBuf {
    let stem = path.file_stem().unwrap().to_string_lossy();
    let exe = work_dir().join(format!(
        "{stem}-{}-{}",
        if lang == Lang::C99 { "c99" } else { "cxx17" },
        if link == Link::Static {
            "static"
        } else {
            "shared"
        }
    ));
    let (compiler, standard) = match lang {
        Lang::C99 => (std::env::var("CC").unwrap_or("cc".into()), "-std=c99"),
        Lang::Cxx17 => (std::env::var("CXX").unwrap_or("c++".into()), "-std=c++17"),
    };
    let mut cmd = Command::new(compiler);
    cmd.args([
        standard,
        "-Wall",
        "-Wextra",
        "-Werror",
        "-pedantic",
        "-g",
        "-I",
    ])
    .arg(root().join("include"));
    // `-x c++` makes the compiler read a .c file as C++; `-x none` goes back to guessing by suffix for the
    // library that follows.
    if lang == Lang::Cxx17 {
        cmd.args(["-x", "c++"]).arg(path).args(["-x", "none"]);
    } else {
        cmd.arg(path);
    }
    cmd.arg("-o").arg(&exe);
    match link {
        Link::Static => cmd
            .arg(lib_dir().join("librockdem.a"))
            .args(native_static_libs()),
        Link::Shared => cmd
            .arg(format!("-L{}", lib_dir().display()))
            .arg("-lrockdem")
            .arg(format!("-Wl,-rpath,{}", lib_dir().display())),
    };
    succeed(&mut cmd);
    exe
}

/// Runs an example, which must succeed, and returns what it printed. The loader looks for the shared library
/// where the example was linked against it: `cargo test` puts its own target directory first on
/// `LD_LIBRARY_PATH`, where a `cargo build` of another revision may have left an older `librockdem.so`.
fn run(exe: &Path, args: &[&str]) -> String {
    succeed(
        Command::new(exe)
            .args(args)
            .env("LD_LIBRARY_PATH", lib_dir()),
    )
}

fn valgrind_available() -> bool {
    let found = Command::new("valgrind")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !found && std::env::var_os("ROCKDEM_REQUIRE_VALGRIND").is_some_and(|v| v == "1") {
        panic!("ROCKDEM_REQUIRE_VALGRIND=1 but valgrind is not on PATH");
    }
    found
}

/// Runs an example under valgrind (when there is one): no memory error, no definite or indirect leak.
fn run_under_valgrind(exe: &Path, args: &[&str]) {
    if !valgrind_available() {
        eprintln!("valgrind not found; {} not checked under it", exe.display());
        return;
    }
    succeed(
        Command::new("valgrind")
            .args(["--error-exitcode=99", "--leak-check=full"])
            .arg("--errors-for-leak-kinds=definite,indirect")
            .arg(exe)
            .args(args)
            .env("LD_LIBRARY_PATH", lib_dir()),
    );
}

/// The number an example printed on its line `key value`.
fn value(output: &str, key: &str) -> f64 {
    output
        .lines()
        .find_map(|l| l.strip_prefix(key)?.strip_prefix(' '))
        .unwrap_or_else(|| panic!("no line '{key} ...' in:\n{output}"))
        .trim()
        .parse()
        .unwrap_or_else(|e| panic!("'{key}' is not a number ({e}) in:\n{output}"))
}

#[test]
fn hello_restitution_matches_the_closed_form() {
    let exe = build("hello.c", Lang::C99, Link::Static);
    let out = run(&exe, &[]);
    let zeta = value(&out, "zeta");
    let restitution = value(&out, "restitution");
    // The damped linear oscillator: e = exp(-pi zeta / sqrt(1 - zeta^2)).
    let closed = (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
    assert!(
        (restitution / closed - 1.0).abs() < 0.01,
        "restitution {restitution}, closed form {closed}"
    );
    // The same program built against the shared library prints the same.
    assert_eq!(run(&build("hello.c", Lang::C99, Link::Shared), &[]), out);
    run_under_valgrind(&exe, &[]);
}

/// Width of the specimen the strength example runs on under valgrind and as C++, and the strain rate it loads
/// at there: ten times the default, since those runs check memory and the language, not the physics.
const STRENGTH_TINY_MM: u32 = 20;
const STRENGTH_TINY_RATE: &str = "2";

/// A 2D micro file: the parameters of `calib/examples/table2.toml` on a rectangle `width` x 2 `width`, at a
/// porosity this packing protocol reaches in 2D.
fn micro_2d(width_mm: u32) -> PathBuf {
    let table2 = std::fs::read_to_string(root().join("calib/examples/table2.toml")).unwrap();
    let micro = &table2[..table2
        .find("[specimen]")
        .expect("table2 has a [specimen] table")];
    let text = format!(
        "{}\n[specimen]\nshape = \"rectangle\"\nwidth = \"{width_mm} mm\"\nheight = \"{} mm\"\n",
        micro.replace("porosity = 0.36", "porosity = 0.18"),
        2 * width_mm
    );
    let path = work_dir().join(format!("micro-2d-{width_mm}mm.toml"));
    write_file(&path, &text);
    path
}

/// Table 2's micro parameters on a cylinder 20 mm across and 40 mm high (about 300 balls).
fn micro_3d_small() -> PathBuf {
    let table2 = std::fs::read_to_string(root().join("calib/examples/table2.toml")).unwrap();
    let (diameter, height) = ("diameter = \"50 mm\"", "height = \"100 mm\"");
    assert!(
        table2.contains(diameter) && table2.contains(height),
        "table2.toml's specimen changed"
    );
    let text = table2
        .replace(diameter, "diameter = \"20 mm\"")
        .replace(height, "height = \"40 mm\"");
    let path = work_dir().join("micro-3d-20mm.toml");
    write_file(&path, &text);
    path
}

/// `calib/examples/fig6.toml` (the paper's figure 6 set-up) on a smaller rectangle, `width` x `height` mm.
fn figure6_micro(width_mm: u32, height_mm: u32) -> PathBuf {
    let fig6 = std::fs::read_to_string(root().join("calib/examples/fig6.toml")).unwrap();
    let (width, height) = ("width = \"100 mm\"", "height = \"50 mm\"");
    assert!(
        fig6.contains(width) && fig6.contains(height),
        "fig6.toml's size changed"
    );
    let text = fig6
        .replace(width, &format!("width = \"{width_mm} mm\""))
        .replace(height, &format!("height = \"{height_mm} mm\""));
    let path = work_dir().join(format!("fig6-{width_mm}x{height_mm}mm.toml"));
    write_file(&path, &text);
    path
}

/// The 2D specimen of a micro file, generated in Rust as `rd_specimen_generate` does in C (or its disc).
fn specimen_2d(micro: &Path, disc: bool) -> Specimen<D2> {
    let m = MicroParams::from_path(micro).unwrap();
    let shape = SpecimenShape::from_micro(&m, 2).unwrap();
    let shape = if disc { shape.brazilian_disc() } else { shape };
    let options = GenesisOptions {
        threads: 1,
        ..GenesisOptions::default()
    };
    generate::<D2>(&Material::from_micro(&m), shape, &options).unwrap()
}

#[test]
fn ucs_equals_the_rust_uniaxial_test() {
    let micro = micro_2d(40);
    let exe = build("ucs.c", Lang::C99, Link::Static);
    // Two threads in C, one in Rust: the results do not depend on the thread count.
    let out = run(&exe, &[micro.to_str().unwrap(), "2", "2"]);

    let specimen = specimen_2d(&micro, false);
    let rust = uniaxial(&specimen, &LoadingOptions::default(), &mut |_| {}).unwrap();
    // %.17g round-trips a double exactly, so the numbers must be equal, not close.
    assert_eq!(value(&out, "E"), rust.young_modulus, "{out}");
    assert_eq!(value(&out, "UCS"), rust.ucs, "{out}");
    assert_eq!(value(&out, "balls"), specimen.report.balls as f64);

    run_under_valgrind(&exe, &[micro_2d(15).to_str().unwrap(), "2", "1"]);
}

/// The 3D path through the header: `rd_specimen_generate` packs the 32-facet cylinder and `rd_test_uniaxial`
/// loads it, to the same bits as the Rust genesis and test.
#[test]
fn ucs_in_3d_equals_the_rust_uniaxial_test() {
    let micro = micro_3d_small();
    let exe = build("ucs.c", Lang::C99, Link::Static);
    let out = run(&exe, &[micro.to_str().unwrap(), "3", "2"]);

    let m = MicroParams::from_path(&micro).unwrap();
    let shape = SpecimenShape::from_micro(&m, 3).unwrap();
    assert!(matches!(shape, SpecimenShape::Cylinder { .. }));
    let options = GenesisOptions {
        threads: 1,
        ..GenesisOptions::default()
    };
    let specimen = generate::<D3>(&Material::from_micro(&m), shape, &options).unwrap();
    let rust = uniaxial(&specimen, &LoadingOptions::default(), &mut |_| {}).unwrap();
    assert_eq!(value(&out, "E"), rust.young_modulus, "{out}");
    assert_eq!(value(&out, "UCS"), rust.ucs, "{out}");
    assert_eq!(value(&out, "balls"), specimen.report.balls as f64);
}

#[test]
fn strength_tests_equal_the_rust_lab_tests() {
    let micro = micro_2d(40);
    let exe = build("strength.c", Lang::C99, Link::Static);
    let out = run(&exe, &[micro.to_str().unwrap()]);

    let specimen = specimen_2d(&micro, false);
    let loading = LoadingOptions::default();
    let biaxial = triaxial(&specimen, &[0.5e6, 1e6, 2e6], &loading, &mut |_| {}).unwrap();
    for (k, run) in biaxial.runs.iter().enumerate() {
        assert_eq!(value(&out, &format!("peak_{k}")), run.peak, "{out}");
    }
    assert_eq!(value(&out, "friction_angle_rad"), biaxial.friction_angle);
    assert_eq!(value(&out, "cohesion"), biaxial.cohesion);
    let points: usize = biaxial.runs.iter().map(|r| r.curve.len() - 1).sum();
    assert_eq!(value(&out, "progress_points"), points as f64);
    let disc = brazilian(&specimen_2d(&micro, true), &loading, &mut |_| {}).unwrap();
    assert_eq!(value(&out, "tensile_strength"), disc.tensile_strength);

    // The host's own compression: it loads the platen, and the break log it reads is consistent.
    assert_eq!(value(&out, "bonds"), specimen.world.bond_count() as f64);
    assert!(value(&out, "platen_force") > 0.0, "{out}");
    let breaks = value(&out, "host_breaks");
    assert!(breaks > 0.0, "{out}");
    assert_eq!(value(&out, "valid_breaks"), breaks, "{out}");

    // The smallest specimen whose Brazilian disc is more than a handful of balls (15 mm gives 13 balls and one
    // bond, which may or may not lie on the load path): the strength tests must find a strength to report.
    run_under_valgrind(
        &exe,
        &[
            micro_2d(STRENGTH_TINY_MM).to_str().unwrap(),
            STRENGTH_TINY_RATE,
        ],
    );
}

/// Figure 6 on a 30 x 15 mm specimen sheared 1.5 mm: the program checks that JSC slides at mu sigma_n and
/// that the regular rule breaks more bonds; here its JSC run equals the Rust direct shear to the last bit.
/// Under valgrind: a 10 x 5 mm specimen sheared 0.1 mm (the program then checks only its curves and records).
#[test]
fn shear_shows_figure6_and_equals_the_rust_direct_shear() {
    let micro = figure6_micro(30, 15);
    let exe = build("shear.c", Lang::C99, Link::Static);
    let out = run(&exe, &[micro.to_str().unwrap(), "1.5e-3", "1"]);
    assert!(out.contains(" 0 failed"), "{out}");

    let specimen = specimen_2d(&micro, false);
    let options = ShearOptions {
        normal_stresses: vec![1e6],
        shear_displacement: 1.5e-3,
        shear_velocity: 0.2,
        rule: JointRule::Jsc,
        ..ShearOptions::default()
    };
    let joint = JointParams::new(10e9, 0.0, 2e9, 0.5);
    let rust = direct_shear(&specimen, &joint, &options, &mut |_| {}).unwrap();
    let jsc = &rust.runs[0];
    assert_eq!(
        value(&out, "jsc_residual_shear"),
        jsc.residual_shear,
        "{out}"
    );
    assert_eq!(
        value(&out, "jsc_joint_residual_shear"),
        jsc.joint_residual_shear
    );
    assert_eq!(value(&out, "jsc_peak_shear"), jsc.peak_shear);
    let breaks = jsc.breaks.tension + jsc.breaks.shear;
    assert_eq!(value(&out, "jsc_breaks"), breaks as f64);
    assert_eq!(value(&out, "jsc_points"), jsc.curve.len() as f64);

    run_under_valgrind(&exe, &[figure6_micro(10, 5).to_str().unwrap(), "1e-4", "1"]);
}

#[test]
fn coupling_moves_balls_as_the_field_implies() {
    let exe = build("coupling.cpp", Lang::Cxx17, Link::Static);
    let out = run(&exe, &["1000"]);
    let error = value(&out, "max_relative_error");
    assert!(error < 1e-6, "{out}");
    assert!((value(&out, "time") - 1.0).abs() < 1e-12, "{out}");
    run_under_valgrind(&exe, &["50"]);
}

#[test]
fn joint_stress_follows_the_msjcm_closed_form() {
    let exe = build("joint.c", Lang::C99, Link::Static);
    let out = run(&exe, &[]);
    // The program checks 1e-9 itself and exits non-zero beyond; the test reads the numbers it printed.
    for side in ["linear", "exponential"] {
        let error = value(&out, &format!("relative_error_{side}"));
        assert!(error <= 1e-9, "{side}: relative error {error}\n{out}");
    }
    // One point on each side of the knee of the MSJCM law at u = 1/B.
    assert!(value(&out, "knee_linear") < 1.0, "{out}");
    assert!(value(&out, "knee_exponential") > 1.0, "{out}");
    assert!(out.contains(" 0 failed"), "{out}");
    run_under_valgrind(&exe, &[]);
}

#[test]
fn errors_are_reported_and_crash_nothing() {
    let exe = build("errors.c", Lang::C99, Link::Static);
    let out = run(&exe, &[]);
    assert!(out.contains(" 0 failed"), "{out}");
    run_under_valgrind(&exe, &[]);
}

/// The header is valid C++ too: every C example compiles as C++17 under the same warnings, and runs.
#[test]
fn c_examples_compile_and_run_as_cpp17() {
    let tiny = micro_2d(15);
    let tiny_strength = micro_2d(STRENGTH_TINY_MM);
    let tiny_figure6 = figure6_micro(10, 5);
    for (source, args) in [
        ("hello.c", vec![]),
        ("errors.c", vec![]),
        ("joint.c", vec![]),
        ("ucs.c", vec![tiny.to_str().unwrap(), "2", "1"]),
        (
            "strength.c",
            vec![tiny_strength.to_str().unwrap(), STRENGTH_TINY_RATE],
        ),
        ("shear.c", vec![tiny_figure6.to_str().unwrap(), "1e-4", "1"]),
    ] {
        let exe = build(source, Lang::Cxx17, Link::Static);
        run(&exe, &args);
    }
}

/// The example in the README's "Use from C" compiles, links both ways, and runs.
#[test]
fn readme_example_builds_and_runs() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let section = &readme[readme
        .find("## Use from C")
        .expect("the README has 'Use from C'")..];
    let start = section
        .find("```c\n")
        .expect("'Use from C' has a C example")
        + 5;
    let code = &section[start..start + section[start..].find("```").unwrap()];
    let path = work_dir().join("readme.c");
    write_file(&path, code);
    for link in [Link::Static, Link::Shared] {
        let out = run(&build_file(&path, Lang::C99, link), &[]);
        assert!(out.starts_with("ball 0 is at x = "), "{out}");
    }
}

fn tool_output(tool: &str, args: &[&str], file: &Path) -> String {
    succeed(Command::new(tool).args(args).arg(file))
}

#[test]
fn libraries_link_nothing_of_the_optimizer() {
    let (shared, archive) = (
        lib_dir().join("librockdem.so"),
        lib_dir().join("librockdem.a"),
    );
    for (what, symbols) in [
        ("librockdem.so", tool_output("nm", &["-D"], &shared)),
        ("librockdem.a", tool_output("nm", &["--no-sort"], &archive)),
    ] {
        let lower = symbols.to_lowercase();
        for name in ["nlopt", "faer"] {
            assert!(!lower.contains(name), "{what} has {name} symbols");
        }
    }
    let deps = tool_output("ldd", &[], &shared);
    assert!(!deps.contains("nlopt"), "librockdem.so links:\n{deps}");
}

#[test]
fn the_shared_library_exports_every_function_of_the_header() {
    let header = std::fs::read_to_string(root().join("include/rockdem.h")).unwrap();
    let declared: Vec<&str> = header
        .lines()
        .filter(|l| !l.starts_with(' ') && !l.starts_with("typedef"))
        .filter_map(|l| l.split_once('(').map(|(head, _)| head))
        .filter_map(|head| head.rsplit([' ', '*']).next())
        .filter(|name| name.starts_with("rd_"))
        .collect();
    assert!(declared.len() > 40, "found only {declared:?}");
    let exported = tool_output(
        "nm",
        &["-D", "--defined-only"],
        &lib_dir().join("librockdem.so"),
    );
    let exported: Vec<&str> = exported
        .lines()
        .filter_map(|l| l.split_whitespace().nth(2))
        .collect();
    for name in declared {
        assert!(
            exported.contains(&name),
            "{name} is declared but not exported"
        );
    }
}
