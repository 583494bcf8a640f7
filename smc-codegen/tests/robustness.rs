//! Inputs that crashed the compiler (stack overflow) or were accepted as a different plant,
//! run through the library on a thread with the 2 MiB stack of a default spawned thread, in
//! the dev profile this test is built in (as a proc macro is in `cargo check`). Each must
//! give a spanned error or a correct expansion, never a crash.

use std::str::FromStr;

use proc_macro2::TokenStream;
use smc_codegen::Macro;

const STACK: usize = 2 << 20;

/// What an expansion gave, in plain data (tokens cannot leave their thread).
#[derive(Debug)]
enum Outcome {
    /// The DAG's value of every `der(..)` at `x = 0.3, 0.4, …`, `u = 0.7`, fields 1.5.
    Ok {
        der: Vec<f64>,
    },
    Err(String),
}

/// `attr` with the sliding-mode scaling stated (`#[sliding_mode]` requires one).
fn stated(attr: String, mac: Macro) -> String {
    match mac {
        Macro::SlidingMode => format!("{attr}, reaching = input_units"),
        Macro::Backstepping => attr,
    }
}

fn expand_on_small_stack(attr: String, fields: &'static str, mac: Macro) -> Outcome {
    let attr = stated(attr, mac);
    std::thread::Builder::new()
        .stack_size(STACK)
        .spawn(move || {
            let attr = TokenStream::from_str(&attr).expect("tokens");
            let item: syn::ItemStruct =
                syn::parse_str(&format!("pub struct P {{ {fields} }}")).expect("struct");
            match smc_codegen::derive(attr, &item, mac) {
                Ok((m, _design)) => {
                    let env = |s: smc_symbolic::Sym| {
                        if let Some(i) = m.states.iter().position(|n| n.sym == s) {
                            0.3 + 0.1 * i as f64
                        } else if m.inputs.iter().any(|n| n.sym == s) {
                            0.7
                        } else {
                            1.5
                        }
                    };
                    Outcome::Ok {
                        der: m.der.iter().map(|&d| m.graph.eval(d, &env)).collect(),
                    }
                }
                Err(e) => Outcome::Err(
                    e.into_iter()
                        .map(|e| e.to_string())
                        .collect::<Vec<_>>()
                        .join("\n"),
                ),
            }
        })
        .expect("thread")
        .join()
        .expect("the expansion must not overflow the stack or panic")
}

fn ok(o: Outcome) -> Vec<f64> {
    match o {
        Outcome::Ok { der } => der,
        Outcome::Err(e) => panic!("expected an expansion, got: {e}"),
    }
}

fn err(o: Outcome) -> String {
    match o {
        Outcome::Err(e) => e,
        Outcome::Ok { der } => panic!("expected an error, got a model with der = {der:?}"),
    }
}

const BOTH: [Macro; 2] = [Macro::Backstepping, Macro::SlidingMode];

#[test]
fn huge_integer_powers_expand() {
    for mac in BOTH {
        for k in [
            100_000i64,
            1_000_000,
            -100_000,
            i32::MAX as i64,
            i32::MIN as i64,
        ] {
            // x^k overflows f64 for |x| > 1 (k > 0) or |x| < 1 (k < 0): accepted when it does
            // on part of the sampled states, refused (and said so) when on most.
            let attr = format!("state(x), input(u), der(x) = u + x.powi({k})");
            match expand_on_small_stack(attr, "", mac) {
                Outcome::Ok { der } => {
                    assert_eq!(
                        der[0],
                        0.7 + 0.3f64.powf(k as f64),
                        "powi({k}) under {mac:?}"
                    )
                }
                Outcome::Err(e) => assert!(
                    k < 0 && e.contains("overflows at") && e.contains("holds"),
                    "powi({k}) under {mac:?}: {e}"
                ),
            }
            // Differentiated along the plant (Taylor coefficients of a huge power). The power
            // leaves f64's range (0.75¹⁰⁰⁰⁰⁰ underflows, its inverse overflows): refused, and
            // said so, or expanded with the right value.
            let attr = format!(
                "state(x1, x2), input(u), der(x1) = x2 + 0.5 * (0.5 + 0.25 * x1.cos()).powi({k}), \
                 der(x2) = u"
            );
            match expand_on_small_stack(attr, "", mac) {
                Outcome::Ok { der } => {
                    let b = 0.5 + 0.25 * 0.3f64.cos();
                    assert_eq!(
                        der[0],
                        0.4 + 0.5 * b.powf(k as f64),
                        "powi({k}) under {mac:?}"
                    );
                }
                Outcome::Err(e) => {
                    assert!(
                        e.contains("range of f64") || e.contains("overflows"),
                        "powi({k}) under {mac:?}: {e}"
                    )
                }
            }
        }
    }
}

#[test]
fn powi_beyond_i32_is_refused() {
    let attr = "state(x), input(u), der(x) = u + x.powi(5_000_000_000)".to_string();
    let e = err(expand_on_small_stack(attr, "", Macro::Backstepping));
    assert!(e.contains("exponent of `powi` is an `i32`"), "{e}");
}

#[test]
fn long_sums_expand_with_their_value() {
    for mac in BOTH {
        let terms: Vec<String> = (0..4000)
            .map(|i| format!("{}.0 * x1 * x2", i % 7))
            .collect();
        let attr = format!(
            "state(x1, x2), input(u), der(x1) = x2 + {}, der(x2) = u",
            terms.join(" + ")
        );
        let der = ok(expand_on_small_stack(attr, "", mac));
        let want: f64 = 0.4 + (0..4000).map(|i| (i % 7) as f64 * 0.3 * 0.4).sum::<f64>();
        assert!((der[0] - want).abs() < 1e-9 * want, "{} vs {want}", der[0]);
    }
}

/// The whole expansion (law, certificate, every generated function, the `DERIVATION` text)
/// of a plant whose sums stay chains thousands of nodes deep: the printers walk them
/// without recursion.
#[test]
fn long_sums_are_emitted_on_a_small_stack() {
    let terms = |i: usize| {
        (0..2000)
            .map(|j| format!("{}.0 * x{} * x{}", j % 7 + 1, j % i + 1, (j / 3) % i + 1))
            .collect::<Vec<_>>()
            .join(" + ")
    };
    let attr = format!(
        "state(x1, x2, x3), input(u), der(x1) = x2 + {}, der(x2) = x3 + {}, der(x3) = u + {}",
        terms(1),
        terms(2),
        terms(3)
    );
    let text = std::thread::Builder::new()
        .stack_size(STACK)
        .spawn(move || {
            let attr = TokenStream::from_str(&attr).expect("tokens");
            let item = TokenStream::from_str("pub struct P { pub p: f64 }").expect("item");
            smc_codegen::expand(attr, item, Macro::Backstepping).to_string()
        })
        .expect("thread")
        .join()
        .expect("the expansion must not overflow the stack or panic");
    assert!(!text.contains("compile_error"), "the plant was refused");
    for item in ["DERIVATION", "fn control", "fn lyapunov_dot", "fn dynamics"] {
        assert!(text.contains(item), "no `{item}` in the expansion");
    }
}

#[test]
fn long_call_chains_expand_with_their_value() {
    for mac in BOTH {
        let attr = format!(
            "state(x1, x2), input(u), der(x1) = x2 + x1{}, der(x2) = u",
            ".sin()".repeat(3000)
        );
        let der = ok(expand_on_small_stack(attr, "", mac));
        let mut want = 0.3f64;
        for _ in 0..3000 {
            want = want.sin();
        }
        assert!((der[0] - (0.4 + want)).abs() < 1e-12);
    }
}

#[test]
fn deep_nesting_is_refused_with_the_limit() {
    for mac in BOTH {
        let parens = format!(
            "state(x), input(u), der(x) = u + {}x{}",
            "(".repeat(5000),
            ")".repeat(5000)
        );
        let e = err(expand_on_small_stack(parens, "", mac));
        assert!(e.contains("nests too deeply") && e.contains("64"), "{e}");
        let negs = format!("state(x), input(u), der(x) = u + {}x", "- ".repeat(5000));
        let e = err(expand_on_small_stack(negs, "", mac));
        assert!(e.contains("nests too deeply"), "{e}");
        let assigns = format!("state(x), input(u), der(x) = {}u", "u = ".repeat(5000));
        let e = err(expand_on_small_stack(assigns, "", mac));
        assert!(e.contains("nests too deeply"), "{e}");
    }
}

#[test]
fn too_long_items_are_refused_with_the_limit() {
    let terms: Vec<String> = (0..10_000).map(|i| format!("x{}", i % 2 + 1)).collect();
    let attr = format!(
        "state(x1, x2), input(u), der(x1) = x2 + {}, der(x2) = u",
        terms.join(" + ")
    );
    let e = err(expand_on_small_stack(attr, "", Macro::Backstepping));
    assert!(
        e.contains("too long") && e.contains("8192") && e.contains("let"),
        "{e}"
    );
    // The same sum split with `let` items is accepted.
    let half = |k: usize| {
        (0..5000)
            .map(|i| format!("x{}", (i + k) % 2 + 1))
            .collect::<Vec<_>>()
            .join(" + ")
    };
    let attr = format!(
        "state(x1, x2), input(u), let a = {}, let b = {}, der(x1) = x2 + a + b, der(x2) = u",
        half(0),
        half(0)
    );
    let der = ok(expand_on_small_stack(attr, "", Macro::Backstepping));
    assert!((der[0] - (0.4 + 5000.0 * 0.3 + 5000.0 * 0.4)).abs() < 1e-9);
}

#[test]
fn a_syntax_error_deep_in_a_long_item_is_reported() {
    let terms: Vec<String> = (0..8000).map(|_| "x".to_string()).collect();
    let attr = format!("state(x), input(u), der(x) = u + {} +", terms.join(" + "));
    let e = err(expand_on_small_stack(attr, "", Macro::Backstepping));
    assert!(e.contains("expected"), "{e}");
}

#[test]
fn deep_struct_fields_are_refused() {
    std::thread::Builder::new()
        .stack_size(STACK)
        .spawn(|| {
            let item = TokenStream::from_str(&format!(
                "pub struct P {{ pub m: {}f64{} }}",
                "(".repeat(5000),
                ")".repeat(5000)
            ))
            .unwrap();
            let attr = TokenStream::from_str("state(x), input(u), der(x) = u").unwrap();
            // The output holds the user's item back; only the error is printed (printing the
            // item would recurse through its 5000 groups in this test, not in the macro).
            let out: Vec<proc_macro2::TokenTree> =
                smc_codegen::backstepping(attr, item).into_iter().collect();
            let msg = out
                .windows(3)
                .find_map(|w| match w {
                    [
                        proc_macro2::TokenTree::Ident(i),
                        _,
                        proc_macro2::TokenTree::Group(g),
                    ] if i == "compile_error" => Some(g.stream().to_string()),
                    _ => None,
                })
                .expect("a compile_error!");
            assert!(msg.contains("nests too deeply"), "{msg}");
        })
        .unwrap()
        .join()
        .expect("no stack overflow");
}

#[test]
fn extreme_magnitudes_work_or_get_an_accurate_message() {
    for mac in BOTH {
        for scale in ["1e308", "1e-308"] {
            let attr = format!("state(z, w), input(u), der(z) = w * {scale}, der(w) = u * {scale}");
            match expand_on_small_stack(attr, "", mac) {
                Outcome::Ok { der } => assert!(der.iter().all(|d| d.is_finite())),
                Outcome::Err(e) => {
                    assert!(
                        e.contains("range of f64")
                            && e.contains("Rescale")
                            && !e.contains("does not hold"),
                        "{scale} under {mac:?}: {e}"
                    )
                }
            }
        }
        // Large but representable: the certificate is checked in extended range and holds.
        let attr = "state(z, w), input(u), der(z) = w * 1e60, der(w) = u * 1e60".to_string();
        ok(expand_on_small_stack(attr, "", mac));
    }
}

/// The whole macro (design, emission, DERIVATION text), not just the model and the design.
#[test]
fn large_inputs_expand_to_code_on_a_small_stack() {
    let sum: Vec<String> = (0..4000)
        .map(|i| format!("{}.0 * x1 * x{}", i % 7 + 1, (i / 3) % 2 + 1))
        .collect();
    let cases = [
        format!(
            "state(x1, x2), input(u), der(x1) = x2 + {}, der(x2) = u",
            sum.join(" + ")
        ),
        format!(
            "state(x1, x2), input(u), der(x1) = x2 + x1{}, der(x2) = u",
            ".sin()".repeat(3000)
        ),
        "state(x), input(u), der(x) = u + x.powi(1_000_000)".to_string(),
    ];
    for attr in cases {
        for mac in BOTH {
            let attr = stated(attr.clone(), mac);
            let ok = std::thread::Builder::new()
                .stack_size(STACK)
                .spawn(move || {
                    let a = TokenStream::from_str(&attr).unwrap();
                    let item = TokenStream::from_str("pub struct P { pub p: f64 }").unwrap();
                    let out = match mac {
                        Macro::Backstepping => smc_codegen::backstepping(a, item),
                        Macro::SlidingMode => smc_codegen::sliding_mode(a, item),
                    };
                    let toks: Vec<proc_macro2::TokenTree> = out.into_iter().collect();
                    match toks.windows(3).find_map(|w| match w {
                        [
                            proc_macro2::TokenTree::Ident(i),
                            _,
                            proc_macro2::TokenTree::Group(g),
                        ] if i == "compile_error" => Some(g.stream().to_string()),
                        _ => None,
                    }) {
                        Some(e) => Err(e),
                        None => Ok(()),
                    }
                })
                .unwrap()
                .join()
                .expect("no stack overflow or panic");
            if let Err(e) = ok {
                panic!("{mac:?} reported an error: {e}");
            }
        }
    }
}
