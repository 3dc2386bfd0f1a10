//! The trait every generated LCM message implements, and its errors.

/// Why a byte buffer could not be decoded into a message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// The buffer's leading 8 bytes are not this type's fingerprint.
    #[error("{type_name}: fingerprint mismatch (expected {expected:#018x}, found {found:#018x})")]
    FingerprintMismatch {
        type_name: &'static str,
        expected: u64,
        found: u64,
    },
    /// The buffer ended before `field` could be read.
    #[error("{type_name}.{field}: buffer truncated (need {needed} more bytes, {remaining} left)")]
    Truncated {
        type_name: &'static str,
        field: &'static str,
        needed: usize,
        remaining: usize,
    },
    /// A length field is negative, or larger than the remaining buffer could hold.
    #[error("{type_name}.{field}: invalid length {length}")]
    InvalidLength {
        type_name: &'static str,
        field: &'static str,
        length: i64,
    },
    /// A string is not valid UTF-8 or is not NUL-terminated.
    #[error("{type_name}.{field}: invalid string ({reason})")]
    InvalidString {
        type_name: &'static str,
        field: &'static str,
        reason: &'static str,
    },
    /// Bytes remain after the message (only reported by strict decoding).
    #[error("{type_name}: {remaining} trailing bytes after the message")]
    TrailingBytes {
        type_name: &'static str,
        remaining: usize,
    },
}

/// Why a message could not be encoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EncodeError {
    /// A variable-length array's length field disagrees with the array's actual length.
    #[error("{type_name}.{field}: length field {declared} but the array holds {actual} elements")]
    LengthMismatch {
        type_name: &'static str,
        field: &'static str,
        declared: i64,
        actual: usize,
    },
    /// A fixed-size array (or a string containing NUL) cannot be written as declared.
    #[error("{type_name}.{field}: {reason}")]
    InvalidField {
        type_name: &'static str,
        field: &'static str,
        reason: &'static str,
    },
}

/// An LCM message type with the exact lcm-gen wire format.
///
/// Wire format: the 8-byte big-endian fingerprint, then the fields in declaration order,
/// big-endian, as lcm-gen's C/Python/Java back ends write them.
pub trait LcmMessage: Sized {
    /// Fully qualified LCM type name, e.g. `"walking.robot_state_t"`.
    const TYPE_NAME: &'static str;
    /// The fingerprint written on the wire: lcm-gen's recursive hash of this type.
    const FINGERPRINT: u64;

    /// Encoded size in bytes, including the 8-byte fingerprint.
    fn encoded_size(&self) -> usize;
    /// Appends fingerprint and payload to `buf`; does not reallocate when
    /// `buf` already has `encoded_size()` spare capacity.
    fn encode_into(&self, buf: &mut Vec<u8>) -> Result<(), EncodeError>;
    /// Encodes into a new buffer.
    fn encode(&self) -> Result<Vec<u8>, EncodeError> {
        let mut buf = Vec::with_capacity(self.encoded_size());
        self.encode_into(&mut buf)?;
        Ok(buf)
    }
    /// Decodes fingerprint and payload from `buf`. Never panics; never allocates
    /// more than `buf.len()` can justify.
    fn decode(buf: &[u8]) -> Result<Self, DecodeError>;

    /// Decodes into `self`, reusing its allocations (`Vec`/`String` capacity), so a control
    /// loop that decodes same-shaped messages every tick does not allocate. Trailing bytes
    /// are ignored, as by `decode` and liblcm. On error `self` holds a partially
    /// overwritten but valid value. Same guarantees as [`decode`](Self::decode).
    fn decode_into(&mut self, buf: &[u8]) -> Result<(), DecodeError> {
        *self = Self::decode(buf)?;
        Ok(())
    }

    /// Like [`decode`](Self::decode) but rejects bytes after the message
    /// ([`DecodeError::TrailingBytes`]).
    fn decode_strict(buf: &[u8]) -> Result<Self, DecodeError> {
        let m = Self::decode(buf)?;
        let used = m.encoded_size();
        if used != buf.len() {
            return Err(DecodeError::TrailingBytes {
                type_name: Self::TYPE_NAME,
                remaining: buf.len().saturating_sub(used),
            });
        }
        Ok(m)
    }
}
