//! Wire-format support used by the generated code (and usable directly).
//!
//! LCM wire format: big-endian integers and IEEE floats; `boolean` as one int8 (decoding
//! reads any non-zero value as `true`, as liblcm and the Python bindings do); `byte` as
//! one octet; `string` as an int32 length counting the terminating NUL, the UTF-8 bytes,
//! and the NUL; arrays as their elements in row-major order, with no length prefix (the
//! length is a separate member); nested structs as their payload without fingerprint.

use crate::{DecodeError, EncodeError, LcmMessage};

/// A cursor over an untrusted byte buffer. Every read is bounds-checked.
#[derive(Debug, Clone)]
pub struct Reader<'a> {
    rest: &'a [u8],
}

impl<'a> Reader<'a> {
    /// A reader over the whole of `buf`.
    pub fn new(buf: &'a [u8]) -> Self {
        Self { rest: buf }
    }

    /// Bytes not yet read.
    #[inline]
    pub fn remaining(&self) -> usize {
        self.rest.len()
    }

    /// Takes the next `n` bytes, or reports `type_name.field` truncated.
    #[inline]
    pub fn take(
        &mut self,
        n: usize,
        type_name: &'static str,
        field: &'static str,
    ) -> Result<&'a [u8], DecodeError> {
        if n > self.rest.len() {
            return Err(DecodeError::Truncated {
                type_name,
                field,
                needed: n,
                remaining: self.rest.len(),
            });
        }
        let (head, tail) = self.rest.split_at(n);
        self.rest = tail;
        Ok(head)
    }

    /// Takes the next `N` bytes as an array.
    #[inline]
    pub fn take_array<const N: usize>(
        &mut self,
        type_name: &'static str,
        field: &'static str,
    ) -> Result<[u8; N], DecodeError> {
        let s = self.take(N, type_name, field)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        Ok(a)
    }

    /// Validates a variable array length read from the wire before anything is allocated:
    /// it must be non-negative and `length * max(min_elem_size, 1)` must fit in the
    /// remaining bytes. (Elements that may encode to zero bytes still count one byte, so an
    /// allocation stays proportional to the buffer.)
    #[inline]
    pub fn array_len(
        &self,
        length: i64,
        min_elem_size: usize,
        type_name: &'static str,
        field: &'static str,
    ) -> Result<usize, DecodeError> {
        let n = usize::try_from(length).map_err(|_| DecodeError::InvalidLength {
            type_name,
            field,
            length,
        })?;
        match n.checked_mul(min_elem_size.max(1)) {
            Some(bytes) if bytes <= self.rest.len() => Ok(n),
            _ => Err(DecodeError::InvalidLength {
                type_name,
                field,
                length,
            }),
        }
    }
}

/// Encoding and decoding of one value without fingerprint: implemented for the LCM
/// primitives (`i8 i16 i32 i64 f32 f64 bool u8 String`) and by every generated struct.
pub trait Codec: Default {
    /// Smallest possible encoding in bytes (variable arrays count as empty).
    const MIN_SIZE: usize;
    /// Encoded size in bytes of this value.
    fn payload_len(&self) -> usize;
    /// Appends the encoding; `type_name`/`field` name the enclosing member in errors
    /// (generated structs name their own members instead).
    fn encode_payload(
        &self,
        buf: &mut Vec<u8>,
        type_name: &'static str,
        field: &'static str,
    ) -> Result<(), EncodeError>;
    /// Decodes into `self`, reusing its allocations.
    fn decode_payload_into(
        &mut self,
        r: &mut Reader<'_>,
        type_name: &'static str,
        field: &'static str,
    ) -> Result<(), DecodeError>;
}

macro_rules! numeric_codec {
    ($($t:ty),*) => {$(
        impl Codec for $t {
            const MIN_SIZE: usize = std::mem::size_of::<$t>();
            #[inline]
            fn payload_len(&self) -> usize { std::mem::size_of::<$t>() }
            #[inline]
            fn encode_payload(&self, buf: &mut Vec<u8>, _: &'static str, _: &'static str) -> Result<(), EncodeError> {
                buf.extend_from_slice(&self.to_be_bytes());
                Ok(())
            }
            #[inline]
            fn decode_payload_into(&mut self, r: &mut Reader<'_>, type_name: &'static str, field: &'static str) -> Result<(), DecodeError> {
                *self = <$t>::from_be_bytes(r.take_array(type_name, field)?);
                Ok(())
            }
        }
    )*};
}
numeric_codec!(i8, i16, i32, i64, f32, f64, u8);

impl Codec for bool {
    const MIN_SIZE: usize = 1;
    #[inline]
    fn payload_len(&self) -> usize {
        1
    }
    #[inline]
    fn encode_payload(
        &self,
        buf: &mut Vec<u8>,
        _: &'static str,
        _: &'static str,
    ) -> Result<(), EncodeError> {
        buf.push(u8::from(*self));
        Ok(())
    }
    #[inline]
    fn decode_payload_into(
        &mut self,
        r: &mut Reader<'_>,
        type_name: &'static str,
        field: &'static str,
    ) -> Result<(), DecodeError> {
        let [b] = r.take_array::<1>(type_name, field)?;
        *self = b != 0;
        Ok(())
    }
}

impl Codec for String {
    const MIN_SIZE: usize = 5;
    #[inline]
    fn payload_len(&self) -> usize {
        4 + self.len() + 1
    }
    fn encode_payload(
        &self,
        buf: &mut Vec<u8>,
        type_name: &'static str,
        field: &'static str,
    ) -> Result<(), EncodeError> {
        if self.as_bytes().contains(&0) {
            return Err(EncodeError::InvalidField {
                type_name,
                field,
                reason: "string contains a NUL byte",
            });
        }
        let len = i32::try_from(self.len() + 1).map_err(|_| EncodeError::InvalidField {
            type_name,
            field,
            reason: "string longer than 2^31-2 bytes",
        })?;
        buf.extend_from_slice(&len.to_be_bytes());
        buf.extend_from_slice(self.as_bytes());
        buf.push(0);
        Ok(())
    }
    fn decode_payload_into(
        &mut self,
        r: &mut Reader<'_>,
        type_name: &'static str,
        field: &'static str,
    ) -> Result<(), DecodeError> {
        let len = i32::from_be_bytes(r.take_array(type_name, field)?);
        if len < 1 || len as usize > r.remaining() {
            return Err(DecodeError::InvalidLength {
                type_name,
                field,
                length: len as i64,
            });
        }
        let bytes = r.take(len as usize, type_name, field)?;
        let (text, nul) = bytes.split_at(bytes.len() - 1);
        if nul != [0] {
            return Err(DecodeError::InvalidString {
                type_name,
                field,
                reason: "missing NUL terminator",
            });
        }
        if text.contains(&0) {
            return Err(DecodeError::InvalidString {
                type_name,
                field,
                reason: "NUL byte inside the string",
            });
        }
        let s = std::str::from_utf8(text).map_err(|_| DecodeError::InvalidString {
            type_name,
            field,
            reason: "invalid UTF-8",
        })?;
        self.clear();
        self.push_str(s);
        Ok(())
    }
}

/// Checks a variable array's length field against the array (encoding).
#[inline]
pub fn check_len(
    declared: i64,
    actual: usize,
    type_name: &'static str,
    field: &'static str,
) -> Result<(), EncodeError> {
    if usize::try_from(declared).ok() == Some(actual) {
        Ok(())
    } else {
        Err(EncodeError::LengthMismatch {
            type_name,
            field,
            declared,
            actual,
        })
    }
}

/// Appends fingerprint and payload of `msg`; on error `buf` is restored to its length before
/// the call. Reserves `encoded_size()` once, so it does not reallocate when `buf` already
/// has that much spare capacity.
#[inline]
pub fn encode_message<T: LcmMessage + Codec>(
    msg: &T,
    buf: &mut Vec<u8>,
) -> Result<(), EncodeError> {
    let start = buf.len();
    buf.reserve(msg.encoded_size());
    buf.extend_from_slice(&T::FINGERPRINT.to_be_bytes());
    msg.encode_payload(buf, T::TYPE_NAME, "")
        .inspect_err(|_| buf.truncate(start))
}

/// Decodes fingerprint and payload from `buf` into `msg` (trailing bytes are ignored).
#[inline]
pub fn decode_message_into<T: LcmMessage + Codec>(
    msg: &mut T,
    buf: &[u8],
) -> Result<(), DecodeError> {
    let mut r = Reader::new(buf);
    let found = u64::from_be_bytes(r.take_array(T::TYPE_NAME, "fingerprint")?);
    if found != T::FINGERPRINT {
        return Err(DecodeError::FingerprintMismatch {
            type_name: T::TYPE_NAME,
            expected: T::FINGERPRINT,
            found,
        });
    }
    msg.decode_payload_into(&mut r, T::TYPE_NAME, "")
}

/// The fingerprint at the start of an encoded message, if `buf` holds at least 8 bytes.
pub fn peek_fingerprint(buf: &[u8]) -> Option<u64> {
    let head: [u8; 8] = buf.get(..8)?.try_into().ok()?;
    Some(u64::from_be_bytes(head))
}
