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
//! analysis, and it keeps a 40 000-row trace at a few MB.

/// One column: its header name and its values, or `None` when it does not apply.
#[derive(Clone, Copy, Debug)]
pub struct Column<'a> {
    /// Header name, e.g. `"theta"`.
    pub name: &'a str,
    /// One value per row, or `None` for a column of empty cells.
    pub values: Option<&'a [f64]>,
}

/// Renders the columns as CSV text. The row count is the longest column's length; a column
/// shorter than that is padded with empty cells (the simulator's columns are all equal
/// length, so this only guards against a malformed trace).
pub fn to_csv(columns: &[Column<'_>]) -> String {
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
                let v = v as f32;
                if v.is_finite() {
                    out.push_str(buf.format_finite(v));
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
        let text = to_csv(&[
            Column { name: "t", values: Some(&t) },
            Column { name: "theta", values: Some(&theta) },
            Column { name: "e_hat", values: None },
            Column { name: "s", values: Some(&s) },
        ]);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines, ["t,theta,e_hat,s", "0.0,0.0,,", "0.0001,0.5,,1.0", "0.0002,-4.0,,2.0"]);
    }

    #[test]
    fn values_read_back_within_f32_precision() {
        let v: Vec<f64> =
            (0..100).map(|k| (k as f64 * 0.731).sin() * 10f64.powi(k % 7 - 3)).collect();
        let text = to_csv(&[Column { name: "x", values: Some(&v) }]);
        for (line, &x) in text.lines().skip(1).zip(&v) {
            let back: f64 = line.parse().unwrap();
            assert!((back - x).abs() <= 1e-7 * x.abs(), "{line} vs {x}");
        }
    }

    #[test]
    fn no_columns_is_an_empty_header() {
        assert_eq!(to_csv(&[]), "\n");
    }
}
