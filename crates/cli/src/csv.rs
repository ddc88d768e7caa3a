//! CSV writer for columnar traces.
//!
//! Format (README "Output contract"): a header line with the column names, then one line per
//! sample; comma separated, `\n` line ends, no quoting (names are plain identifiers, values
//! are numbers). A column that does not apply to a run (for example `s` for the P-PI cascade,
//! which has no sliding variable) is written with empty cells, so every file of a figure has
//! the same header. Non-finite values are also written as empty cells (the simulator marks
//! "not available" with NaN; a diverged run is an error and is never written).
//!
//! Values are written as the shortest decimal that reads back to the same `f32`
//! (at most 9 significant digits, relative error below 6e-8): ample for plotting and
//! analysis, and it keeps a 40 000-row trace at a few MB. [`Precision::F64`]
//! (`pmsm run --precision f64`) writes the shortest decimal that reads back to the same
//! `f64` instead (at most 17 digits; the exact values, for comparisons with other tools
//! that compute the same arithmetic, such as the closed-loop FMU).

/// How values (all columns but time, which is always f64) are written.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Precision {
    /// Shortest decimal that reads back to the same `f32` (the default).
    #[default]
    F32,
    /// Shortest decimal that reads back to the same `f64` (exact).
    F64,
}

/// One column: its header name and its values, or `None` when it does not apply.
#[derive(Clone, Copy, Debug)]
pub struct Column<'a> {
    /// Header name, e.g. `"theta"`.
    pub name: &'a str,
    /// One value per row, or `None` for a column of empty cells.
    pub values: Option<&'a [f64]>,
}

/// Renders the columns as CSV text; the first column is time (written in f64). The row count is the longest column's length; a column
/// shorter than that is padded with empty cells (the simulator's columns are all equal
/// length, so this only guards against a malformed trace).
pub fn to_csv(columns: &[Column<'_>], precision: Precision) -> String {
    let rows = columns.iter().filter_map(|c| c.values.map(<[f64]>::len)).max().unwrap_or(0);
    let present = columns.iter().filter(|c| c.values.is_some()).count();
    // ~10 bytes per present value, 1 per separator.
    let mut out = String::with_capacity(64 + rows * (present * 11 + columns.len()));
    let names: Vec<&str> = columns.iter().map(|c| c.name).collect();
    out.push_str(&names.join(","));
    out.push('\n');
    let mut buf = ryu::Buffer::new();
    for r in 0..rows {
        for (i, c) in columns.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            if let Some(v) = c.values.and_then(|v| v.get(r)).copied() {
                // Values are written with f32 precision (≤ 9 significant digits, half the
                // file size), except the time column, which keeps f64 so that t = k·T_s
                // stays exact over long runs, and finite values beyond the f32 range,
                // which would otherwise read back as empty ("not applicable").
                let narrow = v as f32;
                let wide = i == 0 || precision == Precision::F64;
                if v.is_finite() && (wide || !narrow.is_finite()) {
                    out.push_str(buf.format_finite(v));
                } else if narrow.is_finite() {
                    out.push_str(buf.format_finite(narrow));
                }
            }
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_rows_and_empty_columns() {
        let t = [0.0, 1e-4, 2e-4];
        let theta = [0.0, 0.5, -4.0];
        let s = [f64::NAN, 1.0, 2.0];
        let text = to_csv(
            &[
                Column { name: "t", values: Some(&t) },
                Column { name: "theta", values: Some(&theta) },
                Column { name: "e_hat", values: None },
                Column { name: "s", values: Some(&s) },
            ],
            Precision::F32,
        );
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines, ["t,theta,e_hat,s", "0.0,0.0,,", "0.0001,0.5,,1.0", "0.0002,-4.0,,2.0"]);
    }

    #[test]
    fn values_read_back_within_f32_precision() {
        let v: Vec<f64> =
            (0..100).map(|k| (k as f64 * 0.731).sin() * 10f64.powi(k % 7 - 3)).collect();
        let t = vec![0.0; v.len()];
        let text = to_csv(
            &[Column { name: "t", values: Some(&t) }, Column { name: "x", values: Some(&v) }],
            Precision::F32,
        );
        for (line, &x) in text.lines().skip(1).zip(&v) {
            let back: f64 = line.split(',').nth(1).unwrap().parse().unwrap();
            assert!((back - x).abs() <= 1e-7 * x.abs(), "{line} vs {x}");
        }
    }

    #[test]
    fn time_keeps_f64_and_values_beyond_f32_are_not_emptied() {
        // k·T_s after ~28 h at 100 µs: f32 would round it to a multiple of 8 ms.
        let t = [1_000_000.0 * 1e-4 + 1e-4 * 123_456.0];
        let big = [1e300];
        let text = to_csv(
            &[Column { name: "t", values: Some(&t) }, Column { name: "x", values: Some(&big) }],
            Precision::F32,
        );
        let row: Vec<f64> =
            text.lines().nth(1).unwrap().split(',').map(|c| c.parse().unwrap()).collect();
        assert_eq!(row, [t[0], 1e300]);
    }

    #[test]
    fn f64_precision_reads_back_exactly() {
        // Values an f32 cannot hold: pi, 1/3, 4 + 1e-12, a subnormal-free tiny one.
        let t = [0.0, 1e-4, 2e-4, 3e-4];
        let v = [std::f64::consts::PI, 1.0 / 3.0, 4.0 + 1e-12, -1.234_567_890_123e-30];
        let cols = [Column { name: "t", values: Some(&t) }, Column { name: "x", values: Some(&v) }];
        let back = |text: &str| -> Vec<f64> {
            text.lines().skip(1).map(|l| l.split(',').nth(1).unwrap().parse().unwrap()).collect()
        };
        assert_eq!(back(&to_csv(&cols, Precision::F64)), v);
        let narrow = back(&to_csv(&cols, Precision::F32));
        assert_ne!(narrow, v);
        assert!(narrow.iter().zip(&v).all(|(a, b)| (a - b).abs() <= 1e-7 * b.abs()));
        // Non-finite values stay empty cells in both.
        let nan = [f64::NAN];
        let one = [0.0];
        let text = to_csv(
            &[Column { name: "t", values: Some(&one) }, Column { name: "x", values: Some(&nan) }],
            Precision::F64,
        );
        assert_eq!(text, "t,x\n0.0,\n");
    }

    #[test]
    fn no_columns_is_an_empty_header() {
        assert_eq!(to_csv(&[], Precision::F32), "\n");
    }
}
