//! A Unix time as a UTC calendar date and time of day, for names and stamps written as text
//! (recording file names, DDS permissions' validity). No time zones, no leap seconds (Unix time
//! has none).

/// A UTC date and time of day, to the second.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct UtcDateTime {
    pub(crate) year: i64,
    /// 1 to 12.
    pub(crate) month: i64,
    /// 1 to 31.
    pub(crate) day: i64,
    pub(crate) hour: i64,
    pub(crate) minute: i64,
    pub(crate) second: i64,
}

impl UtcDateTime {
    /// The date and time of `unix_s` seconds after 1970-01-01T00:00:00Z (before it when
    /// negative).
    pub(crate) fn from_unix_s(unix_s: i64) -> Self {
        let (days, rem) = (unix_s.div_euclid(86_400), unix_s.rem_euclid(86_400));
        // Civil date from days since 1970-01-01: Howard Hinnant's civil_from_days
        // (https://howardhinnant.github.io/date_algorithms.html), in 400-year eras from
        // 0000-03-01.
        let z = days + 719_468;
        let era = z.div_euclid(146_097);
        let doe = z.rem_euclid(146_097);
        let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
        let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
        let mp = (5 * doy + 2) / 153;
        let day = doy - (153 * mp + 2) / 5 + 1;
        let month = if mp < 10 { mp + 3 } else { mp - 9 };
        Self {
            year: yoe + era * 400 + i64::from(month <= 2),
            month,
            day,
            hour: rem / 3600,
            minute: rem % 3600 / 60,
            second: rem % 60,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::UtcDateTime;

    fn ymd_hms(unix_s: i64) -> [i64; 6] {
        let t = UtcDateTime::from_unix_s(unix_s);
        [t.year, t.month, t.day, t.hour, t.minute, t.second]
    }

    /// Against dates `date -u -d @S` prints.
    #[test]
    fn known_dates() {
        assert_eq!(ymd_hms(0), [1970, 1, 1, 0, 0, 0]);
        // A leap day, a century that is no leap year, one that is.
        assert_eq!(ymd_hms(1_709_210_096), [2024, 2, 29, 12, 34, 56]);
        assert_eq!(ymd_hms(4_102_444_800), [2100, 1, 1, 0, 0, 0]);
        assert_eq!(ymd_hms(951_782_400), [2000, 2, 29, 0, 0, 0]);
        assert_eq!(ymd_hms(1_781_356_599), [2026, 6, 13, 13, 16, 39]);
        // Before 1970: 1969-12-31T23:59:59Z.
        assert_eq!(ymd_hms(-1), [1969, 12, 31, 23, 59, 59]);
    }
}
