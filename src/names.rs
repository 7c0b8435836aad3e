//! Names of the small closed sets users pick from by name on the command
//! line, in Python and in files (rules, explorers, distance types): one
//! written form of `name`, `from_name`, `ALL` and the list of names.

/// Implements `ALL`, `name`, `from_name` and `names` for a fieldless enum,
/// from one list of `Variant => "name"` pairs (in the order `ALL` lists
/// them).
macro_rules! named_enum {
    ($ty:ident { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $ty {
            /// Every value, in the order the documentation lists them.
            pub const ALL: [$ty; [$($name),+].len()] = [$($ty::$variant),+];

            /// Name as used on the command line, in Python and in files.
            pub fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name),+
                }
            }

            /// Parses a [`name`](Self::name).
            pub fn from_name(name: &str) -> Option<Self> {
                Self::ALL.into_iter().find(|v| v.name() == name)
            }

            /// Every name, comma-separated, for messages that list the choices.
            pub fn names() -> String {
                Self::ALL.map(Self::name).join(", ")
            }
        }
    };
}
