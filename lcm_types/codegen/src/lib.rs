//! Parser and Rust code generator for the LCM type language (`.lcm` files).
//!
//! The generated code has the exact lcm-gen wire format (big-endian, strings as int32
//! length including the NUL, then the bytes and the NUL; booleans as int8; nested structs
//! without their own fingerprint) and lcm-gen's fingerprints (see [`hash`]). It relies on
//! the runtime support of the `lcm_types` crate (`lcm_types::wire`, `lcm_types::LcmMessage`).
//!
//! Naming: one Rust module per LCM package (dots nest modules); struct name is the CamelCase
//! of the LCM name with a trailing `_t` dropped (`robot_state_t` -> `RobotState`); fields keep
//! their LCM names (Rust keywords as raw identifiers); fixed dimensions become `[T; N]`,
//! variable ones `Vec<T>` (outermost first: `double a[3][n]` -> `[Vec<f64>; 3]`); constants
//! become associated consts.
//!
//! ```no_run
//! let code = lcm_codegen::generate(&["lcm/robot_state_t.lcm"], &lcm_codegen::GenOptions::default())?;
//! # Ok::<(), lcm_codegen::CodegenError>(())
//! ```

pub mod ast;
mod gen;
pub mod hash;
mod parse;

use std::collections::HashMap;
use std::path::Path;

pub use ast::{ConstValue, Constant, Dim, Member, Primitive, QualifiedName, Struct, TypeRef};
pub use parse::parse_str;

/// Why `.lcm` input could not be turned into Rust.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CodegenError {
    /// A file could not be read.
    #[error("{path}: {message}")]
    Io { path: String, message: String },
    /// Syntax error.
    #[error("{file}:{line}: {message}")]
    Parse {
        file: String,
        line: usize,
        message: String,
    },
    /// Well-formed but not valid (unknown type, name clash, recursive by-value type, ...).
    #[error("{file}:{line}: {message}")]
    Semantic {
        file: String,
        line: usize,
        message: String,
    },
}

/// Options of the Rust back end.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GenOptions {
    /// Path of the runtime crate in the generated code (it must provide `LcmMessage`,
    /// `DecodeError`, `EncodeError` and `wire`).
    pub runtime: String,
}

impl Default for GenOptions {
    fn default() -> Self {
        Self {
            runtime: "::lcm_types".to_string(),
        }
    }
}

/// Reads and parses one `.lcm` file.
pub fn parse_file(path: impl AsRef<Path>) -> Result<Vec<Struct>, CodegenError> {
    let path = path.as_ref();
    let src = std::fs::read_to_string(path).map_err(|e| CodegenError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    parse_str(&src, &path.display().to_string())
}

/// A validated set of LCM structs with their fingerprints.
#[derive(Debug, Clone)]
pub struct Schema {
    structs: Vec<Struct>,
    fingerprints: Vec<u64>,
    index: HashMap<QualifiedName, usize>,
}

const RESERVED: &[&str] = &["self", "Self", "super", "crate", "_"];
const KEYWORDS: &[&str] = &[
    "as", "break", "const", "continue", "else", "enum", "extern", "false", "fn", "for", "if",
    "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub", "ref", "return", "static",
    "struct", "trait", "true", "type", "unsafe", "use", "where", "while", "async", "await", "dyn",
    "abstract", "become", "box", "do", "final", "macro", "override", "priv", "typeof", "unsized",
    "virtual", "yield", "try", "gen",
];

/// Rust identifier for an LCM name (raw identifier for keywords); `None` if unrepresentable.
pub(crate) fn rust_ident(name: &str) -> Option<String> {
    if RESERVED.contains(&name) {
        None
    } else if KEYWORDS.contains(&name) {
        Some(format!("r#{name}"))
    } else {
        Some(name.to_string())
    }
}

/// Rust struct name of an LCM struct: CamelCase, trailing `_t` dropped.
pub fn rust_struct_name(lcm_name: &str) -> String {
    let base = lcm_name
        .strip_suffix("_t")
        .filter(|b| !b.is_empty())
        .unwrap_or(lcm_name);
    let mut out = String::new();
    for part in base.split('_').filter(|p| !p.is_empty()) {
        let mut cs = part.chars();
        if let Some(c) = cs.next() {
            out.extend(c.to_uppercase());
            out.push_str(cs.as_str());
        }
    }
    if out.is_empty() || out.starts_with(|c: char| c.is_ascii_digit()) {
        out.insert(0, 'T');
    }
    out
}

impl Schema {
    /// Validates `structs` (unique names, known member types, no by-value recursion, Rust
    /// names representable and unique) and computes every fingerprint.
    pub fn new(structs: Vec<Struct>) -> Result<Self, CodegenError> {
        let index = index_names(&structs)?;
        check_member_types(&structs, &index)?;
        check_by_value_cycles(&structs, &index)?;
        let resolve = |t: &TypeRef| match t {
            TypeRef::Struct(q) => index.get(q).copied(),
            TypeRef::Primitive(_) => None,
        };
        let fingerprints = (0..structs.len())
            .map(|i| hash::fingerprint(&structs, i, &resolve))
            .collect();
        Ok(Self {
            structs,
            fingerprints,
            index,
        })
    }

    /// Parses every file and validates them together (types may reference each other across files).
    pub fn from_files<P: AsRef<Path>>(paths: &[P]) -> Result<Self, CodegenError> {
        let mut all = Vec::new();
        for p in paths {
            all.extend(parse_file(p)?);
        }
        Self::new(all)
    }

    /// The structs, in input order.
    pub fn structs(&self) -> &[Struct] {
        &self.structs
    }

    /// lcm-gen fingerprint of a type by its full name (`"walking.robot_state_t"`).
    pub fn fingerprint(&self, full_name: &str) -> Option<u64> {
        let q = match full_name.rsplit_once('.') {
            Some((p, n)) => QualifiedName {
                package: p.to_string(),
                name: n.to_string(),
            },
            None => QualifiedName {
                package: String::new(),
                name: full_name.to_string(),
            },
        };
        self.index.get(&q).map(|&i| self.fingerprints[i])
    }

    pub(crate) fn index_of(&self, q: &QualifiedName) -> Option<usize> {
        self.index.get(q).copied()
    }

    pub(crate) fn fingerprint_at(&self, i: usize) -> u64 {
        self.fingerprints[i]
    }

    /// Rust source of every struct (one module per package), for `include!`.
    pub fn generate_rust(&self, opts: &GenOptions) -> String {
        gen::generate(self, opts)
    }
}

/// Parses, validates and generates Rust for the given `.lcm` files.
pub fn generate<P: AsRef<Path>>(paths: &[P], opts: &GenOptions) -> Result<String, CodegenError> {
    Ok(Schema::from_files(paths)?.generate_rust(opts))
}

/// A semantic error of `s` at `line`.
fn sem(s: &Struct, line: usize, message: String) -> CodegenError {
    CodegenError::Semantic {
        file: s.file.clone(),
        line,
        message,
    }
}

/// Unique type names, Rust names representable and unique: the index of each type.
fn index_names(structs: &[Struct]) -> Result<HashMap<QualifiedName, usize>, CodegenError> {
    let mut index = HashMap::new();
    let mut rust_names: HashMap<(String, String), usize> = HashMap::new();
    for (i, s) in structs.iter().enumerate() {
        if let Some(&j) = index.get(&s.name) {
            let o: &Struct = &structs[j];
            return Err(sem(
                s,
                s.line,
                format!(
                    "duplicate type {} (first declared at {}:{})",
                    s.name.full(),
                    o.file,
                    o.line
                ),
            ));
        }
        index.insert(s.name.clone(), i);
        let rn = rust_struct_name(&s.name.name);
        if rn == "Self" {
            return Err(sem(
                s,
                s.line,
                format!("type name {} maps to the Rust keyword Self", s.name.full()),
            ));
        }
        if let Some(&j) = rust_names.get(&(s.name.package.clone(), rn.clone())) {
            return Err(sem(
                s,
                s.line,
                format!(
                    "types {} and {} both map to Rust name {rn}",
                    structs[j].name.full(),
                    s.name.full()
                ),
            ));
        }
        rust_names.insert((s.name.package.clone(), rn), i);
        for seg in s.name.package.split('.').filter(|p| !p.is_empty()) {
            if rust_ident(seg).is_none() {
                return Err(sem(
                    s,
                    s.line,
                    format!("package segment '{seg}' cannot be a Rust module name"),
                ));
            }
        }
        for m in &s.members {
            if rust_ident(&m.name).is_none() {
                return Err(sem(
                    s,
                    m.line,
                    format!("member name '{}' cannot be a Rust field name", m.name),
                ));
            }
        }
        for c in &s.constants {
            if rust_ident(&c.name).is_none() {
                return Err(sem(
                    s,
                    c.line,
                    format!("constant name '{}' cannot be a Rust constant name", c.name),
                ));
            }
        }
    }
    Ok(index)
}

/// Every member's struct type is declared.
fn check_member_types(
    structs: &[Struct],
    index: &HashMap<QualifiedName, usize>,
) -> Result<(), CodegenError> {
    for s in structs {
        for m in &s.members {
            if let TypeRef::Struct(q) = &m.ty {
                if !index.contains_key(q) {
                    return Err(sem(
                        s,
                        m.line,
                        format!(
                            "unknown type {} of member {}.{}",
                            q.full(),
                            s.name.full(),
                            m.name
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
}

/// No type contains itself by value (not through a variable-length array): an infinite type.
fn check_by_value_cycles(
    structs: &[Struct],
    index: &HashMap<QualifiedName, usize>,
) -> Result<(), CodegenError> {
    // By-value recursion (not through a variable-length array) would be an infinite type.
    fn by_value_cycle(
        structs: &[Struct],
        index: &HashMap<QualifiedName, usize>,
        i: usize,
        path: &mut Vec<usize>,
    ) -> Option<Vec<usize>> {
        if let Some(p) = path.iter().position(|&x| x == i) {
            return Some(path[p..].to_vec());
        }
        path.push(i);
        for m in &structs[i].members {
            if let (TypeRef::Struct(q), false) =
                (&m.ty, m.dims.iter().any(|d| matches!(d, Dim::Var(_))))
            {
                if let Some(c) = by_value_cycle(structs, index, index[q], path) {
                    return Some(c);
                }
            }
        }
        path.pop();
        None
    }
    for i in 0..structs.len() {
        if let Some(cycle) = by_value_cycle(structs, index, i, &mut Vec::new()) {
            let names: Vec<String> = cycle.iter().map(|&j| structs[j].name.full()).collect();
            let s = &structs[i];
            return Err(sem(
                s,
                s.line,
                format!(
                    "types contain each other by value (infinite size): {}",
                    names.join(" -> ")
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn schema(src: &str) -> Result<Schema, CodegenError> {
        Schema::new(parse_str(src, "t.lcm")?)
    }

    fn err(src: &str) -> String {
        match schema(src) {
            Ok(_) => panic!("expected an error for:\n{src}"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn struct_names() {
        assert_eq!(rust_struct_name("robot_state_t"), "RobotState");
        assert_eq!(rust_struct_name("sole_wrench_t"), "SoleWrench");
        assert_eq!(rust_struct_name("imu_t"), "Imu");
        assert_eq!(rust_struct_name("pose3d"), "Pose3d");
        assert_eq!(rust_struct_name("IMU_t"), "IMU");
        assert_eq!(rust_struct_name("_t"), "T");
    }

    #[test]
    fn parses_members_dims_consts_and_comments() {
        let s = schema(
            "// file comment\npackage a.b;\n/** Doc\n * of s */\nstruct s_t {\n  const int32_t A = 0x10, B = -010; // trailing\n  const double D = 1.5e-3;\n  int16_t n, m;\n  double x[3][n], y; // both\n  // leading\n  c.d.e_t q[m];\n}\n",
        );
        let s = match s {
            Err(CodegenError::Semantic { message, .. }) => {
                assert!(message.contains("unknown type c.d.e_t"), "{message}");
                None
            }
            other => Some(other),
        };
        assert!(s.is_none());
        let src = "package a.b;\n/** Doc\n * of s */\nstruct s_t {\n  const int32_t A = 0x10, B = -010; // trailing\n  const double D = 1.5e-3;\n  int16_t n, m;\n  double x[3][n], y; // both\n  // leading\n  e_t q[m];\n}\nstruct e_t { byte b[0x2]; }\n";
        let sc = schema(src).unwrap();
        let s = &sc.structs()[0];
        assert_eq!(s.name.full(), "a.b.s_t");
        assert_eq!(s.doc, vec!["Doc".to_string(), "of s".to_string()]);
        assert_eq!(s.constants.len(), 3);
        assert_eq!(s.constants[0].value, ConstValue::Int(16));
        assert_eq!(
            s.constants[1].value,
            ConstValue::Int(-8),
            "strtoll base 0: leading 0 is octal"
        );
        assert_eq!(s.constants[0].doc, vec!["trailing".to_string()]);
        assert_eq!(s.constants[2].value, ConstValue::Float(1.5e-3));
        let names: Vec<&str> = s.members.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, ["n", "m", "x", "y", "q"]);
        assert_eq!(
            s.members[2].dims,
            vec![
                Dim::Fixed {
                    size: 3,
                    text: "3".into()
                },
                Dim::Var("n".into())
            ]
        );
        assert!(s.members[3].dims.is_empty());
        assert_eq!(s.members[2].doc, vec!["both".to_string()]);
        assert_eq!(s.members[3].doc, vec!["both".to_string()]);
        assert_eq!(s.members[4].doc, vec!["leading".to_string()]);
        assert_eq!(
            s.members[4].ty,
            TypeRef::Struct(QualifiedName {
                package: "a.b".into(),
                name: "e_t".into()
            })
        );
        assert_eq!(
            sc.structs()[1].members[0].dims,
            vec![Dim::Fixed {
                size: 2,
                text: "0x2".into()
            }]
        );
        let code = sc.generate_rust(&GenOptions::default());
        assert!(code.contains("pub mod a {"), "{code}");
        assert!(code.contains("pub mod b {"));
        assert!(code.contains("pub x: [::std::vec::Vec<f64>; 3],"));
        assert!(code.contains("pub q: ::std::vec::Vec<E>,"));
        assert!(code.contains("pub b: [u8; 2],"));
        assert!(code.contains("pub const A: i32 = 16;"));
        assert!(code.contains("pub const D: f64 = 0.0015;"));
        assert!(code.contains("(\"a.b.s_t\", <a::b::S as ::lcm_types::LcmMessage>::FINGERPRINT),"));
    }

    #[test]
    fn keywords_become_raw_identifiers_and_cross_package_paths_are_relative() {
        let a = parse_str("package p.q; struct x_t { int8_t type; r.y_t y; }", "a.lcm").unwrap();
        let b = parse_str(
            "package r; struct y_t { p.q.x_t xs[0]; int8_t n; p.q.x_t v[n]; }",
            "b.lcm",
        );
        // Fixed size 0 is illegal (lcm-gen: "Constant array size must be > 0").
        assert!(b.unwrap_err().to_string().starts_with("b.lcm:1:"));
        let b = parse_str("package r; struct y_t { int8_t n; p.q.x_t v[n]; }", "b.lcm").unwrap();
        let sc = Schema::new([a, b].concat()).unwrap();
        let code = sc.generate_rust(&GenOptions::default());
        assert!(code.contains("pub r#type: i8,"), "{code}");
        assert!(code.contains("pub y: super::super::r::Y,"));
        assert!(code.contains("pub v: ::std::vec::Vec<super::p::q::X>,"));
    }

    #[test]
    fn errors_name_file_and_line() {
        let cases: &[(&str, &str)] = &[
            (
                "struct a_t {\n int32_t x\n}",
                "t.lcm:3: expected ',' or ';' after member, found '}'",
            ),
            (
                "struct a_t {\n double x[n];\n}",
                "t.lcm:2: unknown array size 'n' of x",
            ),
            (
                "struct a_t {\n double n;\n double x[n];\n}",
                "t.lcm:3: array dimension 'n' of x must be an integer type",
            ),
            (
                "struct a_t {\n int8_t x;\n int16_t x;\n}",
                "t.lcm:3: duplicate member name 'x'",
            ),
            (
                "struct a_t {\n const int8_t A = 128;\n}",
                "t.lcm:2: value 128 of A is out of range for int8_t",
            ),
            (
                "struct a_t {\n const string S = 1;\n}",
                "t.lcm:2: invalid type for const",
            ),
            (
                "struct a_t {\n const int32_t A = 1.5;\n}",
                "t.lcm:2: expected integer value",
            ),
            (
                "struct a_t {\n int x;\n}",
                "t.lcm:2: 'int' is not an LCM type",
            ),
            ("struct a_t {\n b_t x;\n}", "t.lcm:2: unknown type b_t"),
            (
                "struct a_t { int8_t x; }\n\nstruct a_t { int8_t y; }",
                "t.lcm:3: duplicate type a_t",
            ),
            (
                "struct a_t { b_t b; }\nstruct b_t { a_t a; }",
                "t.lcm:1: types contain each other by value",
            ),
            (
                "struct a_t { int8_t self; }",
                "t.lcm:1: member name 'self' cannot be a Rust field name",
            ),
            (
                "package p;\nfoo",
                "t.lcm:2: expected 'package' or 'struct', found 'foo'",
            ),
            ("struct a_t {\n int8_t x;\n", "t.lcm:2: end of file"),
            (
                "/* never closed\n struct",
                "t.lcm:1: unterminated /* comment",
            ),
            (
                "struct a_t { int8_t x[3; }",
                "t.lcm:1: expected ']', found ';'",
            ),
            (
                "struct a_t { int8_t 9x; }",
                "t.lcm:1: invalid member name '9x'",
            ),
            ("enum e { A, B }", "t.lcm:1: enums are not supported"),
        ];
        for (src, want) in cases {
            let e = err(src);
            assert!(
                e.starts_with(want),
                "for {src:?}: got {e:?}, want prefix {want:?}"
            );
        }
    }

    #[test]
    fn hash_primitives_follow_lcm_gen() {
        // Empty struct: the seed itself, rotated.
        let sc = schema("struct e_t { }").unwrap();
        assert_eq!(hash::base_hash(&sc.structs()[0]), 0x1234_5678);
        assert_eq!(sc.fingerprint("e_t"), Some(0x1234_5678u64.rotate_left(1)));
        // Renaming a nested type does not change the hash; renaming a member does.
        let a = schema("struct o_t { i_t x; } struct i_t { int8_t v; }").unwrap();
        let b = schema("struct o_t { j_t x; } struct j_t { int8_t v; }").unwrap();
        let c = schema("struct o_t { i_t y; } struct i_t { int8_t v; }").unwrap();
        assert_eq!(a.fingerprint("o_t"), b.fingerprint("o_t"));
        assert_ne!(a.fingerprint("o_t"), c.fingerprint("o_t"));
        // Dimension text, not value, is hashed (lcm-gen hashes the token).
        let d = schema("struct o_t { int8_t v[16]; }").unwrap();
        let e = schema("struct o_t { int8_t v[0x10]; }").unwrap();
        assert_ne!(d.fingerprint("o_t"), e.fingerprint("o_t"));
    }
}
