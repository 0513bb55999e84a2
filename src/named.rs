//! Enums of named choices (hinge kinds, coefficient fits, backends,
//! precisions, SIMD levels): each declared once by [`named_enum!`], whose
//! one list of names gives `ALL`, `name()`, `Display`, the one parser
//! (`FromStr`), `clap::ValueEnum` (flags) and serde (specs, JSON), so that a
//! flag, a spec key and the explorer's query read the same words.

/// A word that names none of an enum's choices.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown {what} {value:?} (allowed: {allowed})")]
pub struct UnknownName {
    /// What the enum is, e.g. "hinge kind".
    pub what: &'static str,
    pub value: String,
    /// The names, comma-separated.
    pub allowed: String,
}

/// Declares an enum of named choices:
///
/// ```text
/// named_enum! {
///     /// doc
///     #[derive(Clone, Copy, Debug, PartialEq, Eq)]
///     pub enum HingeKind: "hinge kind" {
///         /// doc (also the --help text of the value)
///         Linear = "linear",
///         Rigid = "rigid" | "fixed",   // a deprecated alias, parsed, never printed
///     }
/// }
/// ```
macro_rules! named_enum {
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident : $what:literal {
            $(
                $(#[doc = $doc:literal])*
                $variant:ident = $text:literal $(| $alias:literal)*
            ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        $vis enum $name {
            $(
                $(#[doc = $doc])*
                $variant,
            )*
        }

        impl $name {
            /// Every choice, in declaration order.
            pub const ALL: [$name; [$($text),*].len()] = [$($name::$variant),*];

            /// The one spelling of this choice (flags, specs, JSON, stores).
            pub fn name(self) -> &'static str {
                match self {
                    $($name::$variant => $text,)*
                }
            }

            /// Every name, in declaration order.
            pub fn names() -> Vec<&'static str> {
                Self::ALL.iter().map(|v| v.name()).collect()
            }

            /// The names quoted and comma-separated: `"a", "b"`.
            pub fn quoted_names() -> String {
                Self::names()
                    .iter()
                    .map(|n| format!("\"{n}\""))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        }

        impl ::std::fmt::Display for $name {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl ::std::str::FromStr for $name {
            type Err = $crate::named::UnknownName;
            /// A name or one of its aliases, exactly.
            fn from_str(s: &str) -> Result<$name, $crate::named::UnknownName> {
                match s {
                    $($text $(| $alias)* => Ok($name::$variant),)*
                    _ => Err($crate::named::UnknownName {
                        what: $what,
                        value: s.to_string(),
                        allowed: Self::names().join(", "),
                    }),
                }
            }
        }

        impl ::clap::ValueEnum for $name {
            fn value_variants<'a>() -> &'a [Self] {
                &Self::ALL
            }
            fn to_possible_value(&self) -> Option<::clap::builder::PossibleValue> {
                Some(match self {
                    $($name::$variant => ::clap::builder::PossibleValue::new($text)
                        $(.alias($alias))*
                        .help(concat!($($doc),*).trim()),)*
                })
            }
        }

        impl ::serde::Serialize for $name {
            fn serialize<S: ::serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.name())
            }
        }

        impl<'de> ::serde::Deserialize<'de> for $name {
            fn deserialize<D: ::serde::Deserializer<'de>>(d: D) -> Result<$name, D::Error> {
                let s = <::std::borrow::Cow<'de, str>>::deserialize(d)?;
                s.parse().map_err(::serde::de::Error::custom)
            }
        }
    };
}

pub(crate) use named_enum;

#[cfg(test)]
mod tests {
    use clap::ValueEnum;

    named_enum! {
        /// A test enum.
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum Fruit: "fruit" {
            /// Red.
            Apple = "apple",
            /// Long and
            /// yellow.
            Banana = "banana" | "plantain",
        }
    }

    #[test]
    fn one_list_gives_every_spelling() {
        assert_eq!(Fruit::names(), ["apple", "banana"]);
        assert_eq!(Fruit::quoted_names(), "\"apple\", \"banana\"");
        assert_eq!("banana".parse::<Fruit>(), Ok(Fruit::Banana));
        assert_eq!("plantain".parse::<Fruit>(), Ok(Fruit::Banana));
        let e = "kiwi".parse::<Fruit>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown fruit \"kiwi\" (allowed: apple, banana)"
        );
        assert_eq!(Fruit::Banana.to_string(), "banana");
        let v = Fruit::Banana.to_possible_value().unwrap();
        assert_eq!(v.get_name(), "banana");
        assert!(v.matches("plantain", false));
        assert_eq!(v.get_help().unwrap().to_string(), "Long and yellow.");
        assert_eq!(
            <Fruit as ValueEnum>::from_str("apple", false),
            Ok(Fruit::Apple)
        );
        assert_eq!(serde_json::to_string(&Fruit::Apple).unwrap(), "\"apple\"");
        let f: Fruit = serde_json::from_str("\"plantain\"").unwrap();
        assert_eq!(f, Fruit::Banana);
        let e = serde_json::from_str::<Fruit>("\"kiwi\"").unwrap_err();
        assert!(e.to_string().contains("unknown fruit \"kiwi\""), "{e}");
    }
}
