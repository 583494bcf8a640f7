//! Scratch: prints the lowered program of the adaptive law on the benchmark chain.
use smc_codegen::design::{adaptive, chain};
use smc_symbolic::{Graph, Instr, Operand, Program};

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|v| v.parse().ok()).unwrap_or(4);
    let mut g = Graph::new();
    let (plant, p) = chain::benchmark_chain(&mut g, n);
    let phi = plant
        .f
        .iter()
        .map(|&f| p.iter().map(|&t| g.diff(f, t).expect("smooth")).collect())
        .collect();
    let lp = adaptive::LinearlyParametrized { plant, theta: p, phi };
    let names: Vec<String> = (1..=n).map(|i| format!("p{i}")).collect();
    let syms = adaptive::symbols(&mut g, n, &names);
    let law = adaptive::derive(&mut g, &lp, syms).unwrap();
    let mut roots = vec![law.u];
    roots.extend(&law.theta_hat_dot);
    let prog = Program::build(&g, &roots);
    let op = |o: &Operand| match o {
        Operand::Reg(r) => format!("r{r}"),
        Operand::Const(c) => format!("{}", c.to_f64()),
        Operand::Sym(s) => g.sym_name(*s).to_string(),
    };
    for (i, ins) in prog.instrs.iter().enumerate() {
        let s = match ins {
            Instr::Add(a, b) => format!("{} + {}", op(a), op(b)),
            Instr::Sub(a, b) => format!("{} - {}", op(a), op(b)),
            Instr::Mul(a, b) => format!("{} * {}", op(a), op(b)),
            Instr::Div(a, b) => format!("{} / {}", op(a), op(b)),
            Instr::Neg(a) => format!("-{}", op(a)),
            Instr::Call(c, a) => format!("{:?}({})", c, a.iter().map(op).collect::<Vec<_>>().join(", ")),
            Instr::SinCos(a) => format!("sincos({})", op(a)),
            Instr::CosOfPrevious => "cos-half".to_string(),
        };
        println!("r{i} = {s}");
    }
    println!("outputs: {}", prog.outputs.iter().map(op).collect::<Vec<_>>().join(", "));
    println!("ops = {}", prog.ops());
    for (i, &z) in law.z.iter().enumerate() {
        let mut r = law.z[..=i].to_vec();
        let c = Program::build(&g, &r).ops();
        r.extend(law.tau[i].iter().copied());
        let ct = Program::build(&g, &r).ops();
        let _ = z;
        println!("z1..z{}: {c} ops; with tau_{}: {ct}", i + 1, i + 1);
    }
}
