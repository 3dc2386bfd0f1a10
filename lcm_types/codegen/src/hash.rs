//! lcm-gen's type fingerprints.
//!
//! Base hash (lcm-gen `lcm_struct_hash`): starting from 0x12345678, for every member in
//! order hash its name, its type name when primitive (never a struct's name, so renaming a
//! type keeps its hash), the number of dimensions, and each dimension's mode (0 constant,
//! 1 variable) and size text. Characters enter as C `char` (signed) and the state is a
//! signed 64-bit integer, so `>> 55` is arithmetic.
//!
//! Fingerprint (lcm-gen `_get_hash_recursive`): base hash plus (wrapping) the recursive
//! hash of every struct-typed member, once per member; a type already on the recursion
//! path contributes 0; the sum is rotated left by one bit.

use crate::ast::{Dim, Struct, TypeRef};

fn hash_update(v: i64, c: i8) -> i64 {
    ((v << 8) ^ (v >> 55)).wrapping_add(c as i64)
}

fn hash_string_update(mut v: i64, s: &str) -> i64 {
    // strlen is truncated to a (signed) char, as in lcm-gen.
    v = hash_update(v, s.len() as u8 as i8);
    for b in s.bytes() {
        v = hash_update(v, b as i8);
    }
    v
}

/// lcm-gen's non-recursive hash of one struct's declaration.
pub fn base_hash(s: &Struct) -> u64 {
    let mut v: i64 = 0x1234_5678;
    for m in &s.members {
        v = hash_string_update(v, &m.name);
        if let TypeRef::Primitive(p) = &m.ty {
            v = hash_string_update(v, p.lcm_name());
        }
        v = hash_update(v, m.dims.len() as u8 as i8);
        for d in &m.dims {
            match d {
                Dim::Fixed { text, .. } => {
                    v = hash_update(v, 0);
                    v = hash_string_update(v, text);
                }
                Dim::Var(name) => {
                    v = hash_update(v, 1);
                    v = hash_string_update(v, name);
                }
            }
        }
    }
    v as u64
}

/// The recursive fingerprint of `structs[index]`; struct members are looked up by `resolve`
/// (which returns the index of a member's type in `structs`).
pub fn fingerprint(
    structs: &[Struct],
    index: usize,
    resolve: &dyn Fn(&TypeRef) -> Option<usize>,
) -> u64 {
    fn rec(
        structs: &[Struct],
        i: usize,
        parents: &mut Vec<usize>,
        resolve: &dyn Fn(&TypeRef) -> Option<usize>,
    ) -> u64 {
        if parents.contains(&i) {
            return 0;
        }
        parents.push(i);
        let s = &structs[i];
        let mut h = base_hash(s);
        for m in &s.members {
            if let Some(j) = resolve(&m.ty) {
                h = h.wrapping_add(rec(structs, j, parents, resolve));
            }
        }
        parents.pop();
        h.rotate_left(1)
    }
    rec(structs, index, &mut Vec::new(), resolve)
}
