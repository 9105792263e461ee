//! The one number format of every message (errors and refusals, whichever crate found them):
//! shortest round-trip digits, plain for magnitudes in `[1e-3, 1e5)`, exponent form otherwise, so
//! `1e308` reads `1e308` (never a 309-digit number) and `1e-9` reads `1e-9`. Data outputs (CSV,
//! tables, JSON) keep their own format ([`crate::export::num`]).

/// `v` for a message.
pub fn num(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() || (1e-3..1e5).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// `v` rounded to `digits` significant digits, as [`num`] (a bound converted to the file's units).
pub fn num_sig(v: f64, digits: usize) -> String {
    let d = digits.max(1) - 1;
    num(format!("{v:.d$e}").parse().unwrap_or(v))
}

/// `v` with `decimals` decimals (a pole magnitude near 1: `1.000001`), as [`num_sig`] with as many
/// significant digits when it is `1e5` or more in magnitude.
pub fn fixed(v: f64, decimals: usize) -> String {
    if v.is_finite() && v.abs() < 1e5 {
        format!("{v:.decimals$}")
    } else {
        num_sig(v, decimals + 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_in_messages_are_compact() {
        assert_eq!(num(1e308), "1e308");
        assert_eq!(num(-1e308), "-1e308");
        assert_eq!(num(5e-324), "5e-324");
        assert_eq!(num(1e-9), "1e-9");
        assert_eq!(num(1e6), "1e6");
        assert_eq!(num(0.0), "0");
        assert_eq!(num(-1.0), "-1");
        assert_eq!(num(0.07), "0.07");
        assert_eq!(num(20000.0), "20000");
        assert_eq!(num(f64::NAN), "NaN");
        assert_eq!(num(f64::INFINITY), "inf");
        assert_eq!(num_sig(31415.926535, 6), "31415.9");
        assert_eq!(num_sig(1.0 / 3.0 * 1e-7, 6), "3.33333e-8");
        assert_eq!(fixed(1.0000012, 6), "1.000001");
        assert_eq!(fixed(4.727_827_597_979_15e17, 6), "4.727828e17");
    }
}
