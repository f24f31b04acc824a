//! `trajectory.csv`: one [`TrajectoryRow`] per vehicle per sample, its one
//! writer ([`TrajectoryCsv`]) and its one reader ([`TrajectoryReader`], by
//! column name). Numbers are written in Rust's shortest round-trip form, so a
//! row read back holds the very bits the world held.

use crate::decimal::{push_f64, push_u32};
use crate::sample::SampleRef;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};

/// The header of trajectory.csv: [`TrajectoryRow`]'s fields, in order.
pub const TRAJECTORY_HEADER: &str =
    "t,id,x_c,y_c,theta,x_p,y_p,u1,u2,phi,range,alpha,sense_lost,cmd_lost";

/// The number of columns of trajectory.csv.
pub const TRAJECTORY_COLUMNS: usize = 14;

/// One vehicle at one sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryRow {
    /// Sample time kT, s.
    pub t: f64,
    /// Vehicle id.
    pub id: u32,
    /// Centre C, m.
    pub x_c: f64,
    /// Centre C, m.
    pub y_c: f64,
    /// Heading, rad.
    pub theta: f64,
    /// Controlled point P, m.
    pub x_p: f64,
    /// Controlled point P, m.
    pub y_p: f64,
    /// Left wheel speed held over the coming interval, m/s.
    pub u1: f64,
    /// Right wheel speed held over the coming interval, m/s.
    pub u2: f64,
    /// Measured goal bearing, rad (with the noise).
    pub phi: f64,
    /// Measured range to the neighbour, m; empty when none was in range.
    pub range: Option<f64>,
    /// Measured bearing of the neighbour, rad; empty when none was in range.
    pub alpha: Option<f64>,
    /// This sample's Sense was lost (0 or 1).
    #[serde(with = "flag")]
    pub sense_lost: bool,
    /// This sample's Cmd was lost (0 or 1).
    #[serde(with = "flag")]
    pub cmd_lost: bool,
}

/// A 0/1 column (any non-zero number reads as 1).
mod flag {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &bool, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u8(u8::from(*v))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<bool, D::Error> {
        Ok(f64::deserialize(d)? != 0.0)
    }
}

impl TrajectoryRow {
    /// Vehicle `i`'s row in sample `s`.
    pub fn of(s: &SampleRef<'_>, i: usize) -> Self {
        let (pose, p, u, m, lost) = (
            s.poses[i],
            s.points[i],
            s.held[i],
            s.measurements[i],
            s.losses[i],
        );
        Self {
            t: s.t,
            id: s.ids[i].0,
            x_c: pose.x_c,
            y_c: pose.y_c,
            theta: pose.theta,
            x_p: p.x,
            y_p: p.y,
            u1: u.left,
            u2: u.right,
            phi: m.goal_bearing,
            range: m.contact.map(|c| c.range_m),
            alpha: m.contact.map(|c| c.bearing),
            sense_lost: lost.sample,
            cmd_lost: lost.command,
        }
    }

    /// Appends the row as one line of trajectory.csv: every number as
    /// `Display` writes it (`decimal.rs` makes the same text faster).
    pub fn push_to(&self, out: &mut Vec<u8>) {
        let r = self;
        push_f64(out, r.t);
        out.push(b',');
        push_u32(out, r.id);
        for v in [r.x_c, r.y_c, r.theta, r.x_p, r.y_p, r.u1, r.u2, r.phi] {
            out.push(b',');
            push_f64(out, v);
        }
        out.push(b',');
        if let (Some(range), Some(alpha)) = (r.range, r.alpha) {
            push_f64(out, range);
            out.push(b',');
            push_f64(out, alpha);
        } else {
            out.push(b',');
        }
        out.extend_from_slice(match (r.sense_lost, r.cmd_lost) {
            (false, false) => b",0,0\n",
            (true, false) => b",1,0\n",
            (false, true) => b",0,1\n",
            (true, true) => b",1,1\n",
        });
    }
}

/// From this many vehicles on, a sample's rows are formatted on the current
/// rayon pool's threads (`sim --threads`), a piece of rows each, and written
/// in order: the same bytes for any number of threads.
const SPREAD_FROM_ROWS: usize = 4096;
/// Rows per piece.
const ROWS_PER_PIECE: usize = 1024;

/// Writes trajectory.csv rows: one per vehicle per sample.
#[derive(Debug)]
pub struct TrajectoryCsv<W: Write> {
    out: W,
    /// The sample's rows as text, a piece of rows each (reused).
    pieces: Vec<Vec<u8>>,
}

impl<W: Write> TrajectoryCsv<W> {
    /// Writes the header and returns the writer.
    pub fn new(mut out: W) -> io::Result<Self> {
        writeln!(out, "{TRAJECTORY_HEADER}")?;
        Ok(Self::continuing(out))
    }

    /// Appends to a trajectory that already has its header.
    pub fn continuing(out: W) -> Self {
        Self {
            out,
            pieces: Vec::new(),
        }
    }

    /// Writes every vehicle's row of one sample.
    pub fn sample(&mut self, s: &SampleRef<'_>) -> io::Result<()> {
        let n = s.len();
        let spread = n >= SPREAD_FROM_ROWS && rayon::current_num_threads() > 1;
        let per_piece = if spread { ROWS_PER_PIECE } else { n.max(1) };
        let count = n.div_ceil(per_piece);
        self.pieces
            .resize_with(count.max(self.pieces.len()), Vec::new);
        let format = |(k, buf): (usize, &mut Vec<u8>)| {
            buf.clear();
            for i in k * per_piece..((k + 1) * per_piece).min(n) {
                TrajectoryRow::of(s, i).push_to(buf);
            }
        };
        let pieces = &mut self.pieces[..count];
        if spread {
            pieces.par_iter_mut().enumerate().for_each(format);
        } else {
            pieces.iter_mut().enumerate().for_each(format);
        }
        for piece in pieces.iter() {
            self.out.write_all(piece)?;
        }
        Ok(())
    }

    /// Flushes what is buffered.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }

    /// The underlying writer.
    pub fn get_ref(&self) -> &W {
        &self.out
    }

    /// Flushes and returns the underlying writer.
    pub fn into_inner(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

/// Why trajectory.csv could not be read: the file, the row (its line, the
/// header being row 1) where known, and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{}: {message}", path.display(), row.map_or(String::new(), |r| format!(" row {r}")))]
pub struct TrajectoryError {
    /// The file.
    pub path: PathBuf,
    /// The row, counting the header as row 1.
    pub row: Option<u64>,
    /// What is wrong.
    pub message: String,
}

/// What the next line of trajectory.csv holds.
#[derive(Debug, Clone, PartialEq)]
pub enum Line {
    /// A whole row.
    Row(TrajectoryRow),
    /// A row with too few or too many fields (an interrupted run's last line
    /// may be cut short): `fields` is how many it has.
    Short {
        /// The fields it has.
        fields: usize,
    },
}

/// Reads trajectory.csv row by row, by column name, in bounded memory.
pub struct TrajectoryReader {
    path: PathBuf,
    reader: csv::Reader<io::Take<File>>,
    headers: csv::StringRecord,
    record: csv::StringRecord,
    row: u64,
}

impl std::fmt::Debug for TrajectoryReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TrajectoryReader")
            .field("path", &self.path)
            .field("row", &self.row)
            .finish_non_exhaustive()
    }
}

impl TrajectoryReader {
    /// Opens `path`, reading at most its first `len` bytes (`u64::MAX`: all),
    /// and checks its header.
    pub fn open(path: &Path, len: u64) -> Result<Self, TrajectoryError> {
        let err = |row, message: String| TrajectoryError {
            path: path.to_path_buf(),
            row,
            message,
        };
        let file = File::open(path).map_err(|e| err(None, format!("cannot read it: {e}")))?;
        let mut reader = csv::ReaderBuilder::new()
            .flexible(true)
            .from_reader(file.take(len));
        let headers = reader
            .headers()
            .map_err(|e| err(Some(1), e.to_string()))?
            .clone();
        if headers.iter().collect::<Vec<_>>().join(",") != TRAJECTORY_HEADER {
            return Err(err(
                None,
                format!("the header is not trajectory.csv's ({TRAJECTORY_HEADER})"),
            ));
        }
        Ok(Self {
            path: path.to_path_buf(),
            reader,
            headers,
            record: csv::StringRecord::new(),
            row: 1,
        })
    }

    /// The row last read (the header is row 1).
    pub fn row(&self) -> u64 {
        self.row
    }

    /// The next line; `None` at the end (or where the file cannot be read on).
    pub fn next_line(&mut self) -> Option<Result<Line, TrajectoryError>> {
        match self.reader.read_record(&mut self.record) {
            Ok(true) => {}
            Ok(false) | Err(_) => return None,
        }
        self.row += 1;
        if self.record.len() != TRAJECTORY_COLUMNS {
            return Some(Ok(Line::Short {
                fields: self.record.len(),
            }));
        }
        Some(
            self.record
                .deserialize::<TrajectoryRow>(Some(&self.headers))
                .map(Line::Row)
                .map_err(|e| TrajectoryError {
                    path: self.path.clone(),
                    row: Some(self.row),
                    message: field_error(&e, &self.headers),
                }),
        )
    }
}

/// A deserialising error as "column NAME: what".
fn field_error(e: &csv::Error, headers: &csv::StringRecord) -> String {
    match e.kind() {
        csv::ErrorKind::Deserialize { err, .. } => {
            let column = err
                .field()
                .and_then(|i| headers.get(i as usize))
                .unwrap_or("?");
            format!("column {column}: {}", err.kind())
        }
        _ => e.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row() -> TrajectoryRow {
        TrajectoryRow {
            t: 3.0,
            id: 7,
            x_c: -20.5,
            y_c: 0.1 + 0.2,
            theta: 1e-17,
            x_p: 1e16,
            y_p: -0.0,
            u1: 0.45,
            u2: -0.45,
            phi: 6.0,
            range: Some(2.5),
            alpha: Some(0.0),
            sense_lost: true,
            cmd_lost: false,
        }
    }

    #[test]
    fn the_header_is_the_rows_fields_in_order() {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.serialize(row()).expect("serialises");
        let text = String::from_utf8(w.into_inner().expect("bytes")).expect("utf-8");
        assert_eq!(text.lines().next(), Some(TRAJECTORY_HEADER));
        assert_eq!(TRAJECTORY_HEADER.split(',').count(), TRAJECTORY_COLUMNS);
    }

    #[test]
    fn a_row_written_reads_back_bit_for_bit_with_and_without_a_contact() {
        let dir = tempfile::tempdir().expect("tmp");
        let path = dir.path().join("trajectory.csv");
        let alone = TrajectoryRow {
            range: None,
            alpha: None,
            ..row()
        };
        let mut out = Vec::new();
        writeln!(out, "{TRAJECTORY_HEADER}").expect("header");
        row().push_to(&mut out);
        alone.push_to(&mut out);
        std::fs::write(&path, &out).expect("write");
        let mut r = TrajectoryReader::open(&path, u64::MAX).expect("opens");
        for want in [row(), alone] {
            let Some(Ok(Line::Row(got))) = r.next_line() else {
                panic!("a row")
            };
            assert_eq!(format!("{got:?}"), format!("{want:?}"));
            assert_eq!(got.y_p.to_bits(), want.y_p.to_bits());
        }
        assert!(r.next_line().is_none());
    }

    #[test]
    fn a_bad_number_names_its_row_and_column() {
        let dir = tempfile::tempdir().expect("tmp");
        let path = dir.path().join("trajectory.csv");
        let text = format!("{TRAJECTORY_HEADER}\n0,1,x,0,0,0,0,0,0,0,,,0,0\n0,1,0\n");
        std::fs::write(&path, text).expect("write");
        let mut r = TrajectoryReader::open(&path, u64::MAX).expect("opens");
        let e = r.next_line().expect("a line").expect_err("x is no number");
        assert_eq!(e.row, Some(2));
        assert!(e.to_string().contains("row 2: column x_c"), "{e}");
        assert_eq!(r.next_line(), Some(Ok(Line::Short { fields: 3 })));
    }

    /// The row as `write!` with `Display` writes it: the text trajectory.csv
    /// has always held, which [`TrajectoryRow::push_to`] must keep.
    fn displayed(r: &TrajectoryRow) -> String {
        let contact = match (r.range, r.alpha) {
            (Some(range), Some(alpha)) => format!("{range},{alpha},"),
            _ => ",,".to_string(),
        };
        format!(
            "{},{},{},{},{},{},{},{},{},{},{contact}{},{}\n",
            r.t,
            r.id,
            r.x_c,
            r.y_c,
            r.theta,
            r.x_p,
            r.y_p,
            r.u1,
            r.u2,
            r.phi,
            u8::from(r.sense_lost),
            u8::from(r.cmd_lost)
        )
    }

    fn any_row() -> impl proptest::strategy::Strategy<Value = TrajectoryRow> {
        use proptest::prelude::*;
        let f = || prop_oneof![any::<f64>(), -1e3f64..1e3, Just(0.0), Just(-0.0)];
        (
            (f(), any::<u32>(), f(), f(), f(), f(), f()),
            (
                f(),
                f(),
                f(),
                proptest::option::of((f(), f())),
                any::<(bool, bool)>(),
            ),
        )
            .prop_map(
                |((t, id, x_c, y_c, theta, x_p, y_p), (u1, u2, phi, c, l))| TrajectoryRow {
                    t,
                    id,
                    x_c,
                    y_c,
                    theta,
                    x_p,
                    y_p,
                    u1,
                    u2,
                    phi,
                    range: c.map(|c| c.0),
                    alpha: c.map(|c| c.1),
                    sense_lost: l.0,
                    cmd_lost: l.1,
                },
            )
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(5_000))]

        #[test]
        fn a_row_is_the_text_display_writes(r in any_row()) {
            let mut out = Vec::new();
            r.push_to(&mut out);
            proptest::prop_assert_eq!(String::from_utf8(out).expect("ASCII"), displayed(&r));
        }
    }

    /// A sample of `n` vehicles with varied numbers, every other one without contact.
    fn sample_rows(n: usize) -> Vec<u8> {
        use crate::sample::{LinkLoss, NO_NEIGHBOUR};
        use scentswarm_model::scenario::VehicleId;
        use scentswarm_model::sensing::{Measurement, NeighbourContact};
        use scentswarm_model::{Point, Pose, WheelSpeeds};
        let x = |i: usize| (i as f64 * 0.37).sin() * 10f64.powi((i % 9) as i32 - 4);
        let ids: Vec<_> = (0..n).map(|i| VehicleId(i as u32)).collect();
        let poses: Vec<_> = (0..n)
            .map(|i| Pose {
                x_c: x(i),
                y_c: x(i + 1),
                theta: x(i + 2),
            })
            .collect();
        let points: Vec<_> = (0..n).map(|i| Point::new(x(i + 3), x(i + 4))).collect();
        let held: Vec<_> = (0..n)
            .map(|i| WheelSpeeds {
                left: x(i + 5),
                right: x(i + 6),
            })
            .collect();
        let measurements: Vec<_> = (0..n)
            .map(|i| Measurement {
                goal_bearing: x(i + 7),
                contact: (i % 2 == 0).then(|| NeighbourContact {
                    range_m: x(i + 8).abs(),
                    bearing: x(i + 9),
                }),
            })
            .collect();
        let losses: Vec<_> = (0..n)
            .map(|i| LinkLoss {
                sample: i % 3 == 0,
                command: i % 5 == 0,
            })
            .collect();
        let s = SampleRef {
            tick: 7,
            t: 7.0,
            ids: &ids,
            poses: &poses,
            points: &points,
            held: &held,
            measurements: &measurements,
            neighbours: &vec![NO_NEIGHBOUR; n],
            losses: &losses,
        };
        let mut csv = TrajectoryCsv::continuing(Vec::new());
        csv.sample(&s).expect("rows");
        csv.sample(&s).expect("rows again, into the pieces kept");
        csv.into_inner().expect("bytes")
    }

    #[test]
    fn a_sample_s_rows_are_the_same_bytes_on_any_number_of_threads() {
        let n = 3 * ROWS_PER_PIECE + SPREAD_FROM_ROWS + 17;
        let on = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("a pool")
                .install(|| sample_rows(n))
        };
        let one = on(1);
        assert_eq!(one.iter().filter(|&&c| c == b'\n').count(), 2 * n);
        let mut serial = String::new();
        for line in String::from_utf8(one.clone())
            .expect("ASCII")
            .lines()
            .take(n)
        {
            serial.push_str(line);
            serial.push('\n');
        }
        for threads in [2, 3, 4] {
            assert!(on(threads) == one, "{threads} threads wrote other bytes");
        }
        // Below the spreading size, one piece: the same rows as the first n.
        let small = on(2);
        assert!(small.starts_with(serial.as_bytes()));
        assert_eq!(
            sample_rows(5).len(),
            2 * String::from_utf8(sample_rows(5))
                .expect("ASCII")
                .lines()
                .take(5)
                .map(|l| l.len() + 1)
                .sum::<usize>()
        );
    }
}
