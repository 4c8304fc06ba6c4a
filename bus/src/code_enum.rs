//! [`code_enum!`]: an enum whose values travel as numbers (a `RunControl`'s kind, node and
//! reason codes), declared once as a table of variant, code and name.

/// Declares a wire-code enum once: each variant with its doc, its code and its name, in
/// increasing code order (a table out of order, or two variants with one code, does not
/// compile). Emits the enum and `ALL`, in code order; `code()` and its inverse
/// `from_code()`; `name()` (as the generated protocol tables print it); and `codes()`, the
/// list `"1 Ready, 2 Start"` that error messages give as allowed.
#[macro_export]
macro_rules! code_enum {
    (
        $(#[doc = $doc:literal])*
        pub enum $name:ident: $repr:ty {
            $( $(#[doc = $vdoc:literal])* $variant:ident = $code:literal $label:literal, )+
        }
    ) => {
        $(#[doc = $doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[repr($repr)]
        pub enum $name {
            $( $(#[doc = $vdoc])* $variant = $code, )+
        }

        const _: () = {
            let codes: &[$repr] = &[$($code),+];
            let mut i = 1;
            while i < codes.len() {
                assert!(codes[i - 1] < codes[i], "a code_enum! table is in increasing code order");
                i += 1;
            }
        };

        impl $name {
            /// Every value, in code order.
            pub const ALL: [$name; [$($code),+].len()] = [$($name::$variant),+];

            /// The wire code.
            pub const fn code(self) -> $repr {
                self as $repr
            }

            /// The value of a wire code, `None` if unknown.
            pub fn from_code(code: $repr) -> Option<Self> {
                Self::ALL.into_iter().find(|value| value.code() == code)
            }

            /// The name, as in the protocol's tables and logs.
            pub const fn name(self) -> &'static str {
                match self {
                    $( $name::$variant => $label, )+
                }
            }

            /// Every code with its name, `"1 Ready, 2 Start"`: what an error allows.
            pub fn codes() -> &'static str {
                concat!($(stringify!($code), " ", $label, ", "),+).trim_end_matches(", ")
            }
        }
    };
}
