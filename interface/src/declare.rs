//! The one declaration of a message: [`message!`] turns a struct written once into the
//! `#[repr(C)]` `Pod` struct, its field table (names, types, offsets, docs) and its log
//! schema facts. Layouts, hashes, recorder schemas, CSV columns and the C header are all
//! derived from the tables, so they cannot drift apart.

/// A primitive field type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Prim {
    U8,
    U32,
    U64,
    I64,
    F64,
    /// The 64-byte message header (a nested message).
    Header,
}

impl Prim {
    /// Size in bytes.
    pub const fn size(self) -> usize {
        match self {
            Prim::U8 => 1,
            Prim::U32 => 4,
            Prim::U64 | Prim::I64 | Prim::F64 => 8,
            Prim::Header => 64,
        }
    }

    /// The ros2msg type name.
    pub fn ros_name(self) -> &'static str {
        match self {
            Prim::U8 => "uint8",
            Prim::U32 => "uint32",
            Prim::U64 => "uint64",
            Prim::I64 => "int64",
            Prim::F64 => "float64",
            Prim::Header => "spacehil/Header",
        }
    }

    /// The C type name.
    pub fn c_name(self) -> &'static str {
        match self {
            Prim::U8 => "uint8_t",
            Prim::U32 => "uint32_t",
            Prim::U64 => "uint64_t",
            Prim::I64 => "int64_t",
            Prim::F64 => "double",
            Prim::Header => "spacehil_Header",
        }
    }
}

/// What a field type is made of: a primitive and how many (0 = a scalar).
pub trait Elem {
    const PRIM: Prim;
    const COUNT: usize;
}

macro_rules! elem {
    ($($t:ty => $p:ident),*) => {
        $(impl Elem for $t {
            const PRIM: Prim = Prim::$p;
            const COUNT: usize = 0;
        })*
    };
}
elem!(u8 => U8, u32 => U32, u64 => U64, i64 => I64, f64 => F64);

impl<T: Elem, const N: usize> Elem for [T; N] {
    const PRIM: Prim = T::PRIM;
    const COUNT: usize = if T::COUNT == 0 { N } else { N * T::COUNT };
}

/// One field of a message.
#[derive(Clone, Copy, Debug)]
pub struct Field {
    pub name: &'static str,
    pub prim: Prim,
    /// Elements (0 = scalar; nested arrays are flattened).
    pub count: usize,
    /// Byte offset in the message.
    pub offset: usize,
    /// The Rust type as written (`[f64; MAX_JOINTS]`), for the C header.
    pub rust_type: &'static str,
    /// The field's doc comment.
    pub doc: &'static str,
}

impl Field {
    /// The field's size in bytes.
    pub fn size(&self) -> usize {
        self.prim.size() * self.count.max(1)
    }

    /// The name in schemas and exports (a leading `_` is not allowed in ros2msg).
    pub fn public_name(&self) -> &'static str {
        self.name.trim_start_matches('_')
    }
}

/// Where a message is stored in a log.
#[derive(Clone, Copy, Debug)]
pub struct LogChannel {
    /// The log topic, e.g. `/truth`.
    pub topic: &'static str,
    /// The MCAP schema name, e.g. `spacehil/msg/Truth`.
    pub schema_name: &'static str,
    /// One line for the schema text.
    pub doc: &'static str,
}

/// Everything known about one message type.
#[derive(Clone, Copy, Debug)]
pub struct MessageInfo {
    /// The Rust (and C, after `spacehil_`) type name, e.g. `Truth`.
    pub name: &'static str,
    /// The iceoryx2 type name, e.g. `spacehil_Truth`.
    pub type_name: &'static str,
    pub size: usize,
    pub fields: &'static [Field],
    /// The struct's doc comment.
    pub doc: &'static str,
    /// None for messages no log holds (Header, Ready).
    pub log: Option<LogChannel>,
}

/// A `u32` enum declared with [`interface_enum!`], as the C header declares it.
#[derive(Clone, Copy, Debug)]
pub struct CEnum {
    /// The C enum's name, e.g. `spacehil_kind`.
    pub name: &'static str,
    /// The prefix of its constants, e.g. `SPACEHIL_`.
    pub prefix: &'static str,
    pub doc: &'static str,
    /// `(Rust variant, value, doc)`.
    pub variants: &'static [(&'static str, u32, &'static str)],
}

/// A message type declared with [`message!`].
pub trait Message: bytemuck::Pod {
    const INFO: MessageInfo;
}

/// Declares a message once: `name ("iceoryx2 type name") log ("/topic", "schema doc")`
/// followed by the fields with their doc comments. Every field type must implement
/// [`Elem`] (or be [`crate::Header`]).
#[macro_export]
macro_rules! message {
    (
        $(#[doc = $doc:literal])*
        pub struct $name:ident ($type_name:literal) $(log ($topic:literal, $log_doc:literal))? {
            $( $(#[doc = $fdoc:literal])* pub $f:ident : $t:ty ),* $(,)?
        }
    ) => {
        $(#[doc = $doc])*
        #[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
        #[repr(C)]
        pub struct $name {
            $( $(#[doc = $fdoc])* pub $f: $t ),*
        }

        impl $crate::Message for $name {
            const INFO: $crate::MessageInfo = $crate::MessageInfo {
                name: stringify!($name),
                type_name: $type_name,
                size: std::mem::size_of::<$name>(),
                fields: &[$($crate::Field {
                    name: stringify!($f),
                    prim: <$t as $crate::Elem>::PRIM,
                    count: <$t as $crate::Elem>::COUNT,
                    offset: std::mem::offset_of!($name, $f),
                    rust_type: stringify!($t),
                    doc: concat!($($fdoc, "\n"),*),
                }),*],
                doc: concat!($($doc, "\n"),*),
                log: $crate::message!(@log $($topic, $log_doc, $name)?),
            };
        }

        #[cfg(feature = "iceoryx2")]
        // SAFETY: the struct is `repr(C)` and `Pod` (no pointers, every bit pattern
        // valid), and its type name is the one C and Python peers declare.
        unsafe impl iceoryx2::prelude::ZeroCopySend for $name {
            unsafe fn type_name() -> &'static str {
                $type_name
            }
        }
    };
    (@log) => { None };
    (@log $topic:literal, $log_doc:literal, $name:ident) => {
        Some($crate::LogChannel {
            topic: $topic,
            schema_name: concat!("spacehil/msg/", stringify!($name)),
            doc: $log_doc,
        })
    };
}

/// Declares a `u32` enum of the interface once, with its C enum.
#[macro_export]
macro_rules! interface_enum {
    (
        $(#[doc = $doc:literal])*
        pub enum $name:ident (c $c_name:literal, $c_prefix:literal) {
            $( $(#[doc = $vdoc:literal])* $v:ident = $n:literal ),* $(,)?
        }
    ) => {
        $(#[doc = $doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        #[repr(u32)]
        pub enum $name {
            $( $(#[doc = $vdoc])* $v = $n ),*
        }

        impl $name {
            /// Every variant, in declaration order.
            pub const ALL: &'static [$name] = &[$($name::$v),*];

            /// The variant numbered `v`.
            pub fn from_u32(v: u32) -> Option<$name> {
                match v {
                    $($n => Some($name::$v),)*
                    _ => None,
                }
            }

            /// The enum as the C header declares it.
            pub const C: $crate::CEnum = $crate::CEnum {
                name: $c_name,
                prefix: $c_prefix,
                doc: concat!($($doc, "\n"),*),
                variants: &[$((stringify!($v), $n, concat!($($vdoc, "\n"),*))),*],
            };
        }
    };
}
