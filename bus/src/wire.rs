//! The wire layout as data: every message type declared once with [`wire!`], which emits the
//! `#[repr(C)]` struct *and* its [`Wire`] description (field names, types, offsets, counts,
//! docs, taken from the compiler with `offset_of!`). The list of this crate's types and
//! their hash are in `schema.rs`.
//!
//! This file knows nothing of the messages themselves, the transport, the topics' QoS or
//! validation.

use serde::Serialize;

/// One field of a wire type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct FieldSchema {
    /// Field name, as in Rust (and in the Python ctypes structure).
    pub name: &'static str,
    /// Byte offset from the start of the type.
    pub offset: usize,
    /// Element type: `u32`, `i32`, `u64`, `f32`, `f64`, or a wire type's name.
    #[serde(rename = "type")]
    pub ty: &'static str,
    /// 1 for a scalar, N for a fixed array of N elements.
    pub count: usize,
    /// The field's documentation: meaning, unit, frame, sign convention.
    #[serde(serialize_with = "trimmed")]
    pub doc: &'static str,
}

/// One wire type: a message, or a type embedded in messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct TypeSchema {
    /// The iceoryx2 type name, e.g. `bikeloop::Odometry/v1` (the `/vN` changes with the layout).
    pub type_name: &'static str,
    /// Size in bytes.
    pub size: usize,
    /// Alignment in bytes.
    pub align: usize,
    /// The type's documentation.
    #[serde(serialize_with = "trimmed")]
    pub doc: &'static str,
    /// Its fields, in memory order.
    pub fields: &'static [FieldSchema],
}

/// A doc comment as one line of text.
fn trimmed<S: serde::Serializer>(doc: &&'static str, serializer: S) -> Result<S::Ok, S::Error> {
    serializer.serialize_str(&doc.split_whitespace().collect::<Vec<_>>().join(" "))
}

/// A type whose layout is part of the wire contract.
pub trait Wire: Sized {
    /// Its description.
    const SCHEMA: TypeSchema;
}

/// What a field's type contributes to its [`FieldSchema`].
pub trait WireField {
    /// The element type's name.
    const ELEMENT: &'static str;
    /// Elements (1 for a scalar).
    const COUNT: usize;
}

macro_rules! primitive {
    ($($t:ty),+) => {$(
        impl WireField for $t {
            const ELEMENT: &'static str = stringify!($t);
            const COUNT: usize = 1;
        }
    )+};
}
primitive!(u32, i32, u64, f32, f64);

impl<T: WireField, const N: usize> WireField for [T; N] {
    const ELEMENT: &'static str = T::ELEMENT;
    const COUNT: usize = N * T::COUNT;
}

/// Declares a wire type once: the struct (`#[repr(C)]`, `ZeroCopySend`, its iceoryx2 type
/// name), its [`Wire`] schema, and the compile-time checks that it is 8-byte aligned and
/// has no implicit padding (the field sizes add up to its size).
macro_rules! wire {
    (
        $(#[doc = $doc:literal])*
        $name:ident = $type_name:tt {
            $( $(#[doc = $fdoc:literal])* $field:ident : $fty:ty ),+ $(,)?
        }
    ) => {
        $(#[doc = $doc])*
        #[derive(Debug, Clone, Copy, PartialEq, iceoryx2::prelude::ZeroCopySend)]
        #[repr(C)]
        #[type_name($type_name)]
        pub struct $name {
            $( $(#[doc = $fdoc])* pub $field: $fty, )+
        }

        impl $crate::wire::Wire for $name {
            const SCHEMA: $crate::wire::TypeSchema = $crate::wire::TypeSchema {
                type_name: $type_name,
                size: core::mem::size_of::<$name>(),
                align: core::mem::align_of::<$name>(),
                doc: concat!($($doc, "\n"),*),
                fields: &[$($crate::wire::FieldSchema {
                    name: stringify!($field),
                    offset: core::mem::offset_of!($name, $field),
                    ty: <$fty as $crate::wire::WireField>::ELEMENT,
                    count: <$fty as $crate::wire::WireField>::COUNT,
                    doc: concat!($($fdoc, "\n"),*),
                }),+],
            };
        }

        impl $crate::wire::WireField for $name {
            const ELEMENT: &'static str = $type_name;
            const COUNT: usize = 1;
        }

        const _: () = {
            assert!(core::mem::align_of::<$name>() == 8);
            assert!(0 $(+ core::mem::size_of::<$fty>())+ == core::mem::size_of::<$name>());
        };
    };
}
pub(crate) use wire;
