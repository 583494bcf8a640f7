//! Design algorithms on the plant's expression DAG: one module per design (its derivation and
//! its certificate), and [`derive()`], which routes a checked model to the design its attribute
//! and options ask for.

pub mod adaptive;
pub mod backstepping;
pub mod block;
pub mod certificate;
pub mod chain;
pub mod filtered;
pub mod matrix;
pub mod series;
pub mod sliding_mode;
pub mod zero_dynamics;

use crate::ctxt::Ctxt;
use crate::model::{Keys, Model};
use crate::parse;

/// Which attribute.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Macro {
    /// `#[backstepping]`
    Backstepping,
    /// `#[sliding_mode]`
    SlidingMode,
}

impl Macro {
    /// The attribute's name.
    pub fn name(self) -> &'static str {
        match self {
            Macro::Backstepping => "backstepping",
            Macro::SlidingMode => "sliding_mode",
        }
    }

    /// The items and options the attribute accepts.
    pub fn keys(self) -> Keys<'static> {
        match self {
            Macro::Backstepping => Keys {
                macro_name: "backstepping",
                options: &[parse::METHOD],
                output: false,
                backstepping: true,
                option_words: backstepping_option_words,
            },
            Macro::SlidingMode => Keys {
                macro_name: "sliding_mode",
                options: &[parse::SURFACE, parse::REACHING],
                output: true,
                backstepping: false,
                option_words: sliding_mode_option_words,
            },
        }
    }
}

/// How a design reports an option value that is none of its words.
type Report = fn(&syn::Expr, Option<&str>, &mut Ctxt);

/// Each option value that is not a word of its option, reported as the design reports it
/// (for a model that stops before its design runs).
fn option_words(
    options: &[(syn::Ident, syn::Expr)],
    cx: &mut Ctxt,
    check: &[(&str, &[&str], Report)],
) {
    for (key, value) in options {
        let word = parse::as_ident(value).map(|i| i.to_string());
        for (k, words, report) in check {
            if key == k && !word.as_deref().is_some_and(|w| words.contains(&w)) {
                report(value, word.as_deref(), cx);
            }
        }
    }
}

fn backstepping_option_words(options: &[(syn::Ident, syn::Expr)], cx: &mut Ctxt) {
    option_words(
        options,
        cx,
        &[(
            parse::METHOD,
            &backstepping::METHODS,
            backstepping::unknown_method,
        )],
    );
}

fn sliding_mode_option_words(options: &[(syn::Ident, syn::Expr)], cx: &mut Ctxt) {
    option_words(
        options,
        cx,
        &[
            (
                parse::SURFACE,
                &sliding_mode::SURFACES,
                sliding_mode::unknown_surface,
            ),
            (
                parse::REACHING,
                &sliding_mode::REACHINGS,
                sliding_mode::unknown_reaching,
            ),
        ],
    );
}

/// A derived law whose certificate holds, ready for emission.
#[derive(Clone, Debug)]
pub enum Design {
    /// Analytic backstepping (exact α̇).
    Backstepping {
        /// The plant in strict-feedback form.
        plant: backstepping::StrictFeedback,
        /// The law.
        law: backstepping::Law,
    },
    /// Dynamic surface control or command-filtered backstepping.
    Filtered {
        /// The plant in strict-feedback form.
        plant: backstepping::StrictFeedback,
        /// The law.
        law: filtered::Filtered,
    },
    /// Multi-input backstepping on a block strict-feedback plant.
    Block {
        /// The plant in block strict-feedback form.
        plant: block::BlockStrictFeedback,
        /// The law.
        law: block::BlockLaw,
    },
    /// Adaptive backstepping with tuning functions (`unknown(..)`).
    Adaptive {
        /// The plant, linear in its unknowns.
        plant: adaptive::LinearlyParametrized,
        /// The law.
        law: adaptive::AdaptiveLaw,
    },
    /// Sliding mode.
    SlidingMode {
        /// The law.
        law: sliding_mode::SmcLaw,
        /// How the reaching term enters the input.
        reaching: sliding_mode::Reaching,
    },
}

/// The design `mac` and the model's options ask for; every problem goes to `cx`.
pub fn derive(m: &mut Model, mac: Macro, cx: &mut Ctxt) -> Option<Design> {
    match mac {
        Macro::Backstepping if !m.unknowns.is_empty() => adaptive::design(m, cx),
        Macro::Backstepping if m.blocks.is_some() || m.inputs.len() > 1 => block::design(m, cx),
        Macro::Backstepping => backstepping::design(m, cx),
        Macro::SlidingMode => sliding_mode::design(m, cx),
    }
}
