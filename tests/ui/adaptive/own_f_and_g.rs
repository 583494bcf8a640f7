use smc_runtime::backstepping;

// The plant has fields `f` and `g`: the messages call the drift and gain `f₀`, `g₀`, so that
// `g + g·w` never reads as the plant's own `g`.
#[backstepping(
    state(q, w),
    input(tau),
    unknown(g, f),
    der(q) = g * w,
    der(w) = tau * f,
)]
pub struct Link {
    pub f: f64,
    pub g: f64,
}

fn main() {}
