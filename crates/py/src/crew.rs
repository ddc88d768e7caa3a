//! A crew of persistent worker threads for the vector environment's step: each worker owns a
//! job slot and runs one job per [`Crew::start`], and between jobs it spins for a short
//! while before it sleeps, so that a step that follows the previous one within
//! [`SPIN_IDLE`] hands its work over without waking a sleeping thread.
//!
//! Why not rayon's pool: a vector step of 64 drive plants is ≈ 20 µs of work, and handing
//! half of it to a pool thread that has gone to sleep costs a futex wake-up of several µs
//! (tens on an oversubscribed host), which is why `threads = 2` lost to the serial step at
//! N = 64 (README, "Speed against gym-electric-motor"). A worker of this crew that is
//! still spinning sees the start flag within ≈ 100 ns.
//!
//! No `unsafe`: a job's data moves into the worker's slot through a [`Mutex`] (the worker
//! holds the lock only while it runs the job; the caller locks it only while the worker is
//! idle, so the lock is never contended), and an atomic flag per worker says whose turn it
//! is. A job that panics is caught in the worker ([`std::panic::catch_unwind`]) and
//! reported by [`Crew::finish`] as an error; the worker keeps serving.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::{self, JoinHandle, Thread};
use std::time::{Duration, Instant};

/// How long an idle worker, and a caller waiting for a worker, spin before they sleep. A
/// spinning thread occupies its core: long enough to bridge the Python between two steps
/// of a rollout (a few µs, tens with a small policy), short enough that an idle
/// environment gives its cores back at once.
pub const SPIN_IDLE: Duration = Duration::from_micros(200);

/// Slot states (`Slot::state`).
const IDLE: u8 = 0;
const GO: u8 = 1;
const DONE: u8 = 2;
const PANICKED: u8 = 3;
const QUIT: u8 = 4;

/// One worker's job, its turn flag, and who waits for it.
struct Slot<J> {
    job: Mutex<J>,
    state: AtomicU8,
    /// The thread to wake when the job is done (the caller of [`Crew::start`]).
    waiter: Mutex<Option<Thread>>,
}

/// `lock` that ignores poisoning: a job's data stays consistent whatever a panicking job
/// left in it (the panic is reported by [`Crew::finish`]).
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Persistent worker threads, each with a job of type `J` run by `work`.
pub struct Crew<J: Send + 'static> {
    slots: Vec<Arc<Slot<J>>>,
    handles: Vec<JoinHandle<()>>,
}

/// Spins until `done()` or [`SPIN_IDLE`] has passed; true if `done()`.
fn spin_until(mut done: impl FnMut() -> bool) -> bool {
    let t0 = Instant::now();
    loop {
        for _ in 0..64 {
            if done() {
                return true;
            }
            std::hint::spin_loop();
        }
        if t0.elapsed() >= SPIN_IDLE {
            return done();
        }
    }
}

impl<J: Send + 'static> Crew<J> {
    /// `jobs.len()` workers, worker `j` owning job `jobs[j]`, each running `work` on its job
    /// when started. Fails if the OS refuses a thread (the threads already made are
    /// stopped).
    pub fn new(jobs: Vec<J>, work: fn(&mut J)) -> std::io::Result<Self> {
        let mut crew = Crew { slots: Vec::new(), handles: Vec::new() };
        for (j, job) in jobs.into_iter().enumerate() {
            let slot = Arc::new(Slot {
                job: Mutex::new(job),
                state: AtomicU8::new(IDLE),
                waiter: Mutex::new(None),
            });
            let mine = Arc::clone(&slot);
            let handle = thread::Builder::new()
                .name(format!("pmsm-env-{}", j + 1))
                .spawn(move || serve(&mine, work))?;
            crew.slots.push(slot);
            crew.handles.push(handle);
        }
        Ok(crew)
    }

    /// Number of workers.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Worker `j`'s job, to fill before [`Crew::start`] or read after [`Crew::finish`].
    /// Between the two the worker holds it: do not call this for a started worker.
    pub fn job(&self, j: usize) -> MutexGuard<'_, J> {
        lock(&self.slots[j].job)
    }

    /// Starts every worker on its job; the calling thread will be woken by them.
    pub fn start(&self) {
        let me = thread::current();
        for (slot, h) in self.slots.iter().zip(&self.handles) {
            *lock(&slot.waiter) = Some(me.clone());
            slot.state.store(GO, Ordering::Release);
            h.thread().unpark();
        }
    }

    /// Waits until every started worker has finished its job. Err if a job panicked (its
    /// data is whatever the panic left).
    pub fn finish(&self) -> Result<(), String> {
        let mut result = Ok(());
        for (j, slot) in self.slots.iter().enumerate() {
            let ended = || matches!(slot.state.load(Ordering::Acquire), DONE | PANICKED);
            if !spin_until(ended) {
                while !ended() {
                    thread::park_timeout(Duration::from_millis(1));
                }
            }
            if slot.state.swap(IDLE, Ordering::AcqRel) == PANICKED {
                result = Err(format!("worker thread {} of the vector step panicked", j + 1));
            }
        }
        result
    }
}

/// A worker's loop: wait for GO (spinning for [`SPIN_IDLE`], then parked), run the job,
/// publish DONE (or PANICKED) and wake the waiter; until QUIT.
fn serve<J>(slot: &Slot<J>, work: fn(&mut J)) {
    loop {
        let go = || matches!(slot.state.load(Ordering::Acquire), GO | QUIT);
        if !spin_until(go) {
            // The parking token makes an unpark between the test and `park` not lost.
            while !go() {
                thread::park();
            }
        }
        if slot.state.load(Ordering::Acquire) == QUIT {
            return;
        }
        let ok = catch_unwind(AssertUnwindSafe(|| work(&mut lock(&slot.job)))).is_ok();
        let end = if ok { DONE } else { PANICKED };
        // GO → DONE; if the crew was dropped meanwhile (QUIT), leave.
        if slot.state.compare_exchange(GO, end, Ordering::AcqRel, Ordering::Acquire).is_err() {
            return;
        }
        if let Some(t) = lock(&slot.waiter).take() {
            t.unpark();
        }
    }
}

impl<J: Send + 'static> Drop for Crew<J> {
    /// Stops and joins every worker.
    fn drop(&mut self) {
        for (slot, h) in self.slots.iter().zip(&self.handles) {
            slot.state.store(QUIT, Ordering::Release);
            h.thread().unpark();
        }
        for h in self.handles.drain(..) {
            let _ = h.join();
        }
    }
}
