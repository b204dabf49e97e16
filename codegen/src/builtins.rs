//! The operations of the IR, one table row each: the spec name a model calls it by, its
//! arity, its unit rule, its value (the interpreter), its derivative, the names it is
//! emitted as per target, and its cost weight. Lowering ([`crate::lower`]),
//! differentiation ([`crate::diff`]), simplification ([`crate::simplify`]), emission
//! ([`crate::emit`]) and the counts ([`crate::stats`]) all read these rows, so adding a
//! builtin is one row here plus its tests.
//!
//! The weights are latencies measured on this project's machine relative to an add, by
//! `cargo bench --bench ops` (see `codegen/README.md`).

use crate::ir::{Graph, Id};

/// How a builtin's result unit follows from its arguments' units (checked in
/// [`crate::units`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnitRule {
    /// The argument must be dimensionless; so is the result (`sin`, `exp`).
    Pure,
    /// The result has the argument's unit (`abs`, `-x`).
    Same,
    /// Any argument; a dimensionless result (`signum`).
    PureResult,
    /// The argument's unit to the power `1/n` (`sqrt`: 2, `cbrt`: 3); every exponent of
    /// the unit must divide.
    Root(i32),
    /// The arguments must agree; the result has their unit (`min`, `max`, `hypot`).
    Agree,
    /// The arguments must agree; a dimensionless result (`atan2`).
    AgreePure,
    /// A power with a dimensionless exponent that keeps the unit whole (`pow`).
    Pow,
    /// Arithmetic and comparison operators: handled by the expression checker itself.
    Operator,
}

/// How the Rust emitter writes an operation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RustForm {
    /// A prefix operator: `-a`, `!a`.
    Prefix(&'static str),
    /// An infix operator: `a + b`.
    Infix(&'static str),
    /// A method of `f64` in `core`, the same with and without `std`: `f64::abs(a)`.
    Core(&'static str),
    /// A maths function: `f64::NAME(a)` with `std`, `libm::LIBM(a)` without.
    Math {
        /// The `f64` method.
        std: &'static str,
        /// The `libm` function.
        libm: &'static str,
    },
}

/// The derivative rule of a unary operation: `d f` for `f = op(a)`, given `da` (not
/// zero). It may reuse the value node `f`.
pub type Deriv1 = fn(g: &mut Graph, f: Id, a: Id, da: Id) -> Id;

/// The derivative rule of a binary operation: `d f` for `f = op(a, b)` given `da`, `db`
/// (`None` is a structural zero; not both), `zero` the constant 0 node.
pub type Deriv2 =
    fn(g: &mut Graph, f: Id, a: Id, b: Id, da: Option<Id>, db: Option<Id>, zero: Id) -> Id;

/// One unary operation.
#[derive(Clone, Copy, Debug)]
pub struct Unary {
    /// Its name: the spec's call name (when [`Unary::callable`]), the egg operator, the
    /// `--stats` label.
    pub name: &'static str,
    /// Whether a spec calls it by `name(x)` / `x.name()`.
    pub callable: bool,
    /// The unit rule.
    pub unit: UnitRule,
    /// Its value, with the semantics of the generated code.
    pub eval: fn(f64) -> f64,
    /// Its derivative; `None`: zero almost everywhere (`signum`, `!`).
    pub deriv: Option<Deriv1>,
    /// How the Rust emitter writes it.
    pub rust: RustForm,
    /// The C99 `<math.h>` function (double); `None` for operators.
    pub c: Option<&'static str>,
    /// The counting kind (`--stats`), shared by operations of one cost.
    pub kind: &'static str,
    /// Cost relative to an add.
    pub weight: f64,
}

/// One binary operation.
#[derive(Clone, Copy, Debug)]
pub struct Binary {
    /// Its name: the spec's call name (when callable), the egg operator, or the operator
    /// symbol.
    pub name: &'static str,
    /// Whether a spec calls it by `name(a, b)` / `a.name(b)`.
    pub callable: bool,
    /// Whether it yields a boolean.
    pub boolean: bool,
    /// Whether swapping the operands is exact in IEEE-754, so operands can be put in
    /// canonical order for better sharing.
    pub commutative: bool,
    /// The unit rule.
    pub unit: UnitRule,
    /// Its value (booleans as 1.0 / 0.0).
    pub eval: fn(f64, f64) -> f64,
    /// Its derivative; `None` for booleans.
    pub deriv: Option<Deriv2>,
    /// How the Rust emitter writes it.
    pub rust: RustForm,
    /// The C99 spelling: an operator or a `<math.h>` function.
    pub c: &'static str,
    /// The counting kind (`--stats`).
    pub kind: &'static str,
    /// Cost relative to an add.
    pub weight: f64,
}

fn b2f(b: bool) -> f64 {
    f64::from(u8::from(b))
}

/// Sum of two optional terms; `None` is zero.
pub(crate) fn add_opt(g: &mut Graph, a: Option<Id>, b: Option<Id>) -> Id {
    match (a, b) {
        (Some(a), Some(b)) => g.add(a, b),
        (Some(a), None) => a,
        (None, Some(b)) => b,
        (None, None) => g.constant(0.0),
    }
}

/// `p - q` of optional terms; `None` is zero.
fn sub_opt(g: &mut Graph, p: Option<Id>, q: Option<Id>, zero: Id) -> Id {
    match (p, q) {
        (Some(x), Some(y)) => g.sub(x, y),
        (Some(x), None) => x,
        (None, Some(y)) => g.neg(y),
        (None, None) => zero,
    }
}

macro_rules! unary_table {
    ($($(#[$doc:meta])* $v:ident { $($field:ident: $val:expr),* $(,)? })*) => {
        /// Unary operations of the IR (one row of [`UNARY`] each).
        #[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
        pub enum Op1 {
            $($(#[$doc])* $v,)*
        }

        /// The rows of the unary operations, in the order of [`Op1`].
        pub static UNARY: &[Unary] = &[$(Unary { $($field: $val),* },)*];

        impl Op1 {
            /// Every unary operation.
            pub const ALL: &'static [Op1] = &[$(Op1::$v),*];
        }
    };
}

macro_rules! binary_table {
    ($($(#[$doc:meta])* $v:ident { $($field:ident: $val:expr),* $(,)? })*) => {
        /// Binary operations of the IR (one row of [`BINARY`] each).
        #[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
        pub enum Op2 {
            $($(#[$doc])* $v,)*
        }

        /// The rows of the binary operations, in the order of [`Op2`].
        pub static BINARY: &[Binary] = &[$(Binary { $($field: $val),* },)*];

        impl Op2 {
            /// Every binary operation.
            pub const ALL: &'static [Op2] = &[$(Op2::$v),*];
        }
    };
}

const fn math(std: &'static str, libm: &'static str) -> RustForm {
    RustForm::Math { std, libm }
}

unary_table! {
    /// `-x`
    Neg { name: "neg", callable: false, unit: UnitRule::Same, eval: |v| -v,
          deriv: Some(|g, _f, _a, da| g.neg(da)),
          rust: RustForm::Prefix("-"), c: None, kind: "neg", weight: 0.5 }
    /// `sin x`
    Sin { name: "sin", callable: true, unit: UnitRule::Pure, eval: f64::sin,
          deriv: Some(|g, _f, a, da| { let c = g.un(Op1::Cos, a); g.mul(c, da) }),
          rust: math("sin", "sin"), c: Some("sin"), kind: "sin", weight: 15.5 }
    /// `cos x`
    Cos { name: "cos", callable: true, unit: UnitRule::Pure, eval: f64::cos,
          deriv: Some(|g, _f, a, da| { let s = g.un(Op1::Sin, a); let m = g.mul(s, da); g.neg(m) }),
          rust: math("cos", "cos"), c: Some("cos"), kind: "cos", weight: 17.5 }
    /// `tan x`
    Tan { name: "tan", callable: true, unit: UnitRule::Pure, eval: f64::tan,
          // 1 + tan^2 reuses the value node.
          deriv: Some(|g, f, _a, da| {
              let f2 = g.powi(f, 2);
              let one = g.constant(1.0);
              let s = g.add(one, f2);
              g.mul(s, da)
          }),
          rust: math("tan", "tan"), c: Some("tan"), kind: "tan", weight: 20.5 }
    /// `asin x`
    Asin { name: "asin", callable: true, unit: UnitRule::Pure, eval: f64::asin,
           deriv: Some(|g, _f, a, da| {
               let a2 = g.powi(a, 2);
               let one = g.constant(1.0);
               let s = g.sub(one, a2);
               let r = g.un(Op1::Sqrt, s);
               g.div(da, r)
           }),
           rust: math("asin", "asin"), c: Some("asin"), kind: "asin", weight: 16.5 }
    /// `acos x`
    Acos { name: "acos", callable: true, unit: UnitRule::Pure, eval: f64::acos,
           deriv: Some(|g, _f, a, da| {
               let a2 = g.powi(a, 2);
               let one = g.constant(1.0);
               let s = g.sub(one, a2);
               let r = g.un(Op1::Sqrt, s);
               let q = g.div(da, r);
               g.neg(q)
           }),
           rust: math("acos", "acos"), c: Some("acos"), kind: "acos", weight: 16.5 }
    /// `atan x`
    Atan { name: "atan", callable: true, unit: UnitRule::Pure, eval: f64::atan,
           deriv: Some(|g, _f, a, da| {
               let a2 = g.powi(a, 2);
               let one = g.constant(1.0);
               let s = g.add(one, a2);
               g.div(da, s)
           }),
           rust: math("atan", "atan"), c: Some("atan"), kind: "atan", weight: 18.5 }
    /// `sinh x`
    Sinh { name: "sinh", callable: true, unit: UnitRule::Pure, eval: f64::sinh,
           deriv: Some(|g, _f, a, da| { let c = g.un(Op1::Cosh, a); g.mul(c, da) }),
           rust: math("sinh", "sinh"), c: Some("sinh"), kind: "sinh", weight: 26.0 }
    /// `cosh x`
    Cosh { name: "cosh", callable: true, unit: UnitRule::Pure, eval: f64::cosh,
           deriv: Some(|g, _f, a, da| { let s = g.un(Op1::Sinh, a); g.mul(s, da) }),
           rust: math("cosh", "cosh"), c: Some("cosh"), kind: "cosh", weight: 26.0 }
    /// `tanh x`
    Tanh { name: "tanh", callable: true, unit: UnitRule::Pure, eval: f64::tanh,
           deriv: Some(|g, f, _a, da| {
               let f2 = g.powi(f, 2);
               let one = g.constant(1.0);
               let s = g.sub(one, f2);
               g.mul(s, da)
           }),
           rust: math("tanh", "tanh"), c: Some("tanh"), kind: "tanh", weight: 40.0 }
    /// `exp x`
    Exp { name: "exp", callable: true, unit: UnitRule::Pure, eval: f64::exp,
          deriv: Some(|g, f, _a, da| g.mul(f, da)),
          rust: math("exp", "exp"), c: Some("exp"), kind: "exp", weight: 12.5 }
    /// natural logarithm
    Ln { name: "ln", callable: true, unit: UnitRule::Pure, eval: f64::ln,
         deriv: Some(|g, _f, a, da| g.div(da, a)),
         rust: math("ln", "log"), c: Some("log"), kind: "ln", weight: 15.5 }
    /// base-10 logarithm
    Log10 { name: "log10", callable: true, unit: UnitRule::Pure, eval: f64::log10,
            deriv: Some(|g, _f, a, da| {
                let k = g.constant(std::f64::consts::LN_10);
                let m = g.mul(a, k);
                g.div(da, m)
            }),
            rust: math("log10", "log10"), c: Some("log10"), kind: "log10", weight: 23.0 }
    /// `sqrt x`
    Sqrt { name: "sqrt", callable: true, unit: UnitRule::Root(2), eval: f64::sqrt,
           deriv: Some(|g, f, _a, da| {
               let two = g.constant(2.0);
               let m = g.mul(two, f);
               g.div(da, m)
           }),
           rust: math("sqrt", "sqrt"), c: Some("sqrt"), kind: "sqrt", weight: 7.0 }
    /// `|x|`; `abs'(0) = +1` (the derivative of `if x >= 0 { x } else { -x }`).
    Abs { name: "abs", callable: true, unit: UnitRule::Same, eval: f64::abs,
          deriv: Some(|g, _f, a, da| {
              let zero = g.constant(0.0);
              let c = g.bin(Op2::Ge, a, zero);
              let nd = g.neg(da);
              g.select(c, da, nd)
          }),
          // In `core`: no libm needed.
          rust: RustForm::Core("abs"), c: Some("fabs"), kind: "abs/signum", weight: 0.5 }
    /// Rust's `f64::signum` (±1 by the sign bit, NaN for NaN); derivative 0 (the Dirac
    /// at 0 is dropped).
    Signum { name: "signum", callable: true, unit: UnitRule::PureResult, eval: f64::signum,
             deriv: None,
             rust: RustForm::Core("signum"), c: None, kind: "abs/signum", weight: 0.5 }
    /// boolean not
    Not { name: "not", callable: false, unit: UnitRule::Operator, eval: |v| b2f(v == 0.0),
          deriv: None, rust: RustForm::Prefix("!"), c: None, kind: "bool", weight: 1.0 }
    /// `cbrt x`: the real cube root (odd, defined for negative x).
    Cbrt { name: "cbrt", callable: true, unit: UnitRule::Root(3), eval: f64::cbrt,
           // d cbrt(a) = da / (3 cbrt(a)^2), reusing the value node.
           deriv: Some(|g, f, _a, da| {
               let f2 = g.powi(f, 2);
               let three = g.constant(3.0);
               let m = g.mul(three, f2);
               g.div(da, m)
           }),
           rust: math("cbrt", "cbrt"), c: Some("cbrt"), kind: "cbrt", weight: 35.0 }
}

binary_table! {
    /// `a + b`
    Add { name: "+", callable: false, boolean: false, commutative: true,
          unit: UnitRule::Operator, eval: |x, y| x + y,
          deriv: Some(|g, _f, _a, _b, da, db, _zero| add_opt(g, da, db)),
          rust: RustForm::Infix("+"), c: "+", kind: "add/sub", weight: 1.0 }
    /// `a - b`
    Sub { name: "-", callable: false, boolean: false, commutative: false,
          unit: UnitRule::Operator, eval: |x, y| x - y,
          deriv: Some(|g, _f, _a, _b, da, db, zero| sub_opt(g, da, db, zero)),
          rust: RustForm::Infix("-"), c: "-", kind: "add/sub", weight: 1.0 }
    /// `a * b`
    Mul { name: "*", callable: false, boolean: false, commutative: true,
          unit: UnitRule::Operator, eval: |x, y| x * y,
          deriv: Some(|g, _f, a, b, da, db, _zero| {
              let t1 = da.map(|da| g.mul(da, b));
              let t2 = db.map(|db| g.mul(a, db));
              add_opt(g, t1, t2)
          }),
          rust: RustForm::Infix("*"), c: "*", kind: "mul", weight: 1.0 }
    /// `a / b`
    Div { name: "/", callable: false, boolean: false, commutative: false,
          unit: UnitRule::Operator, eval: |x, y| x / y,
          // d(a/b) = (da - f db) / b, reusing f = a/b.
          deriv: Some(|g, f, _a, b, da, db, zero| {
              let m = db.map(|y| g.mul(f, y));
              let num = sub_opt(g, da, m, zero);
              g.div(num, b)
          }),
          rust: RustForm::Infix("/"), c: "/", kind: "div", weight: 4.5 }
    /// `a.powf(b)` (spec: `pow(a, b)` or `powf`)
    Pow { name: "pow", callable: true, boolean: false, commutative: false,
          unit: UnitRule::Pow, eval: f64::powf,
          // d(a^b) = b a^(b-1) da + a^b ln(a) db; the ln term only where b varies.
          deriv: Some(|g, f, a, b, da, db, _zero| {
              let t1 = da.map(|da| {
                  let one = g.constant(1.0);
                  let bm1 = g.sub(b, one);
                  let p = g.bin(Op2::Pow, a, bm1);
                  let m = g.mul(b, p);
                  g.mul(m, da)
              });
              let t2 = db.map(|db| {
                  let l = g.un(Op1::Ln, a);
                  let m = g.mul(f, l);
                  g.mul(m, db)
              });
              add_opt(g, t1, t2)
          }),
          rust: math("powf", "pow"), c: "pow", kind: "pow", weight: 31.5 }
    /// `a.atan2(b)` (a = y, b = x)
    Atan2 { name: "atan2", callable: true, boolean: false, commutative: false,
            unit: UnitRule::AgreePure, eval: f64::atan2,
            // atan2(y, x)' = (x dy - y dx) / (x^2 + y^2)
            deriv: Some(|g, _f, a, b, da, db, zero| {
                let t1 = da.map(|dy| g.mul(b, dy));
                let t2 = db.map(|dx| g.mul(a, dx));
                let num = sub_opt(g, t1, t2, zero);
                let x2 = g.powi(b, 2);
                let y2 = g.powi(a, 2);
                let den = g.add(x2, y2);
                g.div(num, den)
            }),
            rust: math("atan2", "atan2"), c: "atan2", kind: "atan2", weight: 27.0 }
    /// `a.hypot(b)`
    Hypot { name: "hypot", callable: true, boolean: false, commutative: true,
            unit: UnitRule::Agree, eval: f64::hypot,
            deriv: Some(|g, f, a, b, da, db, _zero| {
                let t1 = da.map(|da| g.mul(a, da));
                let t2 = db.map(|db| g.mul(b, db));
                let num = add_opt(g, t1, t2);
                g.div(num, f)
            }),
            rust: math("hypot", "hypot"), c: "hypot", kind: "hypot", weight: 20.0 }
    /// `a.min(b)` (IEEE minNum: a NaN operand yields the other); at a tie the
    /// derivative of the first operand.
    Min { name: "min", callable: true, boolean: false, commutative: false,
          unit: UnitRule::Agree, eval: f64::min,
          // The derivative of the operand the value is: `f == a` picks `a` at a tie and
          // when `b` is NaN (minNum returns `a`), `b` when `a` is NaN (a comparison
          // `a <= b` would take the NaN side).
          deriv: Some(|g, f, a, _b, da, db, zero| {
              let c = g.bin(Op2::Eq, f, a);
              g.select(c, da.unwrap_or(zero), db.unwrap_or(zero))
          }),
          rust: RustForm::Core("min"), c: "fmin", kind: "min/max", weight: 0.5 }
    /// `a.max(b)` (IEEE maxNum); at a tie the derivative of the first operand.
    Max { name: "max", callable: true, boolean: false, commutative: false,
          unit: UnitRule::Agree, eval: f64::max,
          // As `min`: the derivative of the operand the value is.
          deriv: Some(|g, f, a, _b, da, db, zero| {
              let c = g.bin(Op2::Eq, f, a);
              g.select(c, da.unwrap_or(zero), db.unwrap_or(zero))
          }),
          rust: RustForm::Core("max"), c: "fmax", kind: "min/max", weight: 0.5 }
    /// `a < b`
    Lt { name: "<", callable: false, boolean: true, commutative: false,
         unit: UnitRule::Operator, eval: |x, y| b2f(x < y), deriv: None,
         rust: RustForm::Infix("<"), c: "<", kind: "cmp/bool", weight: 1.0 }
    /// `a <= b`
    Le { name: "<=", callable: false, boolean: true, commutative: false,
         unit: UnitRule::Operator, eval: |x, y| b2f(x <= y), deriv: None,
         rust: RustForm::Infix("<="), c: "<=", kind: "cmp/bool", weight: 1.0 }
    /// `a > b`
    Gt { name: ">", callable: false, boolean: true, commutative: false,
         unit: UnitRule::Operator, eval: |x, y| b2f(x > y), deriv: None,
         rust: RustForm::Infix(">"), c: ">", kind: "cmp/bool", weight: 1.0 }
    /// `a >= b`
    Ge { name: ">=", callable: false, boolean: true, commutative: false,
         unit: UnitRule::Operator, eval: |x, y| b2f(x >= y), deriv: None,
         rust: RustForm::Infix(">="), c: ">=", kind: "cmp/bool", weight: 1.0 }
    /// `a == b`
    Eq { name: "==", callable: false, boolean: true, commutative: true,
         unit: UnitRule::Operator, eval: |x, y| b2f(x == y), deriv: None,
         rust: RustForm::Infix("=="), c: "==", kind: "cmp/bool", weight: 1.0 }
    /// `a != b`
    Ne { name: "!=", callable: false, boolean: true, commutative: true,
         unit: UnitRule::Operator, eval: |x, y| b2f(x != y), deriv: None,
         rust: RustForm::Infix("!="), c: "!=", kind: "cmp/bool", weight: 1.0 }
    /// boolean and
    And { name: "&&", callable: false, boolean: true, commutative: true,
          unit: UnitRule::Operator, eval: |x, y| b2f(x != 0.0 && y != 0.0), deriv: None,
          rust: RustForm::Infix("&&"), c: "&&", kind: "cmp/bool", weight: 1.0 }
    /// boolean or
    Or { name: "||", callable: false, boolean: true, commutative: true,
         unit: UnitRule::Operator, eval: |x, y| b2f(x != 0.0 || y != 0.0), deriv: None,
         rust: RustForm::Infix("||"), c: "||", kind: "cmp/bool", weight: 1.0 }
}

impl Op1 {
    /// The row of this operation.
    pub fn row(self) -> &'static Unary {
        &UNARY[self as usize]
    }
}

impl Op2 {
    /// The row of this operation.
    pub fn row(self) -> &'static Binary {
        &BINARY[self as usize]
    }

    /// Whether the operation yields a boolean.
    pub fn is_bool(self) -> bool {
        self.row().boolean
    }

    /// Whether swapping the operands is exact.
    pub fn is_commutative(self) -> bool {
        self.row().commutative
    }
}

/// What a spec-level call lowers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Call {
    /// A unary operation.
    Un(Op1),
    /// A binary operation.
    Bin(Op2),
    /// `x.powi(n)` with an integer constant `n` (its own IR node).
    Powi,
    /// `clamp(x, lo, hi) = min(max(x, lo), hi)`: never panics, unlike `f64::clamp` with
    /// `lo > hi`; its derivative is 1 at both bounds.
    Clamp,
}

/// Spellings that are not an operation's own name.
const ALIASES: &[(&str, Call)] = &[("powf", Call::Bin(Op2::Pow))];

/// The builtin a spec calls by `name`, with its arity.
pub fn lookup(name: &str) -> Option<(Call, usize)> {
    if let Some(&op) = Op1::ALL
        .iter()
        .find(|o| o.row().callable && o.row().name == name)
    {
        return Some((Call::Un(op), 1));
    }
    if let Some(&op) = Op2::ALL
        .iter()
        .find(|o| o.row().callable && o.row().name == name)
    {
        return Some((Call::Bin(op), 2));
    }
    match name {
        "powi" => Some((Call::Powi, 2)),
        "clamp" => Some((Call::Clamp, 3)),
        _ => ALIASES
            .iter()
            .find(|(n, _)| *n == name)
            .map(|&(_, c)| (c, 2)),
    }
}

/// Every name a spec can call (for "did you mean").
pub fn call_names() -> Vec<&'static str> {
    let mut v: Vec<&'static str> = Op1::ALL
        .iter()
        .map(|o| o.row())
        .filter(|r| r.callable)
        .map(|r| r.name)
        .chain(
            Op2::ALL
                .iter()
                .map(|o| o.row())
                .filter(|r| r.callable)
                .map(|r| r.name),
        )
        .chain(["powi", "clamp"])
        .chain(ALIASES.iter().map(|(n, _)| *n))
        .collect();
    v.sort_unstable();
    v
}

/// The C spellings that are `<math.h>` functions (`sin`, `atan2`, `fmin`, ...).
pub fn c_names() -> impl Iterator<Item = &'static str> {
    Op1::ALL
        .iter()
        .filter_map(|o| o.row().c)
        .chain(Op2::ALL.iter().map(|o| o.row().c))
        .filter(|c| c.bytes().all(|b| b.is_ascii_alphanumeric()))
}

/// Builtin constants.
pub const CONSTS: &[(&str, f64)] = &[("PI", std::f64::consts::PI)];

/// Weight of the IR nodes that are not table operations.
pub const SELECT_WEIGHT: f64 = 1.5;

/// Cost of one operation of a counting kind (add = 1); `select` and `powi` are nodes
/// of their own.
pub fn weight(kind: &str) -> f64 {
    match kind {
        "select" => SELECT_WEIGHT,
        "powi" => 1.0,
        // A binary search of a few steps, a multiply-add; not measured (estimate).
        "table" => 12.0,
        "table_slope" => 10.0,
        _ => UNARY
            .iter()
            .map(|r| (r.kind, r.weight))
            .chain(BINARY.iter().map(|r| (r.kind, r.weight)))
            .find(|(k, _)| *k == kind)
            .map_or(1.0, |(_, w)| w),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_in_enum_order() {
        for (i, op) in Op1::ALL.iter().enumerate() {
            assert_eq!(*op as usize, i);
        }
        for (i, op) in Op2::ALL.iter().enumerate() {
            assert_eq!(*op as usize, i);
        }
    }

    #[test]
    fn names_are_unique_and_resolve() {
        let names = call_names();
        let mut dedup = names.clone();
        dedup.dedup();
        assert_eq!(names, dedup);
        for n in names {
            assert!(lookup(n).is_some(), "{n}");
        }
        assert_eq!(lookup("cbrt"), Some((Call::Un(Op1::Cbrt), 1)));
        assert_eq!(lookup("neg"), None);
    }
}
