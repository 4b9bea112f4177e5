use rockdem::genesis::{generate, GenesisOptions, Material, SpecimenShape};
use rockdem::lab::{closure, ClosureOptions};
use rockdem::micro::MicroParams;
use rockdem::*;
fn run<S: Space>(b: f64) {
    let m = MicroParams::from_path(std::path::Path::new("calib/examples/table2.toml")).unwrap();
    let material = Material::from_micro(&m);
    let shape = SpecimenShape::from_micro(&m, S::DIM).unwrap();
    let t = std::time::Instant::now();
    let sp = generate::<S>(
        &material,
        shape,
        &GenesisOptions {
            threads: 2,
            ..Default::default()
        },
    )
    .unwrap();
    eprintln!(
        "genesis {:.1}s balls {}",
        t.elapsed().as_secs_f64(),
        sp.world.balls().len()
    );
    let joint = JointParams::new(4e9, b, 1e9, 0.5);
    let t = std::time::Instant::now();
    let r = closure(&sp, &joint, &ClosureOptions::default(), &mut |_| {}).unwrap();
    for p in r.curve.iter().step_by(4) {
        println!(
            "{:.4} {:.5} {:.5} {:.5}",
            p.stress / 1e6,
            p.deformation * 1e3,
            p.contact_closure * 1e3,
            p.lab_closure * 1e3
        );
    }
    eprintln!(
        "{}D B={b}: {:.1}s steps {} joint contacts {} contact fit {:?} lab fit {:?} breaks {:?}",
        S::DIM,
        t.elapsed().as_secs_f64(),
        r.steps,
        r.joint_contacts,
        r.contact_fit,
        r.lab_fit,
        r.breaks
    );
}
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let b: f64 = args[2].parse().unwrap();
    if args[1] == "2" {
        run::<D2>(b)
    } else {
        run::<D3>(b)
    }
}
