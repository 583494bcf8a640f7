use smc_runtime::backstepping;

// The input's two terms cancel (a sign slip), so the numerator is 0 over a field that the
// macro cannot assume nonzero: refused, and the message says the numerator cancelled.
#[backstepping(
    state(x, v),
    input(u),
    der(x) = v,
    der(v) = (kf * u - kf * u * 1.0) / m - g,
)]
pub struct Ball {
    pub kf: f64,
    pub m: f64,
    pub g: f64,
}

fn main() {}
