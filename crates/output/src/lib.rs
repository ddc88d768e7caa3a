//! Output plumbing shared by the `pmsm` command, `pmsm-sweep` and `pmsm-tune`, so that each
//! concept exists once:
//!
//! - [`Staging`]: the files of one command, written all or nothing;
//! - [`write_atomic`]: a file is written to a temporary file in its own directory and renamed
//!   into place, so a failed or interrupted command never leaves a half-written output;
//! - [`register_font`] / [`FONT_FAMILY`]: the plot font (DejaVu Sans, Bitstream Vera licence,
//!   `assets/DejaVuSans-LICENSE.txt`) is compiled into the binary, so no system font package
//!   is needed;
//! - [`png_from_rgb`]: PNG encoding of the RGB buffer plotters' bitmap backend draws into;
//! - [`PALETTE`]: the plot colours; [`decimate_min_max`]: min/max decimation of long traces
//!   for plotting;
//! - [`Report`], [`Table`], [`Block`], [`Section`], [`escape`], [`html_page`]: the one
//!   document model, rendered as Markdown and as a self-contained HTML page; [`num`] and
//!   [`mean_present`]: numbers as the reports print them.

mod report;

pub use report::{escape, html_page, mean_present, num, Block, Report, Section, Table};

use std::io::Write as _;
use std::path::{Path, PathBuf};

/// An output could not be produced: which file or step, and the cause as
/// [`std::error::Error::source`] (also part of the message).
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// Writing `path` failed at `step` (creating the temporary file, writing, syncing,
    /// renaming into place).
    #[error("cannot write {}: {step}: {source}", path.display())]
    Write {
        /// The file that was to be written.
        path: PathBuf,
        /// Which step of the atomic write failed.
        step: &'static str,
        /// The I/O error.
        source: std::io::Error,
    },
    /// An output directory could not be created.
    #[error("cannot create directory {}: {source}", path.display())]
    CreateDir {
        /// The directory.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The embedded plot font could not be registered.
    #[error("the embedded plot font could not be loaded")]
    Font,
    /// PNG encoding failed.
    #[error("encoding a PNG failed: {0}")]
    Png(#[from] png::EncodingError),
    /// The plotting library failed to draw (its error, in its debug form: plotters' drawing
    /// errors are generic over the backend).
    #[error("drawing a plot failed: {0}")]
    Draw(String),
}

impl OutputError {
    /// A [`OutputError::Draw`] from a plotters error.
    pub fn draw(e: impl std::fmt::Debug) -> Self {
        OutputError::Draw(format!("{e:?}"))
    }
}

/// Creates `dir` and its parents (no error if it exists).
pub fn create_dir(dir: &Path) -> Result<(), OutputError> {
    std::fs::create_dir_all(dir)
        .map_err(|source| OutputError::CreateDir { path: dir.to_path_buf(), source })
}

/// A named temporary file in `dir` (prefix `.pmsm-tmp-`), mode 0644 before the umask (plain
/// `tempfile` files are 0600), to be filled and then persisted with a rename.
pub fn temp_file_in(dir: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    let mut builder = tempfile::Builder::new();
    builder.prefix(".pmsm-tmp-");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o644));
    }
    builder.tempfile_in(dir)
}

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, flushed to
/// disk, then renamed over `path`. On any error nothing is left at `path` that was not there
/// before (an existing file is untouched) and the temporary file is removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let fail = |step: &'static str, source: std::io::Error| OutputError::Write {
        path: path.to_path_buf(),
        step,
        source,
    };
    let mut tmp =
        temp_file_in(parent_of(path)).map_err(|e| fail("creating a temporary file", e))?;
    tmp.write_all(bytes).map_err(|e| fail("writing", e))?;
    tmp.as_file().sync_all().map_err(|e| fail("syncing", e))?;
    tmp.persist(path).map_err(|e| fail("renaming into place", e.error))?;
    Ok(())
}

/// A set of output files written all or nothing: every file is staged (in memory with
/// [`Staging::add`], or streamed into a temporary file with [`Staging::stream`]), then
/// [`Staging::commit`] checks every destination, writes the temporaries beside them and only
/// then renames them into place, in the order they were staged.
///
/// A command that fails before `commit` (or whose `commit` fails its checks) changes nothing
/// visible: dropping the staging removes its temporary files and the directories it created.
/// What `commit` cannot exclude is an I/O error during the renames themselves (after every
/// destination was checked and every temporary written beside it).
#[derive(Debug, Default)]
pub struct Staging {
    files: Vec<(PathBuf, Pending)>,
    created: Vec<PathBuf>,
}

#[derive(Debug)]
enum Pending {
    Bytes(Vec<u8>),
    File(tempfile::NamedTempFile),
}

impl Staging {
    /// An empty staging.
    pub fn new() -> Self {
        Self::default()
    }

    /// Stages `bytes` to be written to `path`.
    pub fn add(&mut self, path: impl Into<PathBuf>, bytes: impl Into<Vec<u8>>) {
        self.files.push((path.into(), Pending::Bytes(bytes.into())));
    }

    /// A temporary file beside `path` to stream a large output into (bounded memory),
    /// creating its directory (removed again if the staging is dropped uncommitted); give it
    /// back with [`Staging::add_file`] (or drop it before the staging, which removes the
    /// directory only once it is empty).
    pub fn stream(&mut self, path: &Path) -> Result<tempfile::NamedTempFile, OutputError> {
        self.create_dirs(parent_of(path))?;
        temp_file_in(parent_of(path)).map_err(|source| OutputError::Write {
            path: path.to_path_buf(),
            step: "creating a temporary file",
            source,
        })
    }

    /// Stages a temporary file from [`Staging::stream`], filled, to be renamed to `path`.
    pub fn add_file(&mut self, path: impl Into<PathBuf>, file: tempfile::NamedTempFile) {
        self.files.push((path.into(), Pending::File(file)));
    }

    /// Moves everything `other` staged (after this staging's files).
    pub fn append(&mut self, mut other: Staging) {
        self.files.append(&mut other.files);
        self.created.append(&mut other.created);
    }

    /// The staged destinations, in order.
    pub fn paths(&self) -> Vec<PathBuf> {
        self.files.iter().map(|(p, _)| p.clone()).collect()
    }

    /// Checks every destination (not a directory, its directory creatable), creates the
    /// directories and writes every staged file to a temporary file beside its destination.
    /// Nothing is renamed yet: on error (and on drop) everything is undone.
    pub fn prepare(&mut self) -> Result<(), OutputError> {
        for (path, _) in &self.files {
            if std::fs::symlink_metadata(path).is_ok_and(|m| m.is_dir()) {
                return Err(OutputError::Write {
                    path: path.clone(),
                    step: "checking the destination",
                    source: std::io::Error::other("a directory is in the way"),
                });
            }
        }
        let paths = self.paths();
        for path in &paths {
            self.create_dirs(parent_of(path))?;
        }
        for (path, pending) in &mut self.files {
            if let Pending::Bytes(bytes) = pending {
                let fail = |step: &'static str, source: std::io::Error| OutputError::Write {
                    path: path.clone(),
                    step,
                    source,
                };
                let mut tmp = temp_file_in(parent_of(path))
                    .map_err(|e| fail("creating a temporary file", e))?;
                tmp.write_all(bytes).map_err(|e| fail("writing", e))?;
                *pending = Pending::File(tmp);
            }
        }
        for (path, pending) in &self.files {
            if let Pending::File(tmp) = pending {
                tmp.as_file().sync_all().map_err(|source| OutputError::Write {
                    path: path.clone(),
                    step: "syncing",
                    source,
                })?;
            }
        }
        Ok(())
    }

    /// [`Staging::prepare`] (if not done), then renames every file into place in staging
    /// order; returns the destinations.
    pub fn commit(mut self) -> Result<Vec<PathBuf>, OutputError> {
        self.prepare()?;
        let paths = self.paths();
        for (path, pending) in std::mem::take(&mut self.files) {
            if let Pending::File(tmp) = pending {
                tmp.persist(&path).map_err(|e| OutputError::Write {
                    path: path.clone(),
                    step: "renaming into place",
                    source: e.error,
                })?;
            }
        }
        self.created.clear();
        Ok(paths)
    }

    /// Creates `dir` and its missing parents, remembering which it created.
    fn create_dirs(&mut self, dir: &Path) -> Result<(), OutputError> {
        let missing: Vec<&Path> =
            dir.ancestors().take_while(|d| !d.as_os_str().is_empty() && !d.exists()).collect();
        for d in missing.into_iter().rev() {
            std::fs::create_dir(d)
                .map_err(|source| OutputError::CreateDir { path: d.to_path_buf(), source })?;
            self.created.push(d.to_path_buf());
        }
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        // Temporary files first (each removes itself), then the directories this staging
        // created, innermost first (only if empty: never anything another process put there).
        self.files.clear();
        for d in self.created.iter().rev() {
            let _ = std::fs::remove_dir(d);
        }
    }
}

/// The directory of `path` (`.` for a bare file name).
fn parent_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

#[cfg(feature = "plot")]
/// Draws the series legend of `chart` at `position` in the plots' common style: a white box
/// (85 % opaque) with a light grey border, labels in the plot font at 12 px.
pub fn draw_legend<'a, DB, CT>(
    chart: &mut plotters::chart::ChartContext<'a, DB, CT>,
    position: plotters::chart::SeriesLabelPosition,
) -> Result<(), OutputError>
where
    DB: plotters::prelude::DrawingBackend + 'a,
    CT: plotters::coord::CoordTranslate,
{
    use plotters::style::{Color, RGBColor, WHITE};
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(200, 200, 200))
        .label_font((FONT_FAMILY, 12))
        .draw()
        .map_err(OutputError::draw)
}

#[cfg(feature = "plot")]
/// The Okabe–Ito colour-blind-safe palette (Okabe & Ito 2008), in the order the plots use
/// it: blue, vermillion, bluish green, reddish purple, orange, sky blue, black.
pub const PALETTE: [plotters::style::RGBColor; 7] = {
    use plotters::style::RGBColor;
    [
        RGBColor(0, 114, 178),
        RGBColor(213, 94, 0),
        RGBColor(0, 158, 115),
        RGBColor(204, 121, 167),
        RGBColor(230, 159, 0),
        RGBColor(86, 180, 233),
        RGBColor(0, 0, 0),
    ]
};

/// Min/max decimation of `(x, y)` points into at most `2 · buckets` points, in x order, so
/// that a chattering command keeps its band when drawn one bucket per pixel.
///
/// Non-finite points are dropped; the rest are split into `buckets` consecutive groups of
/// (nearly) equal count, and each group contributes its minimum and maximum point in the
/// order they occur. At most `2 · buckets` finite points are returned unchanged.
pub fn decimate_min_max(
    points: impl IntoIterator<Item = (f64, f64)>,
    buckets: usize,
) -> Vec<(f64, f64)> {
    let pts: Vec<(f64, f64)> =
        points.into_iter().filter(|(a, b)| a.is_finite() && b.is_finite()).collect();
    let buckets = buckets.max(1);
    if pts.len() <= 2 * buckets {
        return pts;
    }
    let mut out = Vec::with_capacity(2 * buckets);
    for b in 0..buckets {
        let lo = b * pts.len() / buckets;
        let hi = ((b + 1) * pts.len() / buckets).max(lo + 1);
        let Some(chunk) = pts.get(lo..hi) else { continue };
        let (mut imin, mut imax) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if chunk.get(imin).is_some_and(|m| p.1 < m.1) {
                imin = i;
            }
            if chunk.get(imax).is_some_and(|m| p.1 > m.1) {
                imax = i;
            }
        }
        let (first, second) = if imin <= imax { (imin, imax) } else { (imax, imin) };
        out.extend(chunk.get(first).copied());
        if second != first {
            out.extend(chunk.get(second).copied());
        }
    }
    out
}

/// The embedded font file.
#[cfg(feature = "plot")]
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The family name the embedded font is registered under; use it in every text style.
pub const FONT_FAMILY: &str = "sans-serif";

#[cfg(feature = "plot")]
/// Registers the embedded font with plotters (once per process; later calls return the
/// first result).
///
/// On `wasm32` plotters has no font registry (its text goes through the browser's), so this
/// returns [`OutputError::Font`] there; everything else in this crate builds for wasm32
/// (the browser page, `crates/web`, uses [`decimate_min_max`]).
pub fn register_font() -> Result<(), OutputError> {
    static DONE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    #[cfg(not(target_arch = "wasm32"))]
    let register = || {
        plotters::style::register_font(FONT_FAMILY, plotters::style::FontStyle::Normal, FONT)
            .is_ok()
    };
    #[cfg(target_arch = "wasm32")]
    let register = || FONT.is_empty();
    let ok = *DONE.get_or_init(register);
    if ok {
        Ok(())
    } else {
        Err(OutputError::Font)
    }
}

/// Encodes an 8-bit RGB buffer of `width` × `height` pixels (row-major, as plotters'
/// `BitMapBackend::with_buffer` fills it) as a PNG file.
///
/// zlib level 1, not the encoder's default level 6: on the figures `pmsm paper` writes it
/// encodes 5–6× faster for files 1.55–1.6× larger (≈ 240–400 KB; measured by
/// `examples/png_speed.rs`, see the README), and PNG encoding was 8 % of `pmsm paper`'s CPU.
pub fn png_from_rgb(rgb: &[u8], width: u32, height: u32) -> Result<Vec<u8>, OutputError> {
    let mut out = Vec::with_capacity(rgb.len() / 8);
    {
        let mut enc = png::Encoder::new(&mut out, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_deflate_compression(png::DeflateCompression::Level(1));
        let mut writer = enc.write_header()?;
        writer.write_image_data(rgb)?;
        writer.finish()?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_and_leaves_no_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.txt");
        write_atomic(&target, b"first").unwrap();
        write_atomic(&target, b"second, longer").unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"second, longer");
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap()).collect();
        assert_eq!(names.len(), 1, "a temporary file was left behind");
    }

    #[test]
    fn failed_rename_leaves_nothing_behind() {
        let dir = tempfile::tempdir().unwrap();
        // The target is an existing non-empty directory: the rename must fail.
        let target = dir.path().join("occupied");
        std::fs::create_dir(&target).unwrap();
        std::fs::write(target.join("x"), b"x").unwrap();
        let err = write_atomic(&target, b"data").unwrap_err();
        assert!(err.to_string().contains("occupied"), "{err}");
        assert!(std::error::Error::source(&err).is_some(), "the I/O error is the source");
        let names: Vec<_> =
            std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, vec![std::ffi::OsString::from("occupied")], "temporary file left behind");
    }

    #[test]
    fn missing_directory_is_an_error_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("no/such/dir/out.txt");
        let e = write_atomic(&target, b"x").unwrap_err();
        let m = e.to_string();
        assert!(m.contains("out.txt") && m.contains("temporary"), "{e}");
        assert!(!target.exists());
    }

    fn listing(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = walk(dir).into_iter().collect();
        v.sort();
        v
    }

    fn walk(dir: &Path) -> Vec<String> {
        let mut out = Vec::new();
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            out.push(p.display().to_string());
            if p.is_dir() {
                out.extend(walk(&p));
            }
        }
        out
    }

    #[test]
    fn a_staging_with_a_blocked_destination_changes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("o");
        std::fs::create_dir_all(out.join("metrics.json")).unwrap();
        std::fs::write(out.join("a.csv"), b"old").unwrap();
        let before = listing(dir.path());
        let mut st = Staging::new();
        st.add(out.join("a.csv"), b"new".to_vec());
        st.add(out.join("fig/b.csv"), b"new".to_vec());
        let mut tmp = st.stream(&out.join("deep/er/c.csv")).unwrap();
        tmp.write_all(b"streamed").unwrap();
        st.add_file(out.join("deep/er/c.csv"), tmp);
        st.add(out.join("metrics.json"), b"{}".to_vec());
        let e = st.commit().unwrap_err();
        assert!(e.to_string().contains("metrics.json"), "{e}");
        assert_eq!(listing(dir.path()), before, "the failed commit changed the directory");
        assert_eq!(std::fs::read(out.join("a.csv")).unwrap(), b"old");
    }

    #[test]
    fn a_dropped_staging_leaves_nothing_and_a_commit_writes_everything() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("o");
        let mut st = Staging::new();
        let tmp = st.stream(&out.join("x/runs.csv")).unwrap();
        st.add(out.join("y.txt"), b"y".to_vec());
        drop(tmp);
        drop(st);
        assert!(listing(dir.path()).is_empty(), "{:?}", listing(dir.path()));
        let mut st = Staging::new();
        st.add(out.join("x/a.txt"), b"a".to_vec());
        st.add(out.join("b.txt"), b"b".to_vec());
        assert_eq!(st.commit().unwrap(), [out.join("x/a.txt"), out.join("b.txt")]);
        assert_eq!(std::fs::read(out.join("x/a.txt")).unwrap(), b"a");
        assert_eq!(listing(dir.path()).len(), 4, "o, o/x, o/x/a.txt, o/b.txt and no temporary");
    }

    #[test]
    fn png_has_signature_and_size() {
        let (w, h) = (3u32, 2u32);
        let png = png_from_rgb(&vec![200u8; (w * h * 3) as usize], w, h).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        // IHDR: width and height big-endian at bytes 16..24.
        assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), w);
        assert_eq!(u32::from_be_bytes(png[20..24].try_into().unwrap()), h);
        assert!(png_from_rgb(&[0u8; 5], w, h).is_err(), "a short buffer is refused");
    }

    fn dec(t: &[f64], y: &[f64], buckets: usize) -> Vec<(f64, f64)> {
        decimate_min_max(t.iter().copied().zip(y.iter().copied()), buckets)
    }

    #[test]
    fn decimation_keeps_extremes_of_a_chattering_signal() {
        // ±1 alternating every sample: any naive subsampling by an even stride sees one level.
        let t: Vec<f64> = (0..10_000).map(|k| k as f64).collect();
        let y: Vec<f64> = (0..10_000).map(|k| if k % 2 == 0 { 1.0 } else { -1.0 }).collect();
        let d = dec(&t, &y, 100);
        assert!(d.len() <= 200);
        assert_eq!(d.iter().filter(|p| p.1 == 1.0).count(), 100);
        assert_eq!(d.iter().filter(|p| p.1 == -1.0).count(), 100);
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0), "not in time order");
    }

    #[test]
    fn decimation_keeps_a_single_spike_and_drops_non_finite() {
        let t: Vec<f64> = (0..1000).map(f64::from).collect();
        let mut y = vec![0.0; 1000];
        y[537] = 2000.0;
        y[10] = f64::NAN;
        let d = dec(&t, &y, 10);
        assert!(d.contains(&(537.0, 2000.0)));
        assert!(d.iter().all(|p| p.1.is_finite()));
        let short = dec(&t[..15], &y[..15], 10);
        assert_eq!(short.len(), 14, "short traces pass through, minus the NaN");
    }

    #[cfg(feature = "plot")]
    #[test]
    fn font_registers() {
        register_font().unwrap();
        register_font().unwrap();
    }
}
