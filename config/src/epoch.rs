//! `[orbit] epoch_utc`: the UTC instant a run starts at, written `2030-01-01T00:00:00Z`
//! (RFC 3339, UTC, optional fractional seconds). Logs stamp their times from it.

/// Nanoseconds since 1970-01-01T00:00:00Z of `text`, or why it is not an instant.
pub(crate) fn parse_utc(text: &str) -> Result<i64, String> {
    let expected = "expected a UTC time like \"2030-01-01T00:00:00Z\"";
    let t = text
        .strip_suffix('Z')
        .ok_or_else(|| format!("is \"{text}\"; {expected} (ending in Z)"))?;
    let (date, time) = t
        .split_once('T')
        .ok_or_else(|| format!("is \"{text}\"; {expected}"))?;
    let number = |s: &str, what: &str, lo: i64, hi: i64| -> Result<i64, String> {
        match s.parse::<i64>() {
            Ok(v) if s.bytes().all(|b| b.is_ascii_digit()) && (lo..=hi).contains(&v) => Ok(v),
            _ => Err(format!(
                "is \"{text}\": the {what} \"{s}\" is not in {lo}..{hi}; {expected}"
            )),
        }
    };
    let d: Vec<&str> = date.split('-').collect();
    let [year, month, day] = d[..] else {
        return Err(format!("is \"{text}\"; {expected}"));
    };
    let (year, month) = (
        number(year, "year", 1970, 9999)?,
        number(month, "month", 1, 12)?,
    );
    let leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
    let days_in_month = [31, 28 + leap as i64, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31];
    let day = number(day, "day", 1, days_in_month[month as usize - 1])?;
    let (whole, fraction) = time.split_once('.').unwrap_or((time, ""));
    let h: Vec<&str> = whole.split(':').collect();
    let [hour, minute, second] = h[..] else {
        return Err(format!("is \"{text}\"; {expected}"));
    };
    let (hour, minute, second) = (
        number(hour, "hour", 0, 23)?,
        number(minute, "minute", 0, 59)?,
        number(second, "second", 0, 59)?,
    );
    if fraction.len() > 9 || !fraction.bytes().all(|b| b.is_ascii_digit()) {
        return Err(format!(
            "is \"{text}\": fractional seconds are up to 9 digits; {expected}"
        ));
    }
    let nanos = format!("{fraction:0<9}").parse::<i64>().unwrap_or(0);
    let days = days_from_civil(year, month, day);
    Ok(((days * 24 + hour) * 60 + minute) * 60_000_000_000 + second * 1_000_000_000 + nanos)
}

/// Days from 1970-01-01 to a date of the proleptic Gregorian calendar.
fn days_from_civil(year: i64, month: i64, day: i64) -> i64 {
    let y = if month <= 2 { year - 1 } else { year };
    let era = y.div_euclid(400);
    let year_of_era = y - era * 400;
    let month_from_march = (month + 9) % 12;
    let day_of_year = (153 * month_from_march + 2) / 5 + day - 1;
    let day_of_era = year_of_era * 365 + year_of_era / 4 - year_of_era / 100 + day_of_year;
    era * 146_097 + day_of_era - 719_468
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn instants_are_counted_from_the_unix_epoch() {
        assert_eq!(parse_utc("1970-01-01T00:00:00Z"), Ok(0));
        assert_eq!(
            parse_utc("2000-03-01T00:00:00Z"),
            Ok(951_868_800_000_000_000)
        );
        assert_eq!(
            parse_utc("2030-01-01T00:00:00Z"),
            Ok(1_893_456_000_000_000_000)
        );
        assert_eq!(
            parse_utc("2024-02-29T12:30:15.25Z"),
            Ok(1_709_209_815_250_000_000)
        );
    }

    #[test]
    fn what_is_not_an_instant_says_what_was_expected() {
        for bad in [
            "2030-01-01",
            "2030-01-01T00:00:00",
            "2030-01-01T00:00:00+01:00",
            "2023-02-29T00:00:00Z",
            "2030-13-01T00:00:00Z",
            "2030-01-01T24:00:00Z",
            "2030-01-01T00:00:00.1234567890Z",
            "2030-1-+1T00:00:00Z",
        ] {
            let e = parse_utc(bad).unwrap_err();
            assert!(e.contains("expected a UTC time like"), "{bad}: {e}");
        }
    }
}
