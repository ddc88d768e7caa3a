//! A crew's threads end with it (alone in this test binary, so that no other test's threads
//! change the count).

#[cfg(target_os = "linux")]
#[test]
fn its_threads_start_with_it_and_end_with_it() {
    use pmsm_crew::Crew;
    let threads = || std::fs::read_dir("/proc/self/task").map(|d| d.count()).unwrap_or(0);
    let before = threads();
    for _ in 0..20 {
        let mut crew = Crew::new(vec![0u64; 4], 3, |x| *x += 1).expect("threads");
        crew.run().expect("no panic");
        assert_eq!(threads(), before + 3);
        drop(crew);
        // A joined thread leaves /proc/self/task a moment after `join` returns.
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(2);
        while threads() != before && std::time::Instant::now() < deadline {
            std::thread::sleep(std::time::Duration::from_micros(100));
        }
        assert_eq!(threads(), before, "a worker outlived its crew");
    }
}
