//! run.mcap's own writer: the MCAP records of our channels written directly,
//! each chunk compressed and written on a thread of its own while the next
//! one is encoded.
//!
//! The Foxglove SDK's file sink (over the `mcap` crate) cost about 2.6 µs of
//! the writing thread per vehicle-sample at 1 000 vehicles, beyond encoding
//! the messages: a lock, two hash lookups, a B-tree entry and five CRC'd small
//! writes for each of a sample's 2 000-odd messages, then the compression on
//! the same thread (see docs/measurements.md § run.mcap). Here a message is
//! one append to the open chunk's buffer and one index entry; a full chunk
//! goes to the chunk thread, which computes its CRC, compresses it and writes
//! it with its message indexes, and at the end the summary (schemas, channels,
//! statistics, chunk and metadata indexes, summary offsets) and the footer.
//!
//! The bytes depend only on what is logged, never on the threads' timing.
//! Records are laid out as the [MCAP specification](https://mcap.dev/spec)
//! says; the tests read the file back with the `mcap` crate, checking every
//! CRC, and tests/recordings with Python's `mcap` and Rerun.

use super::Compression;
use super::topics::Outlet;
use foxglove::Schema;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

const MAGIC: &[u8] = b"\x89MCAP0\r\n";
/// A chunk is closed once its records reach this many bytes (uncompressed).
const CHUNK_BYTES: usize = 4 << 20;
/// Chunks waiting for the chunk thread: the encoder runs at most this far ahead.
const CHUNKS_QUEUED: usize = 2;

mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const MESSAGE_INDEX: u8 = 0x07;
    pub const CHUNK_INDEX: u8 = 0x08;
    pub const STATISTICS: u8 = 0x0B;
    pub const METADATA: u8 = 0x0C;
    pub const METADATA_INDEX: u8 = 0x0D;
    pub const SUMMARY_OFFSET: u8 = 0x0E;
    pub const DATA_END: u8 = 0x0F;
}

/// Little-endian record fields appended to a buffer.
trait Put {
    fn u16(&mut self, v: u16);
    fn u32(&mut self, v: u32);
    fn u64(&mut self, v: u64);
    fn string(&mut self, s: &str);
    /// A record's opcode and a placeholder length; [`Put::close_record`] sets it.
    fn open_record(&mut self, opcode: u8) -> usize;
    fn close_record(&mut self, at: usize);
}

impl Put for Vec<u8> {
    fn u16(&mut self, v: u16) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn string(&mut self, s: &str) {
        self.u32(len32(s.len()));
        self.extend_from_slice(s.as_bytes());
    }
    fn open_record(&mut self, opcode: u8) -> usize {
        self.push(opcode);
        self.u64(0);
        self.len()
    }
    fn close_record(&mut self, at: usize) {
        let len = (self.len() - at) as u64;
        self[at - 8..at].copy_from_slice(&len.to_le_bytes());
    }
}

fn len32(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

/// A map of strings, as MCAP writes it (byte length, then key and value strings).
fn put_map<'a>(b: &mut Vec<u8>, pairs: impl Iterator<Item = (&'a str, &'a str)>) {
    let at = b.len();
    b.u32(0);
    for (k, v) in pairs {
        b.string(k);
        b.string(v);
    }
    let len = len32(b.len() - at - 4);
    b[at..at + 4].copy_from_slice(&len.to_le_bytes());
}

/// A channel as declared: what the summary repeats.
#[derive(Debug)]
struct ChannelRecord {
    bytes: Vec<u8>,
    /// Messages logged on it.
    count: u64,
    /// The sequence number of its next message.
    sequence: u32,
}

/// A chunk handed to the chunk thread.
#[derive(Debug)]
struct OpenChunk {
    /// Its records, uncompressed.
    records: Vec<u8>,
    /// (channel, log time, offset in `records`) of each message, in order.
    index: Vec<(u16, u64, u64)>,
    start: u64,
    end: u64,
}

/// What the encoder hands the chunk thread, in file order.
#[derive(Debug)]
enum Piece {
    /// Records written as they are (schemas, channels).
    Raw(Vec<u8>),
    /// A metadata record, indexed in the summary under its name.
    Metadata {
        name: String,
        record: Vec<u8>,
    },
    Chunk(OpenChunk),
    /// The summary's schemas, channels and statistics: the end of the file.
    Finish {
        schemas: Vec<u8>,
        channels: Vec<u8>,
        statistics: Vec<u8>,
    },
}

/// An MCAP file being written (see the module's text).
#[derive(Debug)]
pub(crate) struct McapFile {
    schemas: Vec<Vec<u8>>,
    /// Each schema's name, encoding and data: one declared twice keeps its id.
    schema_keys: Vec<(String, String, Vec<u8>)>,
    channels: Vec<ChannelRecord>,
    chunk: OpenChunk,
    message_count: u64,
    metadata_count: u32,
    bounds: Option<(u64, u64)>,
    tx: Option<SyncSender<Piece>>,
    /// Chunks the chunk thread has written, handed back to be filled again:
    /// a fresh 4 MiB buffer would fault its pages in anew.
    spent: Receiver<OpenChunk>,
    worker: Option<JoinHandle<io::Result<()>>>,
    /// The first error of a message logged through [`Outlet::log`], which
    /// cannot return it: [`McapFile::close`] does.
    failed: Option<io::Error>,
}

impl Outlet for McapFile {
    type Channel = u16;
    fn declare(&mut self, topic: &str, encoding: &str, schema: &Schema) -> anyhow::Result<u16> {
        let id = self.schema(&schema.name, &schema.encoding, &schema.data)?;
        Ok(self.channel(id, topic, encoding)?)
    }
    fn log(&mut self, channel: &u16, data: &[u8], log_time_ns: u64) {
        if self.failed.is_none()
            && let Err(e) = self.message(*channel, log_time_ns, data)
        {
            self.failed = Some(e);
        }
    }
}

impl McapFile {
    /// Creates `path` (it must not exist) and writes the file's magic and header.
    pub fn create(path: &Path, compression: Compression, library: &str) -> io::Result<Self> {
        let mut out = BufWriter::with_capacity(1 << 20, File::create_new(path)?);
        let mut head = MAGIC.to_vec();
        let at = head.open_record(op::HEADER);
        head.string("");
        head.string(library);
        head.close_record(at);
        out.write_all(&head)?;
        let (tx, rx) = sync_channel(CHUNKS_QUEUED);
        let (give_back, spent) = sync_channel(CHUNKS_QUEUED + 1);
        let worker = std::thread::Builder::new()
            .name("run.mcap chunks".into())
            .spawn(move || {
                let mut w = ChunkThread::new(out, compression)?;
                w.crc.update(&head);
                w.offset = head.len() as u64;
                w.run(&rx, &give_back)
            })?;
        Ok(Self {
            schemas: Vec::new(),
            schema_keys: Vec::new(),
            channels: Vec::new(),
            chunk: OpenChunk {
                records: Vec::with_capacity(CHUNK_BYTES + (64 << 10)),
                index: Vec::new(),
                start: 0,
                end: 0,
            },
            message_count: 0,
            metadata_count: 0,
            bounds: None,
            tx: Some(tx),
            spent,
            worker: Some(worker),
            failed: None,
        })
    }

    /// Declares a schema; its id (from 1; the same for the same schema).
    pub fn schema(&mut self, name: &str, encoding: &str, data: &[u8]) -> io::Result<u16> {
        if let Some(k) = self
            .schema_keys
            .iter()
            .position(|(n, e, d)| n == name && e == encoding && d == data)
        {
            return Ok(u16::try_from(k + 1).unwrap_or(u16::MAX));
        }
        self.schema_keys
            .push((name.to_string(), encoding.to_string(), data.to_vec()));
        let id = u16::try_from(self.schemas.len() + 1).map_err(|_| too_many("schemas"))?;
        let mut b = Vec::with_capacity(32 + name.len() + data.len());
        let at = b.open_record(op::SCHEMA);
        b.u16(id);
        b.string(name);
        b.string(encoding);
        b.u32(len32(data.len()));
        b.extend_from_slice(data);
        b.close_record(at);
        self.send(Piece::Raw(b.clone()))?;
        self.schemas.push(b);
        Ok(id)
    }

    /// Declares a channel on schema `schema` (0: none); its id (from 1).
    pub fn channel(&mut self, schema: u16, topic: &str, encoding: &str) -> io::Result<u16> {
        let id = u16::try_from(self.channels.len() + 1).map_err(|_| too_many("channels"))?;
        let mut b = Vec::with_capacity(32 + topic.len());
        let at = b.open_record(op::CHANNEL);
        b.u16(id);
        b.u16(schema);
        b.string(topic);
        b.string(encoding);
        put_map(&mut b, std::iter::empty());
        b.close_record(at);
        self.send(Piece::Raw(b.clone()))?;
        self.channels.push(ChannelRecord {
            bytes: b,
            count: 0,
            sequence: 1,
        });
        Ok(id)
    }

    /// Writes a metadata record.
    pub fn metadata(&mut self, name: &str, pairs: &[(&str, &str)]) -> io::Result<()> {
        let mut b = Vec::new();
        let at = b.open_record(op::METADATA);
        b.string(name);
        put_map(&mut b, pairs.iter().map(|(k, v)| (*k, *v)));
        b.close_record(at);
        self.metadata_count += 1;
        self.send(Piece::Metadata {
            name: name.to_string(),
            record: b,
        })
    }

    /// Logs `data` on channel `channel` at `log_time` (also its publish time).
    pub fn message(&mut self, channel: u16, log_time: u64, data: &[u8]) -> io::Result<()> {
        let Some(ch) = usize::from(channel)
            .checked_sub(1)
            .and_then(|k| self.channels.get_mut(k))
        else {
            return Err(io::Error::other(format!("no channel {channel} declared")));
        };
        let sequence = ch.sequence;
        ch.sequence = ch.sequence.wrapping_add(1);
        ch.count += 1;
        self.message_count += 1;
        self.bounds = Some(match self.bounds {
            None => (log_time, log_time),
            Some((a, b)) => (a.min(log_time), b.max(log_time)),
        });
        let c = &mut self.chunk;
        if c.index.is_empty() {
            (c.start, c.end) = (log_time, log_time);
        } else {
            (c.start, c.end) = (c.start.min(log_time), c.end.max(log_time));
        }
        let r = &mut c.records;
        c.index.push((channel, log_time, r.len() as u64));
        r.push(op::MESSAGE);
        r.u64(2 + 4 + 8 + 8 + data.len() as u64);
        r.u16(channel);
        r.u32(sequence);
        r.u64(log_time);
        r.u64(log_time);
        r.extend_from_slice(data);
        if r.len() >= CHUNK_BYTES {
            self.flush_chunk()?;
        }
        Ok(())
    }

    fn flush_chunk(&mut self) -> io::Result<()> {
        if self.chunk.index.is_empty() {
            return Ok(());
        }
        let next = match self.spent.try_recv() {
            Ok(mut c) => {
                c.records.clear();
                c.index.clear();
                c
            }
            Err(_) => OpenChunk {
                records: Vec::with_capacity(CHUNK_BYTES + (64 << 10)),
                index: Vec::with_capacity(self.chunk.index.len()),
                start: 0,
                end: 0,
            },
        };
        let full = std::mem::replace(&mut self.chunk, next);
        self.send(Piece::Chunk(full))
    }

    fn send(&mut self, piece: Piece) -> io::Result<()> {
        let sent = self.tx.as_ref().is_some_and(|tx| tx.send(piece).is_ok());
        if sent {
            Ok(())
        } else {
            // The chunk thread stopped: its error says why.
            Err(self.join().err().unwrap_or_else(|| {
                io::Error::other("the thread writing run.mcap's chunks stopped")
            }))
        }
    }

    fn join(&mut self) -> io::Result<()> {
        drop(self.tx.take());
        match self.worker.take() {
            Some(w) => w
                .join()
                .map_err(|_| io::Error::other("the thread writing run.mcap's chunks panicked"))?,
            None => Ok(()),
        }
    }

    /// Writes the last chunk, the summary and the footer, and closes the file.
    pub fn close(mut self) -> io::Result<()> {
        if let Some(e) = self.failed.take() {
            return Err(e);
        }
        self.flush_chunk()?;
        let (start, end) = self.bounds.unwrap_or((0, 0));
        let mut statistics = Vec::new();
        let at = statistics.open_record(op::STATISTICS);
        statistics.u64(self.message_count);
        statistics.u16(u16::try_from(self.schemas.len()).unwrap_or(u16::MAX));
        statistics.u32(len32(self.channels.len()));
        statistics.u32(0); // attachments
        statistics.u32(self.metadata_count);
        // The chunk count is the chunk thread's: it writes it in.
        statistics.u32(0);
        statistics.u64(start);
        statistics.u64(end);
        let counts_at = statistics.len();
        statistics.u32(0);
        for (k, ch) in self.channels.iter().enumerate() {
            if ch.count > 0 {
                statistics.u16(u16::try_from(k + 1).unwrap_or(u16::MAX));
                statistics.u64(ch.count);
            }
        }
        let counts_len = len32(statistics.len() - counts_at - 4);
        statistics[counts_at..counts_at + 4].copy_from_slice(&counts_len.to_le_bytes());
        statistics.close_record(at);
        let piece = Piece::Finish {
            schemas: self.schemas.concat(),
            channels: self
                .channels
                .iter()
                .flat_map(|c| c.bytes.iter().copied())
                .collect(),
            statistics,
        };
        self.send(piece)?;
        self.join()
    }
}

impl Drop for McapFile {
    fn drop(&mut self) {
        // Not closed (an error on the way): the thread ends, the file stays a part.
        let _ = self.join();
    }
}

fn too_many(what: &str) -> io::Error {
    io::Error::other(format!("more than 65 535 {what} in one run.mcap"))
}

impl Compression {
    /// The compression's name in a chunk and its index.
    fn name(self) -> &'static str {
        match self {
            Compression::Zstd => "zstd",
            Compression::Lz4 => "lz4",
            Compression::None => "",
        }
    }
}

/// A chunk index, as the summary holds it.
#[derive(Debug)]
struct ChunkIndex {
    start: u64,
    end: u64,
    offset: u64,
    length: u64,
    message_indexes: Vec<(u16, u64)>,
    message_index_length: u64,
    compressed: u64,
    uncompressed: u64,
}

/// The chunk thread: compresses and writes what the encoder hands it, in order.
struct ChunkThread {
    out: BufWriter<File>,
    compression: Compression,
    zstd: Option<zstd::bulk::Compressor<'static>>,
    /// The data section's CRC so far, and where the file is.
    crc: crc32fast::Hasher,
    offset: u64,
    chunks: Vec<ChunkIndex>,
    metadata: Vec<(u64, u64, String)>,
    compressed: Vec<u8>,
    /// Each channel's messages in the chunk at hand: (log time, offset).
    by_channel: Vec<Vec<(u64, u64)>>,
}

impl ChunkThread {
    fn new(out: BufWriter<File>, compression: Compression) -> io::Result<Self> {
        let zstd = match compression {
            Compression::Zstd => {
                // Level 1 with a 128 KiB window and a 4 096-entry hash table:
                // in `scentswarm bench mcap` 4–12 points less added time
                // than level 1's own (a 512 KiB window, 8 192 entries), and a
                // file no larger: the records repeat within a sample, so a
                // short window loses nothing.
                let mut c = zstd::bulk::Compressor::new(1)?;
                c.set_parameter(zstd::zstd_safe::CParameter::WindowLog(17))?;
                c.set_parameter(zstd::zstd_safe::CParameter::HashLog(12))?;
                Some(c)
            }
            _ => None,
        };
        Ok(Self {
            out,
            compression,
            zstd,
            crc: crc32fast::Hasher::new(),
            offset: 0,
            chunks: Vec::new(),
            metadata: Vec::new(),
            compressed: Vec::new(),
            by_channel: Vec::new(),
        })
    }

    /// Writes what arrives on `rx`, handing each chunk written back on `spent`.
    fn run(&mut self, rx: &Receiver<Piece>, spent: &SyncSender<OpenChunk>) -> io::Result<()> {
        while let Ok(piece) = rx.recv() {
            match piece {
                Piece::Raw(b) => self.data(&b)?,
                Piece::Metadata { name, record } => {
                    self.metadata.push((self.offset, record.len() as u64, name));
                    self.data(&record)?;
                }
                Piece::Chunk(c) => {
                    self.chunk(&c)?;
                    // The encoder may have enough in hand already: then it goes.
                    let _ = spent.try_send(c);
                }
                Piece::Finish {
                    schemas,
                    channels,
                    mut statistics,
                } => {
                    // The chunk count, at its place in the Statistics record.
                    let at = 9 + 8 + 2 + 4 + 4 + 4;
                    let n = len32(self.chunks.len());
                    statistics[at..at + 4].copy_from_slice(&n.to_le_bytes());
                    return self.finish(&schemas, &channels, &statistics);
                }
            }
        }
        // The encoder went away without finishing: the file stays a part.
        self.out.flush()
    }

    /// Writes bytes of the data section.
    fn data(&mut self, b: &[u8]) -> io::Result<()> {
        self.crc.update(b);
        self.offset += b.len() as u64;
        self.out.write_all(b)
    }

    /// Compresses `records` into `self.compressed` (nothing for `None`).
    fn compress(&mut self, records: &[u8]) -> io::Result<()> {
        self.compressed.clear();
        match self.compression {
            Compression::Zstd => {
                let z = self
                    .zstd
                    .as_mut()
                    .ok_or_else(|| io::Error::other("run.mcap's zstd context was not made"))?;
                self.compressed
                    .reserve(zstd::zstd_safe::compress_bound(records.len()));
                z.compress_to_buffer(records, &mut self.compressed)?;
            }
            Compression::Lz4 => {
                let mut enc = lz4::EncoderBuilder::new()
                    .level(0)
                    .block_size(lz4::BlockSize::Max4MB)
                    .block_mode(lz4::BlockMode::Independent)
                    .block_checksum(lz4::liblz4::BlockChecksum::NoBlockChecksum)
                    .build(std::mem::take(&mut self.compressed))?;
                enc.write_all(records)?;
                let (buf, result) = enc.finish();
                result?;
                self.compressed = buf;
            }
            Compression::None => {}
        }
        Ok(())
    }

    fn chunk(&mut self, c: &OpenChunk) -> io::Result<()> {
        let crc = crc32fast::hash(&c.records);
        self.compress(&c.records)?;
        let compression = self.compression.name();
        let body: &[u8] = if self.compression == Compression::None {
            &c.records
        } else {
            &self.compressed
        };
        let mut head = Vec::with_capacity(64);
        let length = 1 + 8 + 8 + 8 + 8 + 4 + 4 + compression.len() + 8 + body.len();
        head.push(op::CHUNK);
        head.u64((length - 9) as u64);
        head.u64(c.start);
        head.u64(c.end);
        head.u64(c.records.len() as u64);
        head.u32(crc);
        head.string(compression);
        head.u64(body.len() as u64);
        let (offset, compressed) = (self.offset, body.len() as u64);
        // `body` borrows self.compressed or the chunk: write through split borrows.
        self.crc.update(&head);
        self.crc.update(body);
        self.out.write_all(&head)?;
        self.out.write_all(body)?;
        self.offset += length as u64;
        // The message indexes, one record per channel in id order.
        for entries in &mut self.by_channel {
            entries.clear();
        }
        for &(ch, t, at) in &c.index {
            let k = usize::from(ch);
            if self.by_channel.len() <= k {
                self.by_channel.resize_with(k + 1, Vec::new);
            }
            self.by_channel[k].push((t, at));
        }
        let mut indexes = Vec::new();
        let mut message_indexes = Vec::new();
        for (ch, entries) in self.by_channel.iter().enumerate() {
            if entries.is_empty() {
                continue;
            }
            let ch = u16::try_from(ch).unwrap_or(u16::MAX);
            message_indexes.push((ch, offset + length as u64 + indexes.len() as u64));
            let at = indexes.open_record(op::MESSAGE_INDEX);
            indexes.u16(ch);
            indexes.u32(len32(entries.len() * 16));
            for &(t, o) in entries {
                indexes.u64(t);
                indexes.u64(o);
            }
            indexes.close_record(at);
        }
        self.data(&indexes)?;
        self.chunks.push(ChunkIndex {
            start: c.start,
            end: c.end,
            offset,
            length: length as u64,
            message_indexes,
            message_index_length: indexes.len() as u64,
            compressed,
            uncompressed: c.records.len() as u64,
        });
        Ok(())
    }

    /// DataEnd, the summary, its offsets, the footer and the closing magic.
    fn finish(&mut self, schemas: &[u8], channels: &[u8], statistics: &[u8]) -> io::Result<()> {
        let mut end = Vec::new();
        let at = end.open_record(op::DATA_END);
        end.u32(self.crc.clone().finalize());
        end.close_record(at);
        self.out.write_all(&end)?;
        let summary_start = self.offset + end.len() as u64;
        let mut s = Vec::new();
        let mut groups = Vec::new();
        let mut group = |s: &mut Vec<u8>, opcode: u8, bytes: &[u8]| {
            if !bytes.is_empty() {
                groups.push((opcode, summary_start + s.len() as u64, bytes.len() as u64));
                s.extend_from_slice(bytes);
            }
        };
        group(&mut s, op::SCHEMA, schemas);
        group(&mut s, op::CHANNEL, channels);
        group(&mut s, op::STATISTICS, statistics);
        let mut b = Vec::new();
        for c in &self.chunks {
            let at = b.open_record(op::CHUNK_INDEX);
            b.u64(c.start);
            b.u64(c.end);
            b.u64(c.offset);
            b.u64(c.length);
            b.u32(len32(c.message_indexes.len() * 10));
            for &(ch, o) in &c.message_indexes {
                b.u16(ch);
                b.u64(o);
            }
            b.u64(c.message_index_length);
            b.string(self.compression.name());
            b.u64(c.compressed);
            b.u64(c.uncompressed);
            b.close_record(at);
        }
        group(&mut s, op::CHUNK_INDEX, &b);
        b.clear();
        for (offset, length, name) in &self.metadata {
            let at = b.open_record(op::METADATA_INDEX);
            b.u64(*offset);
            b.u64(*length);
            b.string(name);
            b.close_record(at);
        }
        group(&mut s, op::METADATA_INDEX, &b);
        let offsets_start = summary_start + s.len() as u64;
        for (opcode, start, length) in groups {
            let at = s.open_record(op::SUMMARY_OFFSET);
            s.push(opcode);
            s.u64(start);
            s.u64(length);
            s.close_record(at);
        }
        // The footer's CRC covers the summary and the footer up to itself.
        s.push(op::FOOTER);
        s.u64(8 + 8 + 4);
        s.u64(summary_start);
        s.u64(offsets_start);
        let crc = crc32fast::hash(&s);
        s.u32(crc);
        s.extend_from_slice(MAGIC);
        self.out.write_all(&s)?;
        self.out.flush()
    }
}
