//! A harness that drives an exported C controller from Rust: the plant file is exported with
//! `smc_cli`, a small driver (`main` reading commands on stdin, answering on stdout, values
//! as shortest round-trip decimals) is generated from the export's `Api`, both are compiled
//! with the system C compiler (`$CC` or `cc`) at `-O2` with `-std=c99 -Wall -Wextra -Werror
//! -pedantic -Wdouble-promotion -Wfloat-equal`, and the process is spoken to line by line. Without a C compiler every test using
//! it prints why and returns.
#![allow(dead_code)]

pub mod link;

use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};

use smc_codegen::c::Api;
use smc_runtime::ControlError;
use smc_symbolic::FloatTy;

/// The C compiler, if there is one.
pub fn compiler() -> Option<String> {
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".to_string());
    let ok = Command::new(&cc)
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if ok {
        Some(cc)
    } else {
        eprintln!("SKIPPED: no C compiler (`{cc}`); set CC to run the C export tests");
        None
    }
}

/// The flags every export must compile cleanly with.
pub const CFLAGS: &[&str] = &[
    "-std=c99",
    "-O2",
    "-Wall",
    "-Wextra",
    "-Werror",
    "-pedantic",
    "-Wdouble-promotion",
    "-Wfloat-equal",
];

/// A plant file's text from `examples/plants/`.
pub fn plant_file(name: &str) -> String {
    let path = format!("{}/examples/plants/{name}.smc", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// A running exported controller.
pub struct CPlant {
    /// Its API.
    pub api: Api,
    /// The header and source.
    pub header: String,
    /// The source.
    pub source: String,
    /// The derivation the export was made from.
    pub derivation: String,
    /// OPS of the Rust controller, as read from the expansion.
    pub ops: usize,
    child: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
}

impl Drop for CPlant {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn driver(api: &Api) -> String {
    let (p, ty) = (
        &api.prefix,
        if api.float == FloatTy::F32 {
            "float"
        } else {
            "double"
        },
    );
    let (rd, fmt) = if api.float == FloatTy::F32 {
        ("strtof", "%.9g")
    } else {
        ("strtod", "%.17g")
    };
    let st = if api.control_takes_state { "&st, " } else { "" };
    // Adaptive backstepping: θ̂ has `np` entries, V and V̇ take the true θ last.
    let np = api.unknowns.len();
    let theta = if np > 0 { ", th" } else { "" };
    let params: String = api
        .params
        .iter()
        .map(|n| format!("            p.{n} = rd();\n"))
        .collect();
    let gains: String = api
        .gains
        .iter()
        .map(|g| format!("            if (!strcmp(name, \"{g}\")) {{ g.{g} = v; known = 1; }}\n"))
        .collect();
    let dt = if api.control_takes_dt { ", rd()" } else { "" };
    // The adaptive controller starts from the params (θ̂ = their unknown fields).
    let init_args = if np > 0 { "&st, &p" } else { "&st, &g" };
    let init = if api.stateful {
        format!("    {p}_init({init_args});\n")
    } else {
        String::new()
    };
    let state_decl = if api.stateful {
        format!("    {p}_state st;\n")
    } else {
        String::new()
    };
    let step = if api.stateful && api.inputs > 1 {
        // Several inputs: every input, then the fault.
        let m = api.inputs;
        format!(
            "        }} else if (!strcmp(op, \"I\")) {{\n            {p}_init(&st, &g);\n            puts(\"ok\");\n\
             \x20       }} else if (!strcmp(op, \"S\")) {{\n            {ty} u[{m}];\n            {ty} dt;\n            int i;\n            rdx(x, yd);\n            dt = rd();\n            {p}_step(&st, &p, &g, x, yd, dt, u);\n            for (i = 0; i < {m}; i++) {{\n                wr(u[i]);\n                putchar(' ');\n            }}\n            printf(\"%d\\n\", st.fault);\n"
        )
    } else if api.stateful {
        format!(
            "        }} else if (!strcmp(op, \"I\")) {{\n            {p}_init({init_args});\n            puts(\"ok\");\n\
             \x20       }} else if (!strcmp(op, \"S\")) {{\n            {ty} u;\n            rdx(x, yd);\n            u = {p}_step(&st, &p, &g, x, yd, rd());\n            wr(u);\n            printf(\" %d\\n\", st.fault);\n"
        )
    } else {
        String::new()
    };
    let (n, r) = (api.states, api.reference);
    let nth = np.max(1);
    // Adaptive: the update law (A), its checked variant (Q), θ̂ set (H) and read (T), the
    // projection's box set (B) and cleared (X), and reset (R).
    let wrth = if np > 0 {
        format!(
            "static void wrth(const {ty} th[{nth}])\n{{\n    int j;\n    for (j = 0; j < {np}; j++) {{\n        wr(th[j]);\n        putchar(' ');\n    }}\n    putchar('\\n');\n}}\n\n"
        )
    } else {
        String::new()
    };
    // Backstepping's input limit (U lo hi rate).
    let limit = if api.gains.iter().any(|g| g == "input_limit.lo") {
        format!(
            r#"        }} else if (!strcmp(op, "U")) {{
            {ty} lo, hi;
            lo = rd();
            hi = rd();
            {p}_set_input_limit(&g, lo, hi, rd());
            puts("ok");
"#
        )
    } else {
        String::new()
    };
    // Backstepping's Lyapunov weights (W c_1..c_n): the return code of set_weights.
    let weights = if api.gains.iter().any(|g| g == "weights[0]") {
        let n = api.states;
        format!(
            r#"        }} else if (!strcmp(op, "W")) {{
            {ty} c[{n}];
            int i;
            for (i = 0; i < {n}; i++) {{
                c[i] = rd();
            }}
            printf("%d\n", {p}_set_weights(&g, c));
"#
        )
    } else {
        String::new()
    };
    let adaptive = if np > 0 {
        format!(
            r#"        }} else if (!strcmp(op, "A")) {{
            rdx(x, yd);
            {p}_adaptation(&st, &p, &g, x, yd, th);
            wrth(th);
        }} else if (!strcmp(op, "Q")) {{
            int e, j;
            for (j = 0; j < {np}; j++) {{
                th[j] = NAN;
            }}
            rdx(x, yd);
            e = {p}_adaptation_checked(&st, &p, &g, x, yd, th);
            printf("%d ", e);
            wrth(th);
        }} else if (!strcmp(op, "H")) {{
            rdth(st.theta_hat);
            puts("ok");
        }} else if (!strcmp(op, "T")) {{
            wrth(st.theta_hat);
        }} else if (!strcmp(op, "B")) {{
            {ty} lo[{np}];
            rdth(lo);
            rdth(th);
            {p}_set_bounds(&st, lo, th);
            puts("ok");
        }} else if (!strcmp(op, "X")) {{
            {p}_clear_bounds(&st);
            puts("ok");
        }} else if (!strcmp(op, "R")) {{
            {p}_reset(&st, &p);
            puts("ok");
"#
        )
    } else {
        String::new()
    };
    let io = if api.inputs == 1 {
        format!(
            r#"        }} else if (!strcmp(op, "C")) {{
            {ty} u;
            rdx(x, yd);
            u = {p}_control({st}&p, &g, x, yd{dt});
            wr(u);
            putchar('\n');
        }} else if (!strcmp(op, "K")) {{
            {ty} u = NAN;
            int e;
            rdx(x, yd);
            e = {p}_control_checked({st}&p, &g, x, yd{dt}, &u);
            printf("%d ", e);
            wr(u);
            putchar('\n');
        }} else if (!strcmp(op, "V")) {{
            {ty} u;
            rdx(x, yd);
            u = rd();
            rdth(th);
            wr({p}_lyapunov_dot({st}&p, &g, x, yd, u{theta}));
            putchar('\n');
"#
        )
    } else {
        // Several inputs: u is an array, printed (and read) entry by entry.
        let m = api.inputs;
        format!(
            r#"        }} else if (!strcmp(op, "C")) {{
            {ty} u[{m}];
            int i;
            rdx(x, yd);
            {p}_control({st}&p, &g, x, yd{dt}, u);
            for (i = 0; i < {m}; i++) {{
                wr(u[i]);
                putchar(' ');
            }}
            putchar('\n');
        }} else if (!strcmp(op, "K")) {{
            {ty} u[{m}];
            int e, i;
            for (i = 0; i < {m}; i++) {{
                u[i] = NAN;
            }}
            rdx(x, yd);
            e = {p}_control_checked({st}&p, &g, x, yd{dt}, u);
            printf("%d ", e);
            for (i = 0; i < {m}; i++) {{
                wr(u[i]);
                putchar(' ');
            }}
            putchar('\n');
        }} else if (!strcmp(op, "V")) {{
            {ty} u[{m}];
            int i;
            rdx(x, yd);
            for (i = 0; i < {m}; i++) {{
                u[i] = rd();
            }}
            wr({p}_lyapunov_dot({st}&p, &g, x, yd, u));
            putchar('\n');
"#
        )
    };
    format!(
        r#"#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include "{p}.h"

static {ty} rd(void)
{{
    char b[64];
    if (scanf("%63s", b) != 1) {{
        exit(0);
    }}
    return {rd}(b, 0);
}}

static void wr({ty} v)
{{
    printf("{fmt}", (double)v);
}}

static void rdth({ty} th[{nth}])
{{
    int j;
    for (j = 0; j < {np}; j++) {{
        th[j] = rd();
    }}
}}

{wrth}static void rdx({ty} x[{n}], {ty} yd[{r}])
{{
    int i;
    for (i = 0; i < {n}; i++) {{
        x[i] = rd();
    }}
    for (i = 0; i < {r}; i++) {{
        yd[i] = rd();
    }}
}}

int main(void)
{{
    {p}_params p;
    {p}_gains g;
{state_decl}    char op[16];
    {ty} x[{n}];
    {ty} yd[{r}];
    {ty} th[{nth}];
    memset(&p, 0, sizeof p);
    memset(th, 0, sizeof th);
    {p}_default_gains(&g);
{init}    while (scanf("%15s", op) == 1) {{
        if (!strcmp(op, "P")) {{
{params}            puts("ok");
        }} else if (!strcmp(op, "G")) {{
            char name[64];
            {ty} v;
            int known = 0;
            if (scanf("%63s", name) != 1) {{
                return 1;
            }}
            v = rd();
{gains}            puts(known ? "ok" : "unknown");
{io}        }} else if (!strcmp(op, "L")) {{
            rdx(x, yd);
            rdth(th);
            wr({p}_lyapunov({st}&p, &g, x, yd{theta}));
            putchar('\n');
{step}{limit}{weights}{adaptive}        }} else {{
            puts("?");
        }}
        fflush(stdout);
    }}
    return 0;
}}
"#
    )
}

/// Parses a reply number (C's `nan`, `-nan`, `inf` included).
fn num(s: &str, f: FloatTy) -> f64 {
    let t = s.trim();
    if t.trim_start_matches('-').eq_ignore_ascii_case("nan") {
        return f64::NAN;
    }
    match f {
        FloatTy::F32 => f64::from(t.parse::<f32>().unwrap_or(f32::NAN)),
        FloatTy::F64 => t.parse::<f64>().unwrap_or(f64::NAN),
    }
}

impl CPlant {
    /// Exports `text` (a plant file), compiles the export with the driver, starts it. `None`
    /// without a C compiler.
    pub fn build(tag: &str, text: &str) -> Option<CPlant> {
        let cc = compiler()?;
        let pf = smc_cli::parse_plant(text).unwrap_or_else(|e| panic!("{tag}: {e}"));
        let d = smc_cli::derive(&pf).unwrap_or_else(|e| panic!("{tag}: {e}"));
        let x = smc_cli::export_c(&pf, &d, &format!("{tag}.smc"))
            .unwrap_or_else(|e| panic!("{tag}: {e}"));
        // One directory per build: several tests build the same plant (the same tag) at once,
        // and one must not relink the driver another is running.
        static BUILDS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = BUILDS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
            .join("c_export")
            .join(format!("{tag}-{n}"));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let p = &x.api.prefix;
        std::fs::write(dir.join(format!("{p}.h")), &x.header).expect("write");
        std::fs::write(dir.join(format!("{p}.c")), &x.source).expect("write");
        std::fs::write(dir.join("driver.c"), driver(&x.api)).expect("write");
        let exe = dir.join("driver");
        let out = Command::new(&cc)
            .args(CFLAGS)
            .arg("-o")
            .arg(&exe)
            .arg(dir.join("driver.c"))
            .arg(dir.join(format!("{p}.c")))
            .arg("-lm")
            .output()
            .expect("run the C compiler");
        assert!(
            out.status.success(),
            "{tag}: the export does not compile with {CFLAGS:?}:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let mut child = Command::new(&exe)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("start the driver");
        let stdin = child.stdin.take().expect("stdin");
        let stdout = BufReader::new(child.stdout.take().expect("stdout"));
        Some(CPlant {
            api: x.api,
            header: x.header,
            source: x.source,
            derivation: d.derivation,
            ops: d.ops,
            child,
            stdin,
            stdout,
        })
    }

    fn fmt(&self, v: f64) -> String {
        match self.api.float {
            FloatTy::F32 => format!("{:?}", v as f32),
            FloatTy::F64 => format!("{v:?}"),
        }
    }

    fn ask(&mut self, line: &str) -> Vec<String> {
        writeln!(self.stdin, "{line}").expect("write to the driver");
        self.stdin.flush().expect("flush");
        let mut reply = String::new();
        self.stdout.read_line(&mut reply).expect("read the driver");
        reply.split_whitespace().map(String::from).collect()
    }

    fn args(&self, x: &[f64], yd: &[f64], more: &[f64]) -> String {
        assert_eq!(x.len(), self.api.states);
        assert_eq!(yd.len(), self.api.reference);
        x.iter()
            .chain(yd)
            .chain(more)
            .map(|v| self.fmt(*v))
            .collect::<Vec<_>>()
            .join(" ")
    }

    /// Sets the parameters, in the struct's order.
    pub fn params(&mut self, values: &[f64]) {
        assert_eq!(values.len(), self.api.params.len());
        let line = format!(
            "P {}",
            values
                .iter()
                .map(|v| self.fmt(*v))
                .collect::<Vec<_>>()
                .join(" ")
        );
        assert_eq!(self.ask(&line), ["ok"]);
    }

    /// Sets one gain by its member path.
    pub fn gain(&mut self, path: &str, v: f64) {
        let line = format!("G {path} {}", self.fmt(v));
        assert_eq!(self.ask(&line), ["ok"], "gain `{path}`");
    }

    /// `set_input_limit(lo, hi, rate)` (backstepping).
    pub fn set_input_limit(&mut self, lo: f64, hi: f64, rate: f64) {
        let line = format!("U {} {} {}", self.fmt(lo), self.fmt(hi), self.fmt(rate));
        assert_eq!(self.ask(&line), ["ok"]);
    }

    /// `init` (stateful designs).
    pub fn init(&mut self) {
        assert_eq!(self.ask("I"), ["ok"]);
    }

    /// `control`; `dt` is passed when the design's control takes it.
    pub fn control(&mut self, x: &[f64], yd: &[f64], dt: f64) -> f64 {
        let more: Vec<f64> = if self.api.control_takes_dt {
            vec![dt]
        } else {
            vec![]
        };
        let line = format!("C {}", self.args(x, yd, &more));
        num(&self.ask(&line)[0], self.api.float)
    }

    /// `control_checked`: the code and the value (NaN when not written).
    pub fn control_checked(&mut self, x: &[f64], yd: &[f64], dt: f64) -> (i32, f64) {
        let more: Vec<f64> = if self.api.control_takes_dt {
            vec![dt]
        } else {
            vec![]
        };
        let line = format!("K {}", self.args(x, yd, &more));
        let r = self.ask(&line);
        (r[0].parse().expect("code"), num(&r[1], self.api.float))
    }

    /// `dt` as the last argument when the design's control takes it.
    fn dt_arg(&self, dt: f64) -> Vec<f64> {
        if self.api.control_takes_dt {
            vec![dt]
        } else {
            vec![]
        }
    }

    /// `control` of a multi-input design: every input; `dt` is passed when the design's
    /// control takes it.
    pub fn controls(&mut self, x: &[f64], yd: &[f64], dt: f64) -> Vec<f64> {
        let line = format!("C {}", self.args(x, yd, &self.dt_arg(dt)));
        let f = self.api.float;
        self.ask(&line).iter().map(|v| num(v, f)).collect()
    }

    /// `control_checked` of a multi-input design: the code and every input (NaN when not
    /// written); `dt` is passed when the design's control takes it.
    pub fn controls_checked(&mut self, x: &[f64], yd: &[f64], dt: f64) -> (i32, Vec<f64>) {
        let line = format!("K {}", self.args(x, yd, &self.dt_arg(dt)));
        let f = self.api.float;
        let r = self.ask(&line);
        (
            r[0].parse().expect("code"),
            r[1..].iter().map(|v| num(v, f)).collect(),
        )
    }

    /// `lyapunov_dot` of a multi-input design.
    pub fn lyapunov_dot_inputs(&mut self, x: &[f64], yd: &[f64], u: &[f64]) -> f64 {
        let line = format!("V {}", self.args(x, yd, u));
        num(&self.ask(&line)[0], self.api.float)
    }

    /// `lyapunov`.
    pub fn lyapunov(&mut self, x: &[f64], yd: &[f64]) -> f64 {
        let line = format!("L {}", self.args(x, yd, &[]));
        num(&self.ask(&line)[0], self.api.float)
    }

    /// `lyapunov_dot`.
    pub fn lyapunov_dot(&mut self, x: &[f64], yd: &[f64], u: f64) -> f64 {
        let line = format!("V {}", self.args(x, yd, &[u]));
        num(&self.ask(&line)[0], self.api.float)
    }

    /// Adaptive: `lyapunov` for the true parameters `theta`.
    pub fn lyapunov_theta(&mut self, x: &[f64], yd: &[f64], theta: &[f64]) -> f64 {
        assert_eq!(theta.len(), self.api.unknowns.len());
        let line = format!("L {}", self.args(x, yd, theta));
        num(&self.ask(&line)[0], self.api.float)
    }

    /// Adaptive: `lyapunov_dot` with input `u` for the true parameters `theta`.
    pub fn lyapunov_dot_theta(&mut self, x: &[f64], yd: &[f64], u: f64, theta: &[f64]) -> f64 {
        assert_eq!(theta.len(), self.api.unknowns.len());
        let mut more = vec![u];
        more.extend(theta);
        let line = format!("V {}", self.args(x, yd, &more));
        num(&self.ask(&line)[0], self.api.float)
    }

    /// Adaptive: the update law θ̂̇.
    pub fn adaptation(&mut self, x: &[f64], yd: &[f64]) -> Vec<f64> {
        let line = format!("A {}", self.args(x, yd, &[]));
        let f = self.api.float;
        self.ask(&line).iter().map(|v| num(v, f)).collect()
    }

    /// Adaptive: `adaptation_checked`, the code and θ̂̇ (NaN when not written).
    pub fn adaptation_checked(&mut self, x: &[f64], yd: &[f64]) -> (i32, Vec<f64>) {
        let line = format!("Q {}", self.args(x, yd, &[]));
        let f = self.api.float;
        let r = self.ask(&line);
        (
            r[0].parse().expect("code"),
            r[1..].iter().map(|v| num(v, f)).collect(),
        )
    }

    /// Adaptive: sets `st.theta_hat`.
    pub fn set_theta_hat(&mut self, th: &[f64]) {
        assert_eq!(th.len(), self.api.unknowns.len());
        let line = format!(
            "H {}",
            th.iter()
                .map(|v| self.fmt(*v))
                .collect::<Vec<_>>()
                .join(" ")
        );
        assert_eq!(self.ask(&line), ["ok"]);
    }

    /// Adaptive: `st.theta_hat`.
    pub fn theta_hat(&mut self) -> Vec<f64> {
        let f = self.api.float;
        self.ask("T").iter().map(|v| num(v, f)).collect()
    }

    /// Backstepping: `set_weights(c)`, its return code (1 when every weight is finite and
    /// positive).
    pub fn set_weights(&mut self, c: &[f64]) -> i32 {
        assert_eq!(c.len(), self.api.states);
        let line = format!(
            "W {}",
            c.iter().map(|v| self.fmt(*v)).collect::<Vec<_>>().join(" ")
        );
        self.ask(&line)[0].parse().expect("a code")
    }

    /// Adaptive: `set_bounds(lo, hi)`.
    pub fn set_bounds(&mut self, lo: &[f64], hi: &[f64]) {
        assert_eq!(lo.len(), self.api.unknowns.len());
        assert_eq!(hi.len(), self.api.unknowns.len());
        let line = format!(
            "B {}",
            lo.iter()
                .chain(hi)
                .map(|v| self.fmt(*v))
                .collect::<Vec<_>>()
                .join(" ")
        );
        assert_eq!(self.ask(&line), ["ok"]);
    }

    /// Adaptive: `clear_bounds`.
    pub fn clear_bounds(&mut self) {
        assert_eq!(self.ask("X"), ["ok"]);
    }

    /// Adaptive: `reset` (θ̂ back to the params' unknown fields, bounds kept).
    pub fn reset(&mut self) {
        assert_eq!(self.ask("R"), ["ok"]);
    }

    /// `step`: the control and `st.fault`.
    pub fn step(&mut self, x: &[f64], yd: &[f64], dt: f64) -> (f64, i32) {
        let line = format!("S {}", self.args(x, yd, &[dt]));
        let r = self.ask(&line);
        (num(&r[0], self.api.float), r[1].parse().expect("fault"))
    }

    /// `step` of a multi-input design: every input and `st.fault`.
    pub fn steps(&mut self, x: &[f64], yd: &[f64], dt: f64) -> (Vec<f64>, i32) {
        let line = format!("S {}", self.args(x, yd, &[dt]));
        let f = self.api.float;
        let r = self.ask(&line);
        let (fault, u) = r.split_last().expect("a reply");
        (
            u.iter().map(|v| num(v, f)).collect(),
            fault.parse().expect("fault"),
        )
    }

    /// The operations of the law's program, counted on the C text independently of the
    /// printer: every `+ - * /` (binary and unary) and every call in the body of
    /// `api.ops_function`, with `sin(a)` and `cos(a)` of one argument on adjacent lines
    /// counted once (the compiler fuses them into `sincos`).
    pub fn c_ops(&self) -> usize {
        let sig = format!("static inline void {}(", self.api.ops_function);
        let start = self.source.find(&sig).expect("the ops function");
        let open = start + self.source[start..].find("\n{\n").expect("body") + 3;
        let close = open + self.source[open..].find("\n}\n").expect("end");
        let body = &self.source[open..close];
        let mut ops = 0;
        let mut prev_sin: Option<String> = None;
        for line in body.lines() {
            let line = line.trim();
            if line.starts_with("(void)") {
                continue;
            }
            // The expression after `=`.
            let Some(eq) = line.find(" = ") else { continue };
            let expr = &line[eq + 3..];
            let sin_arg = expr
                .strip_prefix("sin(")
                .or_else(|| expr.strip_prefix("sinf("));
            let cos_arg = expr
                .strip_prefix("cos(")
                .or_else(|| expr.strip_prefix("cosf("));
            if let (Some(c), Some(s)) = (cos_arg, prev_sin.as_deref())
                && c == s
            {
                prev_sin = None;
                continue;
            }
            prev_sin = sin_arg.map(String::from);
            let chars: Vec<char> = expr.chars().collect();
            for (i, &ch) in chars.iter().enumerate() {
                let prev = i.checked_sub(1).map(|j| chars[j]);
                let next = chars.get(i + 1).copied();
                let is_ident =
                    |c: Option<char>| c.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_');
                ops += match ch {
                    '+' | '*' | '/' => 1,
                    // `p->m` is a member access.
                    '-' if next == Some('>') => 0,
                    // `1e-5` is an exponent.
                    '-' if prev == Some('e')
                        && i >= 2
                        && (chars[i - 2].is_ascii_digit() || chars[i - 2] == '.') =>
                    {
                        0
                    }
                    // `(-0.5)`, `(-INFINITY)` are constants.
                    '-' if prev == Some('(')
                        && next.is_some_and(|c| c.is_ascii_digit() || c == 'I') =>
                    {
                        0
                    }
                    '-' => 1,
                    // A call: an identifier directly followed by `(`.
                    '(' if is_ident(prev) => 1,
                    _ => 0,
                };
            }
        }
        ops
    }
}

/// The code `control_checked` returns for a Rust result.
pub fn code(r: Result<f64, ControlError>) -> i32 {
    match r {
        Ok(_) => 0,
        Err(e) => fault_code(Some(e)),
    }
}

/// The code of a Rust fault.
pub fn fault_code(e: Option<ControlError>) -> i32 {
    match e {
        None => 0,
        Some(ControlError::NonFiniteInput) => -1,
        Some(ControlError::NonFiniteOutput) => -2,
        Some(ControlError::InvalidStep) => -3,
        Some(ControlError::SingularGain { index }) => index as i32,
        Some(ControlError::InvalidGain { index }) => -100 - index as i32,
    }
}

/// Relative difference, 0 for equal values (NaNs and infinities included).
pub fn rel(c: f64, r: f64) -> f64 {
    if c == r || (c.is_nan() && r.is_nan()) {
        return 0.0;
    }
    (c - r).abs() / r.abs().max(f64::MIN_POSITIVE)
}

/// What a comparison measured.
#[derive(Default, Debug)]
pub struct Agreement {
    /// Values compared.
    pub values: usize,
    /// Largest relative difference, and where.
    pub max_rel: f64,
    /// Which quantity it was.
    pub worst: String,
    /// Error codes compared, and how many agreed.
    pub codes: usize,
    /// Agreeing codes.
    pub codes_equal: usize,
    /// Non-zero codes among them.
    pub faults: usize,
}

impl Agreement {
    /// Compares a value.
    pub fn value(&mut self, what: &str, c: f64, r: f64) {
        self.values += 1;
        let d = rel(c, r);
        if d > self.max_rel || d.is_nan() {
            self.max_rel = if d.is_nan() { f64::INFINITY } else { d };
            self.worst = format!("{what}: C {c:e} vs Rust {r:e}");
        }
    }

    /// Compares a value that is the small remainder of terms of size `scale`: the difference
    /// relative to the larger of `|r|` and `scale`.
    pub fn value_scaled(&mut self, what: &str, c: f64, r: f64, scale: f64) {
        self.values += 1;
        let d = if c == r || (c.is_nan() && r.is_nan()) {
            0.0
        } else {
            (c - r).abs() / r.abs().max(scale).max(f64::MIN_POSITIVE)
        };
        if d > self.max_rel || d.is_nan() {
            self.max_rel = if d.is_nan() { f64::INFINITY } else { d };
            self.worst = format!("{what}: C {c:e} vs Rust {r:e} (relative to {scale:e})");
        }
    }

    /// Compares an error code.
    pub fn code(&mut self, what: &str, c: i32, r: i32) {
        self.codes += 1;
        if c == r {
            self.codes_equal += 1;
        } else if self.worst.is_empty() || !self.worst.starts_with("code") {
            self.worst = format!("code {what}: C {c} vs Rust {r}; {}", self.worst);
        }
        if r != 0 {
            self.faults += 1;
        }
    }

    /// Prints the numbers and asserts them.
    pub fn check(&self, tag: &str, tol: f64) {
        eprintln!(
            "{tag}: {} values, max relative difference {:.3e}; {}/{} error codes agree ({} faults)",
            self.values, self.max_rel, self.codes_equal, self.codes, self.faults
        );
        if self.max_rel > 0.0 {
            eprintln!("  the largest difference: {}", self.worst);
        }
        assert!(
            self.max_rel <= tol,
            "{tag}: max relative difference {:e} > {tol:e} ({})",
            self.max_rel,
            self.worst
        );
        assert_eq!(self.codes_equal, self.codes, "{tag}: {}", self.worst);
    }
}
