use smc_runtime::backstepping;

// A misspelt method and a misspelt state at once: both are reported in one build (the
// unknown name stops the model before the design that reads `method` runs).
#[backstepping(
    state(omega, iq),
    input(v),
    der(omegaa) = (kt * iq - b * omega) / j,
    der(iq) = (v - r * iq) / l,
    method = dcs,
)]
pub struct Speed {
    pub j: f64,
    pub b: f64,
    pub kt: f64,
    pub r: f64,
    pub l: f64,
}

fn main() {}
