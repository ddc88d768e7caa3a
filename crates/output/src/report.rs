//! Documents: one [`Report`] model rendered as Markdown (`summary.md`, the terminal) and as
//! a self-contained HTML page (`report.html`: inline CSS and inline SVG figures, no external
//! resource, so it can be mailed or archived as one file). Used by the `pmsm` command and
//! by `pmsm-sweep`'s HTML section ([`escape`], [`html_page`]).

use std::fmt::Write as _;

/// A table of text cells.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    /// Column headers.
    pub header: Vec<String>,
    /// Rows; each as long as the header.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// A table with the given headers and no rows.
    pub fn new<S: Into<String>>(header: impl IntoIterator<Item = S>) -> Self {
        Table { header: header.into_iter().map(Into::into).collect(), rows: Vec::new() }
    }

    /// Appends a row.
    pub fn push<S: Into<String>>(&mut self, row: impl IntoIterator<Item = S>) {
        self.rows.push(row.into_iter().map(Into::into).collect());
    }

    /// GitHub-flavoured Markdown; `|` in cells is escaped.
    pub fn to_markdown(&self) -> String {
        let cell = |s: &str| s.replace('|', "\\|").replace('\n', " ");
        let line = |cells: &[String]| {
            let inner: Vec<String> = cells.iter().map(|c| cell(c)).collect();
            format!("| {} |\n", inner.join(" | "))
        };
        let mut out = line(&self.header);
        out.push_str(&format!("|{}\n", "---|".repeat(self.header.len())));
        for r in &self.rows {
            out.push_str(&line(r));
        }
        out
    }

    /// An HTML `<table>`.
    pub fn to_html(&self) -> String {
        let mut out = String::from("<table>\n<thead><tr>");
        for h in &self.header {
            let _ = write!(out, "<th>{}</th>", escape(h));
        }
        out.push_str("</tr></thead>\n<tbody>\n");
        for r in &self.rows {
            out.push_str("<tr>");
            for c in r {
                let class = match c.as_str() {
                    "holds" => " class=\"holds\"",
                    "does not hold" => " class=\"fails\"",
                    _ => "",
                };
                let _ = write!(out, "<td{class}>{}</td>", escape(c));
            }
            out.push_str("</tr>\n");
        }
        out.push_str("</tbody>\n</table>\n");
        out
    }
}

/// One block of a section, in order.
#[derive(Clone, Debug, PartialEq)]
pub enum Block {
    /// A paragraph of plain text.
    Text(String),
    /// A bulleted list.
    List(Vec<String>),
    /// A table.
    Table(Table),
    /// A figure: caption, the PNG file name relative to the output directory (used by the
    /// Markdown), and the SVG document (inlined in the HTML).
    Figure {
        /// Caption.
        caption: String,
        /// Relative path of the PNG, e.g. `fig3/fig3.png`.
        png: String,
        /// The SVG document.
        svg: String,
    },
    /// Detail a reader opens on demand: `<details>` with `summary` as its label in HTML;
    /// in Markdown the label in bold, then the blocks.
    Details {
        /// The label.
        summary: String,
        /// The folded content.
        blocks: Vec<Block>,
    },
}

/// A titled section.
#[derive(Clone, Debug, PartialEq)]
pub struct Section {
    /// Heading.
    pub heading: String,
    /// Content.
    pub blocks: Vec<Block>,
}

/// A whole document.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// Title.
    pub title: String,
    /// Sections, in order.
    pub sections: Vec<Section>,
}

/// Escapes text for HTML element content and attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

impl Report {
    /// Markdown. With `figures = false` figures are omitted (for the terminal).
    pub fn to_markdown(&self, figures: bool) -> String {
        let mut out = format!("# {}\n", self.title);
        for s in &self.sections {
            let _ = write!(out, "\n## {}\n", s.heading);
            for b in &s.blocks {
                b.markdown(&mut out, figures);
            }
        }
        out
    }

    /// A self-contained HTML5 page.
    pub fn to_html(&self) -> String {
        let mut out = page_head(&self.title);
        for s in &self.sections {
            let _ = writeln!(out, "<section>\n<h2>{}</h2>", escape(&s.heading));
            for b in &s.blocks {
                b.html(&mut out);
            }
            out.push_str("</section>\n");
        }
        out.push_str("</body>\n</html>\n");
        out
    }
}

impl Block {
    fn markdown(&self, out: &mut String, figures: bool) {
        match self {
            Block::Text(t) => {
                let _ = write!(out, "\n{t}\n");
            }
            Block::List(items) => {
                out.push('\n');
                for i in items {
                    let _ = writeln!(out, "- {i}");
                }
            }
            Block::Table(t) => {
                out.push('\n');
                out.push_str(&t.to_markdown());
            }
            Block::Figure { caption, png, .. } => {
                if figures {
                    let _ = write!(out, "\n![{caption}]({png})\n");
                }
            }
            Block::Details { summary, blocks } => {
                let _ = write!(out, "\n**{summary}**\n");
                for b in blocks {
                    b.markdown(out, figures);
                }
            }
        }
    }

    fn html(&self, out: &mut String) {
        match self {
            Block::Text(t) => {
                let _ = writeln!(out, "<p>{}</p>", escape(t));
            }
            Block::List(items) => {
                out.push_str("<ul>\n");
                for i in items {
                    let _ = writeln!(out, "<li>{}</li>", escape(i));
                }
                out.push_str("</ul>\n");
            }
            Block::Table(t) => out.push_str(&t.to_html()),
            Block::Figure { caption, svg, .. } => {
                let _ = write!(
                    out,
                    "<figure>\n{}\n<figcaption>{}</figcaption>\n</figure>\n",
                    strip_xml_prolog(svg),
                    escape(caption)
                );
            }
            Block::Details { summary, blocks } => {
                let _ = writeln!(out, "<details>\n<summary>{}</summary>", escape(summary));
                for b in blocks {
                    b.html(out);
                }
                out.push_str("</details>\n");
            }
        }
    }
}

/// Drops an `<?xml ...?>` prolog, which is not allowed inside HTML.
/// The start of a self-contained page: doctype, inline style, the title as `<h1>`.
fn page_head(title: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{}</title>\n<style>{CSS}</style>\n</head>\n<body>\n<h1>{}</h1>\n",
        escape(title),
        escape(title)
    )
}

/// A self-contained page (the report's style) around an HTML fragment that is already
/// escaped and self-contained, e.g. the `<section>` a sweep writes as `sweep.html`.
pub fn html_page(title: &str, body: &str) -> String {
    let mut out = page_head(title);
    out.push_str(body);
    out.push_str("</body>\n</html>\n");
    out
}

fn strip_xml_prolog(svg: &str) -> &str {
    let t = svg.trim_start();
    if t.starts_with("<?xml") {
        t.find("?>").map_or(t, |i| t[i + 2..].trim_start())
    } else {
        t
    }
}

const CSS: &str =
    "body{font-family:system-ui,sans-serif;max-width:1250px;margin:2em auto;padding:0 1em;\
color:#222;line-height:1.45}table{border-collapse:collapse;margin:1em 0;font-size:.9em}\
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:left;vertical-align:top}\
th{background:#f3f3f3}td.holds{background:#e3f4e3}td.fails{background:#fbe3e3}\
figure{margin:1.5em 0}figure svg{max-width:100%;height:auto}figcaption{font-style:italic}\
details{margin:1em 0}summary{cursor:pointer;font-weight:600}";

/// A number in a table: 4 significant digits, scientific notation outside [1e-3, 1e5).
pub fn num(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    if !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{x:.3e}");
    }
    let digits = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
    format!("{x:.digits$}")
}

/// Mean of the present values and how many were present.
pub fn mean_present(values: impl Iterator<Item = Option<f64>>) -> (Option<f64>, usize, usize) {
    let (mut sum, mut n, mut total) = (0.0, 0, 0);
    for v in values {
        total += 1;
        if let Some(v) = v {
            sum += v;
            n += 1;
        }
    }
    ((n > 0).then(|| sum / n as f64), n, total)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Report {
        let mut t = Table::new(["claim", "verdict"]);
        t.push(["a | b", "holds"]);
        t.push(["<c>", "does not hold"]);
        Report {
            title: "R & D".into(),
            sections: vec![Section {
                heading: "Claims".into(),
                blocks: vec![
                    Block::Text("x < y".into()),
                    Block::List(vec!["one".into()]),
                    Block::Table(t),
                    Block::Figure {
                        caption: "Fig".into(),
                        png: "f/f.png".into(),
                        svg: "<?xml version=\"1.0\"?>\n<svg><text>z</text></svg>".into(),
                    },
                    Block::Details {
                        summary: "More <detail>".into(),
                        blocks: vec![Block::Text("folded".into())],
                    },
                ],
            }],
        }
    }

    #[test]
    fn markdown_table_escapes_pipes() {
        let md = sample().to_markdown(true);
        assert!(md.contains("| a \\| b | holds |"), "{md}");
        assert!(md.contains("|---|---|"));
        assert!(md.contains("![Fig](f/f.png)"));
        assert!(!sample().to_markdown(false).contains("f.png"));
        assert!(md.contains("\n**More <detail>**\n\nfolded\n"), "{md}");
    }

    #[test]
    fn html_is_self_contained_and_escaped() {
        let html = sample().to_html();
        assert!(html.starts_with("<!DOCTYPE html>"));
        assert!(html.contains("<title>R &amp; D</title>"));
        assert!(html.contains("<td>&lt;c&gt;</td>") && html.contains("<p>x &lt; y</p>"));
        assert!(html.contains("<figure>\n<svg><text>z</text></svg>"), "prolog not stripped");
        assert!(!html.contains("<?xml"));
        assert!(html.contains("class=\"holds\"") && html.contains("class=\"fails\""));
        assert!(
            html.contains(
                "<details>\n<summary>More &lt;detail&gt;</summary>\n<p>folded</p>\n</details>"
            ),
            "{html}"
        );
        // Apostrophes are escaped too (names like `O'Brien's sweep` in attributes).
        assert_eq!(escape("a'b"), "a&#39;b");
        // No external resources.
        for bad in ["src=\"http", "href=\"http", "<link", "<script src"] {
            assert!(!html.contains(bad), "{bad}");
        }
        assert!(html.trim_end().ends_with("</html>"));
    }
}
