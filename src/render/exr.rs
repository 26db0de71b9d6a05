//! `--format exr`: one 32-bit float OpenEXR per receiver set and light,
//! with the data itself rather than a picture of it: the normal as R, G, B,
//! the mask as A (1 lit, 0 not), the status code, and each scalar output
//! (`irradiance`, `path_length`, `incidence` as cos θ) and the point
//! (`point.X`, `point.Y`, `point.Z`) as channels of their own.
//!
//! Rows are streamed band by band into a temporary file laid out as EXR
//! scanlines (each row, channel after channel in the header's order), and
//! the EXR (ZIP, 16 lines a block) is written from it at the end, so that
//! memory stays at a band whatever the grid's size. The values are the
//! `.npz` arrays' rounded to f32: the same bits where those are f32 (the
//! f32 GPU kernel), and f64 values rounded otherwise.

use std::cell::RefCell;
use std::fs::File;
use std::io::{BufWriter, Read, Seek, SeekFrom, Write};
use std::path::PathBuf;
use std::sync::Arc;

use crate::error::{Error, Result};
use crate::grid::Band;
use crate::io::{AtomicFile, LiveFiles};
use crate::render::paint::LightResults;
use crate::render::plan::Plan;
use crate::solve::Wanted;

/// One EXR channel and where its values come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Channel {
    /// Normal component 0, 1 or 2.
    Normal(usize),
    /// 1 where lit, else 0.
    Alpha,
    /// The status code.
    Status,
    /// Point component 0, 1 or 2.
    Point(usize),
    PathLength,
    Incidence,
    Irradiance,
}

impl Channel {
    fn name(self) -> &'static str {
        match self {
            Channel::Normal(k) => ["R", "G", "B"][k],
            Channel::Alpha => "A",
            Channel::Status => "status",
            Channel::Point(k) => ["point.X", "point.Y", "point.Z"][k],
            Channel::PathLength => "path_length",
            Channel::Incidence => "incidence",
            Channel::Irradiance => "irradiance",
        }
    }

    /// Receiver `i`'s value, rounded to f32.
    fn value(self, r: &LightResults, i: usize) -> f32 {
        let b = &r.band;
        (match self {
            Channel::Normal(k) => b.normal[i][k],
            Channel::Alpha => f64::from(u8::from(b.status[i] == crate::problem::Status::Lit)),
            Channel::Status => f64::from(b.status[i].code()),
            Channel::Point(k) => b.point[i][k],
            Channel::PathLength => b.path_length[i],
            Channel::Incidence => b.cos_incidence[i],
            Channel::Irradiance => b.irradiance[i],
        }) as f32
    }

    /// The channels of a render that computes `wanted`, in the order of
    /// their names (the order of an EXR header and of its scanlines).
    fn of(wanted: Wanted) -> Vec<Channel> {
        let mut all = vec![Channel::Alpha, Channel::Status];
        if wanted.normal {
            all.extend((0..3).map(Channel::Normal));
        }
        if wanted.point {
            all.extend((0..3).map(Channel::Point));
        }
        for (on, c) in [
            (wanted.path_length, Channel::PathLength),
            (wanted.incidence, Channel::Incidence),
            (wanted.irradiance, Channel::Irradiance),
        ] {
            if on {
                all.push(c);
            }
        }
        all.sort_by_key(|c| c.name());
        all
    }
}

/// One EXR being streamed: its rows so far, in a temporary file.
#[derive(Debug)]
struct ExrStream {
    path: PathBuf,
    staged: PathBuf,
    rows: BufWriter<File>,
}

/// The EXR files of one grid, one per light; empty without `--format exr`.
#[derive(Debug, Default)]
pub struct ExrFiles {
    channels: Vec<Channel>,
    width: usize,
    height: usize,
    streams: Vec<ExrStream>,
}

impl ExrFiles {
    /// Starts the files of grid set `set` of `[width, height]` receivers;
    /// their spools (anonymous files in the staging directory) are created
    /// only while `live` is not stopped.
    pub fn create(
        plan: &Plan,
        set: &str,
        [width, height]: [u32; 2],
        on: bool,
        live: &Arc<LiveFiles>,
    ) -> Result<ExrFiles> {
        if !on {
            return Ok(ExrFiles::default());
        }
        let streams = (0..plan.lights_len())
            .map(|l| {
                let path = plan
                    .out_dir
                    .join(format!("{}.exr", plan.file_stem(set, Some(l))));
                plan.check_output(&path)?;
                let staged = plan.staged(&path);
                let rows = live.unless_stopped(&path, || {
                    tempfile::tempfile_in(
                        staged.parent().unwrap_or_else(|| std::path::Path::new(".")),
                    )
                    .map_err(|error| Error::Write {
                        path: path.clone(),
                        error,
                    })
                })?;
                Ok(ExrStream {
                    path,
                    staged,
                    rows: BufWriter::new(rows),
                })
            })
            .collect::<Result<_>>()?;
        Ok(ExrFiles {
            channels: Channel::of(plan.wanted),
            width: width as usize,
            height: height as usize,
            streams,
        })
    }

    /// Appends the rows of one band (one result per light).
    pub fn append(&mut self, band: &Band, results: &[LightResults]) -> Result<()> {
        let w = band.width as usize;
        let mut line = Vec::with_capacity(w * 4);
        for (stream, r) in self.streams.iter_mut().zip(results) {
            for row in 0..band.rows as usize {
                for &c in &self.channels {
                    line.clear();
                    for i in row * w..(row + 1) * w {
                        line.extend_from_slice(&c.value(r, i).to_le_bytes());
                    }
                    stream.rows.write_all(&line).map_err(|error| Error::Write {
                        path: stream.path.clone(),
                        error,
                    })?;
                }
            }
        }
        Ok(())
    }

    /// Writes every EXR from its rows, atomically; returns their paths.
    pub fn finish(self, live: &Arc<LiveFiles>) -> Result<Vec<PathBuf>> {
        let mut written = Vec::new();
        for stream in self.streams {
            let err = |error| Error::Write {
                path: stream.path.clone(),
                error,
            };
            let rows = stream.rows.into_inner().map_err(|e| err(e.into_error()))?;
            let mut file = AtomicFile::create(&stream.staged, live)?;
            write_exr(file.writer(), rows, &self.channels, self.width, self.height).map_err(err)?;
            file.commit()?;
            written.push(stream.path);
        }
        Ok(written)
    }
}

/// The EXR of `channels` whose scanlines are in `rows`, to `out`.
fn write_exr(
    out: &mut (impl Write + Seek),
    rows: File,
    channels: &[Channel],
    width: usize,
    height: usize,
) -> std::io::Result<()> {
    use exr::block::writer::ChunksWriter;
    use exr::meta::attribute::{ChannelDescription, SampleType};
    use exr::meta::header::Header;
    use exr::prelude::{Compression, LineOrder};
    let list = channels
        .iter()
        .map(|c| ChannelDescription::new(c.name(), SampleType::F32, true))
        .collect();
    let header = Header::new("alhazen".into(), (width, height), list).with_encoding(
        Compression::ZIP16,
        exr::meta::BlockDescription::ScanLines,
        LineOrder::Increasing,
    );
    let line_bytes = (width * channels.len() * 4) as u64;
    let rows = RefCell::new(rows);
    let failed: RefCell<Option<std::io::Error>> = RefCell::new(None);
    let read_lines = |first: usize, count: usize| -> Vec<u8> {
        let mut data = vec![0u8; count * line_bytes as usize];
        let mut rows = rows.borrow_mut();
        let read = rows
            .seek(SeekFrom::Start(first as u64 * line_bytes))
            .and_then(|_| rows.read_exact(&mut data));
        if let Err(e) = read {
            failed.borrow_mut().get_or_insert(e);
        }
        data
    };
    let written = exr::block::write(
        out,
        std::iter::once(header).collect(),
        true,
        |meta, chunks| {
            let blocks = meta.collect_ordered_block_data(|index| {
                read_lines(index.pixel_position.y(), index.pixel_size.height())
            });
            chunks
                .on_progress(|_| {})
                .compress_all_blocks_sequential(&meta, blocks)
        },
    );
    if let Some(e) = failed.into_inner() {
        return Err(e);
    }
    written.map_err(std::io::Error::other)
}
