//! The values and key tables of `[faults]`: a [`FaultValue`] (what a TOML value, a `--set` text
//! or a sweep value is), a [`FaultKey`] (one settable key, as each model lists its own), and the
//! checks the models' setters share.

/// A value given to [`super::Faults::set`]: what a TOML value, a `--set` text or a sweep value is.
#[derive(Debug, Clone, PartialEq)]
pub enum FaultValue {
    /// A number (integers included).
    Number(f64),
    /// A text (a model or shape name).
    Text(String),
    /// `true` or `false`.
    Bool(bool),
    /// A list of numbers.
    List(Vec<f64>),
}

impl FaultValue {
    /// A command-line text as a value: `true`/`false`, a number, else the text itself.
    pub fn parse(text: &str) -> FaultValue {
        let t = text.trim();
        match t {
            "true" => FaultValue::Bool(true),
            "false" => FaultValue::Bool(false),
            _ => t
                .parse::<f64>()
                .map(FaultValue::Number)
                .unwrap_or_else(|_| FaultValue::Text(t.trim_matches('"').to_string())),
        }
    }

    /// What kind of value this is, for messages.
    pub fn describe(&self) -> String {
        match self {
            FaultValue::Number(x) => format!("the number {x}"),
            FaultValue::Text(s) => format!("the string {s:?}"),
            FaultValue::Bool(b) => format!("the boolean {b}"),
            FaultValue::List(_) => "a list".to_string(),
        }
    }
}

/// What a fault key holds, and its accepted values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// A finite number ≥ 0.
    NonNegative,
    /// A number > 0, `+∞` allowed.
    PositiveOrInf,
    /// An integer.
    Count,
    /// One of a list of names.
    Name(&'static [&'static str]),
    /// `true` or `false`.
    Bool,
    /// A probability, in [0, 1].
    Probability,
    /// An integer ≥ 0.
    Whole,
    /// A list of robot indices.
    Indices,
    /// A number > 0, or a range `[lo, hi]`.
    Scale,
}

/// One settable key: its path below `faults`, kind and meaning (the reference in
/// `docs/faults.md` lists the same).
#[derive(Debug, Clone, Copy)]
pub struct FaultKey {
    /// Path below `faults`, e.g. `noise.position`.
    pub key: &'static str,
    /// Accepted values.
    pub kind: FaultKind,
    /// Unit, or `-`.
    pub unit: &'static str,
    /// One line.
    pub meaning: &'static str,
}

/// The keys of every model in one table, in order (`N`: their total count).
pub(super) const fn concat_keys<const N: usize>(parts: &[&[FaultKey]]) -> [FaultKey; N] {
    let blank = FaultKey {
        key: "",
        kind: FaultKind::Bool,
        unit: "",
        meaning: "",
    };
    let mut out = [blank; N];
    let (mut k, mut p) = (0, 0);
    while p < parts.len() {
        let mut i = 0;
        while i < parts[p].len() {
            out[k] = parts[p][i];
            k += 1;
            i += 1;
        }
        p += 1;
    }
    assert!(
        k == N,
        "the key count must be the sum of the models' key counts"
    );
    out
}

/// A whole number ≥ 0 from a fault value (`key`'s reasons name what was given).
pub(crate) fn whole(value: &FaultValue, max: usize) -> Result<usize, String> {
    match value {
        FaultValue::Number(x) if x.fract() == 0.0 && (0.0..=max as f64).contains(x) => {
            Ok(*x as usize)
        }
        FaultValue::Number(x) => Err(format!("must be an integer from 0 to {max}, got {x}")),
        v => Err(format!("expected an integer, got {}", v.describe())),
    }
}

/// A finite number ≥ 0 from a fault value.
pub(crate) fn non_negative(value: &FaultValue) -> Result<f64, String> {
    match value {
        FaultValue::Number(x) => check_non_negative(*x).map(|()| *x),
        v => Err(format!(
            "expected a finite number >= 0, got {}",
            v.describe()
        )),
    }
}

/// `true` or `false` from a fault value.
pub(crate) fn boolean(value: &FaultValue) -> Result<bool, String> {
    match value {
        FaultValue::Bool(b) => Ok(*b),
        v => Err(format!("expected true or false, got {}", v.describe())),
    }
}

/// One of `names` from a fault value (`parse` maps a name to its value).
pub(crate) fn choice<T>(
    value: &FaultValue,
    names: &[&str],
    parse: impl Fn(&str) -> Option<T>,
) -> Result<T, String> {
    match value {
        FaultValue::Text(s) => {
            parse(s).ok_or_else(|| format!("expected {}, got {s:?}", quoted_choices(names)))
        }
        v => Err(format!(
            "expected {}, got {}",
            quoted_choices(names),
            v.describe()
        )),
    }
}

/// Whether `x` is a finite number ≥ 0 (the reason when not).
pub(crate) fn check_non_negative(x: f64) -> Result<(), String> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(format!("must be a finite number >= 0, got {x}"))
    }
}

/// The reason for a key `key` that is not one of `keys` (paths below `faults`, one table's).
pub(crate) fn unknown_key(key: &str, keys: &[FaultKey]) -> String {
    let known: Vec<&str> = keys
        .iter()
        .filter_map(|k| k.key.split_once('.').map(|(_, k)| k))
        .collect();
    format!("unknown key `{key}` (known: {})", known.join(", "))
}

/// `"a", "b" or "c"`.
pub(crate) fn quoted_choices(names: &[&str]) -> String {
    let q: Vec<String> = names.iter().map(|n| format!("{n:?}")).collect();
    match q.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        _ => q.join(""),
    }
}
