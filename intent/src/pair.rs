//! A second thread for one caller's short parallel sections: [`Helper::join`] runs one closure
//! on the calling thread and another on the helper, and returns when both are done.
//!
//! Why not a thread per section or a pool: MINT-RVAE's hand-written pass runs some 150 matrix
//! products a batch, most of them tens of microseconds long. Starting a thread for each cost more
//! than it saved (`dense`'s module note), and a pool's idle workers go to sleep and must be woken.
//! The helper here spins on an atomic counter for a while after each section (so the next one,
//! microseconds later, starts at once) and only then parks.
//!
//! What runs where never depends on timing: a section is always the same two closures, so
//! what a caller computes through it is the same at any load, and the same as running both
//! closures on one thread.

use std::cell::UnsafeCell;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::thread::{self, JoinHandle};
use std::time::Duration;

/// Spins of the helper between sections before it parks (about 50 µs on this project's CPU).
const SPINS_BEFORE_PARKING: u32 = 1 << 14;

/// A closure's address with its lifetime erased: valid while the section that posted it runs.
#[derive(Clone, Copy)]
struct Job(*const (dyn Fn() + Sync));

// SAFETY: the closure behind it is `Sync`, so calling it from the helper is sound; the pointer
// is only dereferenced while the posting `join` waits for it (see `Helper::join`).
#[allow(unsafe_code)]
unsafe impl Send for Job {}

/// What the caller and the helper share.
struct Shared {
    /// Sections posted so far; a new value tells the helper that `job` holds the next one.
    posted: AtomicUsize,
    /// Sections the helper has finished.
    finished: AtomicUsize,
    /// The posted section's closure, written by the caller before `posted` is raised and read
    /// by the helper after it sees the new count (release/acquire on `posted`).
    job: UnsafeCell<Option<Job>>,
    /// Whether the helper's last closure panicked.
    panicked: AtomicBool,
    /// Set when the [`Helper`] is dropped.
    stop: AtomicBool,
}

// SAFETY: `job` is written only by the one caller of `join` (it takes `&mut Helper`) while the
// helper is waiting for a new `posted`, and read only by the helper after it saw that count;
// the counters order the two.
#[allow(unsafe_code)]
unsafe impl Sync for Shared {}

/// A named helper thread that runs the second closure of each [`Helper::join`].
pub(crate) struct Helper {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for Helper {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Helper")
            .field("posted", &self.shared.posted.load(Ordering::Relaxed))
            .finish_non_exhaustive()
    }
}

impl Helper {
    /// Starts the helper thread, named `name`.
    ///
    /// # Errors
    /// If the thread cannot be started.
    pub(crate) fn start(name: &str) -> std::io::Result<Self> {
        let shared = Arc::new(Shared {
            posted: AtomicUsize::new(0),
            finished: AtomicUsize::new(0),
            job: UnsafeCell::new(None),
            panicked: AtomicBool::new(false),
            stop: AtomicBool::new(false),
        });
        let theirs = Arc::clone(&shared);
        let thread = thread::Builder::new()
            .name(name.to_owned())
            .spawn(move || serve(&theirs))?;
        Ok(Self {
            shared,
            thread: Some(thread),
        })
    }

    /// Runs `here` on this thread and `there` on the helper; returns once both have finished.
    ///
    /// # Panics
    /// If either closure panicked (after both have finished).
    #[allow(unsafe_code)]
    pub(crate) fn join(&mut self, here: impl FnOnce(), there: &(dyn Fn() + Sync)) {
        // SAFETY: only the lifetime is erased. The helper calls the closure before it raises
        // `finished`, and this function does not return or unwind before `finished` has caught
        // up with `posted` (the guard below waits on drop), so the closure outlives every use.
        let job = Job(unsafe {
            std::mem::transmute::<*const (dyn Fn() + Sync + '_), *const (dyn Fn() + Sync)>(there)
        });
        let shared = &*self.shared;
        // SAFETY: the helper reads `job` only after seeing a new `posted`, and the last section
        // has finished (every `join` waits), so nothing reads it now.
        unsafe { *shared.job.get() = Some(job) };
        // A panic left over from a section whose caller unwound is not this section's.
        shared.panicked.store(false, Ordering::Relaxed);
        let section = shared.posted.fetch_add(1, Ordering::Release) + 1;
        if let Some(thread) = &self.thread {
            thread.thread().unpark();
        }
        let wait = WaitFor { shared, section };
        here();
        drop(wait);
        if shared.panicked.swap(false, Ordering::Relaxed) {
            panic!("the helper thread's half of a parallel section panicked");
        }
    }
}

impl Drop for Helper {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        if let Some(thread) = self.thread.take() {
            thread.thread().unpark();
            // A helper that panicked outside a closure has nothing left to report.
            let _ = thread.join();
        }
    }
}

/// Waits, when dropped, until the helper has finished `section`: also when the caller's own
/// closure unwinds, so the helper never runs a closure whose data is gone.
struct WaitFor<'a> {
    shared: &'a Shared,
    section: usize,
}

impl Drop for WaitFor<'_> {
    fn drop(&mut self) {
        let mut spins = 0u32;
        while self.shared.finished.load(Ordering::Acquire) < self.section {
            if spins < SPINS_BEFORE_PARKING {
                spins += 1;
                std::hint::spin_loop();
            } else {
                thread::yield_now();
            }
        }
    }
}

/// The helper's loop: wait for a section, run its closure, say it is done.
#[allow(unsafe_code)]
fn serve(shared: &Shared) {
    let mut done = 0usize;
    loop {
        let mut spins = 0u32;
        loop {
            if shared.posted.load(Ordering::Acquire) > done {
                break;
            }
            if shared.stop.load(Ordering::Acquire) {
                return;
            }
            if spins < SPINS_BEFORE_PARKING {
                spins += 1;
                std::hint::spin_loop();
            } else {
                // `join` unparks after posting, so a section posted meanwhile is not missed;
                // the timeout only bounds a lost wake-up.
                thread::park_timeout(Duration::from_millis(1));
            }
        }
        // SAFETY: the caller wrote `job` before raising `posted` (acquired above) and waits for
        // `finished` before writing it again or letting the closure go.
        let job = unsafe { *shared.job.get() };
        if let Some(Job(closure)) = job {
            // SAFETY: see `Helper::join`: the closure is alive until `finished` is raised.
            let closure = unsafe { &*closure };
            if catch_unwind(AssertUnwindSafe(closure)).is_err() {
                shared.panicked.store(true, Ordering::Relaxed);
            }
        }
        done += 1;
        shared.finished.store(done, Ordering::Release);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    #[test]
    fn both_halves_run_and_see_the_callers_data() {
        let mut helper = Helper::start("pair-test").unwrap();
        let mut data = vec![0u64; 1000];
        for round in 1..=200u64 {
            let (left, right) = data.split_at_mut(500);
            let right = Mutex::new(right);
            helper.join(|| left.iter_mut().for_each(|v| *v += round), &|| {
                right
                    .lock()
                    .unwrap()
                    .iter_mut()
                    .for_each(|v| *v += 2 * round)
            });
        }
        let sum: u64 = (1..=200).sum();
        assert!(data[..500].iter().all(|&v| v == sum));
        assert!(data[500..].iter().all(|&v| v == 2 * sum));
    }

    /// A section posted after the helper has stopped spinning and parked still runs.
    #[test]
    fn a_parked_helper_wakes_for_the_next_section() {
        let mut helper = Helper::start("pair-test").unwrap();
        let count = AtomicUsize::new(0);
        for _ in 0..3 {
            helper.join(|| {}, &|| {
                count.fetch_add(1, Ordering::Relaxed);
            });
            // Far longer than the spins before parking.
            thread::sleep(Duration::from_millis(20));
        }
        assert_eq!(count.load(Ordering::Relaxed), 3);
    }

    #[test]
    fn a_panic_on_the_helper_reaches_the_caller_and_the_helper_goes_on() {
        let mut helper = Helper::start("pair-test").unwrap();
        let caught = catch_unwind(AssertUnwindSafe(|| helper.join(|| {}, &|| panic!("there"))));
        assert!(caught.is_err());
        let ran = AtomicBool::new(false);
        helper.join(|| {}, &|| ran.store(true, Ordering::Relaxed));
        assert!(ran.load(Ordering::Relaxed));
    }
}
