//! Enums whose values have names in the vocabulary (filters, wrap modes,
//! backends, render modes...): one macro writes `ALL`, `name`, `names`,
//! `Display` and a `FromStr` whose error lists the accepted names.

/// Implement the named-value API for an existing enum:
/// `named_enum!(Wrap, "wrap mode", { Repeat => "repeat", ... });`, with
/// optional extra spellings after `aliases`: `{ "quad-fine" => Quad }`.
#[macro_export]
macro_rules! named_enum {
    ($ty:ident, $kind:literal, { $($v:ident => $n:literal),+ $(,)? } $(, aliases { $($an:literal => $av:ident),+ $(,)? })?) => {
        impl $ty {
            /// Every value, in the documented order.
            pub const ALL: [$ty; [$(stringify!($v)),+].len()] = [$($ty::$v),+];

            /// The value's name in the vocabulary.
            #[must_use]
            pub fn name(self) -> &'static str {
                match self {
                    $($ty::$v => $n,)+
                }
            }

            /// Every name, in the order of [`Self::ALL`].
            #[must_use]
            pub fn names() -> Vec<&'static str> {
                Self::ALL.iter().map(|x| x.name()).collect()
            }
        }

        impl ::std::fmt::Display for $ty {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl ::std::str::FromStr for $ty {
            type Err = $crate::Error;
            fn from_str(s: &str) -> ::std::result::Result<Self, $crate::Error> {
                $($(if s == $an {
                    return Ok($ty::$av);
                })+)?
                Self::ALL.iter().copied().find(|x| x.name() == s).ok_or_else(|| $crate::Error::UnknownName {
                    kind: $kind,
                    name: s.to_string(),
                    accepted: Self::names(),
                })
            }
        }
    };
}
