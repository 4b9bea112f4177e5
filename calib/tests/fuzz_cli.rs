//! Command lines and targets files no sequence of words can crash (issue 10): random argument lists drawn
//! from the program's own flags and from good and bad values exit 0 (help), 1 or 2 with a `calibrate: error:`
//! line and never panic, and no list names a usable input file, so none starts a real run; mutated targets
//! files are parsed or refused, never a panic.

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

const TABLE1: &str = include_str!("../targets/table1.toml");

/// Table 1's targets file mutated line by line: each of 2000 versions (a line dropped or doubled, a value
/// replaced by a bad one, a stray byte, the text cut short) is parsed or refused with a message, without a
/// panic. Seeded, so a failure reproduces.
#[test]
fn mutated_targets_files_never_panic() {
    let mut rng = Rng::new(1066);
    let mut pick = |n: usize| (rng.next_u64() % n.max(1) as u64) as usize;
    let (mut parsed, mut refused) = (0, 0);
    for _ in 0..2000 {
        let mut lines: Vec<String> = TABLE1.lines().map(str::to_string).collect();
        for _ in 0..1 + pick(4) {
            let k = pick(lines.len());
            match pick(5) {
                0 => {
                    lines.remove(k);
                }
                1 => {
                    let line = lines[k].clone();
                    lines.insert(k, line);
                }
                2 | 3 => {
                    if let Some(eq) = lines[k].find('=') {
                        lines[k] = format!("{} {}", &lines[k][..=eq], VALUES[pick(VALUES.len())]);
                    }
                }
                _ => {
                    let at = pick(lines[k].len() + 1);
                    if lines[k].is_char_boundary(at) {
                        lines[k].insert(at, ['[', '"', '=', '#', 'x'][pick(5)]);
                    }
                }
            }
            if lines.is_empty() {
                break;
            }
        }
        let mut text = lines.join("\n");
        if pick(8) == 0 {
            let mut at = pick(text.len() + 1);
            while !text.is_char_boundary(at) {
                at -= 1;
            }
            text.truncate(at);
        }
        let outcome = std::panic::catch_unwind(|| rockdem_calib::calibrate::targets::parse(&text));
        match outcome.unwrap_or_else(|_| panic!("a targets file panicked:\n{text}")) {
            Ok(_) => parsed += 1,
            Err(e) => {
                assert!(!e.message().is_empty());
                refused += 1;
            }
        }
    }
    println!("2000 mutated targets files: {parsed} parsed, {refused} refused, none panicked");
}
