//! Recycled 8-bit texel storage. A large pyramid (64 MB for a 12 Mpx RGB
//! image) is above glibc's mmap threshold, so every build maps fresh pages and
//! the kernel zeroes each on first touch: perf put ~10 ms of a 4000x3000 RGB
//! build in `clear_page_erms` under the level-0 copy. A dropped texture parks
//! its storage here and the next build of about the same size takes it back
//! (as a GPU driver recycles allocations), so repeated warps of big images
//! skip the zeroing. Bounded: at most [`MAX_BUFFERS`] buffers and
//! [`MAX_BYTES`] in all; buffers under [`MIN_BYTES`] are left to malloc.

use std::sync::Mutex;

/// Smaller buffers come from malloc's own free lists cheaply.
pub const MIN_BYTES: usize = 4 << 20;
/// The most memory the pool holds (and the largest buffer it keeps).
pub const MAX_BYTES: usize = 512 << 20;
pub const MAX_BUFFERS: usize = 2;

/// Parked buffers, oldest first.
struct Pool(Vec<Vec<u8>>);

impl Pool {
    /// A buffer of `len` bytes cut from one of `len` up to 1.25 `len`.
    fn take(&mut self, len: usize) -> Option<Vec<u8>> {
        if len < MIN_BYTES {
            return None;
        }
        let k = self.0.iter().position(|v| v.len() >= len && v.len() - len <= len / 4)?;
        let mut v = self.0.remove(k);
        v.truncate(len);
        Some(v)
    }

    fn give(&mut self, v: Vec<u8>) {
        if !(MIN_BYTES..=MAX_BYTES).contains(&v.len()) {
            return;
        }
        self.0.push(v);
        while self.0.len() > MAX_BUFFERS || self.bytes() > MAX_BYTES {
            self.0.remove(0);
        }
    }

    fn bytes(&self) -> usize {
        self.0.iter().map(Vec::len).sum()
    }
}

static SPARE: Mutex<Pool> = Mutex::new(Pool(Vec::new()));

fn spare() -> std::sync::MutexGuard<'static, Pool> {
    // A panic while holding the lock leaves only a list of buffers behind: still valid.
    SPARE.lock().unwrap_or_else(|e| e.into_inner())
}

/// A parked buffer of `len` bytes, or None. Its bytes are another texture's:
/// the caller must overwrite all of them.
pub(crate) fn take(len: usize) -> Option<Vec<u8>> {
    spare().take(len)
}

/// Park `v` (all `v.len()` bytes initialised) for a later [`take`]; small or
/// huge buffers are dropped, and the oldest goes when the pool is full.
pub(crate) fn give(v: Vec<u8>) {
    spare().give(v)
}

/// Free every parked buffer (the memory goes back to the system).
pub fn release() {
    spare().0.clear();
}

/// Bytes parked now.
pub fn parked_bytes() -> usize {
    spare().bytes()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hands_back_only_a_close_size() {
        let mut p = Pool(Vec::new());
        let n = MIN_BYTES + 12_345;
        let v = vec![7u8; 2 * n];
        let ptr = v.as_ptr();
        p.give(v);
        assert!(p.take(n).is_none(), "a buffer over 1.25x the request is not handed out");
        assert!(p.take(2 * n + 1).is_none(), "nor a shorter one");
        let w = p.take(2 * n - n / 4).expect("a parked buffer within 1.25x");
        assert_eq!((w.as_ptr(), w.len()), (ptr, 2 * n - n / 4));
        assert!(w.iter().all(|&b| b == 7), "the old bytes, initialised");
        assert_eq!(p.bytes(), 0);
        p.give(vec![0u8; 1000]);
        assert_eq!(p.bytes(), 0, "small buffers are not kept");
        assert!(p.take(1000).is_none());
    }

    #[test]
    fn stays_within_its_bounds() {
        let mut p = Pool(Vec::new());
        for k in 0..4 {
            p.give(vec![k as u8; MIN_BYTES + k]);
        }
        assert_eq!(p.0.len(), MAX_BUFFERS);
        assert_eq!(p.0[0][0], 2, "the oldest went first");
        p.give(vec![0u8; MAX_BYTES + 1]);
        assert_eq!(p.0.len(), MAX_BUFFERS, "a buffer over MAX_BYTES is not kept");
        p.give(vec![9u8; MAX_BYTES]);
        assert_eq!(p.0.len(), 1, "the total stays within MAX_BYTES");
        assert!(p.bytes() <= MAX_BYTES);
    }
}
