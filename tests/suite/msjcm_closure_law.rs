//! A single smooth-joint contact driven by prescribed motion, against the closed forms of physics.md:
//! the MSJCM normal law `sigma = k_min u` up to `u = 1/B`, `(k_min / B) exp(B u - 1)` beyond, closed and
//! reopened at three timesteps 10x apart; Coulomb sliding at `mu^J sigma_n` with dilation `tan(psi)` per unit of
//! slip. Run with `--nocapture` for the table of the forward update's error against its run time.

use std::time::Instant;

use rockdem::contact::smooth_joint::closure_stress;
use rockdem::space::unit;
use rockdem::{
    BallSpec, ClosureUpdate, Fixity, Joint, JointParams, Settings, Space, Vector, World, D2, D3,
};

const R: f64 = 1e-3;
const KN_MIN: f64 = 4.0e9;
const B: f64 = 31.0e3;
const KS: f64 = 1.0e9;
const MU: f64 = 0.5;
/// Closing speed: 0.1 m/s takes the joint to about 50 MPa in 2.2 ms.
const SPEED: f64 = 0.1;

/// Two balls touching across a joint through the contact point, both moved only by their prescribed velocity.
fn pair<S: Space>(params: JointParams, dt: f64) -> World<S> {
    pair_apart(params, dt, S::V::zero())
}

/// As [`pair`], the upper ball moved by `offset` (along the joint: apart).
fn pair_apart<S: Space>(params: JointParams, dt: f64, offset: S::V) -> World<S> {
    let up = unit::<S::V>(S::DIM - 1);
    let settings = Settings::<S> {
        fixed_dt: Some(dt),
        ..Settings::default()
    };
    let mut w = World::<S>::new(settings).unwrap();
    let a = w.add_ball(BallSpec::new(S::V::zero(), R, 2650.0)).unwrap();
    let b = w
        .add_ball(BallSpec::new(up * (2.0 * R) + offset, R, 2650.0))
        .unwrap();
    for id in [a, b] {
        w.set_fixity(id, Fixity::ALL).unwrap();
    }
    w.add_joint(Joint::new(up * R, up, None, params).unwrap())
        .unwrap();
    w
}

fn joint_state<S: Space>(w: &World<S>) -> rockdem::JointContactReport<S> {
    w.joint_contacts()
        .next()
        .expect("the pair is a smooth joint")
}

fn msjcm(update: ClosureUpdate) -> JointParams {
    JointParams {
        update,
        ..JointParams::new(KN_MIN, B, KS, MU)
    }
}

/// Closes the joint to `u_max` and opens it to `-u_max / 4`; returns the largest relative stress error against
/// the closed form of the prescribed closure where that carries at least 1 kPa (below it the rounding of the
/// summed closure dominates any relative measure), and the run time. The exact update must meet the law to the
/// rounding of the closure.
fn close_and_reopen<S: Space>(update: ClosureUpdate, dt: f64, u_max: f64) -> (f64, f64) {
    let clock = Instant::now();
    let mut w = pair::<S>(msjcm(update), dt);
    let down = -unit::<S::V>(S::DIM - 1);
    let moving = w.balls().id[1];
    let mut worst: f64 = 0.0;
    let mut closure = 0.0;
    let mut check = |w: &World<S>, closure: f64| {
        let s = joint_state(w);
        assert!(
            (s.closure - closure).abs() <= 1e-9 * u_max,
            "closure {} against {closure}",
            s.closure
        );
        let exact = closure_stress(closure, KN_MIN, B).max(0.0);
        if update == ClosureUpdate::Exact {
            let rounding = KN_MIN.max(B * exact) * 1e-9 * u_max;
            assert!(
                (s.normal_stress - exact).abs() <= rounding,
                "stress {} against {exact} at closure {closure:e}",
                s.normal_stress
            );
        }
        if exact >= 1e3 {
            worst = worst.max((s.normal_stress - exact).abs() / exact);
        }
    };
    let chunk = ((u_max / SPEED / dt) / 200.0).ceil() as u64;
    w.set_velocity(moving, down * SPEED).unwrap();
    while closure < u_max {
        w.cycle(chunk).unwrap();
        closure = SPEED * w.time();
        check(&w, closure);
    }
    let t_turn = w.time();
    w.set_velocity(moving, down * -SPEED).unwrap();
    while closure > -0.25 * u_max {
        w.cycle(chunk).unwrap();
        closure = SPEED * (2.0 * t_turn - w.time());
        check(&w, closure);
    }
    assert_eq!(
        joint_state(&w).normal_stress,
        0.0,
        "an open joint carries nothing"
    );
    (worst, clock.elapsed().as_secs_f64())
}

/// The closure that carries 50 MPa with B = 31 /mm, from the inverse of the law.
fn u_at_50_mpa() -> f64 {
    rockdem::contact::smooth_joint::stress_closure(50e6, KN_MIN, B)
}

fn exact_update_follows_the_closed_form<S: Space>() {
    let u_max = u_at_50_mpa();
    eprintln!(
        "{}D: dt [s] | exact: max rel error, run s | forward: max rel error, run s",
        S::DIM
    );
    for dt in [1e-6, 1e-7, 1e-8] {
        let (exact, t_exact) = close_and_reopen::<S>(ClosureUpdate::Exact, dt, u_max);
        let (forward, t_forward) = close_and_reopen::<S>(ClosureUpdate::Forward, dt, u_max);
        eprintln!("{dt:e} | {exact:.2e}, {t_exact:.3} | {forward:.2e}, {t_forward:.3}");
        assert!(
            exact < 1e-8,
            "exact update off the closed form by {exact:e} at dt {dt:e}"
        );
        assert!(
            forward > 10.0 * exact,
            "the forward update ({forward:e}) should be the less accurate at dt {dt:e}"
        );
    }
}

#[test]
fn msjcm_exact_update_follows_the_closed_form_2d() {
    exact_update_follows_the_closed_form::<D2>();
}

#[test]
fn msjcm_exact_update_follows_the_closed_form_3d() {
    exact_update_follows_the_closed_form::<D3>();
}

#[test]
fn forward_update_error_falls_with_the_timestep() {
    let u_max = u_at_50_mpa();
    let errors: Vec<f64> = [1e-6, 1e-7]
        .iter()
        .map(|&dt| close_and_reopen::<D2>(ClosureUpdate::Forward, dt, u_max).0)
        .collect();
    // A first-order update: ten times smaller steps, about ten times smaller error.
    let ratio = errors[0] / errors[1];
    assert!(
        (5.0..20.0).contains(&ratio),
        "error ratio {ratio} for 10x smaller steps"
    );
}

/// Pressed to a closure, then sheared along the joint: the shear force caps at `mu sigma_n A` and the slip
/// adds `tan(psi)` closure per unit of slip. The cap is set before the slip's dilation raises the normal stress
/// (PFC's order), so with dilation the ratio ends a little below `mu`.
fn slides_at_mu_sigma_with_dilation<S: Space>(psi_deg: f64) {
    let dt = 1e-7;
    let psi: f64 = psi_deg.to_radians();
    let params = JointParams {
        dilation: psi,
        ..JointParams::new(KN_MIN, 0.0, KS, MU)
    };
    let mut w = pair::<S>(params, dt);
    let (up, along) = (unit::<S::V>(S::DIM - 1), unit::<S::V>(0));
    let moving = w.balls().id[1];
    let u0 = 2e-6;
    w.set_velocity(moving, up * -SPEED).unwrap();
    let steps = (u0 / SPEED / dt).round() as u64;
    w.cycle(steps).unwrap();
    let pressed = SPEED * w.time();
    w.set_velocity(moving, along * SPEED).unwrap();
    let t0 = w.time();
    w.cycle(4000).unwrap();
    let s = joint_state(&w);
    let sheared = SPEED * (w.time() - t0);
    let friction = s.shear_force.norm() / (s.normal_stress * s.area);
    let lag = if psi_deg == 0.0 { 1e-12 } else { 1e-3 };
    assert!(
        friction <= MU + 1e-12 && MU - friction < lag,
        "sliding at tau/sigma = {friction}"
    );
    let slip = sheared - s.shear_force.norm() / (KS * s.area);
    assert!(
        slip > 0.5 * sheared,
        "the joint should be sliding (slip {slip:e} of {sheared:e})"
    );
    let expected = pressed + psi.tan() * slip;
    assert!(
        (s.closure - expected).abs() < 1e-9 * expected,
        "closure {} against {expected} with dilation",
        s.closure
    );
    assert!((s.normal_stress - KN_MIN * expected).abs() < 1e-6 * KN_MIN * expected);
}

#[test]
fn smooth_joint_slides_at_mu_sigma_with_dilation_2d() {
    slides_at_mu_sigma_with_dilation::<D2>(0.0);
    slides_at_mu_sigma_with_dilation::<D2>(5.0);
}

#[test]
fn smooth_joint_slides_at_mu_sigma_with_dilation_3d() {
    slides_at_mu_sigma_with_dilation::<D3>(0.0);
    slides_at_mu_sigma_with_dilation::<D3>(5.0);
}

/// A free ball pressed onto a fixed one across an MSJCM joint, by a force raised step by step to 50 MPa on the
/// joint: the automatic timestep follows the stiffening, `dt = 0.8 sqrt(m / ((max(k_min, B sigma) + k_s) A))`,
/// and every stage settles at `sigma = F / A`.
fn automatic_timestep_follows_the_stiffening<S: Space>() {
    let settings = Settings::<S> {
        local_damping: 0.7,
        ..Settings::default()
    };
    let up = unit::<S::V>(S::DIM - 1);
    let mut w = World::<S>::new(settings).unwrap();
    let a = w.add_ball(BallSpec::new(S::V::zero(), R, 2650.0)).unwrap();
    let b = w
        .add_ball(BallSpec::new(up * (2.0 * R), R, 2650.0))
        .unwrap();
    w.set_fixity(a, Fixity::ALL).unwrap();
    w.add_joint(Joint::new(up * R, up, None, msjcm(ClosureUpdate::Exact)).unwrap())
        .unwrap();
    let area = joint_state(&w).area;
    let mass = 2650.0
        * if S::DIM == 2 {
            std::f64::consts::PI * R * R
        } else {
            4.0 / 3.0 * std::f64::consts::PI * R.powi(3)
        };
    eprintln!("{}D: sigma [MPa] | dt [s] | closed form [s]", S::DIM);
    for stress in [0.05e6, 0.5e6, 2e6, 10e6, 25e6, 50e6] {
        w.set_external_force(b, up * (-stress * area)).unwrap();
        w.cycle(3000).unwrap();
        let s = joint_state(&w);
        assert!(
            (s.normal_stress / stress - 1.0).abs() < 1e-3,
            "settled at {} Pa under {stress} Pa",
            s.normal_stress
        );
        let k = (KN_MIN.max(B * s.normal_stress) + KS) * area;
        let expected = 0.8 * (mass / k).sqrt();
        eprintln!(
            "{:.2} | {:.3e} | {expected:.3e}",
            s.normal_stress / 1e6,
            w.timestep()
        );
        assert!(
            (w.timestep() / expected - 1.0).abs() < 1e-3,
            "dt {} against {expected} at {stress} Pa",
            w.timestep()
        );
    }
}

#[test]
fn msjcm_stays_stable_to_50_mpa_2d() {
    automatic_timestep_follows_the_stiffening::<D2>();
}

#[test]
fn msjcm_stays_stable_to_50_mpa_3d() {
    automatic_timestep_follows_the_stiffening::<D3>();
}

/// Closed so far that `exp(B u - 1)` leaves floating point: the step is refused naming the contact and the
/// step, and the world keeps the state from before it.
#[test]
fn overflowing_closure_is_an_error_and_keeps_the_state() {
    let params = JointParams::new(KN_MIN, 31.0e6, KS, MU);
    let mut w = pair::<D2>(params, 1e-6);
    let moving = w.balls().id[1];
    w.set_velocity(moving, unit::<rockdem::Vec2>(1) * -SPEED)
        .unwrap();
    for _ in 0..1000 {
        let before = (w.balls().position.clone(), w.steps(), joint_state(&w));
        match w.cycle(1) {
            Ok(()) => assert!(joint_state(&w).normal_stress.is_finite()),
            Err(e) => {
                let text = e.to_string();
                assert!(
                    text.contains("smooth joint between balls 0 and 1"),
                    "{text}"
                );
                assert!(text.contains(&format!("step {}", before.1 + 1)), "{text}");
                assert_eq!(w.balls().position, before.0);
                assert_eq!(w.steps(), before.1);
                assert_eq!(joint_state(&w), before.2);
                return;
            }
        }
    }
    panic!("the closure never overflowed");
}

/// A ball that has moved on its own since the joint was installed (come loose from its block) meets a ball of
/// the other side. Its approach since installation, 0.4 mm here, is no closure of the joint: by the MSJCM law
/// it would carry 1.2e10 Pa (e^11 above k_min / B), a stored energy that flung balls apart at a km/s in the
/// Table 1 calibration's 3D shear box. A contact starts at no more than e^2 times the mean stress of its
/// joint's touching contacts, here none: at zero stress, and from there it follows the law.
fn loose_ball_enters_the_joint_unloaded<S: Space>() {
    let (up, across) = (unit::<S::V>(S::DIM - 1), unit::<S::V>(0));
    let dt = 1e-7;
    let mut w = pair_apart::<S>(msjcm(ClosureUpdate::Exact), dt, across * (3.0 * R));
    let a = w.balls().id[0];
    let rise = 0.4e-3;
    assert!(closure_stress(rise, KN_MIN, B) > 1e10);
    // Up by `rise`, then across until the balls touch, then 0.02 mm closer along the joint's normal.
    w.set_velocity(a, up * SPEED).unwrap();
    w.cycle((rise / SPEED / dt).round() as u64).unwrap();
    let touch = 3.0 * R - (4.0 * R * R - (2.0 * R - rise).powi(2)).sqrt();
    w.set_velocity(a, across * SPEED).unwrap();
    w.cycle((touch / SPEED / dt).ceil() as u64 + 1).unwrap();
    let met = joint_state(&w);
    assert!(met.engaged, "the balls touch: {met:?}");
    assert_eq!(
        met.normal_stress, 0.0,
        "the loose ball brought a stress with it"
    );
    let closing = 0.02e-3;
    w.set_velocity(a, up * SPEED).unwrap();
    let steps = (closing / SPEED / dt).round() as u64;
    w.cycle(steps).unwrap();
    let s = joint_state(&w);
    let exact = closure_stress(s.closure, KN_MIN, B);
    assert!(
        (s.closure / closing - 1.0).abs() < 0.02 && (s.normal_stress / exact - 1.0).abs() < 1e-9,
        "closure {} m (closed {closing} m since the touch), stress {} Pa against the law's {exact} Pa",
        s.closure,
        s.normal_stress
    );
}

#[test]
fn loose_ball_enters_the_joint_unloaded_2d() {
    loose_ball_enters_the_joint_unloaded::<D2>();
}

#[test]
fn loose_ball_enters_the_joint_unloaded_3d() {
    loose_ball_enters_the_joint_unloaded::<D3>();
}
