//! The printed virtual controls read as functions of what they depend on: α_i of x_1..x_i
//! (the law computes `x_{i+1} − z_{i+1}`, in which x_{i+1} cancels only on paper, and printed
//! that way `α₁ = iq − …` seemed to depend on the next state) and α̇_i of x_1..x_{i+1}. Their
//! values are checked against the generated functions by `tests/derivation_text.rs`. And no
//! two definitions say the same thing twice under two names.

use smc_runtime::backstepping;

#[backstepping(
    state(omega, iq),
    input(v),
    der(omega) = (kt * iq - b * omega - tl) / j,
    der(iq) = (v - r * iq - ke * omega) / l,
)]
#[derive(Clone, Copy, Debug)]
pub struct Speed {
    pub j: f64,
    pub b: f64,
    pub kt: f64,
    pub tl: f64,
    pub r: f64,
    pub ke: f64,
    pub l: f64,
}

#[backstepping(
    state(x1, x2, x3, x4),
    input(u),
    der(x1) = x2 * (2.0 + x1.cos()) + a * x1 * x1,
    der(x2) = x3 + x1.sin() * x2,
    der(x3) = x4 * (1.5 + 0.5 * x2.sin()) - a * x3,
    der(x4) = u + x1 * x4,
)]
#[derive(Clone, Copy, Debug)]
pub struct Chain4 {
    pub a: f64,
}

#[backstepping(
    state(omega, iq, w),
    input(v),
    unknown(b, tl),
    der(omega) = (kt * iq - b * omega - tl) / j,
    der(iq) = w - r * iq,
    der(w) = v - ke * omega,
)]
#[derive(Clone, Copy, Debug)]
pub struct SpeedAdaptive {
    pub j: f64,
    pub b: f64,
    pub kt: f64,
    pub tl: f64,
    pub r: f64,
    pub ke: f64,
}

// The two-link arm of tests/backstepping_blocks.rs (blocks [q1, q2], [w1, w2]).
#[backstepping(
    state([q1, q2], [w1, w2]),
    input(t1, t2),
    der(q1) = w1,
    der(q2) = w2,
    der(w1) = (a3 * (t1 + a2 * q2.sin() * (2.0 * w1 * w2 + w2 * w2) - b1 * q1.cos() - b2 * (q1 + q2).cos())
        - (a3 + a2 * q2.cos()) * (t2 - a2 * q2.sin() * w1 * w1 - b2 * (q1 + q2).cos()))
        / ((a1 + 2.0 * a2 * q2.cos()) * a3 - (a3 + a2 * q2.cos()) * (a3 + a2 * q2.cos())),
    der(w2) = ((a1 + 2.0 * a2 * q2.cos()) * (t2 - a2 * q2.sin() * w1 * w1 - b2 * (q1 + q2).cos())
        - (a3 + a2 * q2.cos()) * (t1 + a2 * q2.sin() * (2.0 * w1 * w2 + w2 * w2) - b1 * q1.cos() - b2 * (q1 + q2).cos()))
        / ((a1 + 2.0 * a2 * q2.cos()) * a3 - (a3 + a2 * q2.cos()) * (a3 + a2 * q2.cos())),
)]
#[derive(Clone, Copy, Debug)]
pub struct Arm {
    pub a1: f64,
    pub a2: f64,
    pub a3: f64,
    pub b1: f64,
    pub b2: f64,
}

/// The identifiers of the right-hand side of the definition `name = …`.
fn names_in(derivation: &str, name: &str) -> Vec<String> {
    let line = derivation
        .lines()
        .find(|l| l.starts_with(&format!("{name} = ")))
        .unwrap_or_else(|| panic!("no `{name} = ` in\n{derivation}"));
    line[name.len() + 3..]
        .split(|c: char| !(c.is_alphanumeric() || c == '_'))
        .filter(|w| !w.is_empty())
        .map(str::to_string)
        .collect()
}

fn check(derivation: &str, states: &[&str], alpha_dot: bool) {
    let mut bodies = std::collections::HashMap::new();
    for line in derivation.lines().filter(|l| !l.starts_with("//")) {
        if let Some((name, body)) = line.split_once(" = ")
            && body.chars().count() > 12
            && let Some(first) = bodies.insert(body.to_string(), name.to_string())
        {
            panic!("`{first}` and `{name}` are both `{body}`\n{derivation}");
        }
    }
    for i in 1..states.len() {
        let a = names_in(derivation, &format!("α{}", smc_symbolic::subscript(i)));
        for later in &states[i..] {
            assert!(
                !a.iter().any(|w| w == later),
                "α{i} mentions the later state `{later}`: {a:?}\n{derivation}"
            );
        }
        if alpha_dot {
            let ad = names_in(derivation, &format!("α̇{}", smc_symbolic::subscript(i)));
            for later in states.get(i + 1..).unwrap_or(&[]) {
                assert!(
                    !ad.iter().any(|w| w == later),
                    "α̇{i} mentions `{later}`: {ad:?}\n{derivation}"
                );
            }
        }
    }
}

/// Blocks: α_k (the virtual control of w_k) reads q1, q2 only, α̇_k no input, and no
/// definition subtracts a quantity from itself (`α̇₁ = h₂ − h₂ + …` was printed: the law's
/// ẋ − ż, two nodes of one value).
#[test]
fn block_virtual_controls_are_printed_free_of_the_next_block() {
    let d = ArmBackstepping::DERIVATION;
    for k in ["α₁", "α₂"] {
        let a = names_in(d, k);
        assert!(!a.iter().any(|w| w == "w1" || w == "w2"), "{k}: {a:?}\n{d}");
        let ad = names_in(d, &format!("{}̇{}", &k[..k.len() - 3], &k[k.len() - 3..]));
        assert!(
            !ad.iter().any(|w| w == "t1" || w == "t2"),
            "{k}̇: {ad:?}\n{d}"
        );
    }
    for line in d.lines().filter(|l| !l.starts_with("//")) {
        let words: Vec<&str> = line.split(' ').collect();
        for w in words.windows(3) {
            assert!(
                !(w[1] == "−"
                    && w[0].trim_start_matches('(') == w[2].trim_end_matches(')')
                    && w[0].starts_with('h')),
                "{line}"
            );
        }
    }
    check(d, &[], false);
}

#[test]
fn virtual_controls_are_printed_free_of_later_states() {
    check(SpeedBackstepping::DERIVATION, &["omega", "iq"], true);
    // α̇₁ = ∂α₁/∂ω·ω̇ + ∂α₁/∂yd·(yd shifted) reads der(omega) only: r, ke and l, which only
    // der(iq) has, do not appear (they did, as `(−r·iq − ke·omega)/l − h₁`, the law's
    // ẋ₂ − ż₂ in which they cancel).
    let ad = names_in(SpeedBackstepping::DERIVATION, "α̇₁");
    for p in ["r", "ke", "l"] {
        assert!(!ad.iter().any(|w| w == p), "α̇₁ mentions `{p}`: {ad:?}");
    }
    check(
        Chain4Backstepping::DERIVATION,
        &["x1", "x2", "x3", "x4"],
        true,
    );
    check(
        SpeedAdaptiveBackstepping::DERIVATION,
        &["omega", "iq", "w"],
        false,
    );
}
