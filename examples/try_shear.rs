use rockdem::genesis::{generate, GenesisOptions, Material, SpecimenShape};
use rockdem::lab::{direct_shear, ShearOptions};
use rockdem::*;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let rule: JointRule = args[1].parse().unwrap();
    let v: f64 = args[2].parse().unwrap();
    let disp: f64 = args[3].parse().unwrap();
    let w: f64 = args[4].parse().unwrap();
    let ks: f64 = args[5].parse().unwrap();
    let sn: f64 = args[6].parse().unwrap();
    let material = Material {
        linear: LinearParams::new(1.2e9, 2.5, 0.5),
        bond: BondParams { modulus: 1.2e9, stiffness_ratio: 2.5, radius_multiplier: 1.0,
            tensile: Strength { mean: 5e6, std: 1e6 }, cohesion: Strength { mean: 5e6, std: 1e6 }, friction_angle: 0.0 },
        density: 2650.0, local_damping: 0.7, min_radius: 0.5e-3, max_radius: 0.75e-3, porosity: 0.16, seed: 3,
    };
    let shape = SpecimenShape::Prism { width: w, depth: 1.0, height: w / 2.0 };
    let t = std::time::Instant::now();
    let opts = GenesisOptions { threads: 2, ..Default::default() };
    let sp = generate::<D2>(&material, shape, &opts).unwrap();
    eprintln!("genesis {:.1}s balls {}", t.elapsed().as_secs_f64(), sp.world.balls().len());
    let joint = JointParams::new(10e9, 0.0, ks, 0.5);
    let o = ShearOptions { rule, shear_velocity: v, shear_displacement: disp, record_every: 200, normal_stresses: vec![sn], ..Default::default() };
    let t = std::time::Instant::now();
    let r = direct_shear(&sp, &joint, &o, &mut |_| {}).unwrap();
    let run = &r.runs[0];
    for p in run.curve.iter().step_by(5) { println!("{:.3} {:.4} {:.4} {:.3} | {:.4} {:.4}", p.shear_displacement*1e3, p.shear_stress/1e6, p.normal_displacement*1e3, p.normal_stress/1e6, p.joint_shear_stress/1e6, p.joint_normal_stress/1e6); }
    let m = |f: &dyn Fn(&rockdem::lab::shear::ShearPoint) -> f64| { let v: Vec<f64> = run.curve.iter().filter(|p| p.shear_displacement > 1e-3).map(|p| f(p)).collect(); v.iter().sum::<f64>() / v.len() as f64 };
    eprintln!("means past 1 mm: tau {:.4} joint tau {:.4} joint sigma {:.4} lid sigma {:.4}", m(&|p| p.shear_stress)/1e6, m(&|p| p.joint_shear_stress)/1e6, m(&|p| p.joint_normal_stress)/1e6, m(&|p| p.normal_stress)/1e6);
    eprintln!("shear {:.1}s steps {} joint contacts {} peak {:.3} residual {:.3} breaks {:?} near {}", t.elapsed().as_secs_f64(), run.steps, run.joint_contacts, run.peak_shear/1e6, run.residual_shear/1e6, run.breaks, run.breaks_near_joint);
}
