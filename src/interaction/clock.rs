//! Time for the loops: one shared monotonic clock and a deadline pacer for periodic loops.

use std::time::{Duration, Instant};

/// Seconds since a common start, shared by the haptic and simulation threads so that
/// time stamps (e.g. the watchdog's) compare across threads.
#[derive(Debug, Clone, Copy)]
pub struct SessionClock {
    start: Instant,
}

impl SessionClock {
    /// A clock reading 0 now.
    pub fn start() -> Self {
        SessionClock {
            start: Instant::now(),
        }
    }

    /// Seconds since the start.
    pub fn now(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// The instant `t` seconds after the start.
    pub fn instant(&self, t: f64) -> Instant {
        self.start + Duration::from_secs_f64(t.max(0.0))
    }
}

/// How long before a deadline [`wait_until`] stops sleeping and spins: Linux wakes a sleeping
/// thread 50-100 us late (timer slack plus scheduling), so sleeping to the deadline itself
/// would make every period long.
pub const SPIN_MARGIN: Duration = Duration::from_micros(100);

/// Waits until `deadline`: sleeps until [`SPIN_MARGIN`] before it, then spins.
pub fn wait_until(deadline: Instant) {
    let now = Instant::now();
    if deadline > now + SPIN_MARGIN {
        std::thread::sleep(deadline - now - SPIN_MARGIN);
    }
    while Instant::now() < deadline {
        std::hint::spin_loop();
    }
}

/// Deadlines of a periodic loop of period `period` (s) on a [`SessionClock`].
///
/// Deadlines are `start + k * period` (no drift from accumulated rounding). When the loop has
/// fallen more than one period behind, the missed deadlines are skipped rather than run back
/// to back, so a hiccup costs one long period instead of a burst of short ones.
#[derive(Debug, Clone)]
pub struct Pacer {
    clock: SessionClock,
    period: f64,
    k: u64,
    t0: f64,
    skipped: u64,
}

impl Pacer {
    /// A pacer whose first deadline is one period from now.
    pub fn new(clock: SessionClock, period: f64) -> Self {
        Pacer {
            clock,
            period,
            k: 0,
            t0: clock.now(),
            skipped: 0,
        }
    }

    /// Waits for the next deadline and returns the clock time (s) on waking.
    pub fn wait(&mut self) -> f64 {
        self.k += 1;
        let mut deadline = self.t0 + self.k as f64 * self.period;
        let now = self.clock.now();
        if now > deadline + self.period {
            let behind = ((now - deadline) / self.period).floor() as u64;
            self.k += behind;
            self.skipped += behind;
            deadline = self.t0 + self.k as f64 * self.period;
        }
        wait_until(self.clock.instant(deadline));
        self.clock.now()
    }

    /// Deadlines skipped so far because the loop was late.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }
}
