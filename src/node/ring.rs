//! A bounded single-producer single-consumer queue: wait-free, no locks, no allocation after
//! creation. The real-time loop talks to the other threads only through these.
//!
//! `try_push` fails at once when the queue is full (the caller counts the drop); `try_pop`
//! returns `None` when it is empty. Each side also sees the current depth.

use std::cell::UnsafeCell;
use std::mem::MaybeUninit;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

struct Shared<T> {
    slots: Box<[UnsafeCell<MaybeUninit<T>>]>,
    /// Next slot to read; written only by the consumer.
    head: AtomicUsize,
    /// Next slot to write; written only by the producer.
    tail: AtomicUsize,
}

// SAFETY: a slot is accessed by exactly one side at a time, handed over by the release/acquire
// pair on `tail` (producer to consumer) and `head` (consumer to producer).
unsafe impl<T: Send> Sync for Shared<T> {}
unsafe impl<T: Send> Send for Shared<T> {}

impl<T> Shared<T> {
    fn capacity(&self) -> usize {
        self.slots.len()
    }
    fn len(&self) -> usize {
        let tail = self.tail.load(Ordering::Acquire);
        let head = self.head.load(Ordering::Acquire);
        tail.wrapping_sub(head)
    }
}

impl<T> Drop for Shared<T> {
    fn drop(&mut self) {
        let head = *self.head.get_mut();
        let tail = *self.tail.get_mut();
        let cap = self.capacity();
        let mut i = head;
        while i != tail {
            // SAFETY: slots between head and tail hold initialised values nobody else owns.
            unsafe { (*self.slots[i % cap].get()).assume_init_drop() };
            i = i.wrapping_add(1);
        }
    }
}

/// The writing end.
pub struct Producer<T> {
    shared: Arc<Shared<T>>,
}

/// The reading end.
pub struct Consumer<T> {
    shared: Arc<Shared<T>>,
}

/// A queue holding up to `capacity` items (at least 1).
pub fn ring<T: Send>(capacity: usize) -> (Producer<T>, Consumer<T>) {
    let capacity = capacity.max(1);
    let slots = (0..capacity)
        .map(|_| UnsafeCell::new(MaybeUninit::uninit()))
        .collect();
    let shared = Arc::new(Shared {
        slots,
        head: AtomicUsize::new(0),
        tail: AtomicUsize::new(0),
    });
    (
        Producer {
            shared: Arc::clone(&shared),
        },
        Consumer { shared },
    )
}

impl<T: Send> Producer<T> {
    /// Appends `value`, or hands it back when the queue is full.
    #[inline]
    pub fn try_push(&mut self, value: T) -> Result<(), T> {
        let s = &*self.shared;
        let tail = s.tail.load(Ordering::Relaxed);
        let head = s.head.load(Ordering::Acquire);
        if tail.wrapping_sub(head) >= s.capacity() {
            return Err(value);
        }
        // SAFETY: the slot at tail is free (the consumer is past it) and only we write it.
        unsafe { (*s.slots[tail % s.capacity()].get()).write(value) };
        s.tail.store(tail.wrapping_add(1), Ordering::Release);
        Ok(())
    }

    /// Items queued now.
    pub fn len(&self) -> usize {
        self.shared.len()
    }

    /// Whether the queue is empty now.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The capacity.
    pub fn capacity(&self) -> usize {
        self.shared.capacity()
    }
}

impl<T: Send> Consumer<T> {
    /// Takes the oldest item, if any.
    #[inline]
    pub fn try_pop(&mut self) -> Option<T> {
        let s = &*self.shared;
        let head = s.head.load(Ordering::Relaxed);
        let tail = s.tail.load(Ordering::Acquire);
        if head == tail {
            return None;
        }
        // SAFETY: the slot at head was written and released by the producer; only we read it.
        let value = unsafe { (*s.slots[head % s.capacity()].get()).assume_init_read() };
        s.head.store(head.wrapping_add(1), Ordering::Release);
        Some(value)
    }

    /// Items queued now.
    pub fn len(&self) -> usize {
        self.shared.len()
    }

    /// Whether the queue is empty now.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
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
