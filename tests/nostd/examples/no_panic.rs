//! Links every `#[no_panic]` function of `smc-nostd-check`: the build fails at link time,
//! naming the function, if the optimiser cannot prove that one of them never panics.
//! Run by `.ci/run` as
//! `cargo build --release -p smc-nostd-check --features no-panic --example no_panic`.

use std::hint::black_box;

use smc_nostd_check::*;

fn main() {
    let quad = QuadAltitude { m: 1.4, g: 9.81 };
    let mut c = QuadAltitudeBackstepping::new(quad, [2.5, 3.0]);
    let x = black_box([0.0, 0.0]);
    let yd = black_box([1.0, 0.0, 0.0]);
    let thrust = step_quad(&mut c, &x, &yd, 1e-3);
    let unchecked = control_quad(&c, &x, &yd);

    let quad32 = QuadAltitude32 { m: 1.4, g: 9.81 };
    let mut c32 = QuadAltitude32Backstepping::new(quad32, [2.5, 3.0]);
    let thrust32 = step_quad32(
        &mut c32,
        &black_box([0.0, 0.0]),
        &black_box([1.0, 0.0, 0.0]),
        1e-3,
    );

    let link = MotorLink {
        j: 0.0578,
        b: 16.25e-3,
        kt: 0.9,
        ke: 0.9,
        r: 5.0,
        l_ind: 25e-3,
        m: 0.687,
        g: 9.81,
        l: 0.305,
    };
    let mut cl = MotorLinkBackstepping::new(link, [10.0, 10.0, 50.0]);
    let xl = black_box([0.1, 0.0, 0.0]);
    let ydl = black_box([0.5, 0.0, 0.0, 0.0]);
    let v = step_link(&mut cl, &xl, &ydl, 1e-4);
    let checked = control_link_checked(&cl, &xl, &ydl);
    let (lyap, lyap_dot) = certificate_link(&cl, &xl, &ydl, v);

    let link32 = MotorLink32 {
        j: 0.0578,
        b: 16.25e-3,
        kt: 0.9,
        ke: 0.9,
        r: 5.0,
        l_ind: 25e-3,
        m: 0.687,
        g: 9.81,
        l: 0.305,
    };
    let mut cl32 = MotorLink32Backstepping::new(link32, [10.0, 10.0, 50.0]);
    let v32 = step_link32(
        &mut cl32,
        &black_box([0.1, 0.0, 0.0]),
        &black_box([0.5, 0.0, 0.0, 0.0]),
        1e-4,
    );

    let servo = DcServo {
        j: 1.2e-4,
        b: 5e-4,
        kt: 0.085,
    };
    let sat = smc_runtime::reaching::Saturation::new(5.0, 0.05);
    let mut cs = DcServoSlidingMode::new(servo, [50.0], sat);
    let i_bl = step_servo(
        &mut cs,
        &black_box([0.0, 0.0]),
        &black_box([1.0, 0.0, 0.0]),
        1e-4,
    );
    let st = smc_runtime::reaching::SuperTwisting::new(10.0, 100.0);
    let mut cst = DcServoSlidingMode::new(servo, [50.0], st);
    let i_st = step_servo_st(
        &mut cst,
        &black_box([0.0, 0.0]),
        &black_box([1.0, 0.0, 0.0]),
        1e-4,
    );
    let dl = MotorLinkDsc {
        j: 0.0578,
        b: 16.25e-3,
        kt: 0.9,
        ke: 0.9,
        r: 5.0,
        l_ind: 25e-3,
        m: 0.687,
        g: 9.81,
        l: 0.305,
    };
    let filters = [smc_runtime::filter::FirstOrderFilter::new(5e-3); 2];
    let mut cd = MotorLinkDscBackstepping::new(dl, [10.0, 10.0, 50.0], filters);
    let v_dsc = step_link_dsc(
        &mut cd,
        &black_box([0.1, 0.0, 0.0]),
        &black_box([0.5, 0.0, 0.0, 0.0]),
        1e-4,
    );
    let arm = Arm2 {
        a1: 3.2,
        a2: 0.6,
        a3: 0.7,
        b1: 9.0,
        b2: 2.5,
    };
    let mut ca = Arm2Backstepping::new(arm, [10.0, 10.0, 20.0, 20.0]);
    let tau = step_arm(
        &mut ca,
        &black_box([0.1, 0.2, 0.0, 0.0]),
        &black_box([0.3, 0.0, 0.0, -0.1, 0.0, 0.0]),
        1e-3,
    );
    println!("arm torques {tau:?}");
    let (lin_arm, ref_arm) = linearize_arm(
        &ca,
        &black_box([0.1, 0.2, 0.0, 0.0]),
        &black_box([0.3, 0.0, 0.0, -0.1, 0.0, 0.0]),
        black_box(1e-3),
    );
    println!(
        "arm du/dx {:?}, on the reference {ref_arm:?}",
        lin_arm.du_dx
    );
    let al = AdaptiveLink {
        jl: 0.0578,
        kt: 0.9,
        la: 25e-3,
        ra: 5.0,
        b: 0.0,
        mgl: 4.0,
    };
    let mut cad = AdaptiveLinkBackstepping::new(al, [20.0, 40.0, 200.0], [0.5, 20.0]);
    bound_adaptive(&mut cad, black_box([0.0, 1.0]), black_box([0.03, 3.0]));
    let xa = black_box([0.1, 0.0, 0.0]);
    let yda = black_box([0.5, 0.0, 0.0, 0.0]);
    let v_ad = step_adaptive(&mut cad, &xa, &yda, 1e-4);
    let law_ad = law_adaptive_checked(&cad, &xa, &yda);
    let cert_ad = certificate_adaptive(&cad, &xa, &yda, v_ad, &black_box([0.016, 2.05]));
    let (lin_ad, rates_ad, ref_ad) = linearize_adaptive(&cad, &xa, &yda, black_box(1e-4));
    set_estimate_adaptive(&mut cad, &black_box([0.01, 2.0]));
    println!(
        "adaptive link dq/dq {:?}, rates {:?}, on the reference {ref_ad:?}, θ̂ {:?}",
        lin_ad.dq_dq, rates_ad.1, cad.theta_hat
    );
    let al32 = AdaptiveLink32 {
        jl: 0.0578,
        kt: 0.9,
        la: 25e-3,
        ra: 5.0,
        b: 0.0,
        mgl: 4.0,
    };
    let mut ca32 = AdaptiveLink32Backstepping::new(al32, [20.0, 40.0, 200.0], [0.5, 20.0]);
    let v_ad32 = step_adaptive32(
        &mut ca32,
        &black_box([0.1, 0.0, 0.0]),
        &yda.map(|v| v as f32),
        1e-4,
    );
    println!(
        "adaptive link voltage {v_ad} ({law_ad:?} checked, {v_ad32} in f32), (V, V̇) = {cert_ad:?}"
    );
    println!(
        "servo current {i_bl} (boundary layer), {i_st} (super-twisting); DSC link voltage {v_dsc}"
    );
    let cart = CartPole {
        mc: 1.0,
        mp: 0.1,
        l: 0.5,
        g: 9.81,
        a: -0.05,
    };
    let cc = CartPoleSlidingMode::new(
        cart,
        [5.0],
        smc_runtime::reaching::Saturation::new(10.0, 0.05),
    );
    let zc = zero_dynamics_cart(&cc, &black_box([0.0; 4]), &black_box([0.0; 3]));
    let cu = CubicSlidingMode::new(
        Cubic { k: 2.0 },
        [3.0],
        smc_runtime::reaching::Sign::new(1.0),
    );
    let zq = zero_dynamics_cubic(&cu, &black_box([0.0, 0.0, 0.5]), &black_box([0.0; 3]));
    println!("zero dynamics: cart-pole {zc:?}, cubic {zq:?}");
    let cc2 = CoupledSlidingMode::new(
        Coupled {},
        [],
        [smc_runtime::reaching::Saturation::new(1.0, 0.5); 2],
    );
    let (lin_c2, ref_c2) = linearize_coupled(
        &cc2,
        &black_box([0.2, 0.1]),
        &black_box([0.1, 0.0, 0.2, 0.0]),
    );
    println!(
        "coupled SMC du/dx {:?}, on the reference {ref_c2:?}",
        lin_c2.du_dx
    );
    let si = DcServoIntegral {
        j: 1.2e-4,
        b: 5e-4,
        kt: 0.085,
    };
    let mut csi = DcServoIntegralSlidingMode::new(si, [50.0], sat).with_lambda(100.0);
    let i_ism = step_servo_integral(
        &mut csi,
        &black_box([0.0, 0.0]),
        &black_box([1.0, 0.0, 0.0]),
        1e-4,
    );
    let (lin_si, rates_si, q_si, ref_si) = linearize_servo_integral(
        &csi,
        &black_box([0.1, 0.0]),
        &black_box([1.0, 0.0, 0.0]),
        black_box(1e-4),
    );
    set_servo_integral(&mut csi, &black_box([0.0]));
    let cci = CoupledIntegralSlidingMode::new(
        CoupledIntegral {},
        [],
        [smc_runtime::reaching::Saturation::new(1.0, 0.5); 2],
    );
    let (lin_ci, rates_ci, ref_ci) = linearize_coupled_integral(
        &cci,
        &black_box([0.2, 0.1]),
        &black_box([0.1, 0.0, 0.2, 0.0]),
        black_box(1e-3),
    );
    let mut cci = cci;
    set_coupled_integral(&mut cci, &black_box([0.1, -0.1]));
    println!(
        "integral servo current {i_ism}, du/dq {:?}, dq/dx {:?}, rates {:?}, q {q_si:?}, on the reference \
         {ref_si:?}; coupled integral du/dq {:?}, rates {:?}, on the reference {ref_ci:?}",
        lin_si.du_dq, lin_si.dq_dx, rates_si.0, lin_ci.du_dq, rates_ci.0
    );
    let lin = linearize_link(&cl, &xl, &ydl, black_box(1e-4));
    let (xs, us) = reference_link(&cl, &ydl);
    let (lin_dsc, rates) = linearize_link_dsc(&cd, &xl, &ydl, black_box(1e-4));
    println!(
        "link linearisation du/dx = {:?} at u = {:?}, x* = {xs:?}, u* = {us}; DSC dq/dq = {:?}, rates {:?}",
        lin.du_dx, lin.u, lin_dsc.dq_dq, rates.1
    );

    let mut c4 = Chain4SlidingMode::new(
        Chain4 { b: 2.0 },
        black_box([6.0, 11.0, 6.0]),
        smc_runtime::reaching::Sign::new(3.0),
    );
    let u4 = step_chain4(&mut c4, &black_box([0.1; 4]), &black_box([0.0; 5]), 1e-3);
    println!("chain of four: u = {u4}, fault {:?}", c4.fault());

    println!(
        "thrust {thrust} ({unchecked} unchecked, {thrust32} in f32), link voltage {v} ({checked:?} checked, \
         {v32} in f32), V = {lyap}, V̇ = {lyap_dot}"
    );
}
