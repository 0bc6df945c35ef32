//! The animated GIF: one global palette trained once, frames mapped to it in parallel and
//! streamed to a temporary file that is renamed over the target at the end.

use anyhow::{Context, Result};
use color_quant::NeuQuant;
use image::RgbImage;
use std::borrow::Cow;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// Bits per channel of the colour → palette index table.
const BITS: u32 = 6;

pub(crate) struct GifWriter {
    /// `None` once finished.
    encoder: Option<gif::Encoder<BufWriter<File>>>,
    tmp: PathBuf,
    path: PathBuf,
    size: (u16, u16),
    delay: u16,
    /// Palette index of every colour quantised to [`BITS`] bits per channel.
    index: Vec<u8>,
}

impl GifWriter {
    /// Starts the GIF at `path`, with a global palette of 256 colours trained (NeuQuant) on the
    /// RGBA pixels of `sample`.
    pub fn create(path: &Path, size: (u32, u32), fps: u32, sample: &[u8]) -> Result<GifWriter> {
        let (w, h) = (size.0 as u16, size.1 as u16);
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("cannot create the directory {}", parent.display()))?;
        }
        let name = path
            .file_name()
            .with_context(|| format!("--gif {} has no file name", path.display()))?;
        let mut tmp_name = std::ffi::OsString::from(".");
        tmp_name.push(name);
        tmp_name.push(format!(".{}.tmp", std::process::id()));
        let tmp = path.with_file_name(tmp_name);

        let quant = NeuQuant::new(3, 256, sample);
        let palette = quant.color_map_rgb();
        let levels = 1u32 << BITS;
        let widen = |v: u32| ((v << (8 - BITS)) | (v >> (2 * BITS - 8))) as u8;
        let mut index = Vec::with_capacity((levels * levels * levels) as usize);
        for r in 0..levels {
            for g in 0..levels {
                for b in 0..levels {
                    let i = quant.index_of(&[widen(r), widen(g), widen(b), 255]);
                    index.push(i as u8);
                }
            }
        }

        let file =
            File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
        let mut encoder = gif::Encoder::new(BufWriter::new(file), w, h, &palette)
            .with_context(|| format!("cannot write {}", tmp.display()))?;
        encoder.set_repeat(gif::Repeat::Infinite)?;
        Ok(GifWriter {
            encoder: Some(encoder),
            tmp,
            path: path.to_path_buf(),
            size: (w, h),
            delay: (100 / fps).max(1) as u16,
            index,
        })
    }

    /// Maps an image to the global palette (call it from several threads).
    pub fn quantise(&self, img: &RgbImage) -> gif::Frame<'static> {
        let shift = 8 - BITS;
        let buffer: Vec<u8> = img
            .as_raw()
            .chunks_exact(3)
            .map(|p| {
                let key = ((p[0] as usize >> shift) << (2 * BITS))
                    | ((p[1] as usize >> shift) << BITS)
                    | (p[2] as usize >> shift);
                self.index[key]
            })
            .collect();
        gif::Frame {
            width: self.size.0,
            height: self.size.1,
            delay: self.delay,
            buffer: Cow::Owned(buffer),
            ..gif::Frame::default()
        }
    }

    /// Appends a frame.
    pub fn write(&mut self, frame: gif::Frame<'static>) -> Result<()> {
        self.encoder
            .as_mut()
            .expect("the GIF is not finished yet")
            .write_frame(&frame)
            .with_context(|| format!("cannot write {}", self.tmp.display()))
    }

    /// Writes the trailer, syncs and renames the file over the target.
    pub fn finish(mut self) -> Result<()> {
        let failed = |what: &Path| format!("cannot write {}", what.display());
        let file = self
            .encoder
            .take()
            .expect("the GIF is finished once")
            .into_inner()
            .with_context(|| failed(&self.tmp))?;
        let file = file
            .into_inner()
            .map_err(|e| e.into_error())
            .with_context(|| failed(&self.tmp))?;
        file.sync_all().with_context(|| failed(&self.tmp))?;
        std::fs::rename(&self.tmp, &self.path).with_context(|| failed(&self.path))?;
        Ok(())
    }
}

impl Drop for GifWriter {
    fn drop(&mut self) {
        // The temporary file is still there only if the GIF was not finished.
        let _ = std::fs::remove_file(&self.tmp);
    }
}
