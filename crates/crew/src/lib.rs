//! # pmsm-crew
//!
//! A parallel loop over pieces of work with persistent helper threads, made for the vector
//! step of the Python package's Gymnasium environment (`crates/py`): [`Crew::run`] applies
//! `work` to every piece once, on the calling thread and the crew's workers.
//!
//! Why not rayon's pool: a vector step of 64 drive plants is ≈ 20 µs of work, and handing
//! half of it to a pool thread that has gone to sleep costs a futex wake-up of that thread,
//! which is why rayon's `threads = 2` lost to the serial step at
//! N = 64 (README, "Speed against gym-electric-motor"). Here
//! * a worker spins for [`SPIN_IDLE`] after a run before it sleeps, so the next step of a
//!   rollout finds it awake, polling the start flag, and no wake-up is needed;
//! * the pieces are cut into one block per thread (the caller is thread 0, worker j is
//!   thread j) and each thread claims the pieces of its own block, so that when all run,
//!   each steps the same pieces every run and their data stays in its core's cache;
//! * a thread that has finished its block also claims the blocks no thread has started
//!   (its thread asleep or descheduled), and the caller, after waiting [`SPIN_IDLE`] for
//!   a block that was started but is not finished (its thread descheduled mid-block), takes
//!   its unclaimed pieces too. A busy thread's pieces are not taken earlier: a piece that
//!   changes thread brings its data over from the other core's cache, which costs more than
//!   it saves when that thread is merely a little behind (measured: 1.2× against 1.6× the
//!   serial rate for 64 drive plants on 2 threads).
//!
//! Which thread runs a piece never changes its result. [`AutoThreads`] picks between a
//! serial and a parallel step by timing both.
//!
//! No `unsafe`: each piece sits in its own [`Mutex`], locked only by the thread that claimed
//! it (or by the caller between runs), so no lock is ever contended; atomics count the
//! claimed and finished pieces. A piece whose work panics is caught
//! ([`std::panic::catch_unwind`]), counted as finished and reported by [`Crew::run`].

pub mod auto;
pub use auto::AutoThreads;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering::*};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::{self, JoinHandle, Thread};
use std::time::{Duration, Instant};

/// How long an idle worker spins for the next run before it sleeps; the caller, done with
/// its own pieces, spins this long for the others, then takes the unclaimed pieces of a
/// started block, spins this long again and then sleeps. A spinning thread occupies its
/// core: long enough to bridge the Python between two steps of a rollout (a few µs), short
/// enough to give the core back while a policy network thinks.
pub const SPIN_IDLE: Duration = Duration::from_micros(50);

/// A value alone on its cache lines (two 64-byte lines: adjacent-line prefetch), so that a
/// thread spinning on one counter does not slow down the writers of another.
#[repr(align(128))]
struct Padded<T>(T);

/// A block of pieces, claimed from `next` up to `end`.
struct Block {
    next: Padded<AtomicUsize>,
    end: usize,
}

/// The state the caller and the workers share.
struct Shared<P> {
    /// Padded, so that two pieces' locks and buffer headers share no cache line (the heap
    /// buffers a piece points to are not padded).
    pieces: Vec<Padded<Mutex<P>>>,
    work: fn(&mut P),
    /// Block j: the pieces thread j claims first (the caller is thread 0).
    blocks: Vec<Block>,
    /// Pieces of the current run finished.
    done: Padded<AtomicUsize>,
    /// Runs started; a worker that sees it change joins the run.
    epoch: Padded<AtomicU64>,
    quit: AtomicBool,
    panicked: AtomicBool,
    /// The thread in [`Crew::run`], and whether it sleeps until the last piece is done.
    waiter: Mutex<Option<Thread>>,
    waiting: AtomicBool,
}

/// `lock` that ignores poisoning: a panic is reported by [`Crew::run`] itself.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl<P> Shared<P> {
    /// The next unclaimed piece for thread `j`: from its own block, else from a block whose
    /// thread has not started it (asleep or descheduled), else, if `steal`, from any block.
    /// A busy thread's pieces are left to it: a piece that changes thread brings its plants'
    /// state over from the other core's cache, which costs more than it saves when that
    /// thread is merely a little behind.
    fn claim(&self, j: usize, steal: bool) -> Option<usize> {
        let (m, k) = (self.pieces.len(), self.blocks.len());
        (0..k).find_map(|o| {
            let (jb, b) = ((j + o) % k, &self.blocks[(j + o) % k]);
            // A block's counter only grows during a run: once past `end` it stays there.
            let next = b.next.0.load(Relaxed);
            if next >= b.end || (o > 0 && !steal && next != m * jb / k) {
                return None;
            }
            let i = b.next.0.fetch_add(1, AcqRel);
            (i < b.end).then_some(i)
        })
    }

    /// Thread `j` claims (see [`Shared::claim`]) and runs pieces until none is left, then
    /// adds them to `done` (one write of the shared counter per thread and run, not one per
    /// piece) and wakes the caller if it sleeps.
    fn claim_all(&self, j: usize, steal: bool) {
        let mut ran = 0;
        while let Some(i) = self.claim(j, steal) {
            let piece = &self.pieces[i].0;
            let ok = catch_unwind(AssertUnwindSafe(|| (self.work)(&mut lock(piece)))).is_ok();
            if !ok {
                self.panicked.store(true, Release);
            }
            ran += 1;
        }
        if ran > 0 {
            self.done.0.fetch_add(ran, SeqCst);
            // Dekker with `Crew::run`: it sets `waiting`, then reads `done`.
            if self.waiting.load(SeqCst) {
                if let Some(t) = lock(&self.waiter).as_ref() {
                    t.unpark();
                }
            }
        }
    }

    /// Every block's counter at its first piece: a run starts.
    fn reset_blocks(&self) {
        let m = self.pieces.len();
        let k = self.blocks.len();
        for (j, b) in self.blocks.iter().enumerate() {
            b.next.0.store(m * j / k, Release);
        }
    }
}

/// One helper thread and whether it sleeps.
struct Worker {
    handle: Option<JoinHandle<()>>,
    parked: Arc<AtomicBool>,
}

/// Persistent helper threads running `work` on pieces of type `P`.
pub struct Crew<P: Send + 'static> {
    shared: Arc<Shared<P>>,
    workers: Vec<Worker>,
}

/// Spins until `done()` or `limit` has passed; true if `done()`.
fn spin_until(limit: Duration, mut done: impl FnMut() -> bool) -> bool {
    let t0 = Instant::now();
    loop {
        for _ in 0..32 {
            if done() {
                return true;
            }
            std::hint::spin_loop();
        }
        if t0.elapsed() >= limit {
            return done();
        }
    }
}

/// A worker's loop: wait for a new run (spinning for [`SPIN_IDLE`], then asleep), claim
/// pieces until none is left; until the crew is dropped.
fn serve<P>(shared: &Shared<P>, j: usize, parked: &AtomicBool) {
    // Run 0 is the crew's creation: a run started before this thread got here is run 1,
    // which it must still join (reading `epoch` here would skip it).
    let mut seen = 0;
    loop {
        let new_run = || shared.epoch.0.load(Acquire) != seen || shared.quit.load(Acquire);
        if !spin_until(SPIN_IDLE, new_run) {
            // Announce the sleep, then look again: a run started after this store sees
            // `parked` and unparks (SeqCst on both sides), one started before it is seen
            // here; the parking token keeps an unpark between the test and `park`.
            parked.store(true, SeqCst);
            while shared.epoch.0.load(SeqCst) == seen && !shared.quit.load(SeqCst) {
                thread::park();
            }
            parked.store(false, SeqCst);
        }
        if shared.quit.load(Acquire) {
            return;
        }
        seen = shared.epoch.0.load(Acquire);
        shared.claim_all(j, false);
    }
}

impl<P: Send + 'static> Crew<P> {
    /// A crew of `workers` helper threads over `pieces`, each run applying `work` to every
    /// piece. Fails if the OS refuses a thread (those already made are stopped).
    pub fn new(pieces: Vec<P>, workers: usize, work: fn(&mut P)) -> std::io::Result<Self> {
        let (m, k) = (pieces.len(), workers + 1);
        let shared = Arc::new(Shared {
            blocks: (0..k)
                .map(|j| Block { next: Padded(AtomicUsize::new(m)), end: m * (j + 1) / k })
                .collect(),
            done: Padded(AtomicUsize::new(m)),
            pieces: pieces.into_iter().map(|p| Padded(Mutex::new(p))).collect(),
            work,
            epoch: Padded(AtomicU64::new(0)),
            quit: AtomicBool::new(false),
            panicked: AtomicBool::new(false),
            waiter: Mutex::new(None),
            waiting: AtomicBool::new(false),
        });
        let mut crew = Crew { shared, workers: Vec::new() };
        for j in 0..workers {
            let (shared, parked) = (Arc::clone(&crew.shared), Arc::new(AtomicBool::new(false)));
            let mine = Arc::clone(&parked);
            let handle = thread::Builder::new()
                .name(format!("pmsm-env-{}", j + 1))
                .spawn(move || serve(&shared, j + 1, &mine))?;
            crew.workers.push(Worker { handle: Some(handle), parked });
        }
        Ok(crew)
    }

    /// Number of pieces.
    pub fn pieces(&self) -> usize {
        self.shared.pieces.len()
    }

    /// Number of helper threads.
    pub fn workers(&self) -> usize {
        self.workers.len()
    }

    /// Piece `i`, to fill before [`Crew::run`] or read after it.
    pub fn piece(&self, i: usize) -> MutexGuard<'_, P> {
        lock(&self.shared.pieces[i].0)
    }

    /// Runs `work` on every piece (on this thread and the workers) and returns when all are
    /// finished. Err if the work of some piece panicked. `&mut self`: one run at a time
    /// (two callers resetting the counters at once would each wait for the other's pieces).
    pub fn run(&mut self) -> Result<(), String> {
        let s = &*self.shared;
        *lock(&s.waiter) = Some(thread::current());
        s.panicked.store(false, Relaxed);
        s.done.0.store(0, Relaxed);
        // Release: a thread that claims a piece of this run sees what was filled in.
        s.reset_blocks();
        s.epoch.0.fetch_add(1, SeqCst);
        for w in &self.workers {
            if w.parked.load(SeqCst) {
                if let Some(h) = &w.handle {
                    h.thread().unpark();
                }
            }
        }
        s.claim_all(0, false);
        let all_done = || s.done.0.load(SeqCst) == s.pieces.len();
        if !spin_until(SPIN_IDLE, all_done) {
            // A worker is stuck in its block (descheduled): take what it has not claimed.
            s.claim_all(0, true);
        }
        if !all_done() && !spin_until(SPIN_IDLE, all_done) {
            // Sleep until the last worker's `claim_all` wakes this thread: announce it, then
            // look again (Dekker with `claim_all`; the timeout only bounds a lost race).
            s.waiting.store(true, SeqCst);
            while !all_done() {
                thread::park_timeout(Duration::from_micros(500));
            }
            s.waiting.store(false, SeqCst);
        }
        if s.panicked.load(Acquire) {
            Err("a piece of the parallel vector step panicked".into())
        } else {
            Ok(())
        }
    }
}

impl<P: Send + 'static> Drop for Crew<P> {
    /// Stops and joins every worker.
    fn drop(&mut self) {
        self.shared.quit.store(true, SeqCst);
        for w in &mut self.workers {
            if let Some(h) = w.handle.take() {
                h.thread().unpark();
                let _ = h.join();
            }
        }
    }
}
