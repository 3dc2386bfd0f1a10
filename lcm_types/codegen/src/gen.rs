//! Rust back end.

use std::collections::BTreeMap;
use std::fmt::Write;

use crate::ast::{ConstValue, Dim, Member, Primitive, QualifiedName, Struct, TypeRef};
use crate::{rust_ident, rust_struct_name, GenOptions, Schema};

/// Escapes comment text for rustdoc (no intra-doc links, HTML or indented code blocks).
fn doc_line(s: &str) -> String {
    let mut out = String::new();
    for c in s.trim().chars() {
        match c {
            '[' | ']' | '<' | '>' | '`' | '*' | '_' | '#' => {
                out.push('\\');
                out.push(c);
            }
            _ => out.push(c),
        }
    }
    out
}

fn push_doc(out: &mut String, indent: &str, lines: &[String]) {
    for l in lines {
        let _ = writeln!(out, "{indent}/// {}", doc_line(l));
    }
}

fn ident(name: &str) -> String {
    // Schema::new rejected unrepresentable names.
    rust_ident(name).unwrap_or_else(|| format!("r#{name}"))
}

fn package_segments(pkg: &str) -> Vec<&str> {
    pkg.split('.').filter(|p| !p.is_empty()).collect()
}

/// Path of struct `q` as seen from module `from_pkg`.
fn struct_path(from_pkg: &str, q: &QualifiedName) -> String {
    let name = rust_struct_name(&q.name);
    if from_pkg == q.package {
        return name;
    }
    let mut parts: Vec<String> = package_segments(from_pkg)
        .iter()
        .map(|_| "super".to_string())
        .collect();
    parts.extend(package_segments(&q.package).iter().map(|s| ident(s)));
    parts.push(name);
    parts.join("::")
}

struct Ctx<'a> {
    rt: &'a str,
    pkg: &'a str,
    s: &'a Struct,
}

impl Ctx<'_> {
    /// The length member `n` as an `i64` expression.
    fn len_field(&self, n: &str) -> String {
        let is_i64 = self
            .s
            .members
            .iter()
            .any(|m| m.name == n && m.ty == TypeRef::Primitive(Primitive::Int64));
        if is_i64 {
            format!("self.{}", ident(n))
        } else {
            format!("i64::from(self.{})", ident(n))
        }
    }

    fn elem_type(&self, ty: &TypeRef) -> String {
        match ty {
            TypeRef::Primitive(p) => p.rust_type().to_string(),
            TypeRef::Struct(q) => struct_path(self.pkg, q),
        }
    }

    fn member_type(&self, m: &Member) -> String {
        let mut t = self.elem_type(&m.ty);
        for d in m.dims.iter().rev() {
            t = match d {
                Dim::Fixed { size, .. } => format!("[{t}; {size}]"),
                Dim::Var(_) => format!("::std::vec::Vec<{t}>"),
            };
        }
        t
    }

    fn default_expr(&self, dims: &[Dim]) -> String {
        match dims.first() {
            None => "::core::default::Default::default()".to_string(),
            Some(Dim::Fixed { .. }) => format!(
                "::core::array::from_fn(|_| {})",
                self.default_expr(&dims[1..])
            ),
            Some(Dim::Var(_)) => "::std::vec::Vec::new()".to_string(),
        }
    }

    /// Minimum encoded size of one element of type `ty`, as a const expression.
    fn elem_min(&self, ty: &TypeRef) -> String {
        match ty {
            TypeRef::Primitive(p) => p.min_size().to_string(),
            TypeRef::Struct(q) => format!(
                "<{} as {}::wire::Codec>::MIN_SIZE",
                struct_path(self.pkg, q),
                self.rt
            ),
        }
    }

    /// Minimum encoded size of a value with dims `dims` (0 when any is variable), as a
    /// constant part and a struct-dependent const-expression part.
    fn min_terms(&self, ty: &TypeRef, dims: &[Dim]) -> (usize, Option<String>) {
        let mut factor: usize = 1;
        for d in dims {
            match d {
                Dim::Fixed { size, .. } => factor = factor.saturating_mul(*size),
                Dim::Var(_) => return (0, None),
            }
        }
        match ty {
            TypeRef::Primitive(p) => (factor.saturating_mul(p.min_size()), None),
            TypeRef::Struct(_) if factor == 1 => (0, Some(self.elem_min(ty))),
            TypeRef::Struct(_) => (0, Some(format!("{factor} * {}", self.elem_min(ty)))),
        }
    }

    /// [`Self::min_terms`] as one expression.
    fn min_expr(&self, ty: &TypeRef, dims: &[Dim]) -> String {
        match self.min_terms(ty, dims) {
            (c, None) => c.to_string(),
            (0, Some(e)) => e,
            (c, Some(e)) => format!("{c} + {e}"),
        }
    }

    /// Expression for the encoded length of `v` (a reference) with dims `dims`.
    fn len_expr(&self, ty: &TypeRef, dims: &[Dim], v: &str, depth: usize) -> String {
        let fixed_elem = match ty {
            TypeRef::Primitive(p) => p.fixed_size(),
            TypeRef::Struct(_) => None,
        };
        let all_fixed = dims.iter().all(|d| matches!(d, Dim::Fixed { .. }));
        if let (Some(sz), true) = (fixed_elem, all_fixed) {
            let n: usize = dims
                .iter()
                .map(|d| {
                    if let Dim::Fixed { size, .. } = d {
                        *size
                    } else {
                        1
                    }
                })
                .fold(1usize, |a, b| a.saturating_mul(b));
            return format!("{}", n.saturating_mul(sz));
        }
        match dims.first() {
            None => format!("{v}.payload_len()"),
            Some(_) => {
                let inner_fixed = fixed_elem.is_some()
                    && dims[1..].iter().all(|d| matches!(d, Dim::Fixed { .. }));
                if inner_fixed {
                    let inner = self.len_expr(ty, &dims[1..], "_unused", depth + 1);
                    if inner == "1" {
                        format!("{v}.len()")
                    } else {
                        format!("{v}.len() * {inner}")
                    }
                } else {
                    let x = format!("x{depth}");
                    let inner = self.len_expr(ty, &dims[1..], &x, depth + 1);
                    format!("{v}.iter().map(|{x}| {inner}).sum::<usize>()")
                }
            }
        }
    }

    fn is_byte(ty: &TypeRef) -> bool {
        matches!(ty, TypeRef::Primitive(Primitive::Byte))
    }

    fn encode_stmts(
        &self,
        out: &mut String,
        m: &Member,
        dims: &[Dim],
        v: &str,
        depth: usize,
        indent: &str,
    ) {
        let rt = self.rt;
        let f = &m.name;
        if let Some(d) = dims.first() {
            if let Dim::Var(n) = d {
                let _ = writeln!(
                    out,
                    "{indent}{rt}::wire::check_len({}, {v}.len(), TYPE, \"{f}\")?;",
                    self.len_field(n)
                );
            }
            if dims.len() == 1 && Self::is_byte(&m.ty) {
                let _ = writeln!(out, "{indent}buf.extend_from_slice(&{v}[..]);");
                return;
            }
            let x = format!("v{}", depth + 1);
            let _ = writeln!(out, "{indent}for {x} in {v}.iter() {{");
            self.encode_stmts(out, m, &dims[1..], &x, depth + 1, &format!("{indent}    "));
            let _ = writeln!(out, "{indent}}}");
        } else {
            let _ = writeln!(
                out,
                "{indent}{rt}::wire::Codec::encode_payload({v}, buf, TYPE, \"{f}\")?;"
            );
        }
    }

    fn decode_stmts(
        &self,
        out: &mut String,
        m: &Member,
        dims: &[Dim],
        v: &str,
        depth: usize,
        indent: &str,
    ) {
        let rt = self.rt;
        let f = &m.name;
        if let Some(d) = dims.first() {
            match d {
                Dim::Var(n) => {
                    let unit = self.min_expr(&m.ty, &dims[1..]);
                    let _ = writeln!(
                        out,
                        "{indent}let len = r.array_len({}, {unit}, TYPE, \"{f}\")?;",
                        self.len_field(n)
                    );
                    if dims.len() == 1 && Self::is_byte(&m.ty) {
                        let _ = writeln!(out, "{indent}{v}.clear();");
                        let _ = writeln!(
                            out,
                            "{indent}{v}.extend_from_slice(r.take(len, TYPE, \"{f}\")?);"
                        );
                        return;
                    }
                    let _ = writeln!(
                        out,
                        "{indent}{v}.resize_with(len, ::core::default::Default::default);"
                    );
                }
                Dim::Fixed { size, .. } => {
                    if dims.len() == 1 && Self::is_byte(&m.ty) {
                        let _ = writeln!(
                            out,
                            "{indent}{v}.copy_from_slice(r.take({size}, TYPE, \"{f}\")?);"
                        );
                        return;
                    }
                }
            }
            let x = format!("v{}", depth + 1);
            let _ = writeln!(out, "{indent}for {x} in {v}.iter_mut() {{");
            self.decode_stmts(out, m, &dims[1..], &x, depth + 1, &format!("{indent}    "));
            let _ = writeln!(out, "{indent}}}");
        } else {
            let _ = writeln!(
                out,
                "{indent}{rt}::wire::Codec::decode_payload_into({v}, r, TYPE, \"{f}\")?;"
            );
        }
    }
}

fn const_literal(ty: Primitive, v: &ConstValue) -> String {
    match (ty, v) {
        (Primitive::Float, ConstValue::Float(x)) => float_lit(*x as f32 as f64, "f32"),
        (_, ConstValue::Float(x)) => float_lit(*x, "f64"),
        (_, ConstValue::Int(i)) => i.to_string(),
    }
}

fn float_lit(x: f64, ty: &str) -> String {
    if x.is_nan() {
        format!("{ty}::NAN")
    } else if x == f64::INFINITY {
        format!("{ty}::INFINITY")
    } else if x == f64::NEG_INFINITY {
        format!("{ty}::NEG_INFINITY")
    } else if ty == "f32" {
        format!("{:?}", x as f32)
    } else {
        format!("{x:?}")
    }
}

fn gen_struct(schema: &Schema, s: &Struct, opts: &GenOptions, out: &mut String, indent: &str) {
    let rt = opts.runtime.as_str();
    let ctx = Ctx {
        rt,
        pkg: &s.name.package,
        s,
    };
    let name = rust_struct_name(&s.name.name);
    let full = s.name.full();
    let fp = schema
        .index_of(&s.name)
        .map(|i| schema.fingerprint_at(i))
        .unwrap_or(0);
    let file = std::path::Path::new(&s.file)
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();

    push_doc(out, indent, &s.doc);
    if !s.doc.is_empty() {
        let _ = writeln!(out, "{indent}///");
    }
    let _ = writeln!(
        out,
        "{indent}/// LCM type `{full}` (fingerprint `{fp:#018x}`), generated from `{file}`."
    );
    let big_array = s.members.iter().any(|m| {
        m.dims
            .iter()
            .any(|d| matches!(d, Dim::Fixed { size, .. } if *size > 32))
    });
    if big_array {
        let _ = writeln!(out, "{indent}#[derive(Debug, Clone, PartialEq)]");
    } else {
        let _ = writeln!(out, "{indent}#[derive(Debug, Clone, PartialEq, Default)]");
    }
    let _ = writeln!(out, "{indent}#[allow(non_snake_case)]");
    let _ = writeln!(out, "{indent}pub struct {name} {{");
    for m in &s.members {
        let fi = format!("{indent}    ");
        push_doc(out, &fi, &m.doc);
        let dims: Vec<String> = m
            .dims
            .iter()
            .map(|d| match d {
                Dim::Fixed { text, .. } => format!("[{text}]"),
                Dim::Var(n) => format!("[{n}]"),
            })
            .collect();
        let lcm_ty = match &m.ty {
            TypeRef::Primitive(p) => p.lcm_name().to_string(),
            TypeRef::Struct(q) => q.full(),
        };
        if !m.doc.is_empty() {
            let _ = writeln!(out, "{fi}///");
        }
        let _ = writeln!(out, "{fi}/// LCM: `{lcm_ty} {}{}`.", m.name, dims.join(""));
        let _ = writeln!(out, "{fi}pub {}: {},", ident(&m.name), ctx.member_type(m));
    }
    let _ = writeln!(out, "{indent}}}\n");

    if big_array {
        let _ = writeln!(out, "{indent}impl ::core::default::Default for {name} {{");
        let _ = writeln!(out, "{indent}    fn default() -> Self {{");
        let _ = writeln!(out, "{indent}        Self {{");
        for m in &s.members {
            let _ = writeln!(
                out,
                "{indent}            {}: {},",
                ident(&m.name),
                ctx.default_expr(&m.dims)
            );
        }
        let _ = writeln!(out, "{indent}        }}\n{indent}    }}\n{indent}}}\n");
    }
    gen_constants(s, &name, out, indent);
    gen_codec(&ctx, &name, &full, out, indent);
    gen_message_impl(rt, &name, &full, fp, out, indent);
}

/// The `impl` block of the struct's LCM constants (none when it has none).
fn gen_constants(s: &Struct, name: &str, out: &mut String, indent: &str) {
    if !s.constants.is_empty() {
        let _ = writeln!(
            out,
            "{indent}#[allow(non_upper_case_globals, clippy::approx_constant)]"
        );
        let _ = writeln!(out, "{indent}impl {name} {{");
        for c in &s.constants {
            push_doc(out, &format!("{indent}    "), &c.doc);
            if !c.doc.is_empty() {
                let _ = writeln!(out, "{indent}    ///");
            }
            let _ = writeln!(
                out,
                "{indent}    /// LCM: `const {} {} = {}`.",
                c.ty.lcm_name(),
                c.name,
                c.text
            );
            let _ = writeln!(
                out,
                "{indent}    pub const {}: {} = {};",
                ident(&c.name),
                c.ty.rust_type(),
                const_literal(c.ty, &c.value)
            );
        }
        let _ = writeln!(out, "{indent}}}\n");
    }
}

/// `impl Codec`: the payload's minimum size, length, encoder and decoder.
fn gen_codec(ctx: &Ctx<'_>, name: &str, full: &str, out: &mut String, indent: &str) {
    let rt = ctx.rt;
    let s = ctx.s;
    let mut min_const = 0usize;
    let mut min_terms = Vec::new();
    for m in &s.members {
        let (c, e) = ctx.min_terms(&m.ty, &m.dims);
        min_const = min_const.saturating_add(c);
        min_terms.extend(e);
    }
    let mut min = vec![min_const.to_string()];
    min.extend(min_terms);
    let _ = writeln!(
        out,
        "{indent}#[allow(clippy::too_many_lines, reason = \"generated: one block per LCM member\")]"
    );
    let _ = writeln!(out, "{indent}impl {rt}::wire::Codec for {name} {{");
    let _ = writeln!(
        out,
        "{indent}    const MIN_SIZE: usize = {};",
        min.join(" + ")
    );
    let _ = writeln!(out, "{indent}    #[inline]");
    let _ = writeln!(out, "{indent}    fn payload_len(&self) -> usize {{");
    let _ = writeln!(out, "{indent}        #[allow(unused_imports)]");
    let _ = writeln!(out, "{indent}        use {rt}::wire::Codec as _;");
    let mut len_const = 0usize;
    let mut len_terms = Vec::new();
    for m in &s.members {
        let v = format!("self.{}", ident(&m.name));
        let e = ctx.len_expr(&m.ty, &m.dims, &v, 0);
        match e.parse::<usize>() {
            Ok(c) => len_const = len_const.saturating_add(c),
            Err(_) => len_terms.push(e),
        }
    }
    let _ = writeln!(out, "{indent}        {len_const}");
    for e in len_terms {
        let _ = writeln!(out, "{indent}            + {e}");
    }
    let _ = writeln!(out, "{indent}    }}");
    let encode = format!("fn encode_payload(&self, buf: &mut ::std::vec::Vec<u8>, _type_name: &'static str, _field: &'static str) -> ::core::result::Result<(), {rt}::EncodeError>");
    gen_payload_fn(
        out,
        indent,
        &encode,
        full,
        "buf",
        &s.members,
        |out, m, i| {
            let _ = writeln!(out, "{i}let v0 = &self.{};", ident(&m.name));
            ctx.encode_stmts(out, m, &m.dims, "v0", 0, i);
        },
    );
    let decode = format!("fn decode_payload_into(&mut self, r: &mut {rt}::wire::Reader<'_>, _type_name: &'static str, _field: &'static str) -> ::core::result::Result<(), {rt}::DecodeError>");
    gen_payload_fn(out, indent, &decode, full, "r", &s.members, |out, m, i| {
        let _ = writeln!(out, "{i}let v0 = &mut self.{};", ident(&m.name));
        ctx.decode_stmts(out, m, &m.dims, "v0", 0, i);
    });
    let _ = writeln!(out, "{indent}}}\n");
}

/// One payload function of `impl Codec`: `signature`, then a block per member written by
/// `member(out, member, indent)`, then `Ok(())`; `io` is the buffer or reader argument.
fn gen_payload_fn(
    out: &mut String,
    indent: &str,
    signature: &str,
    full: &str,
    io: &str,
    members: &[Member],
    mut member: impl FnMut(&mut String, &Member, &str),
) {
    let i2 = format!("{indent}        ");
    let i3 = format!("{i2}    ");
    let _ = writeln!(out, "{indent}    #[inline]");
    let _ = writeln!(out, "{indent}    {signature} {{");
    let _ = writeln!(out, "{i2}const TYPE: &str = \"{full}\";");
    let _ = writeln!(out, "{i2}let _ = (&{io}, TYPE);");
    for m in members {
        let _ = writeln!(out, "{i2}{{");
        member(out, m, &i3);
        let _ = writeln!(out, "{i2}}}");
    }
    let _ = writeln!(out, "{i2}Ok(())");
    let _ = writeln!(out, "{indent}    }}");
}

/// `impl LcmMessage`: type name, fingerprint, whole-message encode and decode.
fn gen_message_impl(rt: &str, name: &str, full: &str, fp: u64, out: &mut String, indent: &str) {
    let _ = writeln!(out, "{indent}impl {rt}::LcmMessage for {name} {{");
    let _ = writeln!(
        out,
        "{indent}    const TYPE_NAME: &'static str = \"{full}\";"
    );
    let _ = writeln!(out, "{indent}    const FINGERPRINT: u64 = {fp:#018x};");
    let _ = writeln!(out, "{indent}    #[inline]");
    let _ = writeln!(out, "{indent}    fn encoded_size(&self) -> usize {{ 8 + {rt}::wire::Codec::payload_len(self) }}");
    let _ = writeln!(out, "{indent}    #[inline]");
    let _ = writeln!(
        out,
        "{indent}    fn encode_into(&self, buf: &mut ::std::vec::Vec<u8>) -> ::core::result::Result<(), {rt}::EncodeError> {{ {rt}::wire::encode_message(self, buf) }}"
    );
    let _ = writeln!(
        out,
        "{indent}    fn decode(buf: &[u8]) -> ::core::result::Result<Self, {rt}::DecodeError> {{ let mut m = <Self as ::core::default::Default>::default(); {rt}::wire::decode_message_into(&mut m, buf)?; Ok(m) }}"
    );
    let _ = writeln!(out, "{indent}    #[inline]");
    let _ = writeln!(
        out,
        "{indent}    fn decode_into(&mut self, buf: &[u8]) -> ::core::result::Result<(), {rt}::DecodeError> {{ {rt}::wire::decode_message_into(self, buf) }}"
    );
    let _ = writeln!(out, "{indent}}}\n");
}

#[derive(Default)]
struct ModTree<'a> {
    structs: Vec<&'a Struct>,
    children: BTreeMap<String, ModTree<'a>>,
}

fn emit_tree(
    schema: &Schema,
    tree: &ModTree<'_>,
    path: &str,
    opts: &GenOptions,
    out: &mut String,
    indent: &str,
) {
    for s in &tree.structs {
        gen_struct(schema, s, opts, out, indent);
    }
    for (seg, child) in &tree.children {
        let pkg = if path.is_empty() {
            seg.clone()
        } else {
            format!("{path}.{seg}")
        };
        let _ = writeln!(out, "{indent}/// LCM package `{pkg}`.");
        let _ = writeln!(out, "{indent}pub mod {} {{", ident(seg));
        emit_tree(schema, child, &pkg, opts, out, &format!("{indent}    "));
        let _ = writeln!(out, "{indent}}}\n");
    }
}

pub(crate) fn generate(schema: &Schema, opts: &GenOptions) -> String {
    let mut tree = ModTree::default();
    for s in schema.structs() {
        let mut node = &mut tree;
        for seg in package_segments(&s.name.package) {
            node = node.children.entry(seg.to_string()).or_default();
        }
        node.structs.push(s);
    }
    let mut out = String::from("// @generated by lcm_codegen from .lcm files. Do not edit.\n\n");
    emit_tree(schema, &tree, "", opts, &mut out, "");
    let rt = &opts.runtime;
    out.push_str("/// Every generated type: (full LCM type name, fingerprint).\n");
    out.push_str("pub const MESSAGE_TYPES: &[(&str, u64)] = &[\n");
    for s in schema.structs() {
        let mut path: Vec<String> = package_segments(&s.name.package)
            .iter()
            .map(|p| ident(p))
            .collect();
        path.push(rust_struct_name(&s.name.name));
        let _ = writeln!(
            out,
            "    (\"{}\", <{} as {rt}::LcmMessage>::FINGERPRINT),",
            s.name.full(),
            path.join("::")
        );
    }
    out.push_str("];\n");
    out
}
