//! PNG encoding speed of a figure as `pmsm` writes it, by compression level, in one process:
//! decodes a PNG the CLI wrote (e.g. `pmsm paper`'s `fig3/fig3.png`) and re-encodes its pixels
//! with zlib level 6 (`png::Compression::Balanced`), fdeflate (`Compression::Fast`) and
//! zlib levels 1–3, interleaved, best of 20 each.
//!
//! Run: `cargo run --release -p pmsm-output --example png_speed -- out/fig3/fig3.png`

use std::time::Instant;

fn encode(rgb: &[u8], w: u32, h: u32, level: png::DeflateCompression) -> Vec<u8> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_deflate_compression(level);
    let mut writer = enc.write_header().expect("header");
    writer.write_image_data(rgb).expect("data");
    writer.finish().expect("finish");
    out
}

fn main() {
    let path = std::env::args().nth(1).expect("usage: png_speed FILE.png");
    let file = std::fs::File::open(&path).expect("open");
    let mut reader = png::Decoder::new(std::io::BufReader::new(file)).read_info().expect("png");
    let mut rgb = vec![0; reader.output_buffer_size().expect("size")];
    let info = reader.next_frame(&mut rgb).expect("frame");
    assert_eq!(info.color_type, png::ColorType::Rgb, "an RGB PNG as pmsm writes them");
    let (w, h) = (info.width, info.height);
    use png::DeflateCompression::{FdeflateUltraFast, Level};
    let levels = [
        ("balanced (zlib 6)", Level(6)),
        ("fdeflate (Fast)", FdeflateUltraFast),
        ("zlib 1", Level(1)),
        ("zlib 2", Level(2)),
        ("zlib 3", Level(3)),
    ];
    let mut best = [f64::INFINITY; 5];
    let mut size = [0; 5];
    for _ in 0..20 {
        for (i, (_, level)) in levels.iter().enumerate() {
            let t0 = Instant::now();
            size[i] = encode(&rgb, w, h, *level).len();
            best[i] = best[i].min(t0.elapsed().as_secs_f64());
        }
    }
    for (i, (name, _)) in levels.iter().enumerate() {
        let (t, b) = (best[i] / best[0], size[i] as f64 / size[0] as f64);
        println!("{name:>18}: {:.2} ms ({t:.3}x), {} bytes ({b:.3}x)", best[i] * 1e3, size[i]);
    }
    println!("({w}x{h}; ratios against zlib level 6, Compression::Balanced)");
}
