//! WGSL from a tape (sym.rs): one function per traced model function. A value used more than
//! once becomes a `let`; one used once is written where it is used. Every operation is
//! parenthesised, so the WGSL groups exactly as the tape does.

use super::sym::{Node, Sym};
use std::fmt::Write;

/// What a generated function returns: one number, an array of numbers, or a struct of
/// numbers by field name.
pub(crate) enum Returns<'a> {
    Value(Sym),
    Array(Vec<Sym>),
    Struct(&'a str, Vec<(&'a str, Sym)>),
}

/// The WGSL struct `name` with the fields `fields`, every one of type R.
pub(crate) fn struct_def(name: &str, fields: &[&str]) -> String {
    let mut s = format!("struct {name} {{\n");
    for f in fields {
        let _ = writeln!(s, "    {f}: R,");
    }
    s.push_str("}\n");
    s
}

/// The WGSL function `name(params) -> ...` whose body evaluates `ret` from the tape `nodes`.
pub(crate) fn function(
    name: &str,
    params: &[(&str, &str)],
    ret: &Returns,
    nodes: &[Node],
) -> String {
    let roots: Vec<u32> = match ret {
        Returns::Value(v) => vec![v.0],
        Returns::Array(vs) => vs.iter().map(|v| v.0).collect(),
        Returns::Struct(_, fields) => fields.iter().map(|(_, v)| v.0).collect(),
    };
    let uses = use_counts(nodes, &roots);
    let mut named = vec![false; nodes.len()];
    let mut body = String::new();
    for (i, n) in nodes.iter().enumerate() {
        // A cell's reader is called once, its start named.
        let cell = matches!(n, Node::Cell(..)) && uses[i] > 0;
        if (uses[i] > 1 || cell) && !is_leaf(n) {
            let e = expr(nodes, &named, i as u32);
            let _ = writeln!(body, "    let t{i} = {e};");
            named[i] = true;
        }
    }
    let value = |v: &Sym| expr(nodes, &named, v.0);
    // A struct or an array is filled one line per part.
    let (ty, result) = match ret {
        Returns::Value(v) => ("R".to_string(), value(v)),
        Returns::Array(vs) => {
            body.push_str(&format!("    var out: array<R, {}>;\n", vs.len()));
            for (i, v) in vs.iter().enumerate() {
                let _ = writeln!(body, "    out[{i}] = {};", value(v));
            }
            (format!("array<R, {}>", vs.len()), "out".to_string())
        }
        Returns::Struct(t, fields) => {
            let _ = writeln!(body, "    var out: {t};");
            for (f, v) in fields {
                let _ = writeln!(body, "    out.{f} = {};", value(v));
            }
            (t.to_string(), "out".to_string())
        }
    };
    let params: Vec<String> = params.iter().map(|(n, t)| format!("{n}: {t}")).collect();
    format!(
        "fn {name}({}) -> {ty} {{\n{body}    return {result};\n}}\n",
        params.join(", ")
    )
}

fn is_leaf(n: &Node) -> bool {
    matches!(
        n,
        Node::Const(_) | Node::Input(_) | Node::MaskConst(_) | Node::MaskInput(_)
    )
}

fn operands(n: &Node) -> Vec<u32> {
    match n {
        Node::Bin(_, a, b) | Node::Cmp(_, a, b) | Node::Logic(_, a, b) => vec![*a, *b],
        Node::Neg(a) | Node::Not(a) => vec![*a],
        Node::Call(_, args) | Node::Cell(_, args) => args.clone(),
        Node::Part(c, _) => vec![*c],
        Node::Select(m, a, b) => vec![*m, *a, *b],
        _ => vec![],
    }
}

/// How often each node is read by the nodes the roots reach (a root counts as a read).
fn use_counts(nodes: &[Node], roots: &[u32]) -> Vec<u32> {
    let mut reached = vec![false; nodes.len()];
    let mut uses = vec![0u32; nodes.len()];
    for &r in roots {
        reached[r as usize] = true;
        uses[r as usize] += 1;
    }
    for i in (0..nodes.len()).rev() {
        if reached[i] {
            for o in operands(&nodes[i]) {
                reached[o as usize] = true;
                uses[o as usize] += 1;
            }
        }
    }
    uses
}

fn expr(nodes: &[Node], named: &[bool], i: u32) -> String {
    if named[i as usize] {
        return format!("t{i}");
    }
    let e = |j: u32| expr(nodes, named, j);
    match &nodes[i as usize] {
        Node::Const(b) => {
            let v = f64::from_bits(*b);
            assert!(v.is_finite(), "codegen: the constant {v} has no WGSL form");
            // `{:e}` is the shortest form that reads back as the same f64.
            format!("R({v:e})")
        }
        Node::Input(s) | Node::MaskInput(s) => s.clone(),
        Node::MaskConst(b) => b.to_string(),
        Node::Bin(op, a, b) => format!("({} {op} {})", e(*a), e(*b)),
        Node::Neg(a) => format!("(-{})", e(*a)),
        Node::Not(a) => format!("(!{})", e(*a)),
        Node::Call(f, args) => {
            let a: Vec<String> = args.iter().map(|&j| e(j)).collect();
            format!("{f}({})", a.join(", "))
        }
        Node::Select(m, a, b) => format!("select({}, {}, {})", e(*b), e(*a), e(*m)),
        Node::Cmp(op, a, b) | Node::Logic(op, a, b) => format!("({} {op} {})", e(*a), e(*b)),
        Node::Cell(r, args) => {
            let a: Vec<String> = args.iter().map(|&j| e(j)).collect();
            format!("{}({})", r.function, a.join(", "))
        }
        Node::Part(c, k) => match &nodes[*c as usize] {
            Node::Cell(r, _) => format!("{}[{} + {k}u]", r.buffer, e(*c)),
            _ => unreachable!("a part of a cell"),
        },
    }
}
