//! A bounded single-producer single-consumer queue: wait-free, no locks, no allocation after
//! creation. The real-time loop talks to the other threads only through these.
//!
//! `try_push` fails at once when the queue is full (the caller counts the drop); `try_pop`
//! returns `None` when it is empty. Each side also sees the current depth.
//!
//! A thin face on [`rtrb`] (a realtime-safe SPSC ring buffer, the one audio code uses), so the
//! rest of the node reads `try_push`/`try_pop`/`len` whatever queue is behind them.

/// The writing end.
pub struct Producer<T>(rtrb::Producer<T>);

/// The reading end.
pub struct Consumer<T>(rtrb::Consumer<T>);

/// A queue holding up to `capacity` items (at least 1).
pub fn ring<T: Send>(capacity: usize) -> (Producer<T>, Consumer<T>) {
    let (p, c) = rtrb::RingBuffer::new(capacity.max(1));
    (Producer(p), Consumer(c))
}

impl<T: Send> Producer<T> {
    /// Appends `value`, or hands it back when the queue is full.
    #[inline]
    pub fn try_push(&mut self, value: T) -> Result<(), T> {
        self.0
            .push(value)
            .map_err(|rtrb::PushError::Full(value)| value)
    }

    /// Items queued now.
    pub fn len(&self) -> usize {
        self.capacity() - self.0.slots()
    }

    /// Whether the queue is empty now.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The capacity.
    pub fn capacity(&self) -> usize {
        self.0.buffer().capacity()
    }
}

impl<T: Send> Consumer<T> {
    /// Takes the oldest item, if any.
    #[inline]
    pub fn try_pop(&mut self) -> Option<T> {
        self.0.pop().ok()
    }

    /// Items queued now.
    pub fn len(&self) -> usize {
        self.0.slots()
    }

    /// Whether the queue is empty now.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fifo_full_and_empty() {
        let (mut p, mut c) = ring::<u32>(3);
        assert_eq!(c.try_pop(), None);
        for i in 0..3 {
            p.try_push(i).unwrap();
        }
        assert_eq!(p.try_push(9), Err(9));
        assert_eq!(p.len(), 3);
        assert_eq!(c.try_pop(), Some(0));
        p.try_push(3).unwrap();
        assert_eq!(
            (c.try_pop(), c.try_pop(), c.try_pop(), c.try_pop()),
            (Some(1), Some(2), Some(3), None)
        );
    }

    #[test]
    fn crosses_threads_in_order_and_drops_leftovers() {
        let (mut p, mut c) = ring::<Box<u64>>(64);
        let n = 200_000u64;
        let t = std::thread::spawn(move || {
            let mut next = 0;
            while next < n {
                if let Some(v) = c.try_pop() {
                    assert_eq!(*v, next);
                    next += 1;
                }
            }
            c
        });
        let mut i = 0;
        while i < n {
            if p.try_push(Box::new(i)).is_ok() {
                i += 1;
            }
        }
        let _c = t.join().unwrap();
        p.try_push(Box::new(1)).unwrap(); // left in the queue: freed on drop (miri/valgrind clean)
    }
}
