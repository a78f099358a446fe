//! `builtin_interfaces`: [`Time`] and [`Duration`].

use serde::{Deserialize, Serialize};

use crate::ros_message;

const NANOS_PER_SEC: i64 = 1_000_000_000;

/// `builtin_interfaces/msg/Time`: a point in time, `sec + nanosec·10⁻⁹` seconds.
///
/// `nanosec` is always in `0..10⁹`; times before the epoch have negative `sec`
/// (−0.25 s is `{sec: -1, nanosec: 750_000_000}`), as in rclcpp. The wire format holds `sec` in
/// an `i32`: conversions saturate at its range (years 1901..2038) instead of wrapping.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
pub struct Time {
    /// Whole seconds (since the Unix epoch for wall time; since start for simulated time).
    pub sec: i32,
    /// Nanoseconds within the second, `0..1_000_000_000`.
    pub nanosec: u32,
}

ros_message!(
    Time,
    TIME,
    "builtin_interfaces",
    "Time",
    text: "int32 sec\nuint32 nanosec\n",
    uses: [],
    hash: "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197",
);

/// Splits a signed nanosecond count into (floored seconds, nanoseconds in 0..10⁹), saturating
/// seconds to the `i32` range.
fn split_nanos(nanos: i128) -> (i32, u32) {
    let n = NANOS_PER_SEC as i128;
    let sec = nanos.div_euclid(n);
    let nsec = nanos.rem_euclid(n) as u32;
    if sec > i32::MAX as i128 {
        (i32::MAX, 999_999_999)
    } else if sec < i32::MIN as i128 {
        (i32::MIN, 0)
    } else {
        (sec as i32, nsec)
    }
}

/// Rounds `secs` to whole nanoseconds; NaN maps to 0, ±∞ saturate.
fn secs_f64_to_nanos(secs: f64) -> i128 {
    if secs.is_nan() {
        return 0;
    }
    // i128 holds ±1.7e38 ns; anything beyond i32 seconds saturates in split_nanos anyway.
    let ns = (secs * 1e9).round();
    ns.clamp(-1e30, 1e30) as i128
}

impl Time {
    /// Time zero.
    pub const ZERO: Time = Time { sec: 0, nanosec: 0 };

    /// From seconds as `f64`, rounded to the nearest nanosecond (NaN → zero, out of range →
    /// saturated).
    pub fn from_secs_f64(secs: f64) -> Self {
        let (sec, nanosec) = split_nanos(secs_f64_to_nanos(secs));
        Time { sec, nanosec }
    }

    /// As seconds in `f64` (exact to ~0.2 µs for present-day epoch times, to 1 ns below ~10⁷ s).
    pub fn as_secs_f64(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }

    /// From a nanosecond count (e.g. simulated time `k·dt` in ns).
    pub fn from_nanos(nanos: u64) -> Self {
        let (sec, nanosec) = split_nanos(nanos as i128);
        Time { sec, nanosec }
    }

    /// From a signed nanosecond count (negative = before the epoch).
    pub fn from_nanos_i64(nanos: i64) -> Self {
        let (sec, nanosec) = split_nanos(nanos as i128);
        Time { sec, nanosec }
    }

    /// As a signed nanosecond count. Exact: every `Time` fits in an `i64` of nanoseconds.
    pub fn as_nanos(&self) -> i64 {
        self.sec as i64 * NANOS_PER_SEC + self.nanosec as i64
    }

    /// Current wall-clock time (system clock). For simulated time build it from `k·dt` instead.
    pub fn now() -> Self {
        let since = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH);
        match since {
            Ok(d) => Self::from_nanos(d.as_nanos().min(u64::MAX as u128) as u64),
            Err(e) => Self::from_nanos_i64(-(e.duration().as_nanos().min(i64::MAX as u128) as i64)),
        }
    }
}

/// `builtin_interfaces/msg/Duration`: a signed span of time, `sec + nanosec·10⁻⁹` seconds, with
/// the same normalisation as [`Time`] (`nanosec` in `0..10⁹`, negative spans have negative `sec`).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
pub struct Duration {
    /// Whole seconds (floored).
    pub sec: i32,
    /// Nanoseconds within the second, `0..1_000_000_000`.
    pub nanosec: u32,
}

ros_message!(
    Duration,
    DURATION,
    "builtin_interfaces",
    "Duration",
    text: "int32 sec\nuint32 nanosec\n",
    uses: [],
    hash: "RIHS01_e8d009f659816f758b75334ee1a9ca5b5c0b859843261f14c7f937349599d93b",
);

impl Duration {
    /// From seconds as `f64`, rounded to the nearest nanosecond (NaN → zero, saturating).
    pub fn from_secs_f64(secs: f64) -> Self {
        let (sec, nanosec) = split_nanos(secs_f64_to_nanos(secs));
        Duration { sec, nanosec }
    }

    /// As seconds in `f64`.
    pub fn as_secs_f64(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }

    /// From a signed nanosecond count.
    pub fn from_nanos_i64(nanos: i64) -> Self {
        let (sec, nanosec) = split_nanos(nanos as i128);
        Duration { sec, nanosec }
    }

    /// As a signed nanosecond count.
    pub fn as_nanos(&self) -> i64 {
        self.sec as i64 * NANOS_PER_SEC + self.nanosec as i64
    }
}

impl From<std::time::Duration> for Duration {
    /// Saturates above `i32::MAX` seconds.
    fn from(d: std::time::Duration) -> Self {
        let (sec, nanosec) = split_nanos(d.as_nanos() as i128);
        Duration { sec, nanosec }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_from_secs_splits_and_rounds() {
        assert_eq!(
            Time::from_secs_f64(1.5),
            Time {
                sec: 1,
                nanosec: 500_000_000
            }
        );
        assert_eq!(
            Time::from_secs_f64(0.000_000_000_6),
            Time { sec: 0, nanosec: 1 }
        );
        // 0.001 is not exact in binary; rounding (not truncation) must give 1 ms.
        assert_eq!(
            Time::from_secs_f64(0.001),
            Time {
                sec: 0,
                nanosec: 1_000_000
            }
        );
        assert_eq!(Time::from_secs_f64(f64::NAN), Time::ZERO);
    }

    #[test]
    fn negative_time_is_floored_like_rclcpp() {
        let t = Time::from_secs_f64(-0.25);
        assert_eq!(
            t,
            Time {
                sec: -1,
                nanosec: 750_000_000
            }
        );
        assert_eq!(t.as_nanos(), -250_000_000);
        assert_eq!(
            Time::from_nanos_i64(-1),
            Time {
                sec: -1,
                nanosec: 999_999_999
            }
        );
        assert!((t.as_secs_f64() + 0.25).abs() < 1e-15);
    }

    #[test]
    fn time_saturates_instead_of_wrapping() {
        assert_eq!(
            Time::from_secs_f64(1e12),
            Time {
                sec: i32::MAX,
                nanosec: 999_999_999
            }
        );
        assert_eq!(
            Time::from_secs_f64(f64::NEG_INFINITY),
            Time {
                sec: i32::MIN,
                nanosec: 0
            }
        );
        assert_eq!(Time::from_nanos(u64::MAX).sec, i32::MAX);
    }

    #[test]
    fn nanos_round_trip() {
        for ns in [
            0i64,
            1,
            999_999_999,
            1_000_000_000,
            1_734_567_890_123_456_789,
            -5,
        ] {
            assert_eq!(Time::from_nanos_i64(ns).as_nanos(), ns);
            assert_eq!(Duration::from_nanos_i64(ns).as_nanos(), ns);
        }
        // k·dt with dt = 1 ms stays exact.
        assert_eq!(
            Time::from_nanos(12_345 * 1_000_000),
            Time {
                sec: 12,
                nanosec: 345_000_000
            }
        );
    }

    #[test]
    fn duration_from_std() {
        let d: Duration = std::time::Duration::from_millis(2500).into();
        assert_eq!(
            d,
            Duration {
                sec: 2,
                nanosec: 500_000_000
            }
        );
    }

    #[test]
    fn field_order_matches_msg() {
        let s = serde_json::to_string(&Time { sec: 1, nanosec: 2 }).unwrap();
        assert_eq!(s, r#"{"sec":1,"nanosec":2}"#);
    }
}
