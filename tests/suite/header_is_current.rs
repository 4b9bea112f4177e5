//! The checked-in C header `include/rockdem.h` is what cbindgen makes of `src/ffi/` now (settings in
//! `cbindgen.toml`), and its version macros are the crate version in `Cargo.toml`.
//!
//! After changing the C ABI, regenerate the header with
//! `ROCKDEM_BLESS=1 cargo test --release --test suite header_is_current` and commit it with the change.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn header_path() -> PathBuf {
    root().join("include/rockdem.h")
}

fn generated_header() -> String {
    let config = cbindgen::Config::from_file(root().join("cbindgen.toml"))
        .expect("cbindgen.toml is readable and valid");
    let bindings = cbindgen::Builder::new()
        // Only the ffi module tree: kernel types never leak into the header.
        .with_src(root().join("src/ffi/mod.rs"))
        .with_config(config)
        .generate()
        .expect("cbindgen parses the crate");
    let mut text = Vec::new();
    bindings.write(&mut text);
    String::from_utf8(text).expect("the header is UTF-8")
}

#[test]
fn header_matches_the_source() {
    let fresh = generated_header();
    if std::env::var_os("ROCKDEM_BLESS").is_some_and(|v| v == "1") {
        std::fs::write(header_path(), &fresh).expect("include/rockdem.h is writable");
        return;
    }
    let checked_in = std::fs::read_to_string(header_path()).unwrap_or_default();
    assert!(
        checked_in == fresh,
        "include/rockdem.h is stale; regenerate it with ROCKDEM_BLESS=1 cargo test --release --test suite header_is_current"
    );
}

/// The number a `#define NAME value` line of the header gives.
fn macro_value(header: &str, name: &str) -> u32 {
    let prefix = format!("#define {name} ");
    let line = header
        .lines()
        .find_map(|l| l.strip_prefix(&prefix))
        .unwrap_or_else(|| panic!("the header defines no {name}"));
    line.trim()
        .parse()
        .unwrap_or_else(|_| panic!("{name} is '{line}', not a number"))
}

#[test]
fn version_macros_match_cargo_toml() {
    let header = std::fs::read_to_string(Path::new(&header_path())).unwrap();
    for (name, cargo) in [
        ("RD_VERSION_MAJOR", env!("CARGO_PKG_VERSION_MAJOR")),
        ("RD_VERSION_MINOR", env!("CARGO_PKG_VERSION_MINOR")),
        ("RD_VERSION_PATCH", env!("CARGO_PKG_VERSION_PATCH")),
    ] {
        assert_eq!(
            macro_value(&header, name).to_string(),
            cargo,
            "{name} in include/rockdem.h (set in cbindgen.toml) differs from the version in Cargo.toml"
        );
    }
    assert_eq!(
        macro_value(&header, "RD_ABI_VERSION"),
        rockdem::ffi::RD_ABI_VERSION
    );
}
