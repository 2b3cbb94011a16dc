//! Loop timing statistics: achieved rate and period jitter, allocation-free per sample.
//!
//! The period error of a tick is `|actual period - nominal period|`. It goes into a histogram
//! of 1 us bins (up to [`HISTOGRAM_US`], beyond that one overflow bin) plus an exact maximum,
//! so that median and p99 come at 1 us resolution from a fixed-size structure that a 1 kHz
//! loop can update for hours without allocating.

/// Histogram range (us); larger errors are counted in the overflow bin (and in the maximum).
pub const HISTOGRAM_US: usize = 20_000;

/// Median, 99th percentile and maximum of a loop's period error, in microseconds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Jitter {
    /// Median period error (us).
    pub median_us: f64,
    /// 99th percentile of the period error (us).
    pub p99_us: f64,
    /// Largest period error (us).
    pub max_us: f64,
}

/// Period statistics of a periodic loop.
#[derive(Clone)]
pub struct PeriodStats {
    nominal: f64,
    bins: Box<[u32]>,
    overflow: u64,
    count: u64,
    max_error: f64,
    sum_period: f64,
    /// Periods longer than twice the nominal one (missed deadlines).
    overruns: u64,
}

impl PeriodStats {
    /// Statistics for a loop of `nominal` period (s).
    pub fn new(nominal: f64) -> Self {
        PeriodStats {
            nominal,
            bins: vec![0; HISTOGRAM_US].into_boxed_slice(),
            overflow: 0,
            count: 0,
            max_error: 0.0,
            sum_period: 0.0,
            overruns: 0,
        }
    }

    /// Records one measured period (s). Non-finite or negative periods are ignored.
    pub fn record(&mut self, period: f64) {
        if !(period.is_finite() && period >= 0.0) {
            return;
        }
        let error = (period - self.nominal).abs();
        let us = (error * 1e6) as usize;
        match self.bins.get_mut(us) {
            Some(b) => *b = b.saturating_add(1),
            None => self.overflow += 1,
        }
        self.count += 1;
        self.sum_period += period;
        self.max_error = self.max_error.max(error);
        if period > 2.0 * self.nominal {
            self.overruns += 1;
        }
    }

    /// Number of recorded periods.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Periods longer than twice the nominal one.
    pub fn overruns(&self) -> u64 {
        self.overruns
    }

    /// Achieved rate (Hz): recorded periods over their total duration (0 before any).
    pub fn rate(&self) -> f64 {
        if self.sum_period > 0.0 {
            self.count as f64 / self.sum_period
        } else {
            0.0
        }
    }

    /// Median, p99 and maximum of the period error (us); bins report their upper edge.
    pub fn jitter(&self) -> Jitter {
        let quantile = |q: f64| -> f64 {
            if self.count == 0 {
                return 0.0;
            }
            let rank = ((q * self.count as f64).ceil() as u64).max(1);
            let mut seen = 0u64;
            for (us, &n) in self.bins.iter().enumerate() {
                seen += u64::from(n);
                if seen >= rank {
                    return (us + 1) as f64;
                }
            }
            self.max_error * 1e6
        };
        Jitter {
            median_us: quantile(0.5),
            p99_us: quantile(0.99),
            max_us: self.max_error * 1e6,
        }
    }
}

impl std::fmt::Debug for PeriodStats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PeriodStats")
            .field("nominal", &self.nominal)
            .field("count", &self.count)
            .field("rate", &self.rate())
            .field("jitter", &self.jitter())
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_at_one_microsecond_resolution() {
        let mut s = PeriodStats::new(1e-3);
        for _ in 0..98 {
            s.record(1.0005e-3); // 0.5 us error: bin 0
        }
        s.record(1.0105e-3); // 10.5 us
        s.record(3e-3); // 2000 us, an overrun
        let j = s.jitter();
        assert_eq!(j.median_us, 1.0);
        assert_eq!(j.p99_us, 11.0);
        assert!((j.max_us - 2000.0).abs() < 1e-6);
        assert_eq!(s.overruns(), 1);
        assert!((s.rate() - 100.0 / (98.0 * 1.0005e-3 + 1.0105e-3 + 3e-3)).abs() < 1e-9);
        s.record(f64::NAN);
        assert_eq!(s.count(), 100);
    }
}
