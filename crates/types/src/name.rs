//! Names of choices (`--time affine` on the command line, `time="affine"` in Python): each
//! choice's names live in one table beside its type, parsed by its `FromStr` and printed by its
//! `Display`, so that no front end keeps a list of its own.

/// A name that is none of its choice's values.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown {what} '{got}': use {expected}")]
#[non_exhaustive]
pub struct UnknownName {
    /// The choice (`time model`, `camera model`, …).
    pub what: &'static str,
    /// The name given.
    pub got: String,
    /// The names it may take, for a message (`auto, affine or warp`).
    pub expected: &'static str,
}

/// The value `s` names in `table` (`(name, value)` pairs; a value may have several names), or
/// an [`UnknownName`] for `what`, listing `expected`.
///
/// ```
/// use viewsync_types::name::lookup;
/// let table = [("on", true), ("yes", true), ("off", false)];
/// assert_eq!(lookup("yes", "switch", "on or off", &table), Ok(true));
/// let e = lookup("maybe", "switch", "on or off", &table).unwrap_err();
/// assert_eq!(e.to_string(), "unknown switch 'maybe': use on or off");
/// ```
pub fn lookup<T: Copy>(
    s: &str,
    what: &'static str,
    expected: &'static str,
    table: &[(&'static str, T)],
) -> Result<T, UnknownName> {
    table
        .iter()
        .find(|(name, _)| *name == s)
        .map(|&(_, v)| v)
        .ok_or_else(|| UnknownName {
            what,
            got: s.to_string(),
            expected,
        })
}

/// Names a choice: `choice_names!(Type, "what", "a, b or c", [("a", Type::A), …])` gives the
/// type a `name()` (the first name of each value), `FromStr` through [`lookup`] and `Display`.
/// Every value must appear in the table (a round-trip test of each choice holds it).
#[macro_export]
macro_rules! choice_names {
    ($ty:ty, $what:literal, $expected:literal, [$(($name:literal, $value:expr)),+ $(,)?]) => {
        impl $ty {
            /// Every value with its names (a value's first name is the one it prints as).
            const NAMES: &'static [(&'static str, $ty)] = &[$(($name, $value)),+];

            /// The value's name, as its `FromStr` reads it.
            pub fn name(self) -> &'static str {
                Self::NAMES
                    .iter()
                    .find(|(_, v)| *v == self)
                    .map_or(Self::NAMES[0].0, |(n, _)| n)
            }
        }

        impl ::std::str::FromStr for $ty {
            type Err = $crate::name::UnknownName;

            fn from_str(s: &str) -> ::std::result::Result<Self, Self::Err> {
                $crate::name::lookup(s, $what, $expected, Self::NAMES)
            }
        }

        impl ::std::fmt::Display for $ty {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str(self.name())
            }
        }
    };
}
