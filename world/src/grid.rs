//! A uniform spatial grid over the vehicles' controlled points, rebuilt each
//! sample by counting sort in O(N + cells), so nearest-neighbour search costs
//! O(N · vehicles per block of cells) instead of O(N²). The points are copied
//! in cell order, so a query reads a few contiguous runs of memory.
//!
//! From [`crate::parallel::FROM`] points on, the sort runs on the threads of the
//! current rayon pool: the cells' counts and the scatter go through atomic
//! counters, the counts' prefix sum is taken in chunks, and each cell's entries
//! are then put in index order, so the grid is the one the serial sort builds,
//! on any number of threads.

use scentswarm_common::Point;
use std::sync::atomic::{AtomicU32, Ordering::Relaxed};

/// Cells per chunk of the spread prefix sum and of the spread ordering pass.
const CELL_CHUNK: usize = 4096;

/// Grid of cells at least `min_cell` wide; every point within `cell()` of a query
/// point lies in the 3×3 cells around it.
#[derive(Debug, Default, Clone)]
pub struct SpatialGrid {
    cell: f64,
    origin: Point,
    nx: usize,
    ny: usize,
    inv_cell: f64,
    cell_of: Vec<u32>,
    coords_of: Vec<(u32, u32)>,
    starts: Vec<u32>,
    entries: Vec<u32>,
    /// The points in cell order, beside `entries`, so a query reads contiguous memory.
    sorted: Vec<Point>,
    scratch: Scratch,
}

/// The spread sort's counters, kept between samples (not part of the grid).
#[derive(Debug, Default)]
struct Scratch {
    /// Per cell: its count, then the next free slot of it.
    tally: Vec<AtomicU32>,
    /// Entries as scattered, in no order within a cell.
    scattered: Vec<AtomicU32>,
}

impl Clone for Scratch {
    fn clone(&self) -> Self {
        Self::default()
    }
}

/// Where the grid lies: what a point's cell is computed from.
#[derive(Debug, Clone, Copy)]
struct Frame {
    origin: Point,
    inv_cell: f64,
    nx: usize,
    ny: usize,
}

impl Frame {
    fn coords(&self, p: &Point) -> (usize, usize) {
        let cx = (((p.x - self.origin.x) * self.inv_cell) as usize).min(self.nx - 1);
        let cy = (((p.y - self.origin.y) * self.inv_cell) as usize).min(self.ny - 1);
        (cx, cy)
    }
}

/// The smallest and largest coordinates of `points` ((0, 0) twice for none).
fn bounds(points: &[Point]) -> (Point, Point) {
    if points.is_empty() {
        return (Point::default(), Point::default());
    }
    let (mut lo, mut hi) = (
        Point::new(f64::MAX, f64::MAX),
        Point::new(f64::MIN, f64::MIN),
    );
    for p in points {
        lo.x = lo.x.min(p.x);
        lo.y = lo.y.min(p.y);
        hi.x = hi.x.max(p.x);
        hi.y = hi.y.max(p.y);
    }
    (lo, hi)
}

impl SpatialGrid {
    /// Cell width in use.
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// Rebuilds the grid over `points` with cells at least `min_cell` wide.
    ///
    /// Cells grow when the points are spread so far that the grid would have more
    /// than about 4 cells per point, which bounds memory whatever the positions.
    pub fn build(&mut self, points: &[Point], min_cell: f64) {
        let spread = crate::parallel::worth_it(points.len());
        let (lo, hi) = if spread {
            use rayon::prelude::*;
            // Minima and maxima are exact, whatever order they are taken in.
            points
                .par_chunks(crate::parallel::CHUNK)
                .map(bounds)
                .reduce_with(|a, b| bounds(&[a.0, a.1, b.0, b.1]))
                .unwrap_or_default()
        } else {
            bounds(points)
        };
        let budget = (4 * points.len() + 64) as f64;
        let (w, h) = ((hi.x - lo.x).max(0.0), (hi.y - lo.y).max(0.0));
        let mut cell = min_cell;
        if (w / cell + 1.0) * (h / cell + 1.0) > budget {
            // Smallest cell whose grid fits the budget (solve (w/c+1)(h/c+1) = budget).
            let (a, b, c) = (budget - 1.0, -(w + h), -(w * h));
            cell = cell.max((-b + (b * b - 4.0 * a * c).sqrt()) / (2.0 * a));
        }
        self.cell = cell;
        self.inv_cell = 1.0 / cell;
        self.origin = lo;
        self.nx = (w / cell) as usize + 1;
        self.ny = (h / cell) as usize + 1;
        if spread {
            self.sort_spread(points);
        } else {
            self.sort(points);
        }
    }

    fn frame(&self) -> Frame {
        Frame {
            origin: self.origin,
            inv_cell: self.inv_cell,
            nx: self.nx,
            ny: self.ny,
        }
    }

    /// The counting sort of `points` into the cells, on this thread.
    fn sort(&mut self, points: &[Point]) {
        let cells = self.nx * self.ny;
        let frame = self.frame();
        self.starts.clear();
        self.starts.resize(cells + 1, 0);
        self.cell_of.clear();
        self.coords_of.clear();
        for p in points {
            let (cx, cy) = frame.coords(p);
            let c = cy * self.nx + cx;
            self.cell_of.push(c as u32);
            self.coords_of.push((cx as u32, cy as u32));
            self.starts[c + 1] += 1;
        }
        for c in 0..cells {
            self.starts[c + 1] += self.starts[c];
        }
        self.entries.clear();
        self.entries.resize(points.len(), 0);
        self.sorted.clear();
        self.sorted.resize(points.len(), Point::default());
        let mut fill: Vec<u32> = self.starts[..cells].to_vec();
        for (i, &c) in self.cell_of.iter().enumerate() {
            let slot = &mut fill[c as usize];
            self.entries[*slot as usize] = i as u32;
            self.sorted[*slot as usize] = points[i];
            *slot += 1;
        }
    }

    /// [`SpatialGrid::sort`] on the pool's threads, giving the same grid.
    fn sort_spread(&mut self, points: &[Point]) {
        use rayon::prelude::*;
        let (n, cells, frame) = (points.len(), self.nx * self.ny, self.frame());
        let min = crate::parallel::CHUNK;
        let Scratch { tally, scattered } = &mut self.scratch;
        tally.clear();
        tally.resize_with(cells, || AtomicU32::new(0));
        self.cell_of.resize(n, 0);
        self.coords_of.resize(n, (0, 0));
        // Each point's cell, counted as it is found (counts do not depend on
        // the order they are taken in).
        self.cell_of
            .par_iter_mut()
            .zip(self.coords_of.par_iter_mut())
            .zip(points.par_iter())
            .with_min_len(min)
            .for_each(|((c, xy), p)| {
                let (cx, cy) = frame.coords(p);
                *xy = (cx as u32, cy as u32);
                *c = (cy * frame.nx + cx) as u32;
                tally[*c as usize].fetch_add(1, Relaxed);
            });
        // starts[c + 1] = the counts of cells 0..=c, in chunks of cells: each
        // chunk's sum, their prefix, then each chunk's own prefix from it.
        self.starts.clear();
        self.starts.resize(cells + 1, 0);
        let sums: Vec<u32> = tally
            .par_chunks(CELL_CHUNK)
            .map(|t| t.iter().map(|c| c.load(Relaxed)).sum())
            .collect();
        let offsets: Vec<u32> = sums
            .iter()
            .scan(0, |acc, s| {
                let o = *acc;
                *acc += s;
                Some(o)
            })
            .collect();
        self.starts[1..]
            .par_chunks_mut(CELL_CHUNK)
            .zip(tally.par_chunks(CELL_CHUNK))
            .zip(offsets.par_iter())
            .for_each(|((starts, tally), &offset)| {
                let mut acc = offset;
                for (s, t) in starts.iter_mut().zip(tally) {
                    // From here on, the cell's next free slot.
                    let count = t.swap(acc, Relaxed);
                    acc += count;
                    *s = acc;
                }
            });
        scattered.clear();
        scattered.resize_with(n, || AtomicU32::new(0));
        self.cell_of
            .par_iter()
            .enumerate()
            .with_min_len(min)
            .for_each(|(i, &c)| {
                let slot = tally[c as usize].fetch_add(1, Relaxed);
                scattered[slot as usize].store(i as u32, Relaxed);
            });
        self.entries.resize(n, 0);
        self.sorted.resize(n, Point::default());
        // Each chunk of cells owns one run of entries: within each of its
        // cells, the entries go in index order, as the serial sort leaves them.
        let mut runs = Vec::with_capacity(cells / CELL_CHUNK + 1);
        let (mut entries, mut sorted) = (&mut self.entries[..], &mut self.sorted[..]);
        for c0 in (0..cells).step_by(CELL_CHUNK) {
            let c1 = (c0 + CELL_CHUNK).min(cells);
            let len = (self.starts[c1] - self.starts[c0]) as usize;
            let (e, rest_e) = entries.split_at_mut(len);
            let (p, rest_p) = sorted.split_at_mut(len);
            (entries, sorted) = (rest_e, rest_p);
            runs.push((c0..c1, e, p));
        }
        let starts = &self.starts;
        runs.into_par_iter().for_each(|(cells, e, p)| {
            let base = starts[cells.start] as usize;
            for c in cells {
                let r = starts[c] as usize - base..starts[c + 1] as usize - base;
                for (k, slot) in r.clone().zip(&scattered[r.start + base..r.end + base]) {
                    e[k] = slot.load(Relaxed);
                }
                e[r.clone()].sort_unstable();
                for k in r {
                    p[k] = points[e[k] as usize];
                }
            }
        });
    }

    /// Entries and points in cell order (index k of a run from [`SpatialGrid::near_runs`]).
    pub fn sorted(&self) -> (&[u32], &[Point]) {
        (&self.entries, &self.sorted)
    }

    /// The contiguous runs (ranges into [`SpatialGrid::sorted`]) of the 3×3 cells around
    /// point i: every point within `cell()` of it, itself included.
    pub fn near_runs(&self, i: usize) -> [std::ops::Range<usize>; 3] {
        let (cx, cy) = self.coords_of[i];
        let (cx, cy) = (cx as usize, cy as usize);
        let (x0, x1) = (cx.saturating_sub(1), (cx + 1).min(self.nx - 1));
        std::array::from_fn(|k| {
            let y = (cy + k).wrapping_sub(1);
            if y >= self.ny {
                return 0..0;
            }
            let row = y * self.nx;
            self.starts[row + x0] as usize..self.starts[row + x1 + 1] as usize
        })
    }

    /// Calls `visit(j, P_j)` for every point j ≠ i in the ring of cells at Chebyshev
    /// distance 2 around point i; with [`SpatialGrid::near_runs`] this visits
    /// every point within `2·cell()` of `p`.
    pub fn for_each_in_outer_ring(&self, i: usize, mut visit: impl FnMut(usize, Point)) {
        let (cx, cy) = self.coords_of[i];
        let (cx, cy) = (cx as usize, cy as usize);
        let (x0, x1) = (cx.saturating_sub(2), cx + 2);
        for y in cy.saturating_sub(2)..=(cy + 2).min(self.ny - 1) {
            if y + 2 == cy || y == cy + 2 {
                self.visit_run(y, x0, x1, i, &mut visit);
            } else {
                if cx >= 2 {
                    self.visit_run(y, cx - 2, cx - 2, i, &mut visit);
                }
                self.visit_run(y, cx + 2, cx + 2, i, &mut visit);
            }
        }
    }

    /// Visits the cells x0..=x1 (clipped to the grid) of row y: one contiguous run.
    fn visit_run(
        &self,
        y: usize,
        x0: usize,
        x1: usize,
        i: usize,
        visit: &mut impl FnMut(usize, Point),
    ) {
        let x1 = x1.min(self.nx - 1);
        if x0 > x1 {
            return;
        }
        let row = y * self.nx;
        let (a, b) = (
            self.starts[row + x0] as usize,
            self.starts[row + x1 + 1] as usize,
        );
        for (&j, &q) in self.entries[a..b].iter().zip(&self.sorted[a..b]) {
            if j as usize != i {
                visit(j as usize, q);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Every point j ≠ i in the 3×3 cells around point i, through `near_runs`.
    fn for_each_near(grid: &SpatialGrid, i: usize, mut visit: impl FnMut(usize, Point)) {
        let (entries, sorted) = grid.sorted();
        for run in grid.near_runs(i) {
            for k in run {
                if entries[k] as usize != i {
                    visit(entries[k] as usize, sorted[k]);
                }
            }
        }
    }

    /// A grid's cell starts, entries, points in cell order and cells of the points.
    type Built = (Vec<u32>, Vec<u32>, Vec<Point>, Vec<(u32, u32)>);

    /// The grid built on `threads` threads: its cells, entries and points.
    fn built(points: &[Point], threads: usize) -> Built {
        crate::parallel::with_threads(threads, || {
            let mut g = SpatialGrid::default();
            // Twice, so the second build reuses the first's memory.
            g.build(&points[..points.len() / 2], 5.0);
            g.build(points, 5.0);
            (g.starts, g.entries, g.sorted, g.coords_of)
        })
        .expect("pool")
    }

    #[test]
    fn a_grid_sorted_on_threads_is_the_serial_one() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        // Clusters, so that many cells hold several points, and a far point,
        // so that the cells grow to the budget.
        let n = crate::parallel::FROM + 3 * crate::parallel::CHUNK + 17;
        let mut points: Vec<Point> = (0..n)
            .map(|k| {
                let (cx, cy) = ((k % 13) as f64 * 40.0, (k % 7) as f64 * 40.0);
                Point::new(
                    cx + rng.random::<f64>() * 12.0,
                    cy + rng.random::<f64>() * 12.0,
                )
            })
            .collect();
        points[n / 3] = Point::new(1e5, -3e4);
        let one = built(&points, 1);
        assert!(
            one.0.len() > crate::grid::CELL_CHUNK,
            "more than one chunk of cells"
        );
        for threads in [2, 3] {
            assert!(
                built(&points, threads) == one,
                "{threads} threads built another grid"
            );
        }
    }

    proptest! {
        #[test]
        fn finds_every_point_within_one_cell(
            pts in proptest::collection::vec((-200.0..200.0f64, -200.0..200.0f64), 1..300),
            far in any::<bool>(),
        ) {
            let mut points: Vec<Point> = pts.iter().map(|&(x, y)| Point::new(x, y)).collect();
            if far {
                points.push(Point::new(1e9, -1e9));
            }
            let mut grid = SpatialGrid::default();
            grid.build(&points, 10.0);
            for i in 0..points.len() {
                let mut seen = vec![0u8; points.len()];
                for_each_near(&grid, i, |j, q| {
                    assert_eq!(q, points[j]);
                    seen[j] += 1;
                });
                for j in 0..points.len() {
                    if j != i && points[i].distance(points[j]) <= grid.cell() {
                        prop_assert!(seen[j] == 1, "{i} missed {j}");
                    }
                }
                grid.for_each_in_outer_ring(i, |j, q| {
                    assert_eq!(q, points[j]);
                    seen[j] += 1;
                });
                for j in 0..points.len() {
                    prop_assert!(seen[j] <= 1, "{i} saw {j} twice");
                    if j != i && points[i].distance(points[j]) <= 2.0 * grid.cell() {
                        prop_assert!(seen[j] == 1, "{i} missed {j} in the outer ring");
                    }
                }
            }
        }
    }
}
