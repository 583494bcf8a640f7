//! Readable math: `z₂ = x2 − α₁`, `α₁ = yd₁ − k₁·z₁ − p1·x1²`, with named quantities
//! referenced by name and large shared subexpressions given names of their own (`w₁`, …) so
//! the text stays linear in the size of the DAG.
//!
//! One printer, one precedence table ([`Prec`] and the `*_MIN` constants below): every
//! operand position says the loosest expression it takes without parentheses, and the
//! reader in [`crate::math`] parses with the same grammar, so what is printed is what is
//! read back (property-tested on random expression trees: print → parse → evaluate equals
//! evaluate). The grammar, loosest first:
//!
//! ```text
//! sum     = ["−"] product {("+" | "−") product}       a − b + c = (a − b) + c
//! product = power {("·" | "/") power}                  a·b/c = (a·b)/c
//! power   = ["√"] atom {"²" | "³" | "^" atom}          −x² = −(x²),  √x = x^(1/2)
//! atom    = number | name | name "(" sum {"," sum} ")" | "(" sum ")"
//! ```
//!
//! The printer never writes anything after a `/` but one power-level factor or a
//! parenthesized group (`a/(b·c)`, never `a/b·c`, which reads two ways to a person), and
//! writes a rational coefficient as a division at the end of its product (`z₁²/2`).

use std::collections::HashSet;
use std::fmt::Write;

use crate::graph::{Graph, Id, Node};
use crate::hash::FxHashMap;
use crate::num::{Num, Rat};

/// Shared subexpressions longer than this (in characters) are named rather than repeated.
const INLINE_LIMIT: usize = 48;

/// How tightly a printed expression binds, loosest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Prec {
    /// `a + b`, `a − b`, `−a`, a negative number.
    Sum,
    /// `a·b`, `a/b`, a fraction `1/2`.
    Product,
    /// `a²`, `a^k`, `√a`.
    Power,
    /// A name, a non-negative integer or decimal, a call, a parenthesized group.
    Atom,
}

// The rule table: the loosest operand each position takes without parentheses.
/// A term of a sum (after `+`/`−`, or first, after an optional leading `−`).
pub(crate) const TERM_MIN: Prec = Prec::Product;
/// A factor of a product, on either side of `·` and left of `/`.
pub(crate) const FACTOR_MIN: Prec = Prec::Power;
/// The divisor right of `/`; several divisor factors are parenthesized as one group.
pub(crate) const DIVISOR_MIN: Prec = Prec::Power;
/// The base of `x²`, `x^k`, `√x`.
pub(crate) const BASE_MIN: Prec = Prec::Atom;

/// The kinds of factor, in the order a product lists them (`2·p1·x1²`, as written by hand).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    Number,
    Symbol,
    Other,
}

// Printed forms refer to their operands' forms instead of copying their text: a sum that
// splices the terms of a nested sum (`a + (b − c)` reads `a + b − c`) keeps one reference to
// it, so a chain of k nested sums costs O(k) to print, not O(k²) (a 2000-term sum whose
// terms do not all meet at the top level is such a chain, 4000 nodes deep). The text is
// written once, at the end, by [`write`], without recursion; the length every decision
// needs (naming a shared subexpression past [`INLINE_LIMIT`]) is kept alongside.

/// Index of a printed form in an [`Arena`]. A form never changes once built: a root that is
/// renamed gets a new form (its name), and the forms built before keep the old one.
type Ix = usize;

/// The printed forms of one [`definitions`] or [`inline`] call.
type Arena = Vec<Printed>;

/// A piece of text.
#[derive(Clone, Debug)]
enum Part {
    Lit(String),
    /// Punctuation (`(`, `, `, `√`, `²`).
    Static(&'static str),
    /// The whole text of a printed form.
    Ref(Ix),
    /// A product written in place (the body of a scaled term).
    Factors(Box<Factors>),
}

/// Text as pieces, with its length in characters.
#[derive(Clone, Debug)]
struct Rope {
    parts: Vec<Part>,
    len: usize,
}

impl Rope {
    fn lit(s: String) -> Rope {
        let len = s.chars().count();
        Rope {
            parts: vec![Part::Lit(s)],
            len,
        }
    }

    fn push_lit(&mut self, s: &str) {
        self.len += s.chars().count();
        self.parts.push(Part::Lit(s.to_string()));
    }

    fn push_static(&mut self, s: &'static str) {
        self.len += s.chars().count();
        self.parts.push(Part::Static(s));
    }

    fn push(&mut self, r: Rope) {
        self.len += r.len;
        self.parts.extend(r.parts);
    }

    fn factors(f: Factors, a: &Arena) -> Rope {
        let len = f.len(a);
        Rope {
            parts: vec![Part::Factors(Box::new(f))],
            len,
        }
    }

    /// The literal text of a rope that is one literal.
    fn as_lit(&self) -> Option<&str> {
        match self.parts.as_slice() {
            [Part::Lit(s)] => Some(s),
            _ => None,
        }
    }
}

/// A product as lists of factors, so products nest without parentheses
/// (`a·(b/c) → a·b/c`); each factor's text already binds at least as tightly as
/// [`FACTOR_MIN`]. The lists keep the order factors were met in; the text lists them by
/// [`Kind`] (a stable sort, so a product spliced into another sorts as part of it). A
/// spliced product is referred to, not copied (as a sum splices a sum): a chain of k nested
/// products costs O(k) to print, not O(k²).
#[derive(Clone, Debug, Default)]
struct Factors {
    num: Vec<Factor>,
    den: Vec<Factor>,
    /// How many factors each list holds with the spliced ones expanded, and the sum of their
    /// lengths.
    num_count: usize,
    num_len: usize,
    den_count: usize,
    den_len: usize,
}

/// One entry of a [`Factors`] list.
#[derive(Clone, Debug)]
enum Factor {
    Own(Kind, Rope),
    /// The numerator (`false`) or denominator (`true`) list of the unnamed product `Ix`.
    Splice(Ix, bool),
}

impl Factors {
    /// Appends a factor to the numerator (`den = false`) or the denominator.
    fn push(&mut self, den: bool, kind: Kind, r: Rope) {
        if den {
            self.den_count += 1;
            self.den_len += r.len;
            self.den.push(Factor::Own(kind, r));
        } else {
            self.num_count += 1;
            self.num_len += r.len;
            self.num.push(Factor::Own(kind, r));
        }
    }

    /// Splices the factors of the product `at` (its numerator into the denominator and the
    /// other way round when `flip`, for a product that divides).
    fn splice(&mut self, a: &Arena, at: Ix, flip: bool) {
        let Form::Factors(inner) = &a[at].form else {
            unreachable!("only products are spliced")
        };
        for (from_den, count, len) in [
            (false, inner.num_count, inner.num_len),
            (true, inner.den_count, inner.den_len),
        ] {
            if count == 0 {
                continue;
            }
            if from_den ^ flip {
                self.den_count += count;
                self.den_len += len;
                self.den.push(Factor::Splice(at, from_den));
            } else {
                self.num_count += count;
                self.num_len += len;
                self.num.push(Factor::Splice(at, from_den));
            }
        }
    }

    /// The length of [`Factors::text`]: `n`, `n/d` or `n/(d·…)`, factors joined by `·`.
    fn len(&self, _a: &Arena) -> usize {
        let n = if self.num_count == 0 {
            1
        } else {
            self.num_len + self.num_count - 1
        };
        match self.den_count {
            0 => n,
            1 => n + 1 + self.den_len,
            k => n + 3 + self.den_len + k - 1,
        }
    }

    /// The one literal a product of one own numerator factor is (a number's text).
    fn single_lit(&self) -> Option<&str> {
        match (self.den.as_slice(), self.num.as_slice()) {
            ([], [Factor::Own(_, r)]) => r.as_lit(),
            _ => None,
        }
    }

    fn printed(self, a: &Arena) -> Printed {
        let len = self.len(a);
        Printed {
            prec: Prec::Product,
            len,
            form: Form::Factors(self),
        }
    }
}

/// One item of a sum: a signed term, or the terms of a nested sum, their signs flipped or
/// not.
#[derive(Clone, Debug)]
enum Item {
    Term(bool, Rope),
    Splice(Ix, bool),
}

/// The signed terms of a sum, with what its length needs: the number of terms (a nested
/// sum's spliced terms counted one by one), whether the first is negative, and the length
/// of the terms' bodies.
#[derive(Clone, Debug, Default)]
struct Terms {
    items: Vec<Item>,
    count: usize,
    first_neg: bool,
    body_len: usize,
}

impl Terms {
    fn term(&mut self, neg: bool, body: Rope) {
        if self.count == 0 {
            self.first_neg = neg;
        }
        self.count += 1;
        self.body_len += body.len;
        self.items.push(Item::Term(neg, body));
    }

    /// The terms of the sum `at` (with signs flipped when `flip`).
    fn splice(&mut self, a: &Arena, at: Ix, flip: bool) {
        let Form::Terms(inner) = &a[at].form else {
            unreachable!("only sums are spliced")
        };
        if self.count == 0 {
            self.first_neg = inner.first_neg ^ flip;
        }
        self.count += inner.count;
        self.body_len += inner.body_len;
        self.items.push(Item::Splice(at, flip));
    }

    /// `a − b + c`: a leading `−` on a negative first term, ` + ` or ` − ` before the others.
    fn len(&self) -> usize {
        self.body_len + 3 * self.count.saturating_sub(1) + usize::from(self.first_neg)
    }

    fn printed(self) -> Printed {
        Printed {
            prec: Prec::Sum,
            len: self.len(),
            form: Form::Terms(self),
        }
    }
}

/// What a printed form is made of: the parts a parent may splice in are kept apart (the
/// terms of an unnamed sum, the factors of an unnamed product).
#[derive(Clone, Debug)]
enum Form {
    Rope(Rope),
    Terms(Terms),
    Factors(Factors),
}

/// A printed form: its precedence, its length in characters, and what it is made of.
#[derive(Clone, Debug)]
struct Printed {
    prec: Prec,
    len: usize,
    form: Form,
}

impl Printed {
    fn atom(text: String) -> Printed {
        let r = Rope::lit(text);
        Printed {
            prec: Prec::Atom,
            len: r.len,
            form: Form::Rope(r),
        }
    }

    /// The text, as one string (for the small forms of numbers).
    fn text(&self) -> String {
        let mut s = String::new();
        write(&[], Task::Form(self), &mut s);
        s
    }

    /// The text of a form that refers to no other form, parenthesized unless it binds at
    /// least as tightly as `min`.
    fn at_text(&self, min: Prec) -> String {
        if self.prec < min {
            format!("({})", self.text())
        } else {
            self.text()
        }
    }
}

/// The text of the form `at`, parenthesized unless it binds at least as tightly as `min`.
fn at(a: &Arena, i: Ix, min: Prec) -> Rope {
    let len = a[i].len;
    if a[i].prec < min {
        Rope {
            parts: vec![Part::Static("("), Part::Ref(i), Part::Static(")")],
            len: len + 2,
        }
    } else {
        Rope {
            parts: vec![Part::Ref(i)],
            len,
        }
    }
}

/// A step of [`write`].
enum Task<'a> {
    Str(&'a str),
    Rope(&'a Rope),
    Form(&'a Printed),
    Terms(&'a Terms, bool, bool),
    Factors(&'a Factors),
}

/// Writes the text of `start` to `out`, with an explicit stack (forms nest as deep as the
/// DAG).
fn write<'a>(a: &'a [Printed], start: Task<'a>, out: &mut String) {
    let mut stack = vec![start];
    let mut list: Vec<Task<'a>> = Vec::new();
    while let Some(t) = stack.pop() {
        match t {
            Task::Str(s) => out.push_str(s),
            Task::Rope(r) => stack.extend(r.parts.iter().rev().map(|p| match p {
                Part::Lit(s) => Task::Str(s),
                Part::Static(s) => Task::Str(s),
                Part::Ref(i) => Task::Form(&a[*i]),
                Part::Factors(f) => Task::Factors(f),
            })),
            Task::Form(p) => stack.push(match &p.form {
                Form::Rope(r) => Task::Rope(r),
                Form::Terms(ts) => Task::Terms(ts, false, true),
                Form::Factors(f) => Task::Factors(f),
            }),
            Task::Terms(ts, flip, first) => {
                for (j, item) in ts.items.iter().enumerate().rev() {
                    let first = first && j == 0;
                    match item {
                        Item::Term(neg, body) => {
                            stack.push(Task::Rope(body));
                            stack.push(Task::Str(match (first, *neg ^ flip) {
                                (true, false) => "",
                                (true, true) => "−",
                                (false, false) => " + ",
                                (false, true) => " − ",
                            }));
                        }
                        Item::Splice(i, f) => {
                            let Form::Terms(inner) = &a[*i].form else {
                                unreachable!("only sums are spliced")
                            };
                            stack.push(Task::Terms(inner, flip ^ f, first));
                        }
                    }
                }
            }
            Task::Factors(f) => {
                let sorted = |v: &'a [Factor]| {
                    let mut v = expanded(a, v);
                    v.sort_by_key(|f| f.0);
                    v
                };
                let join = |list: &mut Vec<Task<'a>>, v: Vec<(Kind, &'a Rope)>| {
                    for (j, f) in v.into_iter().enumerate() {
                        if j > 0 {
                            list.push(Task::Str("·"));
                        }
                        list.push(Task::Rope(f.1));
                    }
                };
                list.clear();
                if f.num_count == 0 {
                    list.push(Task::Str("1"));
                } else {
                    join(&mut list, sorted(&f.num));
                }
                match f.den_count {
                    0 => {}
                    1 => {
                        list.push(Task::Str("/"));
                        join(&mut list, sorted(&f.den));
                    }
                    _ => {
                        list.push(Task::Str("/("));
                        join(&mut list, sorted(&f.den));
                        list.push(Task::Str(")"));
                    }
                }
                stack.extend(list.drain(..).rev());
            }
        }
    }
}

/// The factors of a [`Factors`] list in order, spliced products expanded (without recursion:
/// products nest as deep as the DAG).
fn expanded<'a>(a: &'a [Printed], items: &'a [Factor]) -> Vec<(Kind, &'a Rope)> {
    let mut out = Vec::new();
    let mut stack: Vec<core::slice::Iter<'a, Factor>> = vec![items.iter()];
    while let Some(top) = stack.last_mut() {
        match top.next() {
            None => {
                stack.pop();
            }
            Some(Factor::Own(k, r)) => out.push((*k, r)),
            Some(Factor::Splice(at, den)) => {
                let Form::Factors(inner) = &a[*at].form else {
                    unreachable!("only products are spliced")
                };
                stack.push(if *den {
                    inner.den.iter()
                } else {
                    inner.num.iter()
                });
            }
        }
    }
    out
}

/// The text of the form `i`.
fn text_of(a: &Arena, i: Ix) -> String {
    let mut s = String::with_capacity(a[i].len);
    write(a, Task::Form(&a[i]), &mut s);
    s
}

fn superscript(n: i64) -> String {
    match n {
        2 => "²".to_string(),
        3 => "³".to_string(),
        _ => format!("^{n}"),
    }
}

/// `true` for a denominator written as a decimal: a terminating expansion that came from
/// a decimal literal (`0.15 = 3/20`), not a small binary fraction (`1/2`, `3/8`).
fn decimal_denominator(d: i64) -> bool {
    let (mut m, mut fives) = (d, 0);
    while m % 2 == 0 {
        m /= 2;
    }
    while m % 5 == 0 {
        m /= 5;
        fives += 1;
    }
    m == 1 && (fives > 0 || d > 16)
}

/// The decimal expansion of `n/d` for a [`decimal_denominator`].
fn decimal_text(n: i64, d: i64) -> String {
    let (mut scale, mut digits) = (1i128, 0usize);
    while scale % d as i128 != 0 {
        scale *= 10;
        digits += 1;
    }
    let v = n.unsigned_abs() as i128 * (scale / d as i128);
    let int = v / scale;
    let frac = v % scale;
    let sign = if n < 0 { "−" } else { "" };
    format!("{sign}{int}.{frac:0digits$}")
}

/// A magnitude `|n|` as factors (`p` over `q` for a fraction), or one atom.
fn magnitude(n: Num) -> Factors {
    let mut f = Factors::default();
    let mut lit = |den: bool, s: String| f.push(den, Kind::Number, Rope::lit(s));
    match n.abs() {
        Num::Rat(r) if r.is_integer() => lit(false, r.numer().to_string()),
        Num::Rat(r) if decimal_denominator(r.denom()) => {
            lit(false, decimal_text(r.numer(), r.denom()));
        }
        Num::Rat(r) => {
            if r.numer() != 1 {
                lit(false, r.numer().to_string());
            }
            lit(true, r.denom().to_string());
        }
        Num::F64(x) => lit(false, float_text(x)),
    }
    f
}

fn float_text(x: f64) -> String {
    if x.is_nan() {
        "NaN".to_string()
    } else if x.is_infinite() {
        "∞".to_string()
    } else {
        // Rust prints the shortest decimal that reads back to the same double, never with
        // an exponent.
        format!("{x}")
    }
}

fn number(n: Num) -> Printed {
    let mag = magnitude(n);
    let body = if let Some(text) = mag.single_lit() {
        Printed::atom(text.to_string())
    } else {
        mag.printed(&Vec::new())
    };
    if n.is_negative() {
        let mut t = Terms::default();
        t.term(true, Rope::lit(body.at_text(TERM_MIN)));
        t.printed()
    } else {
        body
    }
}

/// `|k|·t` as factors, splicing the factors of an unnamed product `t`.
fn scaled(a: &Arena, k: Num, t: Ix) -> Factors {
    let mut f = magnitude(k);
    if f.single_lit() == Some("1") {
        f = Factors::default();
    }
    match &a[t].form {
        Form::Factors(_) => f.splice(a, t, false),
        _ => f.push(false, Kind::Other, at(a, t, FACTOR_MIN)),
    }
    f
}

/// The printed form of `id`, whose operands' forms are `text[child]` in `a`.
fn render(g: &Graph, id: Id, a: &Arena, text: &FxHashMap<Id, Ix>) -> Printed {
    match g.node(id) {
        Node::Num(n) => number(*n),
        Node::Sym(s) => Printed::atom(g.sym_name(*s).to_string()),
        Node::Add(c, ts) => {
            if c.is_zero() && ts.len() == 1 {
                // A scaled node k·t.
                let (t, k) = ts[0];
                let f = scaled(a, k, text[&t]);
                if k.is_negative() {
                    let mut terms = Terms::default();
                    terms.term(true, Rope::factors(f, a));
                    return terms.printed();
                }
                return f.printed(a);
            }
            let mut terms = Terms::default();
            // The graph orders terms by creation; a sum reads better from a positive term
            // (`z₁ − yd₂`, not `−yd₂ + z₁`), so the first positive term leads when the first is
            // negative.
            let lead = match ts.first() {
                Some((_, k)) if k.is_negative() => ts.iter().position(|(_, k)| !k.is_negative()),
                _ => None,
            };
            let order = lead
                .into_iter()
                .chain((0..ts.len()).filter(move |&i| Some(i) != lead));
            for (t, k) in order.map(|i| &ts[i]) {
                let ti = text[t];
                match (&a[ti].form, k.abs().is_one()) {
                    (Form::Terms(_), true) => terms.splice(a, ti, k.is_negative()),
                    (_, true) => terms.term(k.is_negative(), at(a, ti, TERM_MIN)),
                    (_, false) => {
                        // A product binds at least as tightly as a term.
                        terms.term(k.is_negative(), Rope::factors(scaled(a, *k, ti), a))
                    }
                }
            }
            if !c.is_zero() {
                terms.term(
                    c.is_negative(),
                    Rope::lit(number(c.abs()).at_text(TERM_MIN)),
                );
            }
            terms.printed()
        }
        Node::Mul(fs) => {
            let mut f = Factors::default();
            for (b, e) in fs.iter() {
                let bi = text[b];
                let kind = if matches!(g.node(*b), Node::Sym(_)) {
                    Kind::Symbol
                } else {
                    Kind::Other
                };
                let mag = Rat::new(e.numer().abs(), e.denom()).unwrap_or(*e);
                let (divides, min) = if e.numer() < 0 {
                    (true, DIVISOR_MIN)
                } else {
                    (false, FACTOR_MIN)
                };
                if mag.is_one() {
                    match &a[bi].form {
                        Form::Factors(_) => f.splice(a, bi, divides),
                        _ => f.push(divides, kind, at(a, bi, min)),
                    }
                    continue;
                }
                let mut p = Rope {
                    parts: Vec::new(),
                    len: 0,
                };
                if mag == Rat::HALF {
                    p.push_static("√");
                    p.push(at(a, bi, BASE_MIN));
                } else if mag.is_integer() {
                    p.push(at(a, bi, BASE_MIN));
                    match mag.numer() {
                        2 => p.push_static("²"),
                        3 => p.push_static("³"),
                        k => p.push_lit(&superscript(k)),
                    }
                } else {
                    p.push(at(a, bi, BASE_MIN));
                    p.push_lit(&format!("^({mag})"));
                }
                f.push(divides, Kind::Other, p);
            }
            if f.den_count == 0 && f.num_count == 1 {
                // One factor: a power (x², √x) binds as a power.
                let single_power = fs.len() == 1 && !fs[0].1.is_one();
                let len = f.len(a);
                return Printed {
                    prec: if single_power {
                        Prec::Power
                    } else {
                        Prec::Product
                    },
                    len,
                    form: Form::Factors(f),
                };
            }
            f.printed(a)
        }
        Node::Func(f, args) => {
            let mut r = Rope::lit(format!("{}(", f.name()));
            for (j, x) in args.iter().enumerate() {
                if j > 0 {
                    r.push_static(", ");
                }
                r.push(bare(a, text[x]));
            }
            r.push_static(")");
            Printed {
                prec: Prec::Atom,
                len: r.len,
                form: Form::Rope(r),
            }
        }
    }
}

/// The text without the parentheses a reference to a name like `ṡ|u=0` carries for the
/// reader (`(ṡ|u=0)/b`), where it stands alone anyway: in a call's argument list. Atoms
/// start with a letter or digit otherwise.
fn bare(a: &Arena, i: Ix) -> Rope {
    if a[i].prec == Prec::Atom
        && let Form::Rope(r) = &a[i].form
        && let Some(inner) = r
            .as_lit()
            .and_then(|t| t.strip_prefix('('))
            .and_then(|t| t.strip_suffix(')'))
    {
        return Rope::lit(inner.to_string());
    }
    Rope {
        parts: vec![Part::Ref(i)],
        len: a[i].len,
    }
}

/// `name` with every subscript digit read as an ASCII digit (`w₁` reads `w1`), to keep
/// helper names apart from user names that look like them.
fn reading(name: &str) -> String {
    name.chars()
        .map(|c| match c {
            '₀'..='₉' => char::from(b'0' + (c as u32 - '₀' as u32) as u8),
            _ => c,
        })
        .collect()
}

/// `preferred`, or with primes appended (`V′`) until no symbol of `g` has that name: for the
/// names of generated quantities (`V`, `s`, `v`) where a user's state, input or parameter may
/// already use the letter. A prime is not an identifier character, so the result never
/// meets a user's identifier.
pub fn fresh_name(g: &Graph, preferred: &str) -> String {
    let mut name = preferred.to_string();
    while g.find_sym(&name).is_some() {
        name.push('′');
    }
    name
}

/// Helper names `w₁, w₂, …`: the first letter among a few whose numbered names neither are
/// nor read like (`w₁` vs `w1`) any symbol or named quantity. Subscript digits are not
/// identifier characters, so a helper can never be a user's name either way.
fn helper_base(g: &Graph, roots: &[(String, Id)]) -> String {
    let mut taken: HashSet<String> = (0..g.sym_count())
        .map(|i| reading(g.sym_name(crate::graph::Sym(i as u32))))
        .collect();
    taken.extend(roots.iter().map(|r| reading(&r.0)));
    let clashes = |base: &str| {
        taken.iter().any(|t| {
            t.strip_prefix(base)
                .is_some_and(|rest| !rest.is_empty() && rest.chars().all(|c| c.is_ascii_digit()))
        })
    };
    for base in ["w", "h", "q", "ψ", "χ", "ω"] {
        if !clashes(base) {
            return base.to_string();
        }
    }
    let mut base = "w′".to_string();
    while clashes(&base) {
        base.push('′');
    }
    base
}

/// Prints definitions `name = expression` for named roots, in the order given.
///
/// Each line uses only names defined on earlier lines and the graph's symbols: a root is
/// referred to by its name from its own line on, a large subexpression shared between roots
/// gets a helper line `w₁ = …` just before its first use, and a root that is the same
/// quantity as an earlier one reads `name = earlier`. Helper names never equal or resemble
/// (`w₁` vs `w1`) a symbol or a root name. The result reads back with
/// [`crate::math::parse_definitions`].
pub fn definitions(g: &Graph, roots: &[(String, Id)]) -> String {
    let ids: Vec<Id> = roots.iter().map(|r| r.1).collect();
    let order = g.reachable(&ids);
    let mut uses: FxHashMap<Id, usize> = FxHashMap::default();
    for &id in &order {
        for c in g.children(id) {
            *uses.entry(c).or_default() += 1;
        }
    }
    let is_root: HashSet<Id> = ids.iter().copied().collect();
    let base = helper_base(g, roots);
    let mut arena: Arena = Vec::new();
    let mut text: FxHashMap<Id, Ix> = FxHashMap::default();
    let mut named: FxHashMap<Id, String> = FxHashMap::default();
    let mut aux = 0;
    let mut helper_of: FxHashMap<String, String> = FxHashMap::default();
    let mut out = String::new();
    // Nodes met by an earlier root's walk (all printed by now, so in `text`).
    let mut seen = vec![false; g.len()];
    for (name, id) in roots {
        // The same quantity under a second name reads as that name, unless it is a number
        // or a symbol: `w₁[fc] = 0`, not `w₁[fc] = w₁[b]` (an alias of a zero reads as a claim
        // that the two are related).
        if let Some(first) = named.get(id)
            && !matches!(g.node(*id), Node::Sym(_) | Node::Num(_))
        {
            let _ = writeln!(out, "{name} = {first}");
            continue;
        }
        for dep in unprinted(g, *id, &text, &mut seen) {
            let body = render(g, dep, &arena, &text);
            let shared = uses.get(&dep).copied().unwrap_or(0) >= 2;
            arena.push(body);
            let bi = arena.len() - 1;
            if dep != *id && !is_root.contains(&dep) && shared && arena[bi].len > INLINE_LIMIT {
                // Two nodes that print the same are the same function (the text is what is
                // read): the second reads as the first's name instead of a second definition.
                let mut body_text = String::with_capacity(arena[bi].len);
                write(&arena, Task::Form(&arena[bi]), &mut body_text);
                let h = match helper_of.get(&body_text) {
                    Some(h) => h.clone(),
                    None => {
                        aux += 1;
                        let h = format!("{base}{}", subscript(aux));
                        let _ = writeln!(out, "{h} = {body_text}");
                        helper_of.insert(body_text, h.clone());
                        h
                    }
                };
                arena.push(Printed::atom(h));
                text.insert(dep, arena.len() - 1);
            } else {
                text.insert(dep, bi);
            }
        }
        let mut body_text = String::with_capacity(arena[text[id]].len);
        write(&arena, Task::Form(&arena[text[id]]), &mut body_text);
        let _ = writeln!(out, "{name} = {body_text}");
        named.insert(*id, name.clone());
        // A named plain symbol or number keeps reading as itself (`y = theta`, then
        // `theta − yd₀`, not `y − yd₀`). The forms built so far keep the quantity's text.
        if !matches!(g.node(*id), Node::Sym(_) | Node::Num(_)) {
            let reference = if name.contains(['/', '|']) {
                format!("({name})")
            } else {
                name.clone()
            };
            // A later helper that prints the same reads as this name.
            helper_of
                .entry(body_text)
                .or_insert_with(|| reference.clone());
            arena.push(Printed::atom(reference));
            text.insert(*id, arena.len() - 1);
        }
    }
    out
}

/// `true` when at most `limit` nodes are reachable from `e` (the same count as
/// `g.reachable(&[e]).len() <= limit`), without walking more than `limit + 1` of them: for
/// choosing a print form of small expressions only, in a graph of any size.
pub fn has_at_most_nodes(g: &Graph, e: Id, limit: usize) -> bool {
    let mut seen: HashSet<Id> = HashSet::new();
    let mut stack = vec![e];
    while let Some(id) = stack.pop() {
        if seen.insert(id) {
            if seen.len() > limit {
                return false;
            }
            stack.extend(g.children(id));
        }
    }
    true
}

/// The nodes reachable from `root` that have no form in `text` yet, in ascending id
/// (topological) order. The printed nodes are closed under taking operands, so the walk
/// stops at them: each root costs what it adds, not the size of everything before it.
fn unprinted(g: &Graph, root: Id, text: &FxHashMap<Id, Ix>, seen: &mut [bool]) -> Vec<Id> {
    let mut stack = vec![root];
    let mut out = Vec::new();
    while let Some(id) = stack.pop() {
        if text.contains_key(&id) || std::mem::replace(&mut seen[id.index()], true) {
            continue;
        }
        out.push(id);
        stack.extend(g.children(id));
    }
    out.sort_unstable();
    out
}

/// Prints one expression inline (no naming), for messages and documentation.
pub fn inline(g: &Graph, e: Id) -> String {
    let mut arena: Arena = Vec::new();
    let mut text: FxHashMap<Id, Ix> = FxHashMap::default();
    for id in g.reachable(&[e]) {
        let t = render(g, id, &arena, &text);
        arena.push(t);
        text.insert(id, arena.len() - 1);
    }
    text_of(&arena, text[&e])
}

/// Subscript digits (`k₁`, `yd₀`, `w₁₂`).
pub fn subscript(i: usize) -> String {
    i.to_string()
        .chars()
        .map(|c| char::from_u32('₀' as u32 + (c as u32 - '0' as u32)).unwrap_or(c))
        .collect()
}

/// The line `// given: …` that opens a derivation: what its free names are bound to.
/// `arrays` are argument arrays of the generated functions with the names of their entries
/// (`x = [th, om]`), `scalars` single values, each under an argument name and the name the
/// text uses (`("exponent", "γ")` is written `exponent = γ`; `("plant.m", "m")`, a field of
/// the plant, is written `plant.m`). [`crate::math::check_derivation`] binds values through
/// it.
pub fn given_line(arrays: &[(&str, Vec<String>)], scalars: &[(&str, String)]) -> String {
    let mut items: Vec<String> = arrays
        .iter()
        .map(|(a, names)| format!("{a} = [{}]", names.join(", ")))
        .collect();
    items.extend(scalars.iter().map(|(a, n)| {
        if a == n || a.strip_suffix(n.as_str()).is_some_and(|p| p.ends_with('.')) {
            a.to_string()
        } else {
            format!("{a} = {n}")
        }
    }));
    format!("// given: {}\n", items.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prints_readable_definitions() {
        let mut g = Graph::new();
        let x = g.symbol("x1");
        let yd = g.symbol("yd0");
        let k = g.symbol("k1");
        let p = g.symbol("p1");
        let z = g.sub(x, yd);
        let kz = g.mul(k, z);
        let x2 = g.powi(x, 2);
        let px2 = g.mul(p, x2);
        let a = g.add_terms(Num::ZERO, &[(kz, Num::MINUS_ONE), (px2, Num::MINUS_ONE)]);
        let text = definitions(&g, &[("z₁".into(), z), ("α₁".into(), a)]);
        assert!(text.contains("z₁ = x1 − yd0"), "{text}");
        assert!(text.contains("α₁ = −k1·z₁ − p1·x1²"), "{text}");
    }

    /// A sum whose first term (in the graph's order) is negative reads from a positive one.
    #[test]
    fn a_sum_leads_with_a_positive_term() {
        let mut g = Graph::new();
        let gr = g.symbol("g");
        let u = g.symbol("thrust");
        let m = g.symbol("m");
        let q = g.div(u, m);
        let e = g.add_terms(Num::ZERO, &[(gr, Num::MINUS_ONE), (q, Num::ONE)]);
        let text = definitions(&g, &[("der(w)".into(), e)]);
        assert_eq!(text, "der(w) = thrust/m − g\n");
    }

    /// A second name for a quantity reads as the first name, except for numbers and symbols,
    /// which read as themselves (two regressors that are both 0 are not aliases of each other).
    #[test]
    fn second_names_alias_expressions_but_not_numbers() {
        let mut g = Graph::new();
        let x = g.symbol("x1");
        let zero = g.zero();
        let s = g.sin(x);
        let text = definitions(
            &g,
            &[
                ("w₁[b]".into(), zero),
                ("w₁[fc]".into(), zero),
                ("h".into(), x),
                ("h'".into(), x),
                ("a".into(), s),
                ("b".into(), s),
            ],
        );
        assert!(text.contains("w₁[fc] = 0\n"), "{text}");
        assert!(text.contains("h' = x1\n"), "{text}");
        assert!(text.contains("b = a\n"), "{text}");
    }

    /// The cart-pole's input gain of issue 14: a product in a denominator keeps its
    /// parentheses.
    #[test]
    fn a_product_in_a_denominator_is_parenthesized() {
        let mut g = Graph::new();
        let th = g.symbol("th");
        let l = g.symbol("l");
        let mc = g.symbol("mc");
        let mp = g.symbol("mp");
        let s = g.sin(th);
        let s2 = g.powi(s, 2);
        let ms = g.mul(mp, s2);
        let d = g.add(mc, ms);
        let ld = g.mul(l, d);
        let c = g.cos(th);
        let q = g.div(c, ld);
        let b = g.neg(q);
        assert_eq!(inline(&g, b), "−cos(th)/(l·(mc + mp·sin(th)²))");
    }

    #[test]
    fn rational_coefficients_divide_at_the_end_and_decimals_stay_decimals() {
        let mut g = Graph::new();
        let z = g.symbol("z");
        let x = g.symbol("x");
        let z2 = g.powi(z, 2);
        let half = g.scale(z2, Num::Rat(Rat::HALF));
        assert_eq!(inline(&g, half), "z²/2");
        let tenth = Num::parse_decimal("0.15").unwrap();
        let t = g.scale(x, tenth);
        let s = g.add(t, z);
        assert_eq!(inline(&g, s), "z + 0.15·x");
        let three_halves = g.scale(x, Num::Rat(Rat::new(-3, 2).unwrap()));
        assert_eq!(inline(&g, three_halves), "−3·x/2");
    }

    /// A helper never takes the name of a state that looks like it (issue 14's two-link arm
    /// with states `w1`, `w2`).
    #[test]
    fn helpers_avoid_names_that_read_like_symbols() {
        let mut g = Graph::new();
        let w1 = g.symbol("w1");
        let w2 = g.symbol("w2");
        let q = g.symbol("q2");
        // A long sum used by two roots.
        let mut long = w1;
        for i in 0..8 {
            let a = g.symbol(&format!("a{i}"));
            let c = g.cos(q);
            let t = g.product(&[a, c, w2]);
            long = g.add(long, t);
        }
        let a = g.mul(long, w1);
        let b = g.mul(long, w2);
        let text = definitions(&g, &[("a₁".into(), a), ("b₁".into(), b)]);
        assert!(!text.contains("w₁ ="), "{text}");
        assert!(text.contains("h₁ = "), "{text}");
    }
}
