//! How values appear in messages: floats with their shortest round-trip digits, byte counts with
//! a unit, user text cut to a readable length. Imports nothing of the crate.

/// A float in a message: shortest round-trip digits, with an exponent for very large or small
/// magnitudes (`1e308`, not 309 digits), like Python's `repr`.
pub fn show(v: f64) -> String {
    format!("{v:?}")
}

/// A float whose further digits mean nothing (a condition number) with one significant
/// digit: `3e12`, `inf`.
pub fn show_magnitude(v: f64) -> String {
    format!("{v:.0e}")
}

/// Floats in a message, `[a, b, c]` as [`show`] writes each.
pub fn show_all(v: &[f64]) -> String {
    let shown: Vec<String> = v.iter().map(|c| show(*c)).collect();
    format!("[{}]", shown.join(", "))
}

/// `1234567890` bytes as "1.23 GB (1234567890 bytes)".
pub fn show_bytes(b: u128) -> String {
    let f = b as f64;
    let (v, unit) = if f >= 1e12 {
        (f / 1e12, "TB")
    } else if f >= 1e9 {
        (f / 1e9, "GB")
    } else if f >= 1e6 {
        (f / 1e6, "MB")
    } else if f >= 1e3 {
        (f / 1e3, "kB")
    } else {
        return format!("{b} bytes");
    };
    format!("{v:.2} {unit} ({b} bytes)")
}

/// User text echoed in a message, cut to `SHOWN_CHARS` characters.
pub fn show_text(s: &str) -> String {
    const SHOWN_CHARS: usize = 80;
    let n = s.chars().count();
    if n <= SHOWN_CHARS {
        format!("{s:?}")
    } else {
        let head: String = s.chars().take(SHOWN_CHARS).collect();
        format!("{head:?}... ({n} characters)")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_are_shortest_round_trip() {
        assert_eq!(show(0.1), "0.1");
        assert_eq!(show(1e300), "1e300");
        assert_eq!(show_all(&[1.0, f64::NAN]), "[1.0, NaN]");
        assert_eq!(show_magnitude(3.24e12), "3e12");
        assert_eq!(show_magnitude(9.6e8), "1e9");
        assert_eq!(show_magnitude(f64::INFINITY), "inf");
    }

    #[test]
    fn bytes_and_text() {
        assert_eq!(show_bytes(999), "999 bytes");
        assert_eq!(show_bytes(2_500_000), "2.50 MB (2500000 bytes)");
        assert_eq!(show_text("ab"), "\"ab\"");
        assert!(show_text(&"x".repeat(100)).ends_with("(100 characters)"));
    }
}
