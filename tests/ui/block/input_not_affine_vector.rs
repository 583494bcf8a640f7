use smc_runtime::backstepping;

// An input entering non-affinely in the vector form of `der`: the message points at the
// element where it does.
#[backstepping(
    state([q1, q2], [w1, w2]),
    input(t1, t2),
    der([q1, q2]) = [w1, w2],
    der([w1, w2]) = [t1 * t1 / j, t2 / j],
)]
pub struct Arm {
    pub j: f64,
}

fn main() {}
