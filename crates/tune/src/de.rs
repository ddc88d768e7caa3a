//! Differential evolution, DE/rand/1/bin (R. Storn, K. Price, "Differential Evolution – A
//! Simple and Efficient Heuristic for Global Optimization over Continuous Spaces",
//! J. Global Optimization 11, 341–359, 1997), on the unit cube `[0, 1]^d` (the problem maps
//! it to the gains, linearly or logarithmically).
//!
//! Per generation g, for every member i of the population (size NP ≥ 4):
//!
//! 1. mutation: `v = x_r1 + F·(x_r2 − x_r3)`, r1, r2, r3 distinct, uniform, all ≠ i;
//! 2. binomial crossover: `u_j = v_j` if `U(0,1) < CR` or `j = j_rand`, else `x_i,j`;
//! 3. bounds: a component outside `[0, 1]` is replaced by the midpoint between the base
//!    vector's component and the violated bound (`(x_r1,j + 0)/2` or `(x_r1,j + 1)/2`;
//!    K. Price, R. Storn, J. Lampinen, *Differential Evolution*, Springer 2005, §4.6), so
//!    every evaluated point is inside the cube;
//! 4. selection: `x_i ← u` if `f(u) ≤ f(x_i)`.
//!
//! The initial population is uniform on the cube except member 0, which is the start point
//! (the scenario's own gains), so the result is never worse than the start.
//!
//! **Reproducibility.** All random numbers are drawn sequentially from one seeded
//! xoshiro256++ stream ([`pmsm_sim::rng::Rng`]) while the trial vectors of a generation are
//! built; the trials are then evaluated as one batch (in parallel by the caller), and
//! selection is applied in member order. The result and the history therefore depend only
//! on the seed and the budget, never on the number of threads or on evaluation order. A
//! wall-time budget is checked between generations (so a run stopped by time is
//! reproducible given the number of generations it completed, which is reported).
//!
//! **Stop request.** The caller's `interrupted()` (a signal handler's flag, a host's cancel)
//! is checked before every generation and after every batch: once it is true the search
//! ends with [`Stop::Interrupted`], without recording the batch under way (whose
//! evaluations the caller may have cut short).
//!
//! **Budget.** At most `max_evals` evaluations: the last generation is truncated to the
//! first trials if needed. Non-finite objective values are treated as `+∞` (never selected).

use std::time::{Duration, Instant};

use pmsm_sim::rng::Rng;

/// Settings of one optimisation.
#[derive(Clone, Debug, PartialEq)]
pub struct DeSettings {
    /// Population size NP (≥ 4).
    pub population: usize,
    /// Differential weight F, in (0, 2].
    pub mutation: f64,
    /// Crossover probability CR, in [0, 1].
    pub crossover: f64,
    /// Seed of the random stream.
    pub seed: u64,
    /// Largest number of objective evaluations (`None`: unlimited, then `max_time` must be set).
    pub max_evals: Option<u64>,
    /// Wall-time budget, checked between generations.
    pub max_time: Option<Duration>,
}

/// One objective evaluation.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// 0-based evaluation index.
    pub index: u64,
    /// Generation (0 = initial population).
    pub generation: u32,
    /// The point, in the unit cube.
    pub x: Vec<f64>,
    /// Its objective value.
    pub f: f64,
    /// The best value among evaluations 0..=index.
    pub best: f64,
}

/// Why the optimisation stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// `max_evals` reached.
    Evaluations,
    /// `max_time` elapsed.
    Time,
    /// The caller's stop request (`interrupted()` of [`minimise`]) ended the search.
    Interrupted,
}

/// Result of [`minimise`].
#[derive(Clone, Debug, PartialEq)]
pub struct DeResult {
    /// Best point found, in the unit cube.
    pub best_x: Vec<f64>,
    /// Its objective value.
    pub best_f: f64,
    /// Every evaluation, in order.
    pub history: Vec<Evaluation>,
    /// Number of generations evaluated (including the initial population).
    pub generations: u32,
    /// Why it stopped.
    pub stop: Stop,
}

fn key(f: f64) -> f64 {
    if f.is_nan() {
        f64::INFINITY
    } else {
        f
    }
}

struct Tracker {
    history: Vec<Evaluation>,
    best_f: f64,
    best_x: Vec<f64>,
}

impl Tracker {
    fn record(&mut self, generation: u32, pts: &[Vec<f64>], fs: &[f64]) {
        for (x, &f) in pts.iter().zip(fs) {
            if key(f) < self.best_f || self.history.is_empty() {
                self.best_f = key(f);
                self.best_x = x.clone();
            }
            self.history.push(Evaluation {
                index: self.history.len() as u64,
                generation,
                x: x.clone(),
                f,
                best: self.best_f,
            });
        }
    }

    fn finish(self, generations: u32, stop: Stop) -> DeResult {
        DeResult {
            best_x: self.best_x,
            best_f: self.best_f,
            history: self.history,
            generations,
            stop,
        }
    }
}

/// Uniform index in `0..n` (n ≥ 1), by multiply-shift (D. Lemire, "Fast random integer
/// generation in an interval", ACM TOMACS 29(1), 2019; the tiny bias of skipping the
/// rejection step is < n/2⁶⁴).
fn index(rng: &mut Rng, n: usize) -> usize {
    ((rng.next_u64() as u128 * n as u128) >> 64) as usize
}

/// Minimises over `[0, 1]^dim`. `batch` evaluates a list of points and returns one value per
/// point, in order (it may run them in parallel); `progress` is called after every batch
/// with the number of evaluations so far and the best value. `start`, if given, is member 0
/// of the initial population (clamped into the cube). `interrupted` is the stop request,
/// checked before every batch and after it (see the [module docs](self)).
pub fn minimise(
    dim: usize,
    start: Option<&[f64]>,
    s: &DeSettings,
    batch: &mut dyn FnMut(&[Vec<f64>]) -> Vec<f64>,
    progress: &mut dyn FnMut(u64, f64),
    interrupted: &dyn Fn() -> bool,
) -> DeResult {
    let t0 = Instant::now();
    let np = s.population.max(4);
    let cap = s.max_evals.unwrap_or(u64::MAX);
    let mut rng = Rng::new(s.seed);
    let mut tr = Tracker { history: Vec::new(), best_f: f64::INFINITY, best_x: vec![0.5; dim] };
    let mut stop = Stop::Evaluations;

    // Initial population.
    let mut pop: Vec<Vec<f64>> = (0..np)
        .map(|i| match (i, start) {
            (0, Some(x0)) => x0.iter().map(|v| v.clamp(0.0, 1.0)).collect(),
            _ => (0..dim).map(|_| rng.uniform().min(1.0)).collect(),
        })
        .collect();
    let n0 = (np as u64).min(cap) as usize;
    pop.truncate(n0);
    if interrupted() {
        return tr.finish(0, Stop::Interrupted);
    }
    let mut fit: Vec<f64> = if n0 > 0 { batch(&pop) } else { Vec::new() };
    if interrupted() {
        return tr.finish(0, Stop::Interrupted);
    }
    fit.resize(pop.len(), f64::INFINITY);
    tr.record(0, &pop, &fit);
    progress(tr.history.len() as u64, tr.best_f);
    let mut generations = 1u32;
    if pop.len() < 4 {
        return tr.finish(generations, stop);
    }

    loop {
        let done = tr.history.len() as u64;
        if done >= cap {
            stop = Stop::Evaluations;
            break;
        }
        if s.max_time.is_some_and(|m| t0.elapsed() >= m) {
            stop = Stop::Time;
            break;
        }
        if interrupted() {
            stop = Stop::Interrupted;
            break;
        }
        let n = ((cap - done).min(np as u64)) as usize;
        let mut trials = Vec::with_capacity(n);
        for i in 0..n {
            let mut pick = |avoid: &[usize]| loop {
                let r = index(&mut rng, np);
                if !avoid.contains(&r) {
                    return r;
                }
            };
            let r1 = pick(&[i]);
            let r2 = pick(&[i, r1]);
            let r3 = pick(&[i, r1, r2]);
            let jr = index(&mut rng, dim.max(1));
            let (xi, a, b, c) = (&pop[i], &pop[r1], &pop[r2], &pop[r3]);
            let u: Vec<f64> = (0..dim)
                .map(|j| {
                    let cross = rng.uniform() < s.crossover || j == jr;
                    if !cross {
                        return xi[j];
                    }
                    let v = a[j] + s.mutation * (b[j] - c[j]);
                    if v < 0.0 {
                        0.5 * a[j]
                    } else if v > 1.0 {
                        0.5 * (a[j] + 1.0)
                    } else {
                        v
                    }
                })
                .collect();
            trials.push(u);
        }
        let mut ft = batch(&trials);
        if interrupted() {
            stop = Stop::Interrupted;
            break;
        }
        ft.resize(trials.len(), f64::INFINITY);
        tr.record(generations, &trials, &ft);
        for (i, (u, f)) in trials.into_iter().zip(ft).enumerate() {
            if key(f) <= key(fit[i]) {
                pop[i] = u;
                fit[i] = f;
            }
        }
        generations += 1;
        progress(tr.history.len() as u64, tr.best_f);
    }
    tr.finish(generations, stop)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(seed: u64, evals: u64) -> DeSettings {
        DeSettings {
            population: 20,
            mutation: 0.7,
            crossover: 0.9,
            seed,
            max_evals: Some(evals),
            max_time: None,
        }
    }

    fn run(f: impl Fn(&[f64]) -> f64, dim: usize, s: &DeSettings) -> DeResult {
        let batch = &mut |pts: &[Vec<f64>]| pts.iter().map(|x| f(x)).collect();
        minimise(dim, None, s, batch, &mut |_, _| {}, &|| false)
    }

    #[test]
    fn quadratic_with_interior_minimum() {
        // f = Σ w_j (x_j − m_j)², minimiser m inside the cube, f(m) = 0.
        let m = [0.3, 0.72, 0.55];
        let w = [1.0, 10.0, 0.1];
        let f = |x: &[f64]| (0..3).map(|j| w[j] * (x[j] - m[j]).powi(2)).sum::<f64>();
        let r = run(f, 3, &settings(7, 3000));
        for j in 0..3 {
            // Tolerance from f: w_j·δ² ≤ best_f ⇒ δ ≤ √(best_f/w_j); demand 1e-3.
            assert!((r.best_x[j] - m[j]).abs() < 1e-3, "{:?} vs {m:?}", r.best_x);
        }
        assert!(r.best_f < 1e-7, "{}", r.best_f);
        assert_eq!(r.history.len(), 3000);
        assert_eq!(r.stop, Stop::Evaluations);
    }

    #[test]
    fn minimum_on_a_bound() {
        // f = (x₀ + 1)² + (x₁ − 2)²: unconstrained minimiser (−1, 2) outside the cube; the
        // constrained one is the corner (0, 1), f = 2.
        let f = |x: &[f64]| (x[0] + 1.0).powi(2) + (x[1] - 2.0).powi(2);
        let r = run(f, 2, &settings(3, 1500));
        assert!(r.best_x[0] < 1e-3 && r.best_x[1] > 1.0 - 1e-3, "{:?}", r.best_x);
        assert!((r.best_f - 2.0).abs() < 1e-2);
    }

    #[test]
    fn every_point_is_in_the_cube_and_the_budget_is_exact() {
        // A steep slope pushing the mutation out of the cube all the time.
        let f = |x: &[f64]| -1e3 * x.iter().sum::<f64>();
        for evals in [1, 5, 37, 400] {
            let r = run(f, 4, &settings(11, evals));
            assert_eq!(r.history.len() as u64, evals);
            for e in &r.history {
                assert!(e.x.iter().all(|v| (0.0..=1.0).contains(v)), "{:?}", e.x);
            }
        }
    }

    #[test]
    fn same_seed_same_history_other_seed_differs() {
        let f = |x: &[f64]| (x[0] - 0.4).powi(2) + (x[1] * 3.0).sin();
        let a = run(f, 2, &settings(5, 300));
        let b = run(f, 2, &settings(5, 300));
        let c = run(f, 2, &settings(6, 300));
        assert_eq!(a, b);
        assert_ne!(a.history, c.history);
    }

    #[test]
    fn nan_is_never_selected_and_start_is_kept() {
        // NaN on the left half; the start point (0.9) is member 0 and evaluated first.
        let f = |x: &[f64]| if x[0] < 0.5 { f64::NAN } else { (x[0] - 0.8).powi(2) };
        let s = settings(1, 400);
        let r = minimise(
            1,
            Some(&[0.9]),
            &s,
            &mut |p| p.iter().map(|x| f(x)).collect(),
            &mut |_, _| {},
            &|| false,
        );
        assert_eq!(r.history[0].x, vec![0.9]);
        assert!(r.best_f.is_finite() && (r.best_x[0] - 0.8).abs() < 1e-3, "{:?}", r.best_x);
        assert!(r.history.iter().all(|e| e.best.is_finite()));
    }

    #[test]
    fn best_is_monotone() {
        let f = |x: &[f64]| (x[0] - 0.1).abs() + (x[1] - 0.9).abs();
        let r = run(f, 2, &settings(2, 200));
        assert!(r.history.windows(2).all(|w| w[1].best <= w[0].best));
        let min = r.history.iter().map(|e| e.f).fold(f64::INFINITY, f64::min);
        assert_eq!(r.best_f, min);
    }

    #[test]
    fn a_stop_request_ends_the_search_without_the_batch_under_way() {
        // The request arrives during the third batch (generation 2): the two completed
        // batches are the history, the third is dropped, the search stops at once.
        let s = settings(4, 10_000);
        let batches = std::cell::Cell::new(0u32);
        let r = minimise(
            2,
            None,
            &s,
            &mut |p| {
                batches.set(batches.get() + 1);
                p.iter().map(|x| x[0] + x[1]).collect()
            },
            &mut |_, _| {},
            &|| batches.get() >= 3,
        );
        assert_eq!(r.stop, Stop::Interrupted);
        assert_eq!(batches.get(), 3, "no batch after the request");
        assert_eq!(r.history.len(), 2 * 20);
        assert_eq!(r.generations, 2);
        // A request already set before the start evaluates nothing.
        let calls = std::cell::Cell::new(0u32);
        let r = minimise(
            2,
            None,
            &s,
            &mut |p| {
                calls.set(calls.get() + 1);
                vec![0.0; p.len()]
            },
            &mut |_, _| {},
            &|| true,
        );
        assert_eq!((r.stop, calls.get(), r.history.len()), (Stop::Interrupted, 0, 0));
    }
}
