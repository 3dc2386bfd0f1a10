//! Syntax tree of the LCM type language, as produced by [`crate::parse_str`].

/// An LCM primitive type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Primitive {
    Int8,
    Int16,
    Int32,
    Int64,
    Float,
    Double,
    String,
    Boolean,
    Byte,
}

impl Primitive {
    /// Parses an LCM primitive type name (`int8_t`, ..., `byte`).
    pub fn from_lcm(name: &str) -> Option<Self> {
        Some(match name {
            "int8_t" => Self::Int8,
            "int16_t" => Self::Int16,
            "int32_t" => Self::Int32,
            "int64_t" => Self::Int64,
            "float" => Self::Float,
            "double" => Self::Double,
            "string" => Self::String,
            "boolean" => Self::Boolean,
            "byte" => Self::Byte,
            _ => return None,
        })
    }

    /// The LCM spelling, as hashed by lcm-gen.
    pub fn lcm_name(self) -> &'static str {
        match self {
            Self::Int8 => "int8_t",
            Self::Int16 => "int16_t",
            Self::Int32 => "int32_t",
            Self::Int64 => "int64_t",
            Self::Float => "float",
            Self::Double => "double",
            Self::String => "string",
            Self::Boolean => "boolean",
            Self::Byte => "byte",
        }
    }

    /// The Rust type the generator maps this primitive to.
    pub fn rust_type(self) -> &'static str {
        match self {
            Self::Int8 => "i8",
            Self::Int16 => "i16",
            Self::Int32 => "i32",
            Self::Int64 => "i64",
            Self::Float => "f32",
            Self::Double => "f64",
            Self::String => "::std::string::String",
            Self::Boolean => "bool",
            Self::Byte => "u8",
        }
    }

    /// Encoded size in bytes; `None` for `string` (variable).
    pub fn fixed_size(self) -> Option<usize> {
        match self {
            Self::Int8 | Self::Boolean | Self::Byte => Some(1),
            Self::Int16 => Some(2),
            Self::Int32 | Self::Float => Some(4),
            Self::Int64 | Self::Double => Some(8),
            Self::String => None,
        }
    }

    /// Smallest encoded size in bytes (a string is at least its int32 length and its NUL).
    pub fn min_size(self) -> usize {
        self.fixed_size().unwrap_or(5)
    }

    /// Integer types may name a variable array dimension.
    pub fn is_integer(self) -> bool {
        matches!(self, Self::Int8 | Self::Int16 | Self::Int32 | Self::Int64)
    }

    /// Types lcm-gen accepts for `const`.
    pub fn is_const_type(self) -> bool {
        self.is_integer() || matches!(self, Self::Float | Self::Double)
    }
}

/// Type of a struct member.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum TypeRef {
    Primitive(Primitive),
    /// Another struct, fully qualified (`package.name`, or `name` without package).
    Struct(QualifiedName),
}

/// A fully qualified LCM type name.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct QualifiedName {
    /// Dotted package (`""` when none).
    pub package: String,
    /// Short name, e.g. `robot_state_t`.
    pub name: String,
}

impl QualifiedName {
    /// `package.name`, or `name` without package.
    pub fn full(&self) -> String {
        if self.package.is_empty() {
            self.name.clone()
        } else {
            format!("{}.{}", self.package, self.name)
        }
    }
}

/// One array dimension.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Dim {
    /// Constant size; `text` is the token as written (it enters the hash).
    Fixed { size: usize, text: String },
    /// Size given by an earlier integer member of the same struct.
    Var(String),
}

/// A struct member.
#[derive(Debug, Clone, PartialEq)]
pub struct Member {
    pub name: String,
    pub ty: TypeRef,
    /// Outermost first: `double a[3][n]` has `[Fixed 3, Var n]`.
    pub dims: Vec<Dim>,
    pub line: usize,
    /// Comment text attached to the member (leading or trailing), without comment markers.
    pub doc: Vec<String>,
}

/// Value of a constant.
#[derive(Debug, Clone, PartialEq)]
pub enum ConstValue {
    Int(i64),
    Float(f64),
}

/// A `const` declaration inside a struct.
#[derive(Debug, Clone, PartialEq)]
pub struct Constant {
    pub name: String,
    pub ty: Primitive,
    pub value: ConstValue,
    /// The literal as written.
    pub text: String,
    pub line: usize,
    pub doc: Vec<String>,
}

/// A struct definition.
#[derive(Debug, Clone, PartialEq)]
pub struct Struct {
    pub name: QualifiedName,
    pub members: Vec<Member>,
    pub constants: Vec<Constant>,
    /// File the struct was read from (for messages).
    pub file: String,
    pub line: usize,
    pub doc: Vec<String>,
}
