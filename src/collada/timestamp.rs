//! The `<created>`/`<modified>` dates: xs:dateTime text from Unix seconds, `SOURCE_DATE_EPOCH`
//! (the reproducible-builds convention) or the clock, and a check of user-pinned dates.
//!
//! Hand-written rather than a date crate: it is one civil-from-days conversion (proleptic
//! Gregorian, UTC only) and a lexical check, and the crate has no other use for dates.

use super::ColladaError;
use std::time::{SystemTime, UNIX_EPOCH};

/// `unix_seconds` as an xs:dateTime in UTC, `YYYY-MM-DDThh:mm:ssZ`.
pub fn format_unix_seconds(unix_seconds: i64) -> String {
    let days = unix_seconds.div_euclid(86_400);
    let second_of_day = unix_seconds.rem_euclid(86_400);
    let (year, month, day) = civil_from_days(days);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        second_of_day / 3600,
        second_of_day / 60 % 60,
        second_of_day % 60
    )
}

/// The default date: `SOURCE_DATE_EPOCH` (`source_date_epoch`, its value if set) or `now`.
pub fn timestamp_from_source_date_epoch(
    source_date_epoch: Option<&str>,
    now: SystemTime,
) -> Result<String, ColladaError> {
    let seconds = match source_date_epoch {
        Some(text) => text
            .trim()
            .parse::<u64>()
            .ok()
            .and_then(|s| i64::try_from(s).ok())
            // Past year 9999 xs:dateTime needs more digits than readers expect.
            .filter(|&s| s < 253_402_300_800)
            .ok_or_else(|| ColladaError::SourceDateEpoch(text.to_string()))?,
        None => match now.duration_since(UNIX_EPOCH) {
            Ok(elapsed) => elapsed.as_secs() as i64,
            Err(before) => -(before.duration().as_secs() as i64),
        },
    };
    Ok(format_unix_seconds(seconds))
}

/// Year, month (1–12), day (1–31) of the day `days` after 1970-01-01 (H. Hinnant's
/// `civil_from_days`: eras of 400 years, years starting on March 1st so leap days come last).
fn civil_from_days(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let day_of_era = z.rem_euclid(146_097);
    let year_of_era =
        (day_of_era - day_of_era / 1460 + day_of_era / 36_524 - day_of_era / 146_096) / 365;
    let day_of_year = day_of_era - (365 * year_of_era + year_of_era / 4 - year_of_era / 100);
    let shifted_month = (5 * day_of_year + 2) / 153;
    let day = (day_of_year - (153 * shifted_month + 2) / 5 + 1) as u32;
    let month = if shifted_month < 10 {
        shifted_month + 3
    } else {
        shifted_month - 9
    } as u32;
    let year = year_of_era + era * 400 + i64::from(month <= 2);
    (year, month, day)
}

/// Whether `text` is a lexically valid xs:dateTime: `-?YYYY-MM-DDThh:mm:ss(.s+)?(Z|±hh:mm)?`,
/// fields in range (days up to 31 in any month: the schema's lexical check, not a calendar).
pub fn is_xs_date_time(text: &str) -> bool {
    let text = text.strip_prefix('-').unwrap_or(text);
    let bytes = text.as_bytes();
    let Some(dash) = bytes.iter().position(|&b| b == b'-') else {
        return false;
    };
    let (year, rest) = bytes.split_at(dash);
    // Four digits at least; more only without a leading zero.
    if year.len() < 4 || !all_digits(year) || (year.len() > 4 && year[0] == b'0') {
        return false;
    }
    if year.iter().all(|&b| b == b'0') {
        return false;
    }
    // rest = "-MM-DDThh:mm:ss..."
    if rest.len() < 15 {
        return false;
    }
    let field = |at: usize| -> Option<u32> {
        let pair = &rest[at..at + 2];
        all_digits(pair).then(|| u32::from(pair[0] - b'0') * 10 + u32::from(pair[1] - b'0'))
    };
    let separators = [(0, b'-'), (3, b'-'), (6, b'T'), (9, b':'), (12, b':')];
    if separators.iter().any(|&(at, c)| rest[at] != c) {
        return false;
    }
    let (Some(month), Some(day), Some(hour), Some(minute), Some(second)) =
        (field(1), field(4), field(7), field(10), field(13))
    else {
        return false;
    };
    let time_ok =
        (hour < 24 && minute < 60 && second < 60) || (hour == 24 && minute == 0 && second == 0);
    if !(1..=12).contains(&month) || !(1..=31).contains(&day) || !time_ok {
        return false;
    }
    let mut tail = &rest[15..];
    if let Some(fraction) = tail.strip_prefix(b".") {
        let digits = fraction.iter().take_while(|b| b.is_ascii_digit()).count();
        if digits == 0 {
            return false;
        }
        tail = &fraction[digits..];
    }
    match tail {
        [] | [b'Z'] => true,
        [b'+' | b'-', h1, h2, b':', m1, m2] => {
            let (h, m) = ([*h1, *h2], [*m1, *m2]);
            if !all_digits(&h) || !all_digits(&m) {
                return false;
            }
            let hours = u32::from(h[0] - b'0') * 10 + u32::from(h[1] - b'0');
            let minutes = u32::from(m[0] - b'0') * 10 + u32::from(m[1] - b'0');
            (hours < 14 && minutes < 60) || (hours == 14 && minutes == 0)
        }
        _ => false,
    }
}

fn all_digits(bytes: &[u8]) -> bool {
    !bytes.is_empty() && bytes.iter().all(u8::is_ascii_digit)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn unix_seconds_format_as_utc() {
        // Reference values from `date -u -d @N +%Y-%m-%dT%H:%M:%SZ` (GNU coreutils).
        assert_eq!(format_unix_seconds(0), "1970-01-01T00:00:00Z");
        assert_eq!(format_unix_seconds(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(format_unix_seconds(1_700_000_000), "2023-11-14T22:13:20Z");
        assert_eq!(format_unix_seconds(4_107_542_399), "2100-02-28T23:59:59Z");
        assert_eq!(format_unix_seconds(-1), "1969-12-31T23:59:59Z");
    }

    #[test]
    fn civil_from_days_agrees_with_a_day_by_day_walk() {
        // An independent computation: advance one day at a time through 1970..2400.
        let (mut year, mut month, mut day) = (1970i64, 1u32, 1u32);
        for days in 0..157_000 {
            assert_eq!(civil_from_days(days), (year, month, day), "day {days}");
            let leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
            let length = match month {
                2 if leap => 29,
                2 => 28,
                4 | 6 | 9 | 11 => 30,
                _ => 31,
            };
            day += 1;
            if day > length {
                day = 1;
                month += 1;
                if month > 12 {
                    month = 1;
                    year += 1;
                }
            }
        }
    }

    #[test]
    fn source_date_epoch_wins_over_the_clock() {
        let now = UNIX_EPOCH + Duration::from_secs(1_700_000_000);
        assert_eq!(
            timestamp_from_source_date_epoch(Some("0"), now).unwrap(),
            "1970-01-01T00:00:00Z"
        );
        assert_eq!(
            timestamp_from_source_date_epoch(None, now).unwrap(),
            "2023-11-14T22:13:20Z"
        );
        for bad in ["", "-5", "1.5", "soon", "99999999999999"] {
            let error = timestamp_from_source_date_epoch(Some(bad), now).unwrap_err();
            assert!(error.to_string().contains("SOURCE_DATE_EPOCH"), "{error}");
        }
    }

    #[test]
    fn xs_date_time_lexical_check() {
        for good in [
            "2026-01-31T12:00:00Z",
            "2026-01-31T12:00:00",
            "2026-01-31T12:00:00.125+02:00",
            "-0044-03-15T12:00:00-14:00",
            "12026-01-31T24:00:00Z",
        ] {
            assert!(is_xs_date_time(good), "{good}");
        }
        for bad in [
            "",
            "2026-01-31",
            "2026-1-31T12:00:00Z",
            "2026-13-01T12:00:00Z",
            "2026-01-32T12:00:00Z",
            "2026-01-31 12:00:00Z",
            "2026-01-31T12:60:00Z",
            "2026-01-31T12:00:00.Z",
            "2026-01-31T12:00:00+15:00",
            "0000-01-01T00:00:00Z",
            "02026-01-31T12:00:00Z",
            "2026-01-31T12:00:00Zjunk",
        ] {
            assert!(!is_xs_date_time(bad), "{bad}");
        }
    }
}
