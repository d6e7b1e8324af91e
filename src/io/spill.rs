//! Rows keyed by grain, taken in any interleaving of grains (each grain's rows in its own
//! order) and written out grain by grain, in bounded memory: the way `hops.csv` and
//! `trajectories.csv` are streamed while a run with collisions produces their rows window by
//! window.
//!
//! Rows are encoded as they come (a fixed-size binary payload for the caller, then the CSV
//! row), into an in-memory chunk. A chunk that reaches its byte budget is sorted by grain
//! (stable: a grain's rows keep their order) and written to a hidden spill file in the output
//! set's staging directory. At the end the chunks are merged by (grain, chunk): a grain's rows
//! come out in the order they were taken, grains in increasing order, which is the file a run
//! that held every record would write, byte for byte. Memory: one chunk plus one read buffer
//! per spill file (1/64 of the budget each); every [`MERGE_FAN`] spill files of one size are
//! merged into one of the next size (logarithmically many files, each row rewritten
//! logarithmically often). The spill
//! files are removed once merged; on an error the set's staging directory goes, with them.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use serde::Serialize;

use super::OutputError;

/// Spill files of one size merged into one of the next size (a binary-counter scheme in base
/// `MERGE_FAN`): each row is rewritten about `log_FAN(files)` times, and a merge has at most
/// `(FAN − 1)·levels + 1` files open (36 for 10⁴ spill files). Until 17 Dec every 64th spill
/// merged *all* files into one, the growing first one included, so the rows were rewritten
/// about files/64 times: quadratic (a new user's trial: trajectories of 5 000 grains, 854 MB,
/// took 56 s against 0.33 s without them, 2.4 × per doubling of the grains).
pub(crate) const MERGE_FAN: usize = 8;

/// Bytes of one read or write buffer.
const IO_BUFFER: usize = 1 << 16;

/// A `Write` into a shared vector: the chunk that the CSV encoder writes into and the spill
/// reads from.
#[derive(Debug, Clone, Default)]
struct SharedBuf(Arc<Mutex<Vec<u8>>>);

impl SharedBuf {
    fn with<R>(&self, f: impl FnOnce(&mut Vec<u8>) -> R) -> R {
        let mut g = self.0.lock().unwrap_or_else(|e| e.into_inner());
        f(&mut g)
    }
}

impl Write for SharedBuf {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.with(|v| v.extend_from_slice(buf));
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// One row of a chunk: its grain and its bytes `data[start..end]` (payload, then CSV row).
#[derive(Debug, Clone, Copy)]
struct Entry {
    grain: u32,
    start: u32,
    end: u32,
}

/// The header row the CSV encoder writes before `row`: `row` encoded with a header, less
/// `row` encoded without one (`path` names the file in an error).
pub(crate) fn csv_header<T: Serialize>(path: &Path, row: &T) -> Result<Vec<u8>, OutputError> {
    let encode = |with_header: bool| -> Result<Vec<u8>, OutputError> {
        let mut w = csv::WriterBuilder::new()
            .has_headers(with_header)
            .from_writer(Vec::new());
        w.serialize(row).map_err(|e| OutputError::encode(path, e))?;
        w.into_inner()
            .map_err(|e| OutputError::encode(path, e.into_error()))
    };
    let full = encode(true)?;
    let bare = encode(false)?;
    Ok(full[..full.len() - bare.len()].to_vec())
}

/// Rows by grain, spilled to disk past a budget, written out in grain order.
pub(crate) struct GrainSpill {
    /// The final file (in the staging directory); spill files are hidden beside it.
    path: PathBuf,
    payload: usize,
    budget: usize,
    buf: SharedBuf,
    csv: csv::Writer<SharedBuf>,
    index: Vec<Entry>,
    header: Option<Vec<u8>>,
    /// Spill files in the order made (merged ones in the place of what they merged), with the
    /// size level of each (0: one chunk; `l + 1`: [`MERGE_FAN`] files of level `l`).
    chunks: Vec<PathBuf>,
    levels: Vec<u32>,
    made: usize,
    rows: u64,
}

impl GrainSpill {
    /// A spill for the file `path`, whose rows carry `payload` bytes for the caller, holding
    /// at most about `budget` bytes in memory.
    pub(crate) fn new(path: PathBuf, payload: usize, budget: usize) -> Self {
        let buf = SharedBuf::default();
        let csv = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(buf.clone());
        Self {
            path,
            payload,
            budget: budget.max(1024),
            buf,
            csv,
            index: Vec::new(),
            header: None,
            chunks: Vec::new(),
            levels: Vec::new(),
            made: 0,
            rows: 0,
        }
    }

    /// Sets the header row from `row`'s fields unless a row was taken, so that a file with
    /// no rows still has its header (a CSV reader then sees the columns and no rows).
    pub(crate) fn header_from<T: Serialize>(&mut self, row: &T) -> Result<(), OutputError> {
        if self.header.is_none() {
            self.header = Some(csv_header(&self.path, row)?);
        }
        Ok(())
    }

    /// Rows taken.
    pub(crate) fn rows(&self) -> u64 {
        self.rows
    }

    /// Spill files made so far (for tests of the bound).
    pub(crate) fn spilled(&self) -> usize {
        self.made
    }

    /// Takes one row of grain `grain` with its payload (`payload` bytes long).
    pub(crate) fn push<T: Serialize>(
        &mut self,
        grain: usize,
        payload: &[u8],
        row: &T,
    ) -> Result<(), OutputError> {
        debug_assert_eq!(payload.len(), self.payload);
        let enc = |e: csv::Error| OutputError::encode(&self.path, e);
        let start = self.buf.with(|v| {
            let s = v.len();
            v.extend_from_slice(payload);
            s
        });
        self.csv.serialize(row).map_err(enc)?;
        self.csv
            .flush()
            .map_err(|e| OutputError::encode(&self.path, e))?;
        let end = self.buf.with(|v| v.len());
        if self.header.is_none() {
            self.header = Some(csv_header(&self.path, row)?);
        }
        self.index.push(Entry {
            grain: grain as u32,
            start: start as u32,
            end: end as u32,
        });
        self.rows += 1;
        if end >= self.budget {
            self.spill()?;
        }
        Ok(())
    }

    fn io(&self, p: &Path) -> impl FnOnce(std::io::Error) -> OutputError {
        let p = p.to_path_buf();
        move |source| OutputError::Io { path: p, source }
    }

    fn spill_path(&mut self) -> PathBuf {
        let name = self
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let p = self
            .path
            .with_file_name(format!(".{name}.spill.{}", self.made));
        self.made += 1;
        p
    }

    /// Bytes of each spill file's read buffer in a merge: 1/64 of the budget (4 kB … 64 kB),
    /// so that a merge's buffers (a few dozen files at most, [`MERGE_FAN`]) stay within the
    /// budget's order.
    fn read_buffer(&self) -> usize {
        (self.budget / 64).clamp(4 << 10, IO_BUFFER)
    }

    /// Writes the in-memory chunk, sorted by grain, to a spill file.
    fn spill(&mut self) -> Result<(), OutputError> {
        if self.index.is_empty() {
            return Ok(());
        }
        let p = self.spill_path();
        let io = self.io(&p);
        self.index.sort_by_key(|e| e.grain);
        let index = std::mem::take(&mut self.index);
        let res = self.buf.with(|data| -> std::io::Result<()> {
            let mut w = BufWriter::with_capacity(IO_BUFFER, File::create(&p)?);
            for e in &index {
                let bytes = &data[e.start as usize..e.end as usize];
                w.write_all(&e.grain.to_le_bytes())?;
                w.write_all(&(bytes.len() as u32).to_le_bytes())?;
                w.write_all(bytes)?;
            }
            w.flush()?;
            data.clear();
            Ok(())
        });
        self.index = index;
        self.index.clear();
        res.map_err(io)?;
        self.chunks.push(p);
        self.levels.push(0);
        // The last MERGE_FAN files of one level become one of the next, and so on up.
        while self.levels.len() >= MERGE_FAN {
            let tail = &self.levels[self.levels.len() - MERGE_FAN..];
            if tail.iter().any(|l| *l != tail[0]) {
                break;
            }
            self.compact_tail()?;
        }
        Ok(())
    }

    /// Merges the last [`MERGE_FAN`] spill files (contiguous, so the order by (grain, file,
    /// position) is kept) into one, one level up.
    fn compact_tail(&mut self) -> Result<(), OutputError> {
        let at = self.chunks.len() - MERGE_FAN;
        let chunks = self.chunks.split_off(at);
        let level = self.levels.split_off(at)[0] + 1;
        let p = self.spill_path();
        let mut w = BufWriter::with_capacity(IO_BUFFER, File::create(&p).map_err(self.io(&p))?);
        merge(&chunks, self.read_buffer(), |grain, bytes| {
            w.write_all(&grain.to_le_bytes())?;
            w.write_all(&(bytes.len() as u32).to_le_bytes())?;
            w.write_all(bytes)
        })
        .and_then(|()| w.flush())
        .map_err(self.io(&p))?;
        for c in &chunks {
            let _ = std::fs::remove_file(c);
        }
        self.chunks.push(p);
        self.levels.push(level);
        Ok(())
    }

    /// Writes the file (header, then every row in grain order; empty without rows), calling
    /// `each(grain, payload)` for every row in that order, and removes the spill files.
    pub(crate) fn finish(mut self, mut each: impl FnMut(u32, &[u8])) -> Result<(), OutputError> {
        let path = self.path.clone();
        let io = |e| OutputError::Io {
            path: path.clone(),
            source: e,
        };
        let mut out = BufWriter::with_capacity(IO_BUFFER, File::create(&path).map_err(io)?);
        if let Some(h) = &self.header {
            out.write_all(h).map_err(io)?;
        }
        let payload = self.payload;
        if self.chunks.is_empty() {
            self.index.sort_by_key(|e| e.grain);
            let index = std::mem::take(&mut self.index);
            self.buf
                .with(|data| -> std::io::Result<()> {
                    for e in &index {
                        let bytes = &data[e.start as usize..e.end as usize];
                        each(e.grain, &bytes[..payload]);
                        out.write_all(&bytes[payload..])?;
                    }
                    Ok(())
                })
                .map_err(io)?;
        } else {
            self.spill()?;
            merge(&self.chunks, self.read_buffer(), |grain, bytes| {
                each(grain, &bytes[..payload]);
                out.write_all(&bytes[payload..])
            })
            .map_err(io)?;
            for c in &self.chunks {
                let _ = std::fs::remove_file(c);
            }
        }
        out.flush().map_err(io)
    }
}

/// One spill file being read: its next row.
struct Reader {
    r: BufReader<File>,
    grain: u32,
    bytes: Vec<u8>,
}

impl Reader {
    /// Reads the next row; `false` at the end of the file.
    fn next(&mut self) -> std::io::Result<bool> {
        let mut head = [0u8; 8];
        match self.r.read_exact(&mut head[..4]) {
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(false),
            r => r?,
        }
        self.r.read_exact(&mut head[4..])?;
        self.grain = u32::from_le_bytes(head[..4].try_into().expect("4 bytes"));
        let len = u32::from_le_bytes(head[4..].try_into().expect("4 bytes")) as usize;
        self.bytes.resize(len, 0);
        self.r.read_exact(&mut self.bytes)?;
        Ok(true)
    }
}

/// Calls `out(grain, bytes)` for every row of the spill files `chunks` (each sorted by grain),
/// by grain, then chunk, then the order within the chunk.
fn merge(
    chunks: &[PathBuf],
    buffer: usize,
    mut out: impl FnMut(u32, &[u8]) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let mut readers = Vec::with_capacity(chunks.len());
    let mut heap = BinaryHeap::new();
    for (k, p) in chunks.iter().enumerate() {
        let mut r = Reader {
            r: BufReader::with_capacity(buffer, File::open(p)?),
            grain: 0,
            bytes: Vec::new(),
        };
        if r.next()? {
            heap.push(Reverse((r.grain, k)));
        }
        readers.push(r);
    }
    while let Some(Reverse((_, k))) = heap.pop() {
        let r = &mut readers[k];
        out(r.grain, &r.bytes)?;
        if r.next()? {
            heap.push(Reverse((r.grain, k)));
        }
    }
    Ok(())
}
