// An unknown name in `der` stops the model before the design reads its options, but the
// misspelt surface below is reported with it (an option's words need no model).
use smc_runtime::sliding_mode;

#[sliding_mode(
    state(x1, x2),
    input(u),
    reaching = input_units,
    der(x1) = x2,
    der(x2) = u + mass * x1,
    surface = integal,
)]
pub struct Masked {
    pub m: f64,
}

fn main() {}
