//! The large inputs of issue 12 (`benches/expansion.sh` generates the same ones for a real
//! `cargo check`) through the library in-process: the wall time of each expansion and a hash
//! of its output tokens, so an optimisation can be checked not to change the expansion.
//!
//! ```text
//! cargo run -p smc-codegen --example large_inputs                    # every case
//! cargo run -p smc-codegen --example large_inputs -- three_2000_term # one case
//! ```
//!
//! `SMC_DUMP=path` writes the (last) expansion to `path`. Dev profile: what a proc macro runs at. Each expansion runs on a thread with a 64 MiB
//! stack (rustc gives proc macros a large one; the 2 MiB case is `tests/robustness.rs`).

use std::hash::{Hash, Hasher};
use std::str::FromStr;
use std::time::Instant;

use proc_macro2::TokenStream;
use smc_codegen::Macro;

/// The attribute of `case`, as `benches/expansion.sh` writes it.
fn attribute(case: &str) -> String {
    let items: Vec<String> = match case {
        "three_2000_term" => {
            let terms = |i: usize| {
                (0..2000)
                    .map(|j| {
                        format!(
                            "{} * x{} * x{}",
                            (j % 97 + 1) as f64 / 1000.0,
                            j % i + 1,
                            (j / 3) % i + 1
                        )
                    })
                    .collect::<Vec<_>>()
                    .join(" + ")
            };
            let mut v = vec!["state(x1, x2, x3)".to_string(), "input(u)".to_string()];
            for i in 1..=3 {
                let next = if i < 3 {
                    format!("x{}", i + 1)
                } else {
                    "u".to_string()
                };
                v.push(format!("der(x{i}) = {next} + {}", terms(i)));
            }
            v
        }
        "sum_5000" => vec![
            "state(x1, x2)".into(),
            "input(u)".into(),
            format!(
                "der(x1) = x2 + {}",
                (0..5000)
                    .map(|j| format!("{} * x{}", (j % 89 + 1) as f64 / 100.0, j % 2 + 1))
                    .collect::<Vec<_>>()
                    .join(" + ")
            ),
            "der(x2) = u".into(),
        ],
        "chain_5000" => vec![
            "state(x1, x2)".into(),
            "input(u)".into(),
            format!("der(x1) = x2 + x1{}", ".sin()".repeat(5000)),
            "der(x2) = u".into(),
        ],
        "powi_1e6" => vec![
            "state(x)".into(),
            "input(u)".into(),
            "der(x) = u + x.powi(1_000_000)".into(),
        ],
        c if c.starts_with("dense_") => {
            let n: usize = c[6..].parse().expect("dense_N");
            let mut v = vec![
                format!(
                    "state({})",
                    (1..=n)
                        .map(|i| format!("x{i}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                "input(u)".into(),
            ];
            for i in 1..=n {
                let f = (1..=i)
                    .map(|j| format!("0.1 * x{j}.sin() * x{i}"))
                    .collect::<Vec<_>>()
                    .join(" + ");
                let next = if i < n {
                    format!("x{}", i + 1)
                } else {
                    "u * (1.0 + 0.1 * x1.cos())".into()
                };
                v.push(format!("der(x{i}) = {next} + {f}"));
            }
            v
        }
        other => panic!("unknown case {other}"),
    };
    items.join(", ")
}

fn main() {
    let all = [
        "three_2000_term",
        "sum_5000",
        "chain_5000",
        "powi_1e6",
        "dense_12",
        "dense_16",
    ];
    let args: Vec<String> = std::env::args().skip(1).collect();
    let cases: Vec<String> = if args.is_empty() {
        all.iter().map(|s| s.to_string()).collect()
    } else {
        args
    };
    println!("| case | expansion s | model s | design s | emit s | output chars | output hash |");
    println!("|---|---:|---:|---:|---:|---:|---|");
    for case in cases {
        let attr = attribute(&case);
        let (secs, phases, chars, hash) = std::thread::Builder::new()
            .stack_size(64 << 20)
            .spawn(move || {
                let attr = TokenStream::from_str(&attr).expect("tokens");
                let item = TokenStream::from_str("pub struct P { pub p: f64 }").expect("item");
                // The phases, timed on their own (a second expansion).
                let st: syn::ItemStruct = syn::parse2(item.clone()).expect("struct");
                let mut cx = smc_codegen::ctxt::Ctxt::new();
                let mac = Macro::Backstepping;
                let t0 = Instant::now();
                let mut m = smc_codegen::model::build(attr.clone(), &st, &mac.keys(), &mut cx)
                    .expect("model");
                let t1 = Instant::now();
                let d = smc_codegen::design::derive(&mut m, mac, &mut cx).expect("design");
                let t2 = Instant::now();
                drop(smc_codegen::emit::expand(&mut m, &d));
                let t3 = Instant::now();
                let phases = [t1 - t0, t2 - t1, t3 - t2].map(|d| d.as_secs_f64());
                drop((m, d, cx));
                let t0 = Instant::now();
                let out = smc_codegen::expand(attr, item, Macro::Backstepping);
                let secs = t0.elapsed().as_secs_f64();
                let text = out.to_string();
                assert!(
                    !text.contains("compile_error"),
                    "the macro rejected the plant"
                );
                if let Ok(path) = std::env::var("SMC_DUMP") {
                    std::fs::write(path, &text).expect("SMC_DUMP");
                }
                let mut h = std::collections::hash_map::DefaultHasher::new();
                text.hash(&mut h);
                (secs, phases, text.len(), h.finish())
            })
            .expect("thread")
            .join()
            .expect("expansion");
        let [pm, pd, pe] = phases;
        println!("| {case} | {secs:.3} | {pm:.3} | {pd:.3} | {pe:.3} | {chars} | {hash:016x} |");
    }
}
