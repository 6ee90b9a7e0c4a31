//! Enums with one spelling per variant, written once and used everywhere a person types or reads one:
//! scenario files and `--set` (serde), the command line (clap's `ValueEnum`), the app's combo boxes and the
//! tables (`ALL`, `name`). An unknown spelling is an error that lists the allowed ones.

/// Declares `enum NAME { Variant => "spelling", ... }` with `ALL`, `name()`, `from_name()`, `Display`,
/// serde's `Serialize`/`Deserialize` and clap's `ValueEnum`, all from that one list.
#[macro_export]
macro_rules! named_enum {
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident {
            $( $(#[$vmeta:meta])* $variant:ident => $text:literal ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        $vis enum $name {
            $( $(#[$vmeta])* $variant ),+
        }

        impl $name {
            /// Every variant, in the order menus and tables list them.
            pub const ALL: [$name; [$($text),+].len()] = [$($name::$variant),+];

            /// The spelling in scenario files, on the command line and in the app.
            pub fn name(self) -> &'static str {
                match self {
                    $( $name::$variant => $text ),+
                }
            }

            /// The variant spelled `text`, if there is one.
            pub fn from_name(text: &str) -> Option<Self> {
                Self::ALL.into_iter().find(|v| v.name() == text)
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl serde::Serialize for $name {
            fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
                serializer.serialize_str(self.name())
            }
        }

        impl<'de> serde::Deserialize<'de> for $name {
            fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
                let text = String::deserialize(deserializer)?;
                Self::from_name(&text).ok_or_else(|| serde::de::Error::unknown_variant(&text, &[$($text),+]))
            }
        }

        impl clap::ValueEnum for $name {
            fn value_variants<'a>() -> &'a [Self] {
                &Self::ALL
            }

            fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
                Some(clap::builder::PossibleValue::new(self.name()))
            }
        }
    };
}
