//! 8-bit grey PNG files: the reference image of the teach step, and
//! user-supplied images (colour ones are converted to grey).

use std::fs::File;
use std::io::{BufReader, BufWriter};
use std::path::Path;

/// A grey image in memory, row-major, stride = width.
#[derive(Debug, Clone, PartialEq)]
pub struct GreyImage {
    pub width_px: u32,
    pub height_px: u32,
    pub pixels: Vec<u8>,
}

/// Reads a PNG as 8-bit grey (grey, grey+alpha, RGB, RGBA, palette; 16-bit
/// samples are reduced to 8 bits). Errors name the file.
pub fn read_grey_png(path: &Path) -> Result<GreyImage, String> {
    let what = |e: &dyn core::fmt::Display| format!("{}: cannot read PNG: {e}", path.display());
    let file = File::open(path).map_err(|e| what(&e))?;
    let mut decoder = png::Decoder::new(BufReader::new(file));
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = decoder.read_info().map_err(|e| what(&e))?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| format!("{}: PNG too large", path.display()))?;
    let mut buf = vec![0; size];
    let info = reader.next_frame(&mut buf).map_err(|e| what(&e))?;
    let (w, h) = (info.width, info.height);
    let channels = info.color_type.samples();
    let data = &buf[..info.buffer_size()];
    let pixels: Vec<u8> = match channels {
        1 => data.to_vec(),
        2 => data.chunks_exact(2).map(|p| p[0]).collect(),
        3 | 4 => data
            .chunks_exact(channels)
            // ITU-R BT.601 luma.
            .map(|p| {
                ((299 * p[0] as u32 + 587 * p[1] as u32 + 114 * p[2] as u32 + 500) / 1000) as u8
            })
            .collect(),
        n => {
            return Err(format!(
                "{}: PNG with {n} channels, expected 1-4",
                path.display()
            ));
        }
    };
    Ok(GreyImage {
        width_px: w,
        height_px: h,
        pixels,
    })
}

/// Writes an 8-bit grey PNG.
pub fn write_grey_png(
    path: &Path,
    width_px: u32,
    height_px: u32,
    pixels: &[u8],
) -> Result<(), String> {
    let what = |e: &dyn core::fmt::Display| format!("{}: cannot write PNG: {e}", path.display());
    if pixels.len() != width_px as usize * height_px as usize {
        return Err(format!(
            "{}: {} pixels for {width_px}x{height_px}",
            path.display(),
            pixels.len()
        ));
    }
    let file = File::create(path).map_err(|e| what(&e))?;
    let mut encoder = png::Encoder::new(BufWriter::new(file), width_px, height_px);
    encoder.set_color(png::ColorType::Grayscale);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(|e| what(&e))?;
    writer.write_image_data(pixels).map_err(|e| what(&e))?;
    writer.finish().map_err(|e| what(&e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grey_png_round_trips() {
        let path = std::env::temp_dir().join(format!("cavs-png-{}.png", std::process::id()));
        let pixels: Vec<u8> = (0..64u32 * 48).map(|i| (i % 251) as u8).collect();
        write_grey_png(&path, 64, 48, &pixels).expect("write");
        let back = read_grey_png(&path).expect("read");
        assert_eq!((back.width_px, back.height_px), (64, 48));
        assert_eq!(back.pixels, pixels);
        let _ = std::fs::remove_file(&path);
        assert!(read_grey_png(&path).expect_err("gone").contains("cavs-png"));
    }
}
