//! A number of the model that records what is done with it: `Sym` implements `Real` (and
//! `Wgsl` the kernels over it), so that a generic model function called on `Sym` inputs
//! leaves its operations on a tape, from which `emit` writes the WGSL. The tape is
//! thread-local and belongs to one `trace` at a time.
//!
//! Constants fold in f64 as the CPU computes them, and 0 + x is x; nothing else is rewritten,
//! so the generated code evaluates the same operations in the same order as the Rust (WGSL
//! does not contract a * b + c into a fused multiply-add either). A table chosen by value is read by a
//! kernel's function named for it (`trace_reading`): the cell's numbers lie together in the
//! globals, as the Rust table lays them out. Where the number type gives no symbolic answer
//! (a lookup with no reader named, a branch on a mask) tracing panics: the function is not
//! one the generator can write.

use crate::num::{Kernels, Mask, Real};
use std::cell::RefCell;
use std::collections::{HashMap, VecDeque};
use std::ops::{Add, Div, Mul, Neg, Sub};

/// One operation on the tape. Numbers and masks share it; a node's operands come before it.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Node {
    /// An f64 constant, by its bits.
    Const(u64),
    /// A WGSL expression of the function's inputs (a parameter, a field, a buffer read).
    Input(String),
    /// `+ - * /`.
    Bin(char, u32, u32),
    Neg(u32),
    /// A WGSL function of numbers (`exp_r`, `abs`, `max`, `clamp`, ...).
    Call(&'static str, Vec<u32>),
    /// `select(b, a, m)`: a where the mask m holds.
    Select(u32, u32, u32),
    /// A comparison (`<`, `<=`, `>`, `>=`, `==`): a mask.
    Cmp(&'static str, u32, u32),
    MaskConst(bool),
    MaskInput(String),
    /// `&&`, `||` of masks.
    Logic(&'static str, u32, u32),
    Not(u32),
    /// A table's cell chosen by value: the kernel's WGSL function `reader(args)`, which
    /// returns where the cell's numbers start in its buffer (a `u32`).
    Cell(Reader, Vec<u32>),
    /// Number `k` of a cell: `buffer[cell + k]`.
    Part(u32, u32),
}

/// A kernel's cell reader: its WGSL function, and the buffer the cell lies in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) struct Reader {
    pub function: &'static str,
    pub buffer: &'static str,
}

#[derive(Default)]
struct Tape {
    nodes: Vec<Node>,
    seen: HashMap<Node, u32>,
    active: bool,
    /// The kernel's cell readers for the traced function's table lookups, in the order it
    /// looks them up.
    readers: VecDeque<Reader>,
}

thread_local! {
    static TAPE: RefCell<Tape> = RefCell::new(Tape::default());
}

fn push(n: Node) -> u32 {
    TAPE.with(|t| {
        let mut t = t.borrow_mut();
        assert!(t.active, "a Sym used outside codegen::trace");
        if let Some(&i) = t.seen.get(&n) {
            return i;
        }
        let i = t.nodes.len() as u32;
        t.nodes.push(n.clone());
        t.seen.insert(n, i);
        i
    })
}

fn node(i: u32) -> Node {
    TAPE.with(|t| t.borrow().nodes[i as usize].clone())
}

/// Runs `f` on a fresh tape and returns its result with the tape's nodes.
pub(crate) fn trace<T>(f: impl FnOnce() -> T) -> (T, Vec<Node>) {
    trace_reading(&[], f)
}

/// `trace`, where `f`'s table lookups (`Real::gather`, `Real::gather_values`) are read by the
/// kernel's WGSL functions `readers`, one per lookup in the order `f` makes them.
pub(crate) fn trace_reading<T>(readers: &[Reader], f: impl FnOnce() -> T) -> (T, Vec<Node>) {
    /// Closes the tape however `f` ends (a refused operation panics).
    struct Open;
    impl Drop for Open {
        fn drop(&mut self) {
            TAPE.with(|t| {
                let mut t = t.borrow_mut();
                t.active = false;
                t.seen.clear();
            });
        }
    }
    TAPE.with(|t| {
        let mut t = t.borrow_mut();
        assert!(!t.active, "codegen::trace does not nest");
        *t = Tape {
            active: true,
            readers: readers.iter().copied().collect(),
            ..Tape::default()
        };
    });
    let open = Open;
    let out = f();
    let unread = TAPE.with(|t| t.borrow().readers.len());
    drop(open);
    assert!(
        unread == 0,
        "codegen: {unread} cell readers named but not used"
    );
    let nodes = TAPE.with(|t| std::mem::take(&mut t.borrow_mut().nodes));
    (out, nodes)
}

/// The tape's value at `out` in f64, each input's value from `input` (the kernels in f64
/// libm): the traced operations as the CPU would compute them.
#[cfg(test)]
pub(crate) fn evaluate(nodes: &[Node], out: Sym, input: &dyn Fn(&str) -> f64) -> f64 {
    let mut v = vec![0.0f64; nodes.len()];
    for (i, n) in nodes.iter().enumerate() {
        let b = |m: bool| if m { 1.0 } else { 0.0 };
        v[i] = match n {
            Node::Const(c) => f64::from_bits(*c),
            Node::Input(s) => input(s),
            Node::MaskInput(s) => input(s),
            Node::MaskConst(m) => b(*m),
            Node::Bin(op, x, y) => {
                let (x, y) = (v[*x as usize], v[*y as usize]);
                match op {
                    '+' => x + y,
                    '-' => x - y,
                    '*' => x * y,
                    _ => x / y,
                }
            }
            Node::Neg(x) => -v[*x as usize],
            Node::Not(x) => b(v[*x as usize] == 0.0),
            Node::Call(f, a) => {
                let a: Vec<f64> = a.iter().map(|&j| v[j as usize]).collect();
                match *f {
                    "abs" => a[0].abs(),
                    "floor" => a[0].floor(),
                    "sqrt_r" => a[0].sqrt(),
                    "exp_r" => a[0].exp(),
                    "sin_r" => a[0].sin(),
                    "cos_r" => a[0].cos(),
                    "atan_r" => a[0].atan(),
                    "atan2_r" => a[0].atan2(a[1]),
                    "max" => a[0].max(a[1]),
                    "min" => a[0].min(a[1]),
                    "clamp" => a[0].clamp(a[1], a[2]),
                    other => panic!("no f64 form of {other}"),
                }
            }
            Node::Select(m, x, y) => {
                if v[*m as usize] != 0.0 {
                    v[*x as usize]
                } else {
                    v[*y as usize]
                }
            }
            Node::Cmp(op, x, y) => {
                let (x, y) = (v[*x as usize], v[*y as usize]);
                b(match *op {
                    "<" => x < y,
                    "<=" => x <= y,
                    ">" => x > y,
                    ">=" => x >= y,
                    _ => x == y,
                })
            }
            Node::Logic(op, x, y) => {
                let (x, y) = (v[*x as usize] != 0.0, v[*y as usize] != 0.0);
                b(if *op == "&&" { x && y } else { x || y })
            }
            Node::Cell(..) => 0.0,
            Node::Part(c, k) => match &nodes[*c as usize] {
                Node::Cell(r, _) => input(&format!("{}[{k}]", r.function)),
                _ => unreachable!("a part of a cell"),
            },
        };
    }
    v[out.0 as usize]
}

/// A traced number: its node on the tape.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sym(pub(crate) u32);

/// A traced mask.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SymMask(pub(crate) u32);

impl Sym {
    /// The WGSL expression `wgsl` as an input of the traced function.
    pub fn input(wgsl: impl Into<String>) -> Sym {
        Sym(push(Node::Input(wgsl.into())))
    }
    fn constant(self) -> Option<f64> {
        match node(self.0) {
            Node::Const(b) => Some(f64::from_bits(b)),
            _ => None,
        }
    }
    /// The cell the next named reader reads at `args`: its `N` numbers.
    fn cell<const N: usize>(args: &[Sym]) -> [Sym; N] {
        let reader = TAPE.with(|t| t.borrow_mut().readers.pop_front());
        let reader = reader.unwrap_or_else(|| {
            panic!("codegen: a table chosen by value is read by the kernel: name its reader")
        });
        let c = push(Node::Cell(reader, args.iter().map(|a| a.0).collect()));
        std::array::from_fn(|k| Sym(push(Node::Part(c, k as u32))))
    }
    fn call(name: &'static str, args: &[Sym]) -> Sym {
        Sym(push(Node::Call(name, args.iter().map(|a| a.0).collect())))
    }
    fn bin(self, op: char, o: Sym) -> Sym {
        // 0 + x is x (a table's number lifted into the model's numbers, Real::add_value).
        if op == '+' && self.constant() == Some(0.0) {
            return o;
        }
        if let (Some(a), Some(b)) = (self.constant(), o.constant()) {
            let v = match op {
                '+' => a + b,
                '-' => a - b,
                '*' => a * b,
                _ => a / b,
            };
            return Sym::splat(v);
        }
        Sym(push(Node::Bin(op, self.0, o.0)))
    }
    fn cmp(self, op: &'static str, o: Sym) -> SymMask {
        if let (Some(a), Some(b)) = (self.constant(), o.constant()) {
            let v = match op {
                "<" => a < b,
                "<=" => a <= b,
                ">" => a > b,
                ">=" => a >= b,
                _ => a == b,
            };
            return SymMask::splat(v);
        }
        SymMask(push(Node::Cmp(op, self.0, o.0)))
    }
}

impl SymMask {
    /// The WGSL boolean expression `wgsl` as an input of the traced function.
    pub fn input(wgsl: impl Into<String>) -> SymMask {
        SymMask(push(Node::MaskInput(wgsl.into())))
    }
    fn constant(self) -> Option<bool> {
        match node(self.0) {
            Node::MaskConst(b) => Some(b),
            _ => None,
        }
    }
    fn logic(self, op: &'static str, o: SymMask) -> SymMask {
        match (self.constant(), o.constant(), op) {
            (Some(a), Some(b), "&&") => SymMask::splat(a && b),
            (Some(a), Some(b), _) => SymMask::splat(a || b),
            (Some(true), None, "&&") => o,
            (None, Some(true), "&&") => self,
            (Some(false), None, "||") => o,
            (None, Some(false), "||") => self,
            (Some(false), None, "&&") | (None, Some(false), "&&") => SymMask::splat(false),
            (Some(true), None, "||") | (None, Some(true), "||") => SymMask::splat(true),
            _ => SymMask(push(Node::Logic(op, self.0, o.0))),
        }
    }
}

impl Mask for SymMask {
    fn splat(v: bool) -> Self {
        SymMask(push(Node::MaskConst(v)))
    }
    fn and(self, o: Self) -> Self {
        self.logic("&&", o)
    }
    fn or(self, o: Self) -> Self {
        self.logic("||", o)
    }
    fn not(self) -> Self {
        match self.constant() {
            Some(b) => SymMask::splat(!b),
            None => SymMask(push(Node::Not(self.0))),
        }
    }
    fn any(self) -> bool {
        match self.constant() {
            Some(b) => b,
            None => panic!("codegen: a branch on a traced mask has no WGSL form (use select)"),
        }
    }
}

macro_rules! sym_ops {
    ($($tr:ident $f:ident $op:literal),*) => {$(
        impl $tr for Sym {
            type Output = Sym;
            fn $f(self, o: Sym) -> Sym {
                self.bin($op, o)
            }
        }
        impl $tr<f64> for Sym {
            type Output = Sym;
            fn $f(self, o: f64) -> Sym {
                self.bin($op, Sym::splat(o))
            }
        }
    )*};
}
sym_ops!(Add add '+', Sub sub '-', Mul mul '*', Div div '/');

impl Neg for Sym {
    type Output = Sym;
    fn neg(self) -> Sym {
        match self.constant() {
            Some(v) => Sym::splat(-v),
            None => Sym(push(Node::Neg(self.0))),
        }
    }
}

impl Real for Sym {
    type Mask = SymMask;
    fn splat(v: f64) -> Self {
        Sym(push(Node::Const(v.to_bits())))
    }
    fn select(m: SymMask, a: Self, b: Self) -> Self {
        match m.constant() {
            Some(true) => a,
            Some(false) => b,
            None if a == b => a,
            None => Sym(push(Node::Select(m.0, a.0, b.0))),
        }
    }
    fn abs(self) -> Self {
        Sym::call("abs", &[self])
    }
    /// The shaders' square root, in f32 as their transcendentals (`sqrt_r`): the airflow's
    /// speed as the hand-written shader took it. (In f64 the state's own `sqrt` would follow
    /// the CPU closer, but it moves round-off step decisions that the GPU parity checks hold
    /// at today's figures; codegen's module docs.)
    fn sqrt(self) -> Self {
        Sym::call("sqrt_r", &[self])
    }
    fn recip(self) -> Self {
        Sym::splat(1.0) / self
    }
    fn floor(self) -> Self {
        Sym::call("floor", &[self])
    }
    fn gt(self, o: Self) -> SymMask {
        self.cmp(">", o)
    }
    fn ge(self, o: Self) -> SymMask {
        self.cmp(">=", o)
    }
    fn lt(self, o: Self) -> SymMask {
        self.cmp("<", o)
    }
    fn le(self, o: Self) -> SymMask {
        self.cmp("<=", o)
    }
    fn eq(self, o: Self) -> SymMask {
        self.cmp("==", o)
    }
    /// False: WGSL has no NaN test the shaders can rely on (an implementation may assume no
    /// NaN), and the shaders carry no NaN through a choice (as `max`).
    fn is_nan(self) -> SymMask {
        SymMask::splat(false)
    }
    /// |x| at most the largest finite R (`R_MAX`, the kernel's per precision): an infinity
    /// fails it; a NaN fails it where the device compares as IEEE 754 does (WGSL leaves NaN
    /// to the implementation, so no test can promise more).
    fn is_finite(self) -> SymMask {
        self.abs().cmp("<=", Sym::input("R_MAX"))
    }
    /// The cell is read by the kernel's reader named for this lookup (`trace_reading`).
    fn gather<const N: usize>(self, _f: impl Fn(f64) -> [f64; N]) -> [Self; N] {
        Sym::cell(&[self])
    }
    type Value = Sym;
    fn value(self) -> Sym {
        self
    }
    fn mul_value(self, v: Sym) -> Self {
        self * v
    }
    fn add_value(self, v: Sym) -> Self {
        self + v
    }
    fn gather_values<const M: usize, const N: usize>(
        xs: [Self; M],
        _f: impl Fn([f64; M]) -> [f64; N],
    ) -> [Sym; N] {
        Sym::cell(&xs)
    }
    /// WGSL's `max`: `f64::max` for numbers (the shaders carry no NaN through a max).
    fn max(self, o: Self) -> Self {
        Sym::call("max", &[self, o])
    }
    fn min(self, o: Self) -> Self {
        Sym::call("min", &[self, o])
    }
    fn clamp_to(self, lo: Self, hi: Self) -> Self {
        Sym::call("clamp", &[self, lo, hi])
    }
    /// Horner's rule in self - centre on the same polynomial's coefficients there
    /// (`taylor_shift`): in f32 the form in self loses digits where its terms cancel.
    fn polynomial<const N: usize>(self, c: &[f64; N], centre: f64) -> Self {
        let d = taylor_shift(c, centre);
        let x = self - centre;
        let mut p = Sym::splat(d[N - 1]);
        for i in (0..N - 1).rev() {
            p = p * x + d[i];
        }
        p
    }
}

/// The coefficients d_k of sum c_i x^i = sum d_k (x - centre)^k, in f64:
/// d_k = sum_{i >= k} c_i C(i, k) centre^(i - k).
pub(crate) fn taylor_shift<const N: usize>(c: &[f64; N], centre: f64) -> [f64; N] {
    let binomial =
        |n: usize, k: usize| (0..k).fold(1.0, |acc, j| acc * (n - j) as f64 / (j + 1) as f64);
    std::array::from_fn(|k| {
        (k..N)
            .map(|i| c[i] * binomial(i, k) * centre.powi((i - k) as i32))
            .sum()
    })
}

/// The shaders' transcendentals (shaders/model.wgsl: f32 whatever the state's precision).
#[derive(Clone, Copy, Debug, Default)]
pub struct Wgsl;

impl Kernels<Sym> for Wgsl {
    fn exp(x: Sym) -> Sym {
        Sym::call("exp_r", &[x])
    }
    /// e0 exp(x - x0): the f32 exp sees only the small step from x0.
    fn exp_from(x: Sym, x0: Sym, e0: Sym) -> Sym {
        e0 * Sym::call("exp_r", &[x - x0])
    }
    fn sin_cos(x: Sym) -> (Sym, Sym) {
        (Sym::call("sin_r", &[x]), Sym::call("cos_r", &[x]))
    }
    fn atan(x: Sym) -> Sym {
        Sym::call("atan_r", &[x])
    }
    fn atan2(y: Sym, x: Sym) -> Sym {
        Sym::call("atan2_r", &[y, x])
    }
}
