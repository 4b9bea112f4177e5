//! Command lines no sequence of words can crash (issue 10): random argument lists drawn from the program's
//! own flags and from good and bad values exit 0 (help), 1 or 2 with a `calibrate: error:` line and never
//! panic. No list names a usable input file, so none starts a real run: each ends in milliseconds.

use rockdem::rng::Rng;

mod common;
use common::{calibrate, scratch, stderr};

const WORDS: &[&str] = &[
    "measure",
    "ucs",
    "triaxial",
    "brazilian",
    "closure",
    "shear",
    "bogus",
    "--micro",
    "--dim",
    "--confining",
    "--out",
    "--json",
    "--threads",
    "--rate-check",
    "--strain-rate",
    "--joint-rule",
    "--normal-stress",
    "--shear-displacement",
    "--shear-velocity",
    "--vtk",
    "--vtk-every",
    "--targets",
    "--budget-minutes",
    "--seed",
    "--",
    "-x",
];

/// (A NUL byte cannot be passed as a program argument at all.)
const VALUES: &[&str] = &[
    "2",
    "3",
    "0",
    "-1",
    "NaN",
    "inf",
    "1e999",
    "18446744073709551616",
    "",
    " ",
    "0.5 MPa,1 MPa,2 MPa",
    "1 MPa",
    "1 mm",
    "0.1 1/s",
    "27.5 furlongs",
    "jsc",
    "both",
    "regular,jsc",
    "/nonexistent/file.toml",
    "/dev/null",
    "ü",
];

#[test]
fn random_command_lines_never_panic() {
    let dir = scratch("fuzz-cli");
    let broken = dir.join("broken.toml");
    std::fs::write(&broken, "[micro\nE_c = \"1.2 GPa\"\n").unwrap();
    let broken = broken.to_str().unwrap().to_string();
    let out_dir = dir.join("out").to_str().unwrap().to_string();
    let mut rng = Rng::new(2026);
    let mut pick = |n: usize| (rng.next_u64() % n as u64) as usize;
    let tries = 300;
    let mut codes = [0usize; 3];
    for _ in 0..tries {
        let len = 1 + pick(7);
        let mut args: Vec<String> = vec![];
        if pick(3) > 0 {
            args.push("measure".into());
        }
        for _ in 0..len {
            let word = match pick(4) {
                0 | 1 => WORDS[pick(WORDS.len())].to_string(),
                2 => VALUES[pick(VALUES.len())].to_string(),
                _ => [broken.as_str(), out_dir.as_str()][pick(2)].to_string(),
            };
            args.push(word);
        }
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = calibrate(&refs);
        let err = stderr(&out);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        let code = out.status.code();
        assert!(
            matches!(code, Some(0..=2)),
            "{args:?} exited {code:?}: {err}"
        );
        let code = code.unwrap_or(0) as usize;
        codes[code] += 1;
        if code != 0 {
            assert!(
                err.contains("calibrate: error:") || err.contains("error:"),
                "{args:?}: {err}"
            );
        }
    }
    println!("{tries} command lines: exit codes 0, 1, 2: {codes:?}; none panicked");
}
