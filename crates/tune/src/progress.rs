//! Progress on stderr: an indicatif bar on a terminal, a line every 10 % otherwise.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressStyle};

/// Progress reporter (does nothing when off).
pub struct Progress {
    bar: Option<ProgressBar>,
    lines: bool,
    total: Option<u64>,
    next_pct: u64,
}

impl Progress {
    /// A reporter for `total` evaluations (`None`: time budget only).
    pub fn new(on: bool, total: Option<u64>) -> Progress {
        let tty = std::io::stderr().is_terminal();
        let bar = (on && tty).then(|| {
            let b = match total {
                Some(n) => ProgressBar::new(n),
                None => ProgressBar::new_spinner(),
            };
            let style = ProgressStyle::with_template(
                "tune {bar:30} {pos}/{len} evals, {per_sec}, ETA {eta} {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar());
            b.set_style(style);
            b
        });
        Progress { bar, lines: on && !tty, total, next_pct: 10 }
    }

    /// After a batch: `done` evaluations, best objective `best`.
    pub fn update(&mut self, done: u64, best: f64) {
        if let Some(b) = &self.bar {
            b.set_position(done);
            b.set_message(format!("best {best:.6}"));
        } else if self.lines {
            match self.total {
                Some(n) if n > 0 => {
                    let pct = done * 100 / n;
                    if pct >= self.next_pct || done == n {
                        eprintln!("tune: {done}/{n} evaluations ({pct} %), best {best:.6}");
                        self.next_pct = (pct / 10 + 1) * 10;
                    }
                }
                _ => eprintln!("tune: {done} evaluations, best {best:.6}"),
            }
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}
