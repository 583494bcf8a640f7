//! C ports of the `smc-runtime` pieces an exported controller uses: the scalar helpers
//! (`Float::sign`, `sat`, `signed_pow`, `clamp_to`, `finite_output`), the reaching laws
//! (`smc_runtime::reaching`), the filters of the filtered designs (`smc_runtime::filter`), the
//! actuator limits of backstepping's `step` (`smc_runtime::InputLimit`) and the decoupling
//! matrix's elimination, Hadamard ratio and solve (`smc_runtime::decoupling`).
//!
//! Each port follows its Rust original statement by statement, with the same operation order
//! (C and Rust are both left-associative with the same precedences), so a C controller
//! computes what the Rust one computes; the Rust sources are cited next to each piece. Only the
//! pieces a plant uses are written ([`Runtime::need`]).
//!
//! Templates use `$T` (the scalar type), `$P` (the plant prefix), `$UP` (the prefix in upper
//! case, as the error codes of the header spell it), `$MAX` (the largest finite value), `@f`
//! (the `<math.h>` function `f`, or `ff` for `float`) and `L(v)` (a literal of the scalar
//! type).

use smc_symbolic::{FloatTy, c_literal, c_type};

/// The scalar type and the name prefix of an export.
#[derive(Clone, Debug)]
pub struct Target {
    /// Scalar type.
    pub float: FloatTy,
    /// Prefix of every C name (`servo` gives `servo_control`).
    pub prefix: String,
}

impl Target {
    /// `double` or `float`.
    pub fn ty(&self) -> &'static str {
        c_type(self.float)
    }

    /// A literal of the scalar type.
    pub fn lit(&self, v: f64) -> String {
        c_literal(self.float, v)
    }

    /// The largest finite value of the scalar type.
    pub fn max(&self) -> String {
        match self.float {
            FloatTy::F64 => self.lit(f64::MAX),
            FloatTy::F32 => self.lit(f32::MAX as f64),
        }
    }

    /// The machine epsilon of the scalar type.
    pub fn epsilon(&self) -> String {
        match self.float {
            FloatTy::F64 => self.lit(f64::EPSILON),
            FloatTy::F32 => self.lit(f32::EPSILON as f64),
        }
    }

    /// The `<math.h>` name of `f` for the scalar type.
    pub fn math(&self, f: &str) -> String {
        match self.float {
            FloatTy::F64 => f.to_string(),
            FloatTy::F32 => format!("{f}f"),
        }
    }

    /// Expands a template (see the module docs).
    pub fn render(&self, template: &str) -> String {
        let mut out = String::with_capacity(template.len() + 64);
        let mut rest = template;
        while let Some(c) = rest.chars().next() {
            if let Some(r) = rest.strip_prefix("$T") {
                out.push_str(self.ty());
                rest = r;
            } else if let Some(r) = rest.strip_prefix("$P") {
                out.push_str(&self.prefix);
                rest = r;
            } else if let Some(r) = rest.strip_prefix("$UP") {
                out.push_str(&self.prefix.to_uppercase());
                rest = r;
            } else if let Some(r) = rest.strip_prefix("$MAX") {
                out.push_str(&self.max());
                rest = r;
            } else if let Some(r) = rest.strip_prefix("$EPS") {
                out.push_str(&self.epsilon());
                rest = r;
            } else if let Some(r) = rest.strip_prefix('@') {
                let end = r
                    .find(|c: char| !c.is_ascii_alphanumeric())
                    .unwrap_or(r.len());
                out.push_str(&self.math(&r[..end]));
                rest = &r[end..];
            } else if let Some(r) = rest
                .strip_prefix("L(")
                .filter(|_| !out.ends_with(|c: char| c.is_ascii_alphanumeric() || c == '_'))
            {
                let end = r.find(')').unwrap_or(r.len());
                let v: f64 = r[..end].trim().parse().unwrap_or(f64::NAN);
                out.push_str(&self.lit(v));
                rest = r.get(end + 1..).unwrap_or("");
            } else {
                out.push(c);
                rest = &rest[c.len_utf8()..];
            }
        }
        out
    }
}

/// A reaching law of `smc_runtime::reaching`, as the plant file names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum ReachingLaw {
    /// `Sign`
    Sign,
    /// `Saturation`
    Saturation,
    /// `Tanh`
    Tanh,
    /// `ConstantProportional`
    ConstantProportional,
    /// `PowerRate`
    PowerRate,
    /// `SuperTwisting` (explicit Euler)
    SuperTwisting,
    /// `SuperTwistingImplicit`
    SuperTwistingImplicit,
    /// `Twisting`
    Twisting,
    /// `Adaptive` with `AdaptationLaw::Plestan`
    AdaptivePlestan,
    /// `Adaptive` with `AdaptationLaw::SigmaModification`
    AdaptiveSigmaModification,
    /// `Adaptive` with `AdaptationLaw::DeadZone`
    AdaptiveDeadZone,
}

impl ReachingLaw {
    /// Every law with its plant-file name.
    pub const ALL: [(&'static str, ReachingLaw); 11] = [
        ("sign", ReachingLaw::Sign),
        ("saturation", ReachingLaw::Saturation),
        ("tanh", ReachingLaw::Tanh),
        ("constant_proportional", ReachingLaw::ConstantProportional),
        ("power_rate", ReachingLaw::PowerRate),
        ("super_twisting", ReachingLaw::SuperTwisting),
        (
            "super_twisting_implicit",
            ReachingLaw::SuperTwistingImplicit,
        ),
        ("twisting", ReachingLaw::Twisting),
        ("adaptive_plestan", ReachingLaw::AdaptivePlestan),
        (
            "adaptive_sigma_modification",
            ReachingLaw::AdaptiveSigmaModification,
        ),
        ("adaptive_dead_zone", ReachingLaw::AdaptiveDeadZone),
    ];

    /// The plant-file name.
    pub fn name(self) -> &'static str {
        Self::ALL
            .iter()
            .find(|(_, l)| *l == self)
            .map(|(n, _)| *n)
            .unwrap_or("sign")
    }

    /// The law named `name`.
    pub fn from_name(name: &str) -> Option<ReachingLaw> {
        Self::ALL.iter().find(|(n, _)| *n == name).map(|(_, l)| *l)
    }

    /// `true` when the law keeps a state between samples.
    pub fn has_state(self) -> bool {
        !matches!(
            self,
            ReachingLaw::Sign
                | ReachingLaw::Saturation
                | ReachingLaw::Tanh
                | ReachingLaw::ConstantProportional
                | ReachingLaw::PowerRate
        )
    }

    /// The gain fields `(name, doc, default)`; `None` defaults are required (NaN until set).
    pub fn gains(self) -> &'static [(&'static str, &'static str, Option<f64>)] {
        const ADAPTIVE_COMMON: [(&str, &str, Option<f64>); 4] = [
            (
                "k_initial",
                "initial gain K(0) (NaN: the law's own, μ, K₀ or 0; clamped to the bounds)",
                Some(f64::NAN),
            ),
            ("k_min", "lower bound of K (default 0)", Some(0.0)),
            (
                "k_max",
                "upper bound of K (default: the largest finite value)",
                Some(f64::MAX),
            ),
            (
                "boundary_layer",
                "φ > 0 uses −K sat(s/φ) instead of −K sign(s) (default 0: the relay)",
                Some(0.0),
            ),
        ];
        match self {
            ReachingLaw::Sign => &[("k", "switching gain k ≥ 0 (input units)", None)],
            ReachingLaw::Saturation => &[
                ("k", "gain k ≥ 0 (input units)", None),
                (
                    "eps",
                    "boundary-layer half-width ε (units of s; ≤ 0 gives the relay)",
                    None,
                ),
            ],
            ReachingLaw::Tanh => &[
                ("k", "gain k ≥ 0 (input units)", None),
                (
                    "eps",
                    "layer width ε (units of s; ≤ 0 gives the relay)",
                    None,
                ),
            ],
            ReachingLaw::ConstantProportional => &[
                ("k", "constant rate k ≥ 0", None),
                ("q", "proportional rate q ≥ 0", None),
            ],
            ReachingLaw::PowerRate => &[
                ("k", "gain k ≥ 0", None),
                ("a", "exponent a, normally in (0, 1)", None),
            ],
            ReachingLaw::SuperTwisting | ReachingLaw::SuperTwistingImplicit => &[
                ("alpha", "gain α of the square-root term", None),
                ("beta", "gain β of the integral term", None),
            ],
            ReachingLaw::Twisting => &[
                ("r1", "gain r₁ of sign(s)", None),
                ("r2", "gain r₂ of sign(ṡ), r₁ > r₂ > 0", None),
            ],
            ReachingLaw::AdaptivePlestan => {
                const G: [(&str, &str, Option<f64>); 7] = [
                    ("k_bar", "adaptation rate k̄ > 0", None),
                    ("eps", "band ε > 0 in which the gain decreases", None),
                    ("mu", "floor μ > 0 (and the recovery rate below it)", None),
                    ADAPTIVE_COMMON[0],
                    ADAPTIVE_COMMON[1],
                    ADAPTIVE_COMMON[2],
                    ADAPTIVE_COMMON[3],
                ];
                &G
            }
            ReachingLaw::AdaptiveSigmaModification => {
                const G: [(&str, &str, Option<f64>); 7] = [
                    ("gamma", "adaptation rate γ ≥ 0", None),
                    ("sigma", "leakage σ ≥ 0 (1/s)", None),
                    ("k0", "nominal gain K₀ the leakage pulls towards", None),
                    ADAPTIVE_COMMON[0],
                    ADAPTIVE_COMMON[1],
                    ADAPTIVE_COMMON[2],
                    ADAPTIVE_COMMON[3],
                ];
                &G
            }
            ReachingLaw::AdaptiveDeadZone => {
                const G: [(&str, &str, Option<f64>); 6] = [
                    ("gamma", "adaptation rate γ ≥ 0", None),
                    ("eps", "dead-zone half-width ε ≥ 0", None),
                    ADAPTIVE_COMMON[0],
                    ADAPTIVE_COMMON[1],
                    ADAPTIVE_COMMON[2],
                    ADAPTIVE_COMMON[3],
                ];
                &G
            }
        }
    }

    /// The Rust type it ports.
    pub fn rust(self) -> &'static str {
        match self {
            ReachingLaw::Sign => "smc_runtime::reaching::Sign",
            ReachingLaw::Saturation => "smc_runtime::reaching::Saturation",
            ReachingLaw::Tanh => "smc_runtime::reaching::Tanh",
            ReachingLaw::ConstantProportional => "smc_runtime::reaching::ConstantProportional",
            ReachingLaw::PowerRate => "smc_runtime::reaching::PowerRate",
            ReachingLaw::SuperTwisting => "smc_runtime::reaching::SuperTwisting",
            ReachingLaw::SuperTwistingImplicit => "smc_runtime::reaching::SuperTwistingImplicit",
            ReachingLaw::Twisting => "smc_runtime::reaching::Twisting",
            ReachingLaw::AdaptivePlestan => "smc_runtime::reaching::Adaptive::plestan",
            ReachingLaw::AdaptiveSigmaModification => {
                "smc_runtime::reaching::Adaptive::sigma_modification"
            }
            ReachingLaw::AdaptiveDeadZone => "smc_runtime::reaching::Adaptive::dead_zone",
        }
    }
}

/// A piece of the runtime.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Piece {
    /// `Float::sign`
    Sign,
    /// `__private::signum` (Rust's `signum`)
    Signum,
    /// `Float::sat`
    Sat,
    /// `Float::clamp_to`
    ClampTo,
    /// `Float::signed_pow`
    SignedPow,
    /// `checked::finite_output`
    FiniteOutput,
    /// `checked::valid_step`
    ValidStep,
    /// `filter::FirstOrderFilter`
    FirstOrderFilter,
    /// `filter::CommandFilter`
    CommandFilter,
    /// `limits::InputLimit`
    InputLimit,
    /// A reaching law.
    Reaching(ReachingLaw),
    /// `decoupling::eliminate` of an m×m matrix (Gaussian elimination with partial pivoting,
    /// the Hadamard ratio and the solution), which the two below call.
    Eliminate(usize),
    /// `decoupling::hadamard_ratio` of an m×m matrix.
    HadamardRatio(usize),
    /// `decoupling::solve_arrays` of an m×m system.
    Solve(usize),
}

impl Piece {
    fn deps(self) -> Vec<Piece> {
        match self {
            Piece::HadamardRatio(m) | Piece::Solve(m) => vec![Piece::Eliminate(m)],
            _ => self.fixed_deps().to_vec(),
        }
    }

    fn fixed_deps(self) -> &'static [Piece] {
        use Piece::*;
        match self {
            Sign | Signum | Sat | ClampTo | ValidStep | Eliminate(_) => &[],
            HadamardRatio(_) | Solve(_) => &[],
            SignedPow => &[Sign],
            FiniteOutput => &[ClampTo],
            FirstOrderFilter => &[FiniteOutput, ValidStep],
            CommandFilter => &[Sign, ClampTo, FiniteOutput, ValidStep],
            InputLimit => &[ClampTo, ValidStep],
            Reaching(ReachingLaw::PowerRate) => &[SignedPow, FiniteOutput, Sign],
            Reaching(ReachingLaw::SuperTwisting | ReachingLaw::SuperTwistingImplicit) => {
                &[SignedPow, Sign, FiniteOutput, ValidStep]
            }
            Reaching(
                ReachingLaw::AdaptivePlestan
                | ReachingLaw::AdaptiveSigmaModification
                | ReachingLaw::AdaptiveDeadZone,
            ) => &[Sign, Sat, ClampTo, FiniteOutput, ValidStep],
            Reaching(_) => &[Sign, Sat, FiniteOutput, ValidStep],
        }
    }
}

/// The pieces an export needs, written in a fixed order.
#[derive(Default)]
pub struct Runtime {
    needed: Vec<Piece>,
}

impl Runtime {
    /// Adds `p` and what it uses.
    pub fn need(&mut self, p: Piece) {
        if self.needed.contains(&p) {
            return;
        }
        for d in p.deps() {
            self.need(d);
        }
        self.needed.push(p);
    }

    /// Public types (gains and state structs) for the header.
    pub fn header_types(&self, t: &Target) -> String {
        let mut pieces = self.needed.clone();
        pieces.sort();
        pieces.iter().map(|&p| t.render(&types(p))).collect()
    }

    /// `static inline` functions for the source.
    pub fn functions(&self, t: &Target) -> String {
        let mut pieces = self.needed.clone();
        pieces.sort();
        pieces.iter().map(|&p| t.render(&functions(p))).collect()
    }
}

/// The C type name of a reaching law's gains (`$P_saturation`) and state.
pub fn reaching_type(law: ReachingLaw) -> String {
    format!("$P_reaching_{}", law.name())
}

fn types(p: Piece) -> String {
    match p {
        Piece::FirstOrderFilter => "\
/** State of a first-order filter τ ẏ + y = u (smc_runtime::filter::FirstOrderFilter). */
typedef struct $P_first_order_filter {
    $T u_held; /**< the input held over the last sample */
    $T delta;  /**< y − u_held */
    int started;
} $P_first_order_filter;

"
        .to_string(),
        Piece::CommandFilter => "\
/** Parameters of a command filter (smc_runtime::filter::CommandFilter). */
typedef struct $P_command_filter_gains {
    $T omega_n;    /**< natural frequency ωₙ [rad/s] */
    $T zeta;       /**< damping ζ */
    $T lo;         /**< magnitude limit: lower bound (default −∞; NaN ignored) */
    $T hi;         /**< magnitude limit: upper bound (default +∞; NaN ignored) */
    $T rate_limit; /**< rate limit R > 0 (default +∞; anything not positive: none) */
} $P_command_filter_gains;

/** State of a command filter. */
typedef struct $P_command_filter {
    $T target; /**< the limited command held over the last sample */
    $T d1;     /**< q₁ − target */
    $T q2;     /**< ẋ_c */
    int started;
} $P_command_filter;

"
        .to_string(),
        Piece::InputLimit => "\
/** Magnitude and rate limits on the input step() returns (smc_runtime::InputLimit):
 * u_k = clamp(clamp(u⁰_k, lo, hi), u_{k−1} − R·dt, u_{k−1} + R·dt), the first sample after
 * init magnitude-limited only. */
typedef struct $P_input_limit_gains {
    $T lo;   /**< magnitude limit: lower bound (default −∞; NaN: none) */
    $T hi;   /**< magnitude limit: upper bound (default +∞; NaN: none; lo > hi clamps to hi) */
    $T rate; /**< rate limit R > 0 [input units/s] (default +∞; anything not positive: none) */
} $P_input_limit_gains;

/** The input limit's memory: the input returned at the last step. */
typedef struct $P_input_limit {
    $T last;
    int started;
} $P_input_limit;

"
        .to_string(),
        Piece::Reaching(law) => {
            let name = reaching_type(law);
            let fields: String = law
                .gains()
                .iter()
                .map(|(f, doc, _)| format!("    $T {f}; /**< {doc} */\n"))
                .collect();
            let mut s = format!(
                "/** Gains of the reaching law {} (smc_runtime's `{}`). */\ntypedef struct {name} {{\n{fields}}} {name};\n\n",
                law.name(),
                law.rust()
            );
            let state = match law {
                ReachingLaw::SuperTwisting | ReachingLaw::SuperTwistingImplicit => {
                    Some("    $T w; /**< the integral term */\n")
                }
                ReachingLaw::Twisting => {
                    Some("    $T s_prev; /**< the previous sample of s */\n    int has_prev;\n")
                }
                ReachingLaw::AdaptivePlestan
                | ReachingLaw::AdaptiveSigmaModification
                | ReachingLaw::AdaptiveDeadZone => Some("    $T k; /**< the switching gain K */\n"),
                _ => None,
            };
            if let Some(fields) = state {
                s.push_str(&format!(
                    "/** State of the reaching law {}. */\ntypedef struct {name}_state {{\n{fields}}} {name}_state;\n\n",
                    law.name()
                ));
            }
            s
        }
        _ => String::new(),
    }
}

fn functions(p: Piece) -> String {
    match p {
        Piece::Eliminate(m) => return eliminate(m),
        Piece::HadamardRatio(m) => return hadamard_ratio(m),
        Piece::Solve(m) => return solve(m),
        _ => {}
    }
    let text: &str = match p {
        Piece::Sign => "\
/* Float::sign: sign(0) = 0, NaN stays NaN. */
static inline $T $P_sign($T x)
{
    if (x > L(0.0)) {
        return L(1.0);
    }
    if (x < L(0.0)) {
        return -L(1.0);
    }
    return x;
}

",
        Piece::Signum => "\
/* Rust's signum: ±1 by the sign bit, NaN for NaN. */
static inline $T $P_signum($T x)
{
    if (isnan(x)) {
        return x;
    }
    return signbit(x) ? -L(1.0) : L(1.0);
}

",
        Piece::Sat => "\
/* Float::sat: x clamped to [−1, 1]; NaN stays NaN. */
static inline $T $P_sat($T x)
{
    if (x > L(1.0)) {
        return L(1.0);
    }
    if (x < -L(1.0)) {
        return -L(1.0);
    }
    return x;
}

",
        Piece::ClampTo => "\
/* Float::clamp_to: x clamped to [lo, hi]; hi when lo > hi. */
static inline $T $P_clamp_to($T x, $T lo, $T hi)
{
    const $T y = x < lo ? lo : x;
    return y > hi ? hi : y;
}

",
        Piece::SignedPow => "\
/* Float::signed_pow: |x|^a sign(x), 0 at ±0 (x ≥ 0 && x ≤ 0 is x == 0 without -Wfloat-equal;
 * NaN stays NaN). */
static inline $T $P_signed_pow($T x, $T a)
{
    if (x >= L(0.0) && x <= L(0.0)) {
        return L(0.0);
    }
    return @pow(@fabs(x), a) * $P_sign(x);
}

",
        Piece::FiniteOutput => "\
/* checked::finite_output: v if finite, ±MAX if it overflowed, 0 if NaN. */
static inline $T $P_finite_output($T v)
{
    if (isfinite(v)) {
        return v;
    }
    if (isnan(v)) {
        return L(0.0);
    }
    return $P_clamp_to(v, -$MAX, $MAX);
}

",
        Piece::ValidStep => "\
/* checked::valid_step: dt finite and positive. */
static inline int $P_valid_step($T dt)
{
    return isfinite(dt) && dt > L(0.0);
}

",
        Piece::FirstOrderFilter => FIRST_ORDER_FILTER,
        Piece::CommandFilter => COMMAND_FILTER,
        Piece::InputLimit => INPUT_LIMIT,
        Piece::Eliminate(_) | Piece::HadamardRatio(_) | Piece::Solve(_) => {
            unreachable!("written above")
        }
        Piece::Reaching(law) => match law {
            ReachingLaw::Sign => "\
/* reaching::Sign: v = −k sign(s); non-finite s gives 0. */
static inline $T $P_reaching_sign_step(const $P_reaching_sign *r, $T s)
{
    if (!isfinite(s)) {
        return L(0.0);
    }
    return $P_finite_output(-r->k * $P_sign(s));
}

",
            ReachingLaw::Saturation => "\
/* reaching::Saturation: v = −k sat(s/ε), the relay for ε ≤ 0 or NaN. */
static inline $T $P_reaching_saturation_step(const $P_reaching_saturation *r, $T s)
{
    if (!isfinite(s)) {
        return L(0.0);
    }
    if (r->eps > L(0.0)) {
        return $P_finite_output(-r->k * $P_sat(s / r->eps));
    }
    return $P_finite_output(-r->k * $P_sign(s));
}

",
            ReachingLaw::Tanh => "\
/* reaching::Tanh: v = −k tanh(s/ε), the relay for ε ≤ 0 or NaN. */
static inline $T $P_reaching_tanh_step(const $P_reaching_tanh *r, $T s)
{
    if (!isfinite(s)) {
        return L(0.0);
    }
    if (r->eps > L(0.0)) {
        return $P_finite_output(-r->k * @tanh(s / r->eps));
    }
    return $P_finite_output(-r->k * $P_sign(s));
}

",
            ReachingLaw::ConstantProportional => "\
/* reaching::ConstantProportional: v = −k sign(s) − q s. */
static inline $T $P_reaching_constant_proportional_step(const $P_reaching_constant_proportional *r, $T s)
{
    if (!isfinite(s)) {
        return L(0.0);
    }
    return $P_finite_output(-r->k * $P_sign(s) - r->q * s);
}

",
            ReachingLaw::PowerRate => "\
/* reaching::PowerRate: v = −k |s|^a sign(s). */
static inline $T $P_reaching_power_rate_step(const $P_reaching_power_rate *r, $T s)
{
    if (!isfinite(s)) {
        return L(0.0);
    }
    return $P_finite_output(-r->k * $P_signed_pow(s, r->a));
}

",
            ReachingLaw::SuperTwisting => "\
/* reaching::SuperTwisting (explicit Euler): v_k = −α⌈s_k⌋^½ + w_k, w_{k+1} = w_k − β dt sign(s_k).
 * Non-finite s returns w and holds it; an invalid dt advances nothing. */
static inline void $P_reaching_super_twisting_reset($P_reaching_super_twisting_state *st, const $P_reaching_super_twisting *r)
{
    (void)r;
    st->w = L(0.0);
}

static inline $T $P_reaching_super_twisting_step($P_reaching_super_twisting_state *st, const $P_reaching_super_twisting *r, $T s, $T dt)
{
    $T v;
    $T w_next;
    if (!isfinite(s)) {
        return st->w;
    }
    v = $P_finite_output(-r->alpha * $P_signed_pow(s, L(0.5)) + st->w);
    if (!$P_valid_step(dt)) {
        return v;
    }
    w_next = st->w - r->beta * dt * $P_sign(s);
    if (isfinite(w_next)) {
        st->w = w_next;
    }
    return v;
}

",
            ReachingLaw::SuperTwistingImplicit => "\
/* reaching::SuperTwistingImplicit (implicit Euler, Brogliato, Polyakov & Efimov 2020): with
 * z = s + h w and h = dt, |z| ≤ h²β gives v = −s/h, w' = w − z/h; otherwise
 * r = 2c/(hα + √(h²α² + 4c)), c = |z| − h²β, w' = w − hβ sign(z), v = −α sign(z) r + w'. */
static inline void $P_reaching_super_twisting_implicit_reset($P_reaching_super_twisting_implicit_state *st, const $P_reaching_super_twisting_implicit *r)
{
    (void)r;
    st->w = L(0.0);
}

static inline $T $P_reaching_super_twisting_implicit_step($P_reaching_super_twisting_implicit_state *st, const $P_reaching_super_twisting_implicit *r, $T s, $T dt)
{
    $T v;
    $T w_next;
    $T z;
    $T h2b;
    if (!isfinite(s)) {
        return st->w;
    }
    if (!$P_valid_step(dt)) {
        return $P_finite_output(-r->alpha * $P_signed_pow(s, L(0.5)) + st->w);
    }
    z = s + dt * st->w;
    h2b = dt * dt * r->beta;
    if (@fabs(z) <= h2b) {
        v = -s / dt;
        w_next = st->w - z / dt;
    } else {
        const $T sigma = $P_sign(z);
        const $T ha = dt * r->alpha;
        const $T c = @fabs(z) - h2b;
        const $T root = (L(2.0) * c) / (ha + @sqrt(ha * ha + L(2.0) * L(2.0) * c));
        w_next = st->w - dt * r->beta * sigma;
        v = -r->alpha * sigma * root + w_next;
    }
    if (isfinite(v) && isfinite(w_next)) {
        st->w = w_next;
        return v;
    }
    return $P_finite_output(v);
}

",
            ReachingLaw::Twisting => "\
/* reaching::Twisting: v = −r₁ sign(s) − r₂ sign(s_k − s_{k−1}) (0 on the first sample). */
static inline void $P_reaching_twisting_reset($P_reaching_twisting_state *st, const $P_reaching_twisting *r)
{
    (void)r;
    st->s_prev = L(0.0);
    st->has_prev = 0;
}

static inline $T $P_reaching_twisting_step($P_reaching_twisting_state *st, const $P_reaching_twisting *r, $T s, $T dt)
{
    $T sign_ds;
    $T v;
    if (!isfinite(s)) {
        return L(0.0);
    }
    sign_ds = st->has_prev ? $P_sign(s - st->s_prev) : L(0.0);
    v = $P_finite_output(-r->r1 * $P_sign(s) - r->r2 * sign_ds);
    if (!$P_valid_step(dt)) {
        return v;
    }
    st->s_prev = s;
    st->has_prev = 1;
    return v;
}

",
            ReachingLaw::AdaptivePlestan
            | ReachingLaw::AdaptiveSigmaModification
            | ReachingLaw::AdaptiveDeadZone => return adaptive(law),
        },
    };
    text.to_string()
}

/// `reaching::Adaptive` for one adaptation law: `NAME`, `DOC`, `NATURAL` (the law's own
/// initial gain) and `ADAPT` (the statements setting `k_next`) are filled in by [`adaptive`].
const ADAPTIVE: &str = "\
/* reaching::Adaptive (NAME): v_k = −K_k sign(s_k) (or −K_k sat(s_k/φ)), then
 * K_{k+1} = clamp(DOC; K_min, K_max). Non-finite s gives 0 and freezes K. */
static inline $T $P_reaching_NAME_k_min(const $P_reaching_NAME *r)
{
    return isfinite(r->k_min) ? r->k_min : L(0.0);
}

static inline $T $P_reaching_NAME_k_max(const $P_reaching_NAME *r)
{
    return isfinite(r->k_max) ? r->k_max : $MAX;
}

static inline void $P_reaching_NAME_reset($P_reaching_NAME_state *st, const $P_reaching_NAME *r)
{
    const $T k0 = isfinite(r->k_initial) ? r->k_initial : NATURAL;
    st->k = $P_clamp_to(k0, $P_reaching_NAME_k_min(r), $P_reaching_NAME_k_max(r));
}

static inline $T $P_reaching_NAME_step($P_reaching_NAME_state *st, const $P_reaching_NAME *r, $T s, $T dt)
{
    $T v;
    $T k_next;
    $T abs_s;
    if (!isfinite(s)) {
        return L(0.0);
    }
    v = $P_finite_output(-st->k * (r->boundary_layer > L(0.0) ? $P_sat(s / r->boundary_layer) : $P_sign(s)));
    if (!$P_valid_step(dt)) {
        return v;
    }
    abs_s = @fabs(s);
ADAPT    if (isfinite(k_next)) {
        st->k = $P_clamp_to(k_next, $P_reaching_NAME_k_min(r), $P_reaching_NAME_k_max(r));
    }
    return v;
}

";

/// The adaptive law's template filled in for `law` (`AdaptationLaw::adapt` of smc-runtime).
fn adaptive(law: ReachingLaw) -> String {
    let (doc, natural, adapt) = match law {
        ReachingLaw::AdaptivePlestan => (
            "K + dt k̄ |s| sign(|s| − ε) if K > μ, else K + dt μ",
            "r->mu",
            "    if (st->k > r->mu) {
        k_next = st->k + dt * r->k_bar * abs_s * $P_sign(abs_s - r->eps);
    } else {
        k_next = st->k + dt * r->mu;
    }
",
        ),
        ReachingLaw::AdaptiveSigmaModification => (
            "K + φ(dt)(γ|s| − σ(K − K₀)), φ(h) = (1 − e^{−σh})/σ, h(1 − σh/2) for |σh| < 1e-6",
            "r->k0",
            "    {
        const $T sh = r->sigma * dt;
        const $T phi = @fabs(sh) < L(1e-6) ? dt * (L(1.0) - L(0.5) * sh) : (L(1.0) - @exp(-sh)) / r->sigma;
        k_next = st->k + phi * (r->gamma * abs_s - r->sigma * (st->k - r->k0));
    }
",
        ),
        _ => (
            "K + dt γ |s| if |s| > ε, else K",
            "L(0.0)",
            "    if (abs_s > r->eps) {
        k_next = st->k + dt * r->gamma * abs_s;
    } else {
        k_next = st->k;
    }
",
        ),
    };
    ADAPTIVE
        .replace("NAME", law.name())
        .replace("DOC", doc)
        .replace("NATURAL", natural)
        .replace("ADAPT", adapt)
}

const INPUT_LIMIT: &str = "\
/* limits::InputLimit: apply (u⁰ through the magnitude limits, then, after the first sample and
 * with a usable dt, through the rate limit around the last input; non-finite u⁰ is returned
 * as is and not remembered) and reset (forgets the last input). */
static inline $T $P_input_limit_apply($P_input_limit *s, const $P_input_limit_gains *c, $T u0, $T dt)
{
    const $T lo = isnan(c->lo) ? -($T)INFINITY : c->lo;
    const $T hi = isnan(c->hi) ? ($T)INFINITY : c->hi;
    $T u;
    if (!isfinite(u0)) {
        return u0;
    }
    u = $P_clamp_to(u0, lo, hi);
    if (s->started && c->rate > L(0.0) && $P_valid_step(dt)) {
        const $T step = c->rate * dt;
        u = $P_clamp_to(u, s->last - step, s->last + step);
    }
    s->last = u;
    s->started = 1;
    return u;
}

static inline void $P_input_limit_reset($P_input_limit *s)
{
    s->last = L(0.0);
    s->started = 0;
}

";

const FIRST_ORDER_FILTER: &str = "\
/* filter::FirstOrderFilter, τ ẏ + y = u discretised exactly for u held over the sample:
 * y_{k+1} − u_k = e^{−dt/τ}(y_k − u_k), ẏ_k = (u_k − y_k)/τ. The first valid sample starts at
 * rest on u; τ ≤ 0 or NaN passes through (ẏ = 0); non-finite u returns (y_k, 0) and holds. */
static inline void $P_first_order_filter_reset($P_first_order_filter *f)
{
    f->u_held = L(0.0);
    f->delta = L(0.0);
    f->started = 0;
}

static inline $T $P_first_order_filter_output(const $P_first_order_filter *f)
{
    return f->u_held + f->delta;
}

static inline void $P_first_order_filter_step($P_first_order_filter *f, $T tau, $T u, $T dt)
{
    $T deviation;
    $T delta_next;
    if (!isfinite(u)) {
        return;
    }
    if (tau <= L(0.0) || isnan(tau)) {
        f->u_held = u;
        f->delta = L(0.0);
        f->started = 1;
        return;
    }
    if (!f->started) {
        f->u_held = u;
        f->delta = L(0.0);
        f->started = 1;
    }
    deviation = f->delta + (f->u_held - u);
    if (!$P_valid_step(dt)) {
        return;
    }
    delta_next = @exp(-dt / tau) * deviation;
    if (isfinite(delta_next)) {
        f->u_held = u;
        f->delta = delta_next;
    }
}

";

const COMMAND_FILTER: &str = "\
/* filter::CommandFilter (Farrell, Polycarpou, Sharma & Dong 2009): q̇₁ = q₂,
 * q̇₂ = 2ζωₙ[S_R((ωₙ/2ζ)(S_M(x_c⁰) − q₁)) − q₂], propagated exactly (matrix exponential) while
 * the rate limit is inactive, in 8 sub-steps with the saturated regime solved exactly while a
 * rate limit is set. The first valid sample starts at rest on S_M(x_c⁰); ωₙ or ζ not finite
 * and positive pass through; non-finite input holds the state. */
static inline void $P_command_filter_reset($P_command_filter *f)
{
    f->target = L(0.0);
    f->d1 = L(0.0);
    f->q2 = L(0.0);
    f->started = 0;
}

/* (x_c, ẋ_c) of the current state. */
static inline void $P_command_filter_state(const $P_command_filter *f, $T *value, $T *derivative)
{
    *value = $P_finite_output(f->target + f->d1);
    *derivative = $P_finite_output(f->q2);
}

static inline $T $P_command_filter_rate_limit(const $P_command_filter_gains *c)
{
    return c->rate_limit > L(0.0) ? c->rate_limit : ($T)INFINITY;
}

/* Exact propagation of the linear filter over h, in deviation from a held target. */
static inline void $P_command_filter_linear(const $P_command_filter_gains *c, $T *d1, $T *d2, $T h)
{
    const $T w = c->omega_n;
    const $T zeta = c->zeta;
    const $T zw = zeta * w;
    const $T delta = w * w * (zeta * zeta - L(1.0));
    const $T x = delta * h * h;
    $T ec;
    $T es;
    $T d1_next;
    $T d2_next;
    if (@fabs(x) < L(1e-4)) {
        const $T e = @exp(-zw * h);
        const $T cc = L(1.0) + x / L(2.0) + x * x / L(24.0);
        const $T s = h * (L(1.0) + x / L(6.0) + x * x / L(120.0));
        ec = e * cc;
        es = e * s;
    } else if (delta > L(0.0)) {
        const $T r = @sqrt(delta);
        const $T fast = zw + r;
        const $T e_slow = @exp(-(w * w / fast) * h);
        const $T e_fast = @exp(-fast * h);
        ec = (e_slow + e_fast) / L(2.0);
        es = (e_slow - e_fast) / (L(2.0) * r);
    } else {
        const $T wd = @sqrt(-delta);
        const $T e = @exp(-zw * h);
        ec = e * @cos(wd * h);
        es = e * @sin(wd * h) / wd;
    }
    d1_next = (ec + es * zw) * *d1 + es * *d2;
    d2_next = -es * w * w * *d1 + (ec - es * zw) * *d2;
    *d1 = d1_next;
    *d2 = d2_next;
}

/* S_R saturated at ±R (towards = ±1): q̇₂ = b(±R − q₂), b = 2ζωₙ, solved exactly. */
static inline void $P_command_filter_saturated(const $P_command_filter_gains *c, $T *d1, $T *q2, $T towards, $T h)
{
    const $T rate = $P_command_filter_rate_limit(c) * towards;
    const $T b = L(2.0) * c->zeta * c->omega_n;
    const $T decay = @exp(-b * h);
    const $T q2_next = rate + (*q2 - rate) * decay;
    const $T d1_next = *d1 + rate * h + (*q2 - rate) * (-@expm1(-b * h)) / b;
    *d1 = d1_next;
    *q2 = q2_next;
}

/* One sub-step of the rate-limited filter, split at a crossing into the linear band. */
static inline void $P_command_filter_substep(const $P_command_filter_gains *c, $T *d1, $T *q2, $T band, $T h)
{
    $T towards;
    $T edge;
    $T d1_sat;
    $T q2_sat;
    $T theta;
    $T d1_edge;
    $T q2_edge;
    int crossed;
    if (@fabs(*d1) <= band) {
        $P_command_filter_linear(c, d1, q2, h);
        return;
    }
    towards = -$P_sign(*d1);
    edge = -band * towards;
    d1_sat = *d1;
    q2_sat = *q2;
    $P_command_filter_saturated(c, &d1_sat, &q2_sat, towards, h);
    crossed = towards > L(0.0) ? d1_sat > edge : d1_sat < edge;
    if (!crossed) {
        *d1 = d1_sat;
        *q2 = q2_sat;
        return;
    }
    theta = $P_clamp_to((edge - *d1) / (d1_sat - *d1), L(0.0), L(1.0));
    d1_edge = *d1;
    q2_edge = *q2;
    $P_command_filter_saturated(c, &d1_edge, &q2_edge, towards, theta * h);
    *d1 = edge;
    *q2 = q2_edge;
    $P_command_filter_linear(c, d1, q2, (L(1.0) - theta) * h);
}

static inline void $P_command_filter_step($P_command_filter *f, const $P_command_filter_gains *c, $T x_c0, $T dt)
{
    const $T lo = isnan(c->lo) ? -($T)INFINITY : c->lo;
    const $T hi = isnan(c->hi) ? ($T)INFINITY : c->hi;
    $T target;
    $T d1;
    $T q2;
    int i;
    if (!isfinite(x_c0)) {
        return;
    }
    target = $P_clamp_to(x_c0, lo, hi);
    if (!(isfinite(c->omega_n) && c->omega_n > L(0.0)) || !(isfinite(c->zeta) && c->zeta > L(0.0))) {
        f->target = target;
        f->d1 = L(0.0);
        f->q2 = L(0.0);
        f->started = 1;
        return;
    }
    if (!f->started) {
        f->target = target;
        f->d1 = L(0.0);
        f->q2 = L(0.0);
        f->started = 1;
    }
    d1 = f->d1 + (f->target - target);
    if (!$P_valid_step(dt)) {
        return;
    }
    q2 = f->q2;
    if (isfinite($P_command_filter_rate_limit(c))) {
        const $T h = dt / L(8.0);
        const $T band = L(2.0) * c->zeta * $P_command_filter_rate_limit(c) / c->omega_n;
        for (i = 0; i < 8; i++) {
            $P_command_filter_substep(c, &d1, &q2, band, h);
        }
    } else {
        $P_command_filter_linear(c, &d1, &q2, dt);
    }
    if (isfinite(d1) && isfinite(q2)) {
        f->target = target;
        f->d1 = d1;
        f->q2 = q2;
    }
}

";

/// `decoupling::eliminate` for an m×m matrix, step for step: the product of the row norms,
/// Gaussian elimination with partial pivoting (rows of `a` and `x` swapped together, `det`
/// the product of the pivots with a sign per swap), back substitution; `(0, x)` at a zero or
/// non-finite pivot. `x` holds `r` on entry and the solution (where the ratio is not 0) on
/// return.
fn eliminate(m: usize) -> String {
    format!(
        "\
/* decoupling::eliminate: Gaussian elimination with partial pivoting on B x = r (x holds r on
 * entry, the solution on return); returns the Hadamard ratio |det B| / Π ‖B_j‖₂ (1 for
 * orthogonal rows, 0 when singular), 0 at a zero or non-finite pivot. */
static inline $T $P_eliminate_{m}(const $T b[{m}][{m}], $T x[{m}])
{{
    $T a[{m}][{m}];
    $T norms = L(1.0);
    $T det = L(1.0);
    int i, j, k;
    for (i = 0; i < {m}; i++) {{
        $T s = L(0.0);
        for (j = 0; j < {m}; j++) {{
            a[i][j] = b[i][j];
            s += a[i][j] * a[i][j];
        }}
        norms *= @sqrt(s);
    }}
    for (k = 0; k < {m}; k++) {{
        int p = k;
        $T best = @fabs(a[k][k]);
        $T pivot;
        for (i = k + 1; i < {m}; i++) {{
            $T v = @fabs(a[i][k]);
            if (v > best) {{
                best = v;
                p = i;
            }}
        }}
        if (p != k) {{
            $T t;
            for (j = 0; j < {m}; j++) {{
                t = a[p][j];
                a[p][j] = a[k][j];
                a[k][j] = t;
            }}
            t = x[p];
            x[p] = x[k];
            x[k] = t;
            det = -det;
        }}
        pivot = a[k][k];
        det *= pivot;
        if (!(@fabs(pivot) > L(0.0)) || !isfinite(pivot)) {{
            return L(0.0);
        }}
        for (i = k + 1; i < {m}; i++) {{
            $T l = a[i][k] / pivot;
            for (j = k; j < {m}; j++) {{
                a[i][j] -= l * a[k][j];
            }}
            x[i] -= l * x[k];
        }}
    }}
    for (k = {last}; k >= 0; k--) {{
        $T s = x[k];
        for (j = k + 1; j < {m}; j++) {{
            s -= a[k][j] * x[j];
        }}
        x[k] = s / a[k][k];
    }}
    return norms > L(0.0) ? @fabs(det) / norms : L(0.0);
}}

",
        last = m.saturating_sub(1)
    )
}

/// `decoupling::hadamard_ratio` for an m×m matrix: [`eliminate`] with a zero right-hand side.
fn hadamard_ratio(m: usize) -> String {
    format!(
        "\
/* decoupling::hadamard_ratio: |det B| / Π ‖B_j‖₂ (1 for orthogonal rows, 0 when singular). */
static inline $T $P_hadamard_ratio_{m}(const $T b[{m}][{m}])
{{
    $T x[{m}];
    int i;
    for (i = 0; i < {m}; i++) {{
        x[i] = L(0.0);
    }}
    return $P_eliminate_{m}(b, x);
}}

"
    )
}

/// `decoupling::weakest_row` and `decoupling::solve_arrays` for an m×m system, step for step:
/// the weakest row (unit rows, modified Gram–Schmidt on the others, the least residual; a zero
/// or non-finite row at once), [`eliminate`], the acceptance test `ratio` finite and
/// `≥ min_ratio` (a NaN threshold refuses), the weakest row on refusal, then every entry
/// finite.
fn solve(m: usize) -> String {
    format!(
        "\
/* decoupling::project_out: v less its components along the k orthonormal rows of q (one
 * modified Gram–Schmidt step); returns the length of what is left. */
static inline $T $P_project_out_{m}($T q[{m}][{m}], int k, $T v[{m}])
{{
    $T s = L(0.0);
    int j, p;
    for (p = 0; p < k; p++) {{
        $T d = L(0.0);
        for (j = 0; j < {m}; j++) {{
            d += q[p][j] * v[j];
        }}
        for (j = 0; j < {m}; j++) {{
            v[j] -= d * q[p][j];
        }}
    }}
    for (j = 0; j < {m}; j++) {{
        s += v[j] * v[j];
    }}
    return @sqrt(s);
}}

/* decoupling::weakest_row: the 1-based row of B nearest to a combination of the others (the
 * least distance from its unit vector to the span of the others'), a zero or non-finite row
 * at once; ties to the first. */
static inline int $P_weakest_row_{m}(const $T b[{m}][{m}])
{{
    $T n[{m}][{m}];
    $T q[{m}][{m}];
    $T v[{m}];
    const $T tol = $EPS * L(16.0);
    $T smallest = ($T)INFINITY;
    int weakest = 0;
    int i, j, o, k;
    for (i = 0; i < {m}; i++) {{
        $T s = L(0.0);
        $T norm;
        for (j = 0; j < {m}; j++) {{
            s += b[i][j] * b[i][j];
        }}
        norm = @sqrt(s);
        if (!(isfinite(norm) && norm > L(0.0))) {{
            return i + 1;
        }}
        for (j = 0; j < {m}; j++) {{
            n[i][j] = b[i][j] / norm;
        }}
    }}
    for (i = 0; i < {m}; i++) {{
        $T residual;
        k = 0;
        for (o = 0; o < {m}; o++) {{
            $T len;
            if (o == i) {{
                continue;
            }}
            for (j = 0; j < {m}; j++) {{
                v[j] = n[o][j];
            }}
            len = $P_project_out_{m}(q, k, v);
            if (len > tol) {{
                for (j = 0; j < {m}; j++) {{
                    q[k][j] = v[j] / len;
                }}
                k++;
            }}
        }}
        for (j = 0; j < {m}; j++) {{
            v[j] = n[i][j];
        }}
        residual = $P_project_out_{m}(q, k, v);
        if (residual < smallest) {{
            smallest = residual;
            weakest = i;
        }}
    }}
    return weakest + 1;
}}

/* decoupling::solve_arrays: B u = r. Returns $UP_OK with u written; i > 0 (SingularGain, u
 * untouched) when the Hadamard ratio of B is not finite or below min_ratio, i the weakest row
 * ($P_weakest_row_{m}); $UP_NON_FINITE_OUTPUT (u untouched) when the solution overflows. */
static inline int $P_solve_{m}(const $T b[{m}][{m}], const $T r[{m}], $T min_ratio, $T u[{m}])
{{
    $T x[{m}];
    $T ratio;
    int i;
    for (i = 0; i < {m}; i++) {{
        x[i] = r[i];
    }}
    ratio = $P_eliminate_{m}(b, x);
    if (!(isfinite(ratio) && ratio >= min_ratio)) {{
        return $P_weakest_row_{m}(b);
    }}
    for (i = 0; i < {m}; i++) {{
        if (!isfinite(x[i])) {{
            return $UP_NON_FINITE_OUTPUT;
        }}
    }}
    for (i = 0; i < {m}; i++) {{
        u[i] = x[i];
    }}
    return $UP_OK;
}}

"
    )
}
