use smc_runtime::backstepping;

// A magnetic-levitation ball (position x, speed v, force input f) with the states listed
// speed first: the checks fail on each state, and a hint names the chain order the
// derivatives read as. The plant has its own `f` and `g`, so the messages' placeholders
// for `drift + gain·next` are `f₀` and `g₀`.
#[backstepping(
    state(v, x),
    input(f),
    der(x) = v,
    der(v) = g - f / m,
)]
pub struct Ball {
    pub g: f64,
    pub m: f64,
}

fn main() {}
