//! Run ids for runs that were not given one.

/// A run id unique on this host and not guessable in advance (so nobody can squat on it
/// before the run starts): `r<pid>-<ms since epoch, base 36>-<24 random bits, hex>`, at
/// most 23 characters (a campaign appends `-<index>`).
pub fn fresh_run_id() -> String {
    let ms = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_millis())
        .unwrap_or(0);
    let mut x = ms;
    let mut s = String::new();
    while x > 0 {
        let d = (x % 36) as u32;
        s.insert(0, std::char::from_digit(d, 36).unwrap_or('0'));
        x /= 36;
    }
    let mut r = [0u8; 3];
    let _ = getrandom::fill(&mut r);
    format!(
        "r{}-{s}-{:02x}{:02x}{:02x}",
        std::process::id(),
        r[0],
        r[1],
        r[2]
    )
}
