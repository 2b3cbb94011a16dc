//! A single-writer, single-reader triple buffer: the writer publishes whole values, the reader
//! always gets the latest one, and neither ever waits for the other.
//!
//! Three slots: one owned by the writer, one by the reader, one "back" slot in between. The
//! writer fills its slot and swaps it with the back slot; the reader swaps its slot with the
//! back slot when a fresh value is there. Ownership moves only through one atomic word (the
//! back index plus a "fresh" bit), so at any time each slot has exactly one owner.
//!
//! The slots are `Mutex`es only to stay in safe Rust: by the protocol a slot is never locked by
//! two sides at once, so every lock is uncontended (one atomic compare-and-swap, no system
//! call, no waiting). The writer reuses the slot it gets back, so a value type holding `Vec`s
//! is published without allocating once the vectors have grown to size.

use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

/// Set in the back word when the back slot holds a value the reader has not taken yet.
const FRESH: u8 = 0b100;
const INDEX: u8 = 0b011;

struct Shared<T> {
    slots: [Mutex<T>; 3],
    /// Index of the back slot, plus [`FRESH`].
    back: AtomicU8,
}

impl<T> Shared<T> {
    fn slot(&self, i: u8) -> MutexGuard<'_, T> {
        // Uncontended by construction (see the module docs); a poisoned slot only means a
        // panic while it was written, and the value is still a valid `T`.
        self.slots[usize::from(i & INDEX)]
            .lock()
            .unwrap_or_else(|e| e.into_inner())
    }
}

/// The writing half of a [`triple_buffer`].
pub struct Publisher<T> {
    shared: Arc<Shared<T>>,
    own: u8,
}

/// The reading half of a [`triple_buffer`].
pub struct Subscriber<T> {
    shared: Arc<Shared<T>>,
    own: u8,
}

/// A triple buffer whose three slots start as copies of `initial`.
pub fn triple_buffer<T: Clone>(initial: T) -> (Publisher<T>, Subscriber<T>) {
    let shared = Arc::new(Shared {
        slots: [
            Mutex::new(initial.clone()),
            Mutex::new(initial.clone()),
            Mutex::new(initial),
        ],
        back: AtomicU8::new(1),
    });
    (
        Publisher {
            shared: shared.clone(),
            own: 0,
        },
        Subscriber { shared, own: 2 },
    )
}

impl<T> Publisher<T> {
    /// Lets `fill` overwrite the writer's slot (it holds an older value to reuse), then
    /// publishes it.
    pub fn publish_with(&mut self, fill: impl FnOnce(&mut T)) {
        fill(&mut self.shared.slot(self.own));
        // Release: the slot's content is visible to whoever acquires the swapped index.
        let old = self.shared.back.swap(self.own | FRESH, Ordering::AcqRel);
        self.own = old & INDEX;
    }

    /// Publishes `value`.
    pub fn publish(&mut self, value: T) {
        self.publish_with(|slot| *slot = value);
    }
}

impl<T> Subscriber<T> {
    /// Takes the latest published value if there is a new one; returns whether there was.
    pub fn update(&mut self) -> bool {
        // Cheap check first: no swap (and no cache-line write) while nothing is new.
        if self.shared.back.load(Ordering::Acquire) & FRESH == 0 {
            return false;
        }
        let old = self.shared.back.swap(self.own, Ordering::AcqRel);
        self.own = old & INDEX;
        true
    }

    /// The value taken by the last [`update`](Self::update) (the initial value before any).
    pub fn current(&self) -> MutexGuard<'_, T> {
        self.shared.slot(self.own)
    }

    /// [`update`](Self::update), then [`current`](Self::current).
    pub fn latest(&mut self) -> MutexGuard<'_, T> {
        self.update();
        self.current()
    }
}

impl<T> std::fmt::Debug for Publisher<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Publisher").field("own", &self.own).finish()
    }
}

impl<T> std::fmt::Debug for Subscriber<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Subscriber")
            .field("own", &self.own)
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reader_sees_latest_and_only_once() {
        let (mut w, mut r) = triple_buffer(0u64);
        assert!(!r.update());
        assert_eq!(*r.current(), 0);
        w.publish(1);
        w.publish(2);
        assert!(r.update());
        assert_eq!(*r.current(), 2);
        assert!(!r.update());
        assert_eq!(*r.latest(), 2);
    }

    #[test]
    fn concurrent_values_are_whole_and_monotone() {
        // Each value is a vector of identical numbers: a torn read would mix two of them.
        let (mut w, mut r) = triple_buffer(vec![0u64; 64]);
        let writer = std::thread::spawn(move || {
            for k in 1..=20_000u64 {
                w.publish_with(|v| v.iter_mut().for_each(|x| *x = k));
            }
        });
        let mut last = 0;
        while last < 20_000 {
            let v = r.latest();
            assert!(v.iter().all(|&x| x == v[0]), "torn value");
            assert!(v[0] >= last, "went back from {last} to {}", v[0]);
            last = v[0];
        }
        writer.join().unwrap();
    }
}
