//! Running a sweep (in parallel, in order, in bounded memory), sharding and merging, and
//! writing the outputs.

use std::io::{BufRead, BufWriter, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::time::Instant;

use pmsm_sim::{SimError, Simulation};
use rayon::prelude::*;

use crate::error::SweepError;
use crate::plot;
use crate::record::{header, metric_index, Record, Status, COLUMNS, METRICS, NM};
use crate::sample::{Dist, Stream};
use crate::spec::{self, Mode, Plan};
use crate::summary::{sig, Accumulator, Meta, ParamInfo, PassBound, Summary, SHOWN};
use pmsm_output::{escape, html_page, Staging};
use pmsm_scenario::path::format_path;

/// Which slice of the runs to compute: run indices `i` with `i mod count = index − 1`
/// (round-robin, so every shard gets the same mix of early and late runs and the same
/// number of runs ±1). Written `K/M` on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// K, 1-based (1 ≤ K ≤ M), as a Slurm array or Kubernetes indexed job numbers tasks + 1.
    pub index: u64,
    /// M ≥ 1.
    pub count: u64,
}

impl std::str::FromStr for Shard {
    type Err = SweepError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || {
            SweepError::Usage(format!("bad --shard `{s}`: expected K/M with 1 <= K <= M, e.g. 2/8"))
        };
        let (k, m) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (u64, u64) =
            (k.trim().parse().map_err(|_| bad())?, m.trim().parse().map_err(|_| bad())?);
        if index == 0 || count == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl Shard {
    /// Does run `i` belong to this shard?
    pub fn contains(&self, i: u64) -> bool {
        i % self.count == self.index - 1
    }
}

/// Progress reporting on stderr.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ProgressMode {
    /// A bar with rate and ETA if stderr is a terminal, else a line at every 10 %.
    #[default]
    Auto,
    /// A line at every 10 % (also on a terminal).
    Lines,
    /// Nothing.
    Off,
}

/// Command-line options of `pmsm sweep`.
#[derive(Clone, Debug, Default)]
pub struct SweepOptions {
    /// `--runs N`: overrides the spec's `runs`.
    pub runs: Option<u64>,
    /// `--seed S`: overrides the spec's `seed`.
    pub seed: Option<u64>,
    /// `--jobs J`: worker threads (default: all cores). Results do not depend on it.
    pub jobs: Option<usize>,
    /// `--shard K/M`: compute only that slice (writes `runs.csv` + `sweep.json`; combine
    /// with [`crate::merge`]).
    pub shard: Option<Shard>,
    /// Progress on stderr.
    pub progress: ProgressMode,
    /// Skip the PNG/SVG plots (the HTML fragment then has no figures).
    pub no_plots: bool,
    /// A stop request: when it becomes non-zero (a signal number, set by a signal handler)
    /// the workers stop starting simulations and the sweep returns
    /// [`SweepError::Interrupted`], writing nothing.
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicUsize>>,
}

/// What a finished sweep (or merge) produced.
#[derive(Clone, Debug)]
pub struct SweepReport {
    /// The output directory.
    pub out_dir: PathBuf,
    /// Files written, in order.
    pub files: Vec<PathBuf>,
    /// Rows in `runs.csv`.
    pub rows: u64,
    /// Rows that diverged.
    pub diverged: u64,
    /// Rows whose sampled plant was invalid.
    pub invalid: u64,
    /// The summary (`None` for a shard: merge the shards to get it).
    pub summary: Option<Summary>,
    /// `summary.md` text, for the terminal (empty for a shard).
    pub summary_markdown: String,
    /// The HTML section for the report (also written as `sweep.html`; empty for a shard).
    pub html: String,
    /// Wall time, s.
    pub elapsed: f64,
}

fn meta(plan: &Plan, shard: Option<Shard>) -> Meta {
    Meta {
        format: 1,
        version: crate::merge_dir::VERSION.to_string(),
        name: plan.name.clone(),
        description: plan.description.clone(),
        fingerprint: format!("{:016x}", plan.fingerprint),
        seed: plan.seed,
        runs: plan.runs,
        shard: shard.map(|s| [s.index, s.count]),
        controllers: plan.controllers.clone(),
        grid_paths: plan.grid_paths.clone(),
        grid_labels: plan.grid_labels.clone(),
        parameters: plan
            .vary
            .iter()
            .map(|v| ParamInfo {
                name: v.name.clone(),
                paths: v.paths.iter().map(|p| format_path(p)).collect(),
                nominal: v.nominal.clone(),
                distribution: {
                    let mode = match v.mode {
                        Mode::Relative => "relative: nominal·(1 + x)",
                        Mode::Absolute => "absolute: x",
                    };
                    match v.dist {
                        Dist::Uniform { low, high } => {
                            format!("{mode}, x uniform on [{low}, {high}]")
                        }
                        Dist::Normal { mean, sd, low, high } => format!(
                            "{mode}, x normal (mean {mean}, sd {sd}) clipped to [{low}, {high}]"
                        ),
                    }
                },
            })
            .collect(),
        pass: plan
            .pass
            .iter()
            .map(|&(m, max)| PassBound { metric: METRICS.get(m).unwrap_or(&"").to_string(), max })
            .collect(),
        scatter: plan
            .scatter
            .and_then(|(p, m)| Some([plan.vary.get(p)?.name.clone(), METRICS.get(m)?.to_string()])),
    }
}

fn group_labels(m: &Meta) -> Vec<String> {
    let mut out = Vec::new();
    for labels in &m.grid_labels {
        for c in &m.controllers {
            if labels.is_empty() {
                out.push(c.clone());
            } else {
                let kv: Vec<String> =
                    m.grid_paths.iter().zip(labels).map(|(p, v)| format!("{p}={v}")).collect();
                out.push(format!("{c} [{}]", kv.join(", ")));
            }
        }
    }
    out
}

/// Runs one (run, grid point, controller). Never fails: a divergence, a controller fault
/// (status `diverged`, message `controller fault: …`) or an invalid sampled plant is
/// recorded in the row.
pub(crate) fn simulate(plan: &Plan, run: u64, grid: usize, controller: usize) -> Record {
    let nc = plan.controllers.len();
    let mut cfg = plan.configs.get(grid * nc + controller).cloned().unwrap_or_default();
    let mut params = Vec::with_capacity(plan.vary.len());
    for (k, v) in plan.vary.iter().enumerate() {
        let x = v.dist.draw(&mut Stream::new(plan.seed, run, k as u64));
        v.apply(&mut cfg, x);
        params.push(v.value(0, x));
    }
    // The run's one build (validating it: a sampled plant may be invalid).
    let status_metrics = match Simulation::new(cfg).and_then(|sim| sim.run_columns(0, COLUMNS)) {
        Ok(m) => Ok(m),
        Err(SimError::Diverged { time, message }) => Err(Status::Diverged { time, message }),
        // A controller fault stops the run like a divergence: recorded, not dropped.
        Err(SimError::ControllerFault { time, fault }) => {
            Err(Status::Diverged { time, message: format!("controller fault: {fault}") })
        }
        Err(e @ (SimError::Invalid { .. } | SimError::Control { .. })) => {
            Err(Status::Invalid { message: e.to_string() })
        }
    };
    match status_metrics {
        Ok(metrics) => {
            let pass = plan
                .pass
                .iter()
                .all(|&(i, max)| metrics.get(i).copied().flatten().is_some_and(|x| x <= max));
            Record { run, grid, controller, params, status: Status::Ok, pass, metrics }
        }
        Err(status) => {
            Record { run, grid, controller, params, status, pass: false, metrics: [None; NM] }
        }
    }
}

/// Progress on stderr, updated from the worker threads.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    lines: bool,
    total: u64,
    done: AtomicU64,
    next_decile: AtomicU64,
    start: Instant,
    name: String,
}

impl Progress {
    fn new(mode: ProgressMode, total: u64, name: &str) -> Self {
        let terminal = std::io::stderr().is_terminal();
        let bar = (mode == ProgressMode::Auto && terminal).then(|| {
            let b = indicatif::ProgressBar::new(total);
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} sims, {per_sec}, ETA {eta}",
            ) {
                b.set_style(style);
            }
            b.set_prefix(format!("sweep {name}"));
            b
        });
        let lines = match mode {
            ProgressMode::Auto => !terminal,
            ProgressMode::Lines => true,
            ProgressMode::Off => false,
        };
        Self {
            bar,
            lines,
            total,
            done: AtomicU64::new(0),
            next_decile: AtomicU64::new(1),
            start: Instant::now(),
            name: name.to_string(),
        }
    }

    fn inc(&self) {
        if let Some(b) = &self.bar {
            b.inc(1);
        }
        if !self.lines {
            return;
        }
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        let d = self.next_decile.load(Ordering::Relaxed);
        if d <= 10
            && done * 10 >= d * self.total
            && self
                .next_decile
                .compare_exchange(d, d + 1, Ordering::Relaxed, Ordering::Relaxed)
                .is_ok()
        {
            let t = self.start.elapsed().as_secs_f64();
            let rate = done as f64 / t.max(1e-9);
            let eta = (self.total - done) as f64 / rate.max(1e-9);
            eprintln!("sweep {}: {:>3} % ({done}/{} sims), {rate:.0} sims/s, elapsed {t:.1} s, ETA {eta:.1} s", self.name, d * 10, self.total);
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// Rows per parallel block: results of a block are collected in order, then written. A
/// block is large enough that the idle tail at its end is a small fraction of it.
const BLOCK: usize = 2048;

/// Runs a sweep: see [`crate::run`].
pub fn run(
    spec_source: &str,
    spec_name: &str,
    spec_path: Option<&Path>,
    opts: &SweepOptions,
    out_dir: &Path,
) -> Result<SweepReport, SweepError> {
    let start = Instant::now();
    let plan = spec::load(spec_source, spec_name, spec_path, opts.runs, opts.seed)?;
    let jobs =
        opts.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if jobs == 0 {
        return Err(SweepError::Usage("--jobs must be >= 1".into()));
    }
    // This shard's run indices, generated block by block (never a list of all N).
    let shard = opts.shard.unwrap_or(Shard { index: 1, count: 1 });
    let (first, step) = (shard.index - 1, shard.count);
    let n_runs = if first < plan.runs { (plan.runs - first).div_ceil(step) } else { 0 };
    let per_run = plan.n_groups();
    let total = n_runs * per_run as u64;
    // Never more threads than simulations in a block: the rest would only idle.
    let threads = jobs.min(usize::try_from(total).unwrap_or(usize::MAX).clamp(1, BLOCK));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| SweepError::Usage(format!("cannot start {threads} threads: {e}")))?;
    let progress = Progress::new(opts.progress, total, &plan.name);
    let m = meta(&plan, opts.shard);
    let mut acc = Accumulator::new(plan.n_groups(), plan.controllers.len(), plan.scatter);

    // Every output is staged (runs.csv streamed into a temporary file beside it) and renamed
    // into place only when all are ready: a failed or interrupted sweep changes nothing.
    let mut staging = Staging::new();
    let csv_path = out_dir.join("runs.csv");
    let tmp = staging.stream(&csv_path)?;
    let mut w = BufWriter::new(tmp);
    let io = |e: std::io::Error| SweepError::io(&csv_path, e);
    writeln!(
        w,
        "{}",
        header(&plan.grid_paths, &plan.vary.iter().map(|v| v.name.clone()).collect::<Vec<_>>())
    )
    .map_err(io)?;
    let runs_per_block = (BLOCK / per_run.max(1)).max(1) as u64;
    let (mut diverged, mut invalid) = (0, 0);
    let mut next = 0u64;
    while next < n_runs {
        let block = next..(next + runs_per_block).min(n_runs);
        next = block.end;
        let (ng, nc) = (plan.n_grid(), plan.controllers.len());
        let items: Vec<(u64, usize, usize)> = block
            .map(|j| first + j * step)
            .flat_map(|i| (0..ng).flat_map(move |g| (0..nc).map(move |c| (i, g, c))))
            .collect();
        let stopped = || opts.stop.as_ref().map_or(0, |s| s.load(Ordering::Relaxed));
        let records: Vec<Option<Record>> = pool.install(|| {
            items
                .par_iter()
                .map(|&(i, g, c)| {
                    if stopped() != 0 {
                        return None;
                    }
                    let r = simulate(&plan, i, g, c);
                    progress.inc();
                    Some(r)
                })
                .collect()
        });
        if let signal @ 1.. = stopped() {
            progress.finish();
            return Err(SweepError::Interrupted { signal: signal as i32 });
        }
        let records: Vec<Record> = records.into_iter().flatten().collect();
        for r in &records {
            let labels = plan.grid_labels.get(r.grid).map(Vec::as_slice).unwrap_or(&[]);
            let name = plan.controllers.get(r.controller).map(String::as_str).unwrap_or("");
            writeln!(w, "{}", r.to_line(labels, name)).map_err(io)?;
            diverged += matches!(r.status, Status::Diverged { .. }) as u64;
            invalid += matches!(r.status, Status::Invalid { .. }) as u64;
            acc.add(r);
        }
    }
    progress.finish();
    let tmp = w.into_inner().map_err(|e| io(e.into_error()))?;
    staging.add_file(&csv_path, tmp);
    let mut report = SweepReport {
        out_dir: out_dir.to_path_buf(),
        files: Vec::new(),
        rows: acc.rows(),
        diverged,
        invalid,
        summary: None,
        summary_markdown: String::new(),
        html: String::new(),
        elapsed: 0.0,
    };
    if opts.shard.is_none() {
        finish(&m, &acc, out_dir, !opts.no_plots, &mut report, &mut staging)?;
    }
    report.files = commit(staging, &m, out_dir)?;
    report.elapsed = start.elapsed().as_secs_f64();
    Ok(report)
}

/// Stages the manifest `sweep.json` last, then writes everything staged (see [`Staging`]).
/// The old manifest is removed just before the renames, so a re-run killed between them
/// leaves an unfinished shard (which merge names), never an old manifest beside new rows.
fn commit(mut staging: Staging, m: &Meta, out_dir: &Path) -> Result<Vec<PathBuf>, SweepError> {
    let manifest = out_dir.join("sweep.json");
    let mut js = serde_json::to_string_pretty(m)
        .map_err(|source| SweepError::Json { path: manifest.clone(), source })?;
    js.push('\n');
    staging.add(manifest, js);
    staging.prepare()?;
    crate::merge_dir::remove_manifest(out_dir)?;
    Ok(staging.commit()?)
}

/// Stages the summary, plots and HTML of a complete sweep.
fn finish(
    m: &Meta,
    acc: &Accumulator,
    out_dir: &Path,
    plots: bool,
    report: &mut SweepReport,
    staging: &mut Staging,
) -> Result<(), SweepError> {
    let labels = group_labels(m);
    let summary = acc.summary(m, &labels);
    let md = summary.markdown();
    staging.add(out_dir.join("summary.json"), summary.json());
    staging.add(out_dir.join("summary.md"), md.clone());
    let mut svgs = Vec::new();
    if plots {
        let mut figs = Vec::new();
        if let Some(i) = metric_index("iae") {
            figs.push((
                "box_iae",
                plot::box_plot(
                    &format!("{}: IAE per controller", m.name),
                    "IAE (rad·s)",
                    &labels,
                    &acc.sorted_values(i),
                ),
            ));
        }
        if let Some(i) = metric_index("tv_per_s_steady") {
            figs.push((
                "box_chattering",
                plot::box_plot(
                    &format!("{}: chattering per controller", m.name),
                    "total variation of i_q* per s, quiet rows (A/s)",
                    &labels,
                    &acc.sorted_values(i),
                ),
            ));
        }
        if let Some([x, y]) = &m.scatter {
            let pts = acc.scatter_points();
            figs.push((
                "scatter",
                plot::scatter_plot(&format!("{}: {y} against {x}", m.name), x, y, &labels, &pts),
            ));
        }
        for (stem, fig) in figs {
            let fig = fig?;
            staging.add(out_dir.join(format!("{stem}.png")), fig.png);
            staging.add(out_dir.join(format!("{stem}.svg")), fig.svg.clone());
            svgs.push(fig.svg);
        }
    }
    let html = html_section(&summary, &svgs);
    staging.add(out_dir.join("sweep.html"), html.clone());
    let page = html_page(&format!("pmsm sweep {}", m.name), &html);
    staging.add(out_dir.join("report.html"), page);
    report.summary = Some(summary);
    report.summary_markdown = md;
    report.html = html;
    Ok(())
}

/// The `<section>` the HTML report includes: the summary table and the plots inline.
fn html_section(s: &Summary, svgs: &[String]) -> String {
    let m = &s.sweep;
    let mut h = format!(
        "<section id=\"sweep-{}\" class=\"sweep\">\n<h2>Robustness sweep <code>{}</code></h2>\n",
        escape(&m.name),
        escape(&m.name)
    );
    if !m.description.is_empty() {
        h.push_str(&format!("<p>{}</p>\n", escape(&m.description)));
    }
    h.push_str(&format!("<p>{} runs × {} grid point(s) × {} controller(s) = {} rows, seed {}. The controllers keep their nominal models; only the plant varies.</p>\n<ul>\n", m.runs, m.grid_labels.len(), m.controllers.len(), s.rows, m.seed));
    for p in &m.parameters {
        h.push_str(&format!(
            "<li><code>{}</code>: {}</li>\n",
            escape(&p.paths.join(", ")),
            escape(&p.distribution)
        ));
    }
    h.push_str("</ul>\n<p>Pass: no divergence");
    for b in &m.pass {
        h.push_str(&format!(", <code>{}</code> ≤ {}", escape(&b.metric), b.max));
    }
    h.push_str(". Cells: median [5 %, 95 %] (worst).</p>\n<table>\n<thead><tr><th>controller</th><th>runs</th><th>diverged</th><th>invalid</th><th>pass</th>");
    for (_, head) in SHOWN {
        h.push_str(&format!("<th>{}</th>", escape(&head.replace("\\|", "|"))));
    }
    h.push_str("</tr></thead>\n<tbody>\n");
    for g in &s.groups {
        h.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.1} %</td>",
            escape(&g.label),
            g.runs,
            g.diverged,
            g.invalid,
            100.0 * g.pass_fraction
        ));
        for (col, _) in SHOWN {
            let cell = match g.metrics.iter().find(|x| x.metric == col) {
                Some(x) if x.n > 0 => {
                    format!("{} [{}, {}] ({})", sig(x.median), sig(x.q05), sig(x.q95), sig(x.worst))
                }
                _ => "–".into(),
            };
            h.push_str(&format!("<td>{}</td>", escape(&cell)));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody>\n</table>\n");
    for svg in svgs {
        let body = svg.find("<svg").map_or(svg.as_str(), |i| &svg[i..]);
        h.push_str(&format!("<figure>{body}</figure>\n"));
    }
    h.push_str("</section>\n");
    h
}

fn read_manifest(dir: &Path) -> Result<Meta, SweepError> {
    let p = dir.join("sweep.json");
    let text = std::fs::read_to_string(&p).map_err(|e| {
        SweepError::Usage(format!("{}: cannot read the shard manifest: {e}", p.display()))
    })?;
    serde_json::from_str(&text)
        .map_err(|e| SweepError::Usage(format!("{}: not a sweep manifest: {e}", p.display())))
}

/// Merges shard outputs: see [`crate::merge`].
pub fn merge(
    shard_dirs: &[PathBuf],
    out_dir: &Path,
    no_plots: bool,
    stop: Option<&AtomicUsize>,
) -> Result<SweepReport, SweepError> {
    let start = Instant::now();
    let first_dir = shard_dirs
        .first()
        .ok_or_else(|| SweepError::Usage("merge needs at least one shard directory".into()))?;
    let first = read_manifest(first_dir)?;
    let count = first.shard.map_or(1, |s| s[1]);
    let mut header_line: Option<String> = None;
    type Rows = std::iter::Enumerate<std::io::Lines<std::io::BufReader<std::fs::File>>>;
    let mut readers: Vec<Option<(PathBuf, Rows)>> = (0..count).map(|_| None).collect();
    for dir in shard_dirs {
        let m = read_manifest(dir)?;
        let mut expect = m.clone();
        expect.shard = first.shard;
        if expect != first {
            return Err(SweepError::Usage(format!(
                "{}: this shard belongs to another sweep (spec, base, runs or seed differ) than {}",
                dir.display(),
                first_dir.display()
            )));
        }
        let [k, mm] = m.shard.unwrap_or([1, 1]);
        if mm != count || k == 0 || k > count {
            return Err(SweepError::Usage(format!(
                "{}: shard {k}/{mm} does not fit a split into {count}",
                dir.display()
            )));
        }
        let slot = readers
            .get_mut(k as usize - 1)
            .ok_or_else(|| SweepError::Usage("bad shard index".into()))?;
        if slot.is_some() {
            return Err(SweepError::Usage(format!(
                "{}: shard {k}/{count} given twice",
                dir.display()
            )));
        }
        let p = dir.join("runs.csv");
        let f = std::fs::File::open(&p)
            .map_err(|e| SweepError::Usage(format!("{}: {e}", p.display())))?;
        let mut it = std::io::BufReader::new(f).lines();
        let h = it.next().transpose().map_err(|e| SweepError::io(&p, e))?.unwrap_or_default();
        match &header_line {
            Some(h0) if *h0 != h => {
                return Err(SweepError::Usage(format!(
                    "{}: header differs from the other shards'",
                    p.display()
                )))
            }
            _ => header_line = Some(h),
        }
        *slot = Some((p, it.enumerate()));
    }
    if let Some(missing) = readers.iter().position(Option::is_none) {
        return Err(SweepError::Usage(format!("shard {}/{count} is missing", missing + 1)));
    }
    let per_run = first.grid_labels.len() * first.controllers.len();
    let scatter = first.scatter.as_ref().and_then(|[x, y]| {
        Some((first.parameters.iter().position(|p| p.name == *x)?, metric_index(y)?))
    });
    let mut acc = Accumulator::new(per_run, first.controllers.len(), scatter);
    let csv_path = out_dir.join("runs.csv");
    let io = |e: std::io::Error| SweepError::io(&csv_path, e);
    let mut staging = Staging::new();
    let mut w = BufWriter::new(staging.stream(&csv_path)?);
    writeln!(w, "{}", header_line.as_deref().unwrap_or("")).map_err(io)?;
    let (mut diverged, mut invalid) = (0, 0);
    // Shard k holds the runs i = k − 1, k − 1 + M, … in order, each as its `per_run` rows in
    // (grid, controller) order: taking run i from shard i mod M + 1 restores the single-run
    // order exactly, streaming (one row in memory at a time).
    for i in 0..first.runs {
        stopped(stop)?;
        let Some(Some((p, rows))) = readers.get_mut((i % count) as usize) else { continue };
        for _ in 0..per_run {
            let (n, line) = rows.next().ok_or_else(|| {
                SweepError::Usage(format!("{}: ends before the rows of run {i}", p.display()))
            })?;
            let line = line.map_err(|e| SweepError::io(p, e))?;
            let bad = |e: String| SweepError::Usage(format!("{}:{}: {e}", p.display(), n + 2));
            let r = Record::parse(
                &line,
                first.grid_paths.len(),
                first.parameters.len(),
                &first.controllers,
            )
            .map_err(bad)?;
            if r.run != i {
                return Err(bad(format!("expected a row of run {i}, found run {}", r.run)));
            }
            diverged += matches!(r.status, Status::Diverged { .. }) as u64;
            invalid += matches!(r.status, Status::Invalid { .. }) as u64;
            acc.add(&r);
            writeln!(w, "{line}").map_err(io)?;
        }
    }
    for (p, rows) in readers.iter_mut().flatten() {
        if let Some((n, _)) = rows.next() {
            return Err(SweepError::Usage(format!(
                "{}:{}: more rows than the sweep's {} runs",
                p.display(),
                n + 2,
                first.runs
            )));
        }
    }
    let tmp = w.into_inner().map_err(|e| io(e.into_error()))?;
    staging.add_file(&csv_path, tmp);
    let mut m = first.clone();
    m.shard = None;
    let mut report = SweepReport {
        out_dir: out_dir.to_path_buf(),
        files: Vec::new(),
        rows: acc.rows(),
        diverged,
        invalid,
        summary: None,
        summary_markdown: String::new(),
        html: String::new(),
        elapsed: 0.0,
    };
    finish(&m, &acc, out_dir, !no_plots, &mut report, &mut staging)?;
    stopped(stop)?;
    report.files = commit(staging, &m, out_dir)?;
    report.elapsed = start.elapsed().as_secs_f64();
    Ok(report)
}

/// [`SweepError::Interrupted`] once `stop` holds a signal number (set by a handler).
pub(crate) fn stopped(stop: Option<&AtomicUsize>) -> Result<(), SweepError> {
    match stop.map_or(0, |s| s.load(Ordering::Relaxed)) {
        0 => Ok(()),
        signal => Err(SweepError::Interrupted { signal: signal as i32 }),
    }
}
