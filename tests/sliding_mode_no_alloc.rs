//! The generated sliding-mode controllers allocate nothing: `step`, `surface`,
//! `equivalent_control(_checked)`, `lyapunov(_dot)`, the MIMO decoupling solve and the
//! `Linearization` methods (linear and integral surfaces) are run under a counting global
//! allocator, on the relay and on stateful reaching laws.
//!
//! This file is its own test binary so the counter sees no other test's allocations; the
//! counter is per thread, so the harness's own threads do not disturb it either.

mod roundtrip;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use smc_runtime::reaching::{Saturation, Sign, SuperTwisting, SuperTwistingImplicit};
use smc_runtime::sliding_mode;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator; the counter is a thread-local `Cell` that
// never allocates.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
        // SAFETY: the caller's layout is passed through unchanged.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System.alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
        // SAFETY: as for `alloc` and `dealloc`.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_in(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(Cell::get);
    f();
    ALLOCATIONS.with(Cell::get) - before
}

#[sliding_mode(
    state(x1, x2, x3),
    input(u),
    reaching = input_units,
    der(x1) = x2,
    der(x2) = x3 + x1.sin(),
    der(x3) = (2.0 + x1.cos()) * u - a * x3,
)]
#[derive(Clone, Copy, Debug)]
pub struct Chain3 {
    pub a: f64,
}

#[sliding_mode(
    state(x, v),
    input(u),
    reaching = input_units,
    der(x) = v,
    der(v) = u + a * x.sin(),
    surface = integral,
)]
#[derive(Clone, Copy, Debug)]
pub struct Integral {
    pub a: f64,
}

#[sliding_mode(
    state(x, v),
    input(u),
    der(x) = v,
    der(v) = u + a * x.sin(),
    surface = nonsingular_terminal,
    reaching = normalized,
)]
#[derive(Clone, Copy, Debug)]
pub struct Ntsm {
    pub a: f64,
}

#[sliding_mode(
    state(x1, x2),
    input(u1, u2),
    reaching = normalized,
    output(x1, x2),
    der(x1) = u1 + x1 * u2,
    der(x2) = x1 * u1 + u2,
    surface = integral,
)]
#[derive(Clone, Copy, Debug)]
pub struct Coupled {}

#[sliding_mode(
    state(x1, x2),
    input(u1, u2),
    reaching = normalized,
    output(x1, x2),
    der(x1) = u1 + x1 * u2,
    der(x2) = x1 * u1 + u2,
)]
#[derive(Clone, Copy, Debug)]
pub struct CoupledLinear {}

#[test]
fn the_counter_counts() {
    assert!(allocations_in(|| drop(std::hint::black_box(vec![1u8; 16]))) >= 1);
}

#[test]
fn siso_controllers_do_not_allocate() {
    let mut relay = Chain3SlidingMode::new(Chain3 { a: 1.5 }, [12.0, 7.0], Sign::new(1.0));
    let mut st =
        Chain3SlidingMode::new(Chain3 { a: 1.5 }, [12.0, 7.0], SuperTwisting::new(2.0, 3.0));
    let mut ism = IntegralSlidingMode::new(Integral { a: 2.0 }, [4.0], Saturation::new(2.0, 0.1))
        .with_lambda(3.0);
    let mut ntsm =
        NtsmSlidingMode::new(Ntsm { a: 2.0 }, [3.0], SuperTwistingImplicit::new(2.0, 3.0));
    let mut acc = 0.0;
    let n = allocations_in(|| {
        for k in 0..1000 {
            let t = k as f64 * 1e-3;
            let x3 = [t.sin(), t.cos(), 0.5 - t];
            let yd4 = [0.1, 0.0, 0.0, 0.0];
            acc += relay.step(&x3, &yd4, 1e-3) + st.step(&x3, &yd4, 1e-3);
            acc += relay.surface(&x3, &yd4) + relay.equivalent_control(&x3, &yd4);
            acc += relay.equivalent_control_checked(&x3, &yd4).unwrap_or(0.0);
            acc += relay.lyapunov(&x3, &yd4) + relay.lyapunov_dot(&x3, &yd4, 0.3);
            let x2 = [t.sin(), t.cos()];
            let yd3 = [0.1, 0.0, 0.0];
            acc += ism.step(&x2, &yd3, 1e-3)
                + ism.surface(&x2, &yd3)
                + ism.lyapunov_dot(&x2, &yd3, 1.0);
            acc += ntsm.step(&x2, &yd3, 1e-3) + ntsm.equivalent_control(&x2, &yd3);
        }
        // The fault paths too.
        acc += relay.step(&[f64::NAN, 0.0, 0.0], &[0.0; 4], 1e-3);
        relay.reset();
        ism.reset();
    });
    assert!(acc.is_finite());
    assert_eq!(n, 0, "{n} allocations");
}

#[test]
fn mimo_controller_does_not_allocate() {
    let mut ctrl = CoupledSlidingMode::new(
        Coupled {},
        [],
        [SuperTwisting::new(1.0, 1.0), SuperTwisting::new(1.0, 1.0)],
    );
    let mut acc = 0.0;
    let n = allocations_in(|| {
        for k in 0..1000 {
            let t = k as f64 * 1e-3;
            // Passes x1 = 1 (singular) at k = 500.
            let x = [2.0 * t, t.cos()];
            let yd = [0.1, 0.0, 0.2, 0.0];
            let u = ctrl.step(&x, &yd, 1e-3);
            acc += u[0] + u[1] + ctrl.lyapunov(&x, &yd) + ctrl.lyapunov_dot(&x, &yd, u);
            acc += ctrl.decoupling_matrix(&x)[0][1];
            if let Ok(ueq) = ctrl.equivalent_control_checked(&x, &yd) {
                acc += ueq[0];
            }
        }
        ctrl.reset();
    });
    assert!(acc.is_finite());
    assert_eq!(n, 0, "{n} allocations");
}

#[test]
fn mimo_linearisation_does_not_allocate() {
    let ctrl = CoupledLinearSlidingMode::new(
        CoupledLinear {},
        [],
        [Saturation::new(1.0, 0.5), Saturation::new(1.0, 0.5)],
    );
    let mut acc = 0.0;
    let n = allocations_in(|| {
        for k in 0..1000 {
            let t = k as f64 * 1e-3;
            let x = [2.0 * t, t.cos()];
            let yd = [0.1, 0.0, 0.2, 0.0];
            let lin = smc_runtime::Linearization::linearize(&ctrl, &x, &yd, 1e-3);
            acc += lin.du_dx[0][1] + lin.b[1][0];
            acc += ctrl.reference_state(&yd).1[0];
        }
    });
    // x1 = 1 at k = 500: B is singular there and ∂u/∂x reads NaN.
    assert!(acc.is_nan());
    assert_eq!(n, 0, "{n} allocations");
}

#[test]
fn integral_linearisation_does_not_allocate() {
    use smc_runtime::Linearization;
    let mut ism = IntegralSlidingMode::new(Integral { a: 2.0 }, [4.0], Saturation::new(2.0, 0.1))
        .with_lambda(3.0);
    let mut mimo = CoupledSlidingMode::new(
        Coupled {},
        [],
        [Saturation::new(1.0, 0.5), Saturation::new(1.0, 0.5)],
    )
    .with_lambda(2.0);
    let mut acc = 0.0;
    let n = allocations_in(|| {
        for k in 0..1000 {
            let t = k as f64 * 1e-3;
            let x2 = [t.sin(), t.cos()];
            let yd3 = [0.1, 0.0, 0.0];
            let lin = ism.linearize(&x2, &yd3, 1e-3);
            acc += lin.du_dx[0][1] + lin.du_dq[0][0] + lin.dq_dx[0][0] + lin.dq_dq[0][0];
            acc += ism.internal_rates(&x2, &yd3).0[0][1] + ism.internal_state(&x2, &yd3)[0];
            acc += Linearization::reference_state(&ism, &yd3).1[0];
            ism.set_internal_state(&[0.01 * t]);
            let x = [0.5 * t, t.cos()];
            let yd = [0.1, 0.0, 0.2, 0.0];
            let lin = mimo.linearize(&x, &yd, 1e-3);
            acc += lin.du_dx[0][1] + lin.du_dq[1][0] + lin.dq_dx[1][0] + lin.b[1][0];
            acc += mimo.internal_rates(&x, &yd).0[1][0] + mimo.internal_state(&x, &yd)[1];
            acc += Linearization::reference_state(&mimo, &yd).1[0];
            mimo.set_internal_state(&[0.01 * t, -0.01 * t]);
        }
    });
    assert!(acc.is_finite());
    assert_eq!(n, 0, "{n} allocations");
}

/// The DERIVATION says what the generated functions compute (issue 14), for the integral,
/// non-singular terminal and two-input integral surfaces of this file.
#[test]
fn derivation_reads_back_to_the_generated_functions() {
    roundtrip::sliding_mode_reads_back!(
        Chain3SlidingMode<SuperTwisting<f64>>,
        Chain3SlidingMode::new(Chain3 { a: 1.5 }, [12.0, 7.0], SuperTwisting::new(2.0, 3.0)),
        u,
        [a]
    );
    roundtrip::sliding_mode_reads_back!(
        IntegralSlidingMode<Saturation<f64>>,
        IntegralSlidingMode::new(Integral { a: 2.0 }, [4.0], Saturation::new(2.0, 0.1))
            .with_lambda(3.0),
        u,
        [a],
        params[lambda]
    );
    roundtrip::sliding_mode_reads_back!(
        NtsmSlidingMode<SuperTwistingImplicit<f64>>,
        NtsmSlidingMode::new(Ntsm { a: 2.0 }, [3.0], SuperTwistingImplicit::new(2.0, 3.0)),
        u,
        [a],
        params[exponent]
    );
    roundtrip::sliding_mode_mimo_reads_back!(
        CoupledSlidingMode<Sign<f64>>,
        CoupledSlidingMode::new(Coupled {}, [], [Sign::new(1.0), Sign::new(1.0)]).with_lambda(2.0),
        [u1, u2],
        [],
        params[lambda]
    );
}
