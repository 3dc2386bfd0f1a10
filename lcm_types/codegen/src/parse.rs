//! Tokenizer and recursive-descent parser of the LCM type language.
//!
//! Grammar (as accepted by lcm-gen, without the deprecated `enum`):
//! ```text
//! file    := ( "package" NAME ";" | struct )*
//! struct  := "struct" NAME "{" ( const | member )* "}"
//! const   := "const" TYPE NAME "=" VALUE ( "," NAME "=" VALUE )* ";"
//! member  := TYPE NAME dims ( "," NAME dims )* ";"
//! dims    := ( "[" ( INTEGER | NAME ) "]" )*
//! ```
//! Comments are `// ...` and `/* ... */`; they become doc comments of the next
//! declaration, or of the previous member when they follow it on the same line.

use crate::ast::{ConstValue, Constant, Dim, Member, Primitive, QualifiedName, Struct, TypeRef};
use crate::CodegenError;

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Word(String),
    Punct(char),
    Comment(String),
}

#[derive(Debug, Clone)]
struct Token {
    tok: Tok,
    line: usize,
}

fn is_punct(c: char) -> bool {
    matches!(c, '{' | '}' | '[' | ']' | ';' | ',' | '=')
}

fn tokenize(src: &str, file: &str) -> Result<Vec<Token>, CodegenError> {
    let chars: Vec<char> = src.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    let mut line = 1;
    while i < chars.len() {
        let c = chars[i];
        if c == '\n' {
            line += 1;
            i += 1;
        } else if c.is_whitespace() {
            i += 1;
        } else if c == '/' && chars.get(i + 1) == Some(&'/') {
            let start = i + 2;
            let mut j = start;
            while j < chars.len() && chars[j] != '\n' {
                j += 1;
            }
            let text: String = chars[start..j].iter().collect();
            out.push(Token {
                tok: Tok::Comment(text),
                line,
            });
            i = j;
        } else if c == '/' && chars.get(i + 1) == Some(&'*') {
            let start_line = line;
            let start = i + 2;
            let mut j = start;
            loop {
                if j + 1 >= chars.len() {
                    return Err(CodegenError::Parse {
                        file: file.to_string(),
                        line: start_line,
                        message: "unterminated /* comment".to_string(),
                    });
                }
                if chars[j] == '*' && chars[j + 1] == '/' {
                    break;
                }
                if chars[j] == '\n' {
                    line += 1;
                }
                j += 1;
            }
            let text: String = chars[start..j].iter().collect();
            out.push(Token {
                tok: Tok::Comment(text),
                line: start_line,
            });
            i = j + 2;
        } else if is_punct(c) {
            out.push(Token {
                tok: Tok::Punct(c),
                line,
            });
            i += 1;
        } else {
            let start = i;
            let ends_word = |i: usize| {
                chars[i].is_whitespace()
                    || is_punct(chars[i])
                    || (chars[i] == '/' && matches!(chars.get(i + 1), Some('/') | Some('*')))
            };
            while i < chars.len() && !ends_word(i) {
                i += 1;
            }
            out.push(Token {
                tok: Tok::Word(chars[start..i].iter().collect()),
                line,
            });
        }
    }
    Ok(out)
}

/// Cleans one comment's text into doc lines: strips `*` gutters and surrounding blanks.
fn comment_lines(text: &str) -> Vec<String> {
    let mut lines: Vec<String> = text
        .lines()
        .map(|l| {
            let t = l.trim();
            let t = t.strip_prefix('*').unwrap_or(t); // `/** ... */` gutters and `/**`
            t.trim().to_string()
        })
        .collect();
    while lines.first().is_some_and(|l| l.is_empty()) {
        lines.remove(0);
    }
    while lines.last().is_some_and(|l| l.is_empty()) {
        lines.pop();
    }
    lines
}

fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

fn is_type_name(s: &str) -> bool {
    !s.is_empty() && s.split('.').all(is_identifier)
}

/// Parses an integer the way C's `strtoll(s, _, 0)` does: optional sign, `0x` hex, leading-`0` octal.
pub(crate) fn parse_c_integer(s: &str) -> Option<i64> {
    let (neg, body) = match s.as_bytes().first()? {
        b'-' => (true, &s[1..]),
        b'+' => (false, &s[1..]),
        _ => (false, s),
    };
    let (radix, digits) =
        if let Some(h) = body.strip_prefix("0x").or_else(|| body.strip_prefix("0X")) {
            (16, h)
        } else if body.len() > 1 && body.starts_with('0') {
            (8, &body[1..])
        } else {
            (10, body)
        };
    if digits.is_empty() || !digits.chars().all(|c| c.is_digit(radix)) {
        return None;
    }
    let magnitude = i128::from_str_radix(digits, radix).ok()?;
    let v = if neg { -magnitude } else { magnitude };
    i64::try_from(v).ok()
}

struct Parser<'a> {
    toks: Vec<Token>,
    pos: usize,
    file: &'a str,
    /// Comments seen since the last declaration, for the next one.
    pending_doc: Vec<String>,
    /// Line of the last `;` and the members/consts it ended, for trailing comments.
    last_decl_end: Option<(usize, DeclRef)>,
}

#[derive(Clone, Copy)]
enum DeclRef {
    Members { first: usize, count: usize },
    Consts { first: usize, count: usize },
}

impl<'a> Parser<'a> {
    fn err(&self, line: usize, message: impl Into<String>) -> CodegenError {
        CodegenError::Parse {
            file: self.file.to_string(),
            line,
            message: message.into(),
        }
    }

    fn current_line(&self) -> usize {
        self.toks
            .get(self.pos)
            .or_else(|| self.toks.last())
            .map_or(1, |t| t.line)
    }

    /// Collects comments before the next token. Trailing comments on the line of the last
    /// declaration's `;` are attached to that declaration in `s`.
    fn skip_comments(&mut self, s: Option<&mut Struct>) {
        let mut s = s;
        while let Some(Token {
            tok: Tok::Comment(text),
            line,
        }) = self.toks.get(self.pos).cloned()
        {
            self.pos += 1;
            let lines = comment_lines(&text);
            match (self.last_decl_end, s.as_deref_mut()) {
                (Some((end_line, decl)), Some(st)) if end_line == line => match decl {
                    DeclRef::Members { first, count } => {
                        for m in &mut st.members[first..first + count] {
                            m.doc.extend(lines.iter().cloned());
                        }
                    }
                    DeclRef::Consts { first, count } => {
                        for c in &mut st.constants[first..first + count] {
                            c.doc.extend(lines.iter().cloned());
                        }
                    }
                },
                _ => {
                    self.last_decl_end = None;
                    self.pending_doc.extend(lines);
                }
            }
        }
    }

    fn next(&mut self, what: &str) -> Result<Token, CodegenError> {
        self.skip_comments(None);
        match self.toks.get(self.pos).cloned() {
            Some(t) => {
                self.pos += 1;
                Ok(t)
            }
            None => Err(self.err(
                self.current_line(),
                format!("end of file while looking for {what}"),
            )),
        }
    }

    fn word(&mut self, what: &str) -> Result<(String, usize), CodegenError> {
        let t = self.next(what)?;
        match t.tok {
            Tok::Word(w) => Ok((w, t.line)),
            Tok::Punct(c) => Err(self.err(t.line, format!("expected {what}, found '{c}'"))),
            Tok::Comment(_) => Err(self.err(t.line, format!("expected {what}"))),
        }
    }

    fn expect(&mut self, c: char) -> Result<usize, CodegenError> {
        let t = self.next(&format!("'{c}'"))?;
        match t.tok {
            Tok::Punct(p) if p == c => Ok(t.line),
            Tok::Punct(p) => Err(self.err(t.line, format!("expected '{c}', found '{p}'"))),
            Tok::Word(w) => Err(self.err(t.line, format!("expected '{c}', found '{w}'"))),
            Tok::Comment(_) => Err(self.err(t.line, format!("expected '{c}'"))),
        }
    }

    fn peek_punct(&mut self, c: char, s: Option<&mut Struct>) -> bool {
        self.skip_comments(s);
        matches!(self.toks.get(self.pos), Some(Token { tok: Tok::Punct(p), .. }) if *p == c)
    }

    fn parse_file(&mut self) -> Result<Vec<Struct>, CodegenError> {
        let mut package = String::new();
        let mut structs = Vec::new();
        loop {
            self.skip_comments(None);
            if self.pos >= self.toks.len() {
                return Ok(structs);
            }
            let (w, line) = self.word("'package' or 'struct'")?;
            match w.as_str() {
                "package" => {
                    let (name, l) = self.word("package name")?;
                    if !is_type_name(&name) {
                        return Err(self.err(l, format!("invalid package name '{name}'")));
                    }
                    package = name;
                    self.expect(';')?;
                    self.pending_doc.clear();
                }
                "struct" => {
                    let doc = std::mem::take(&mut self.pending_doc);
                    let s = self.parse_struct(&package, line, doc)?;
                    if structs.iter().any(|o: &Struct| o.name == s.name) {
                        return Err(self.err(line, format!("duplicate type {}", s.name.full())));
                    }
                    structs.push(s);
                }
                "enum" => return Err(self.err(line, "enums are not supported (deprecated in LCM)")),
                other => {
                    return Err(self.err(
                        line,
                        format!("expected 'package' or 'struct', found '{other}'"),
                    ))
                }
            }
        }
    }

    fn parse_struct(
        &mut self,
        package: &str,
        line: usize,
        doc: Vec<String>,
    ) -> Result<Struct, CodegenError> {
        let (name, l) = self.word("struct name")?;
        if !is_identifier(&name) {
            return Err(self.err(l, format!("invalid struct name '{name}'")));
        }
        let mut s = Struct {
            name: QualifiedName {
                package: package.to_string(),
                name,
            },
            members: Vec::new(),
            constants: Vec::new(),
            file: self.file.to_string(),
            line,
            doc,
        };
        self.expect('{')?;
        self.last_decl_end = None;
        self.pending_doc.clear();
        loop {
            if self.peek_punct('}', Some(&mut s)) {
                self.pos += 1;
                break;
            }
            let doc = std::mem::take(&mut self.pending_doc);
            let (w, line) = self.word("member type, 'const' or '}'")?;
            if w == "const" {
                self.parse_const(&mut s, doc)?;
            } else if w == "struct" || w == "enum" {
                return Err(self.err(line, format!("nested {w} declarations are not supported")));
            } else {
                self.parse_member(&mut s, &w, line, package, doc)?;
            }
        }
        self.last_decl_end = None;
        self.pending_doc.clear();
        Ok(s)
    }

    fn check_new_name(&self, s: &Struct, name: &str, line: usize) -> Result<(), CodegenError> {
        if !is_identifier(name) {
            return Err(self.err(
                line,
                format!("invalid member name '{name}': must match [a-zA-Z_][a-zA-Z0-9_]*"),
            ));
        }
        if s.members.iter().any(|m| m.name == name) || s.constants.iter().any(|c| c.name == name) {
            return Err(self.err(
                line,
                format!("duplicate member name '{name}' in {}", s.name.full()),
            ));
        }
        Ok(())
    }

    fn parse_const(&mut self, s: &mut Struct, doc: Vec<String>) -> Result<(), CodegenError> {
        let (tyname, line) = self.word("const type")?;
        let ty = Primitive::from_lcm(&tyname)
            .filter(|p| p.is_const_type())
            .ok_or_else(|| {
                self.err(
                    line,
                    format!("invalid type for const: '{tyname}' (int8_t..int64_t, float, double)"),
                )
            })?;
        let first = s.constants.len();
        let mut doc = Some(doc);
        loop {
            let (name, l) = self.word("const name")?;
            self.check_new_name(s, &name, l)?;
            self.expect('=')?;
            let (text, l) = self.word("const value")?;
            let value = if ty.is_integer() {
                let v = parse_c_integer(&text).ok_or_else(|| {
                    self.err(
                        l,
                        format!("expected integer value for {name}, found '{text}'"),
                    )
                })?;
                let (lo, hi) = match ty {
                    Primitive::Int8 => (i8::MIN as i64, i8::MAX as i64),
                    Primitive::Int16 => (i16::MIN as i64, i16::MAX as i64),
                    Primitive::Int32 => (i32::MIN as i64, i32::MAX as i64),
                    _ => (i64::MIN, i64::MAX),
                };
                if v < lo || v > hi {
                    return Err(self.err(
                        l,
                        format!("value {text} of {name} is out of range for {tyname}"),
                    ));
                }
                ConstValue::Int(v)
            } else {
                let v: f64 = text.parse().map_err(|_| {
                    self.err(
                        l,
                        format!("expected floating-point value for {name}, found '{text}'"),
                    )
                })?;
                if ty == Primitive::Float && v.is_finite() && v.abs() > f32::MAX as f64 {
                    return Err(self.err(
                        l,
                        format!("value {text} of {name} is out of range for float"),
                    ));
                }
                ConstValue::Float(v)
            };
            s.constants.push(Constant {
                name,
                ty,
                value,
                text,
                line: l,
                doc: doc.take().unwrap_or_default(),
            });
            let t = self.next("',' or ';'")?;
            match t.tok {
                Tok::Punct(',') => continue,
                Tok::Punct(';') => {
                    self.last_decl_end = Some((
                        t.line,
                        DeclRef::Consts {
                            first,
                            count: s.constants.len() - first,
                        },
                    ));
                    return Ok(());
                }
                _ => return Err(self.err(t.line, "expected ',' or ';' after const value")),
            }
        }
    }

    /// The type of a member declared as `tyname` in `package`: a primitive or a struct.
    fn member_type(
        &self,
        tyname: &str,
        line: usize,
        package: &str,
    ) -> Result<TypeRef, CodegenError> {
        Ok(match Primitive::from_lcm(tyname) {
            Some(p) => TypeRef::Primitive(p),
            None => {
                if !is_type_name(tyname) {
                    return Err(self.err(line, format!("invalid type name '{tyname}'")));
                }
                if tyname == "int" || tyname == "char" || tyname == "bool" || tyname == "long" {
                    return Err(self.err(line, format!("'{tyname}' is not an LCM type (int8_t, int16_t, int32_t, int64_t, boolean, byte, ...)")));
                }
                match tyname.rsplit_once('.') {
                    Some((pkg, name)) => TypeRef::Struct(QualifiedName {
                        package: pkg.to_string(),
                        name: name.to_string(),
                    }),
                    None => TypeRef::Struct(QualifiedName {
                        package: package.to_string(),
                        name: tyname.to_string(),
                    }),
                }
            }
        })
    }

    /// One array dimension after its `[`: a positive literal size, or an earlier integer member.
    fn parse_dim(&mut self, s: &Struct, name: &str) -> Result<Dim, CodegenError> {
        let (size, dl) = self.word("array size")?;
        if size.starts_with(|c: char| c.is_ascii_digit()) {
            let n = parse_c_integer(&size)
                .ok_or_else(|| self.err(dl, format!("invalid array size '{size}' of {name}")))?;
            if n <= 0 || n > i32::MAX as i64 {
                return Err(self.err(
                    dl,
                    format!("array size of {name} must be in 1..=2^31-1, found {size}"),
                ));
            }
            Ok(Dim::Fixed {
                size: n as usize,
                text: size,
            })
        } else {
            if !is_identifier(&size) {
                return Err(self.err(dl, format!("invalid array size '{size}' of {name}")));
            }
            match s.members.iter().find(|m| m.name == size) {
                Some(m) if !m.dims.is_empty() => {
                    return Err(self.err(
                        dl,
                        format!("array dimension '{size}' of {name} must not be an array"),
                    ));
                }
                Some(Member {
                    ty: TypeRef::Primitive(p),
                    ..
                }) if p.is_integer() => {}
                Some(_) => {
                    return Err(self.err(
                        dl,
                        format!("array dimension '{size}' of {name} must be an integer type"),
                    ));
                }
                None => {
                    return Err(self.err(
                        dl,
                        format!("unknown array size '{size}' of {name}: size members must be declared before the array"),
                    ));
                }
            }
            Ok(Dim::Var(size))
        }
    }

    fn parse_member(
        &mut self,
        s: &mut Struct,
        tyname: &str,
        line: usize,
        package: &str,
        doc: Vec<String>,
    ) -> Result<(), CodegenError> {
        let ty = self.member_type(tyname, line, package)?;
        let first = s.members.len();
        let mut doc = Some(doc);
        loop {
            let (name, l) = self.word("member name")?;
            self.check_new_name(s, &name, l)?;
            let mut dims = Vec::new();
            while self.peek_punct('[', None) {
                self.pos += 1;
                dims.push(self.parse_dim(s, &name)?);
                self.expect(']')?;
            }
            s.members.push(Member {
                name,
                ty: ty.clone(),
                dims,
                line: l,
                doc: doc.clone().unwrap_or_default(),
            });
            let t = self.next("',' or ';'")?;
            match t.tok {
                Tok::Punct(',') => continue,
                Tok::Punct(';') => {
                    doc.take();
                    self.last_decl_end = Some((
                        t.line,
                        DeclRef::Members {
                            first,
                            count: s.members.len() - first,
                        },
                    ));
                    return Ok(());
                }
                Tok::Punct(c) => {
                    return Err(self.err(
                        t.line,
                        format!("expected ',' or ';' after member, found '{c}'"),
                    ))
                }
                Tok::Word(w) => {
                    return Err(self.err(
                        t.line,
                        format!("expected ',' or ';' after member, found '{w}'"),
                    ))
                }
                Tok::Comment(_) => return Err(self.err(t.line, "expected ',' or ';' after member")),
            }
        }
    }
}

/// Parses the text of one `.lcm` file; `file` names it in error messages.
pub fn parse_str(src: &str, file: &str) -> Result<Vec<Struct>, CodegenError> {
    let toks = tokenize(src, file)?;
    let mut p = Parser {
        toks,
        pos: 0,
        file,
        pending_doc: Vec::new(),
        last_decl_end: None,
    };
    p.parse_file()
}
