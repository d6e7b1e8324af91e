//! [`SceneError`] and the helpers that build its messages: every message is one line of
//! bounded length, and every number is echoed in a short form.

/// What is wrong with a scene. Every variant names the field, the value and what is allowed.
///
/// Every message is one line of bounded length: a value is cut to [`MAX_ECHO_CHARS`]
/// characters and any other part to [`MAX_PART_CHARS`] (with "…"), so a 20 MB string value or
/// a parser error about a 10⁵-deep nesting does not flood the terminal.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// The TOML does not parse or does not fit the schema (includes unknown keys).
    #[error("scene does not parse: {}", clip(.0, MAX_PART_CHARS))]
    Parse(String),
    /// A field has a value outside its allowed range.
    #[error("scene field `{field}` = {}: {}", clip(.value, MAX_ECHO_CHARS), clip(.allowed, MAX_PART_CHARS))]
    Invalid {
        /// The field's TOML path, e.g. `bed.friction`.
        field: &'static str,
        /// The value as echoed (cut to [`MAX_ECHO_CHARS`]).
        value: String,
        /// What is allowed, e.g. `must be in [0, 10]`.
        allowed: String,
    },
    /// Options that cannot go together.
    #[error("scene fields {fields}: {}", clip(.reason, MAX_PART_CHARS))]
    Contradiction {
        /// The TOML paths of the fields involved, comma separated.
        fields: &'static str,
        /// Why they cannot go together.
        reason: String,
    },
}

impl SceneError {
    /// The same error about grain `i` of a `list` release: its explanation starts with
    /// `grain {i}: `, as the release checks' do.
    pub(super) fn at_grain(self, i: usize) -> Self {
        self.explained_after(format!("grain {i}"))
    }

    /// An [`SceneError::Invalid`] with `who: ` before its explanation; any other as it is.
    fn explained_after(self, who: String) -> Self {
        match self {
            SceneError::Invalid {
                field,
                value,
                allowed,
            } => SceneError::Invalid {
                field,
                value,
                allowed: format!("{who}: {allowed}"),
            },
            other => other,
        }
    }

    /// The same error about grain `i`, row `i` of the CSV file `path` (`grains.release.file`)
    /// starting on `line`: its explanation starts with `grain {i} (line {line} of {path}): `.
    pub(super) fn at_file_row(self, i: usize, path: &str, line: u64) -> Self {
        self.explained_after(format!(
            "grain {i} (line {line} of {})",
            clip(path, MAX_ECHO_CHARS)
        ))
    }
}

/// Longest echo of a value in an error message (characters).
pub const MAX_ECHO_CHARS: usize = 80;
/// Longest explanation (or parser message) in an error message (characters).
pub const MAX_PART_CHARS: usize = 400;

/// `s` cut to at most `max` characters (on a character boundary), with "…" when cut; line
/// breaks become spaces so the message stays one line.
pub fn clip(s: &str, max: usize) -> String {
    let mut out: String = s
        .chars()
        .take(max)
        .map(|c| if c == '\n' || c == '\r' { ' ' } else { c })
        .collect();
    if s.chars().nth(max).is_some() {
        out.push('…');
    }
    out
}

/// A number as a short string: plain in [1e-4, 1e15), else in exponent form (so 1e-300 is not
/// echoed as 300 zeros).
pub fn num(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-4..1e15).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// `v` to `digits` significant digits, in the shortest form that reads back as the rounded
/// value: plain in [1e-4, 1e6) (`1.0737418`), in exponent form outside (`2.0001e7`, `1.5e9`).
pub fn sig(v: f64, digits: usize) -> String {
    if !v.is_finite() || v == 0.0 {
        return num(v);
    }
    let rounded: f64 = format!("{v:.*e}", digits.clamp(1, 17) - 1)
        .parse()
        .unwrap_or(v);
    if (1e-4..1e6).contains(&rounded.abs()) {
        format!("{rounded}")
    } else {
        format!("{rounded:e}")
    }
}

/// An estimate and the limit it is compared with, each to the fewest significant digits (3 at
/// least) at which the two read differently, so that a refusal never says "1.07 GB, more than
/// the limit 1.07 GB" (trial 12). Equal values read equal.
pub fn apart(value: f64, limit: f64) -> (String, String) {
    for digits in 3..=17 {
        let (a, b) = (sig(value, digits), sig(limit, digits));
        if a != b || digits == 17 {
            return (a, b);
        }
    }
    unreachable!("the loop returns at 17 digits")
}

/// How a value is echoed in an error message.
pub(super) trait Echo {
    fn echo(&self) -> String;
}
impl Echo for f64 {
    fn echo(&self) -> String {
        num(*self)
    }
}
impl Echo for &str {
    fn echo(&self) -> String {
        clip(self, MAX_ECHO_CHARS)
    }
}
impl Echo for usize {
    fn echo(&self) -> String {
        self.to_string()
    }
}
impl Echo for u32 {
    fn echo(&self) -> String {
        self.to_string()
    }
}

/// A string value, echoed in quotes as the scene file writes it (`collision.model = "papr"`,
/// as a wrong-typed `output.trajectories = "true"` is echoed; until 18 Dec a misspelt name
/// was echoed bare).
pub(super) struct Quoted<'a>(pub(super) &'a str);
impl Echo for Quoted<'_> {
    /// In quotes, escaped as Rust's `Debug` (a newline as `\n`); a value longer than the
    /// echo limit keeps its opening quote and ends in `…`.
    fn echo(&self) -> String {
        let keep = MAX_ECHO_CHARS - 3;
        let head: String = self.0.chars().take(keep).collect();
        let quoted = format!("{head:?}");
        if self.0.chars().nth(keep).is_some() {
            format!("{}…", &quoted[..quoted.len() - 1])
        } else {
            quoted
        }
    }
}

/// `field` = `value` is refused: `allowed` says what is allowed.
pub(super) fn invalid(field: &'static str, value: impl Echo, allowed: &str) -> SceneError {
    SceneError::Invalid {
        field,
        value: clip(&value.echo(), MAX_ECHO_CHARS),
        allowed: allowed.to_string(),
    }
}

/// `v` in the closed range `[lo, hi]` (both bounds inclusive, a lower bound of 0 too).
pub(super) fn in_range(
    field: &'static str,
    v: f64,
    (lo, hi): (f64, f64),
) -> Result<f64, SceneError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(v)
    } else {
        Err(invalid(
            field,
            v,
            &format!("must be in [{}, {}]", num(lo), num(hi)),
        ))
    }
}

/// `v` in the closed range `(lo, hi)`; a lower bound of 0 is exclusive (`> 0`).
pub(super) fn range(field: &'static str, v: f64, (lo, hi): (f64, f64)) -> Result<f64, SceneError> {
    let ok = v.is_finite() && v <= hi && if lo == 0.0 { v > 0.0 } else { v >= lo };
    if ok {
        Ok(v)
    } else if lo == 0.0 {
        Err(invalid(field, v, &format!("must be in (0, {}]", num(hi))))
    } else {
        Err(invalid(
            field,
            v,
            &format!("must be in [{}, {}]", num(lo), num(hi)),
        ))
    }
}

/// A release velocity component within ±[`super::limits::RELEASE_SPEED`] m/s.
pub(super) fn speed(field: &'static str, v: f64) -> Result<f64, SceneError> {
    let m = super::limits::RELEASE_SPEED;
    in_range(field, v, (-m, m))
}

/// `v` finite.
pub(super) fn finite(field: &'static str, v: f64) -> Result<f64, SceneError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(field, v, "must be a finite number"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clip_cuts_on_a_character_boundary_and_flattens_lines() {
        assert_eq!(clip("abc", 3), "abc");
        assert_eq!(clip("abcd", 3), "abc…");
        assert_eq!(clip("ééé", 2), "éé…");
        assert_eq!(clip("a\nb\rc", 10), "a b c");
        assert_eq!(clip("", 0), "");
        assert_eq!(clip("x", 0), "…");
    }

    #[test]
    fn apart_reads_a_value_and_its_limit_differently_whenever_they_differ() {
        // trial 12's two: 357 914 grains × 3.0e3 B against 2^30 B, and 2.0001e7 samples.
        assert_eq!(
            apart(357_914.0 * 3.0e3 / 1e9, 1.073741824),
            ("1.073742".into(), "1.0737418".into())
        );
        assert_eq!(apart(2.0001e7, 2e7), ("2.0001e7".into(), "2e7".into()));
        assert_eq!(apart(1.5, 1.0), ("1.5".into(), "1".into()));
        assert_eq!(apart(2.0, 2.0), ("2".into(), "2".into()));
        assert_eq!(apart(1e300, 1e6), ("1e300".into(), "1e6".into()));
        assert_eq!(apart(1.5e9, 1e9), ("1.5e9".into(), "1e9".into()));
        assert_eq!(sig(1.0 / 3.0, 3), "0.333");
    }

    #[test]
    fn num_is_plain_in_its_range_and_exponent_outside() {
        assert_eq!(num(0.0), "0");
        assert_eq!(num(1.5), "1.5");
        assert_eq!(num(1e-4), "0.0001");
        assert_eq!(num(1e-5), "1e-5");
        assert_eq!(num(-1e-300), "-1e-300");
        assert_eq!(num(1e15), "1e15");
        assert_eq!(num(f64::NAN), "NaN");
        assert_eq!(num(f64::INFINITY), "inf");
    }

    #[test]
    fn range_excludes_a_zero_lower_bound_and_in_range_includes_it() {
        assert!(range("f", 0.0, (0.0, 1.0)).is_err());
        assert_eq!(range("f", 1.0, (0.0, 1.0)), Ok(1.0));
        assert_eq!(range("f", 0.5, (0.5, 1.0)), Ok(0.5));
        assert!(range("f", f64::NAN, (0.0, 1.0)).is_err());
        assert_eq!(in_range("f", 0.0, (0.0, 1.0)), Ok(0.0));
        assert!(in_range("f", f64::INFINITY, (0.0, f64::INFINITY)).is_err());
        let msg = |r: Result<f64, SceneError>| r.unwrap_err().to_string();
        assert_eq!(
            msg(range("a.b", 2.0, (0.0, 1.0))),
            "scene field `a.b` = 2: must be in (0, 1]"
        );
        assert_eq!(
            msg(range("a.b", 2.0, (1e-7, 1.0))),
            "scene field `a.b` = 2: must be in [1e-7, 1]"
        );
        assert_eq!(
            msg(in_range("a.b", -1.0, (0.0, 1.0))),
            "scene field `a.b` = -1: must be in [0, 1]"
        );
    }
}
