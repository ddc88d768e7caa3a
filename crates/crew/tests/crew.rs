//! The crew runs every piece exactly once per run, whatever the number of workers and
//! pieces, through idle pauses that put its workers to sleep and through panicking work.
//! (That its threads end with it: `tests/threads.rs`, alone in its binary.)

use pmsm_crew::Crew;
use std::thread;
use std::time::Duration;

/// A piece: which run it last saw, how many times it ran, and on which thread.
#[derive(Default)]
struct Piece {
    run: u64,
    count: u64,
    seen: u64,
    sum: u64,
    on_worker: u64,
    caller: Option<thread::ThreadId>,
    panic_on: Option<u64>,
    sleep: Duration,
}

fn work(p: &mut Piece) {
    p.count += 1;
    p.sum += p.run;
    if p.seen == p.run {
        panic!("piece ran twice in run {}", p.run);
    }
    p.seen = p.run;
    if Some(thread::current().id()) != p.caller {
        p.on_worker += 1;
    }
    if !p.sleep.is_zero() {
        thread::sleep(p.sleep);
    }
    if p.panic_on == Some(p.run) {
        panic!("test panic in run {}", p.run);
    }
}

fn set_run(crew: &Crew<Piece>, run: u64) {
    for i in 0..crew.pieces() {
        let mut p = crew.piece(i);
        p.run = run;
        p.caller = Some(thread::current().id());
    }
}

#[test]
fn every_piece_runs_exactly_once_per_run() {
    for workers in 0..4 {
        for pieces in [1usize, 2, 3, 7, 16, 17] {
            let mut crew =
                Crew::new((0..pieces).map(|_| Piece::default()).collect(), workers, work)
                    .expect("threads");
            assert_eq!((crew.pieces(), crew.workers()), (pieces, workers));
            let runs = 500;
            for run in 1..=runs {
                set_run(&crew, run);
                crew.run().expect("no panic");
                if run % 100 == 0 {
                    thread::sleep(Duration::from_millis(2)); // the workers go to sleep
                }
            }
            for i in 0..pieces {
                let p = crew.piece(i);
                assert_eq!(p.count, runs, "{workers} workers, {pieces} pieces, piece {i}");
                assert_eq!(p.sum, runs * (runs + 1) / 2);
            }
        }
    }
}

#[test]
fn workers_take_their_share_after_sleeping() {
    // 4 pieces of 2 ms each, one worker: while the caller runs its first piece, the worker
    // (asleep after the 5 ms pause) has 2 ms to wake up and claim its own block.
    let mut crew = Crew::new(
        (0..4).map(|_| Piece { sleep: Duration::from_millis(2), ..Piece::default() }).collect(),
        1,
        work,
    )
    .expect("threads");
    for run in 1..=20 {
        set_run(&crew, run);
        crew.run().expect("no panic");
        thread::sleep(Duration::from_millis(5));
    }
    let on_worker: u64 = (0..4).map(|i| crew.piece(i).on_worker).sum();
    assert!(on_worker > 0, "the worker never ran a piece in 20 runs");
    assert_eq!((0..4).map(|i| crew.piece(i).count).sum::<u64>(), 80);
}

#[test]
fn a_panicking_piece_is_reported_and_the_crew_goes_on() {
    let mut crew = Crew::new((0..6).map(|_| Piece::default()).collect(), 2, work).expect("threads");
    crew.piece(4).panic_on = Some(3);
    for run in 1..=5 {
        set_run(&crew, run);
        let r = crew.run();
        assert_eq!(r.is_err(), run == 3, "run {run}: {r:?}");
    }
    for i in 0..6 {
        assert_eq!(crew.piece(i).count, 5, "piece {i}");
    }
}
