//! Numbers as people read them: the unit chosen for the size, the precision for the
//! quantity (JSON outputs keep full precision).

/// A duration in nanoseconds in the unit that suits it: `1 ms`, `2.5 ms`, `250 us`, `3 s`.
pub fn duration_ns(ns: u64) -> String {
    let (value, unit) = match ns {
        n if n >= 1_000_000_000 => (n as f64 * 1e-9, "s"),
        n if n >= 1_000_000 => (n as f64 * 1e-6, "ms"),
        n if n >= 1_000 => (n as f64 * 1e-3, "us"),
        n => (n as f64, "ns"),
    };
    format!("{} {unit}", significant(value, 4))
}

/// `x` to `digits` significant digits, without trailing zeros: `significant(2207.04, 4)`
/// is `2207`, `significant(0.0052359, 3)` is `0.00524`.
pub fn significant(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let magnitude = x.abs().log10().floor() as i64;
    let decimals = (digits as i64 - 1 - magnitude).max(0) as usize;
    let text = format!("{x:.decimals$}");
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        text
    }
}

/// A number written by a program (a log's metadata) with `decimals` decimals, or as it is
/// when it is not a number (`none`).
pub fn fixed(text: &str, decimals: usize) -> String {
    match text.parse::<f64>() {
        Ok(x) => format!("{x:.decimals$}"),
        Err(_) => text.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_pick_their_unit() {
        assert_eq!(duration_ns(1_000_000), "1 ms");
        assert_eq!(duration_ns(10_000_000), "10 ms");
        assert_eq!(duration_ns(2_500_000), "2.5 ms");
        assert_eq!(duration_ns(250_000), "250 us");
        assert_eq!(duration_ns(60_000_000_000), "60 s");
        assert_eq!(duration_ns(999), "999 ns");
    }

    #[test]
    fn significant_digits_without_noise() {
        assert_eq!(significant(16.020000000000003, 4), "16.02");
        assert_eq!(significant(2207.04, 4), "2207");
        assert_eq!(significant(0.005235987755982988, 3), "0.00524");
        assert_eq!(significant(-0.0034906585, 3), "-0.00349");
        assert_eq!(significant(5.0, 3), "5");
        assert_eq!(fixed("15.870000000000001", 2), "15.87");
        assert_eq!(fixed("none", 2), "none");
    }
}
