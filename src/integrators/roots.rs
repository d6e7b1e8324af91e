//! The bracketing root finder of the crate: Anderson–Björck's regula falsi. The driver locates
//! event times with it (guards on a method's continuous output), and the many-grain world
//! locates contact times with it (the gap of two grains).

/// Anderson–Björck regula falsi for a root of `g` in `[a, b]`: `ga = g(a)` is on the starting
/// `side` (`side · ga > 0`, or `ga == 0`: then the root is `a`) and `gb = g(b)` is not. Iterates
/// until the bracket is at most `tol` wide or `max_iterations` evaluations were spent, and
/// returns the final bracket `(a, b)`: `g(a)` still on the starting side, `g(b)` across (or
/// zero).
///
/// Each step takes the secant point, kept at least `tol/4` inside the bracket; when the same
/// end is kept twice in a row its value is scaled by Anderson & Björck's factor
/// `1 − g(c)/g(kept end)` (or ½), which keeps the order above one on convex functions where
/// plain regula falsi stalls (Anderson & Björck 1973, BIT 13; the "Illinois"-type
/// modification). After 20 steps that fail to halve the bracket it bisects.
#[allow(clippy::too_many_arguments)]
pub fn anderson_bjorck(
    mut g: impl FnMut(f64) -> f64,
    mut a: f64,
    mut b: f64,
    mut ga: f64,
    mut gb: f64,
    side: f64,
    tol: f64,
    max_iterations: u32,
) -> (f64, f64) {
    if ga == 0.0 {
        return (a, a);
    }
    // Which end was replaced last: +1 = a, -1 = b, 0 = none.
    let mut last = 0i8;
    let mut slow = 0u32;
    for _ in 0..max_iterations {
        let width = b - a;
        if width <= tol {
            break;
        }
        let mut c = if slow >= 20 {
            0.5 * (a + b)
        } else {
            b - gb * (b - a) / (gb - ga)
        };
        let margin = 0.25 * tol;
        if !(c > a + margin && c < b - margin) {
            c = if c.is_finite() && c <= a + margin {
                a + margin.min(0.5 * width)
            } else if c.is_finite() && c >= b - margin {
                b - margin.min(0.5 * width)
            } else {
                0.5 * (a + b)
            };
        }
        let gc = g(c);
        if gc * side > 0.0 {
            // Not crossed yet: the root is in [c, b].
            if last == 1 {
                let m = 1.0 - gc / ga;
                gb *= if m > 0.0 { m } else { 0.5 };
            }
            a = c;
            ga = gc;
            last = 1;
        } else {
            if gc == 0.0 {
                return (c, c);
            }
            if last == -1 {
                let m = 1.0 - gc / gb;
                ga *= if m > 0.0 { m } else { 0.5 };
            }
            b = c;
            gb = gc;
            last = -1;
        }
        if b - a > 0.5 * width {
            slow += 1;
        }
    }
    (a, b)
}

#[cfg(test)]
mod tests {
    use super::anderson_bjorck;

    /// √2 as the root of x² − 2 on [1, 2], from below (side −1): the bracket closes to the
    /// tolerance around the exact value, in far fewer evaluations than bisection's ~50.
    #[test]
    fn sqrt2_within_tolerance_and_fast() {
        let mut n = 0;
        let (a, b) = anderson_bjorck(
            |x| {
                n += 1;
                x * x - 2.0
            },
            1.0,
            2.0,
            -1.0,
            2.0,
            -1.0,
            1e-14,
            100,
        );
        let r = std::f64::consts::SQRT_2;
        assert!(
            a <= r + 1e-15 && b >= r - 1e-15 && b - a <= 1e-14,
            "{a} {b}"
        );
        assert!(n < 15, "{n} evaluations");
    }

    /// A root at the left end is returned at once.
    #[test]
    fn root_at_left_end() {
        assert_eq!(
            anderson_bjorck(|x| x, 0.0, 1.0, 0.0, 1.0, 1.0, 1e-12, 100),
            (0.0, 0.0)
        );
    }
}
