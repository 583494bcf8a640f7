use smc_runtime::sliding_mode;

// Misspelt option values and a misspelt name at once: all are reported in one build.
#[sliding_mode(
    state(x, v),
    input(u),
    der(x) = v,
    der(v) = u - c * vv,
    surface = lineer,
    reaching = input_unit,
)]
pub struct Cart {
    pub c: f64,
}

fn main() {}
