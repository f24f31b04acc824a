//! A uniform spatial grid over the vehicles' controlled points, rebuilt each
//! sample by counting sort in O(N + cells), so nearest-neighbour search costs
//! O(N · vehicles per block of cells) instead of O(N²). The points are copied
//! in cell order, so a query reads a few contiguous runs of memory.
//!
//! From [`crate::parallel::SPREAD_FROM_VEHICLES`] points on, the sort runs on the threads of the
//! current rayon pool: each thread counts and scatters its own contiguous part
//! of the points into slots of its own, the counts' prefix sum is taken in
//! chunks of cells, and the grid is the one the serial sort builds, on any
//! number of threads.

use scentswarm_model::Point;
use std::sync::atomic::{AtomicU32, Ordering::Relaxed};

/// Cells per chunk of the spread prefix sum.
const CELL_CHUNK: usize = 4096;

/// Most parts the spread sort cuts the points into: each keeps a count per
/// cell (up to 4 per point), so this bounds the sort's memory on many cores.
const MAX_PARTS: usize = 8;

/// Grid of cells at least `min_cell` wide; every point within `cell()` of a query
/// point lies in the 3×3 cells around it.
#[derive(Debug, Default, Clone)]
pub(crate) struct SpatialGrid {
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
    /// Per part of the points, per cell: the part's count, then its next free slot there.
    counts: Vec<Vec<u32>>,
    /// Per part, per chunk of cells: the part's points in the chunk's cells.
    sums: Vec<Vec<u32>>,
    /// Entries as each part scatters them, already in their final places.
    scattered: Vec<AtomicU32>,
}

impl Clone for Scratch {
    fn clone(&self) -> Self {
        Self::default()
    }
}

/// Where the grid lies: what a point's cell is computed from.
#[derive(Debug, Clone, Copy)]
struct SwarmFrame {
    origin: Point,
    inv_cell: f64,
    nx: usize,
    ny: usize,
}

impl SwarmFrame {
    fn coords(&self, p: &Point) -> (usize, usize) {
        let cx = (((p.x - self.origin.x) * self.inv_cell) as usize).min(self.nx - 1);
        let cy = (((p.y - self.origin.y) * self.inv_cell) as usize).min(self.ny - 1);
        (cx, cy)
    }
}

/// The bounds of no point at all: what [`widen`] starts from.
pub(crate) const NO_BOUNDS: (Point, Point) = (
    Point::new(f64::MAX, f64::MAX),
    Point::new(f64::MIN, f64::MIN),
);

/// The smallest and largest coordinates of `points` ((0, 0) twice for none).
fn bounds(points: &[Point]) -> (Point, Point) {
    if points.is_empty() {
        return (Point::default(), Point::default());
    }
    let (mut lo, mut hi) = NO_BOUNDS;
    for p in points {
        lo.x = lo.x.min(p.x);
        lo.y = lo.y.min(p.y);
        hi.x = hi.x.max(p.x);
        hi.y = hi.y.max(p.y);
    }
    (lo, hi)
}

/// The smallest and largest coordinates of two such pairs together.
pub(crate) fn widen(a: (Point, Point), b: (Point, Point)) -> (Point, Point) {
    (
        Point::new(a.0.x.min(b.0.x), a.0.y.min(b.0.y)),
        Point::new(a.1.x.max(b.1.x), a.1.y.max(b.1.y)),
    )
}

impl SpatialGrid {
    /// Cell width in use.
    pub(crate) fn cell(&self) -> f64 {
        self.cell
    }

    /// Rebuilds the grid over `points` with cells at least `min_cell` wide.
    ///
    /// Cells grow when the points are spread so far that the grid would have more
    /// than about 4 cells per point, which bounds memory whatever the positions.
    ///
    /// `known`, if given, is the points' smallest and largest coordinates
    /// (as [`widen`] takes them), so they need not be found again.
    pub(crate) fn build(&mut self, points: &[Point], known: Option<(Point, Point)>, min_cell: f64) {
        let spread = crate::parallel::worth_it(points.len());
        let (lo, hi) = if let Some(b) = known.filter(|_| !points.is_empty()) {
            debug_assert!(b == bounds(points), "the bounds handed in are the points'");
            b
        } else if spread {
            use rayon::prelude::*;
            // Minima and maxima are exact, whatever order they are taken in.
            points
                .par_chunks(crate::parallel::PIECE_VEHICLES)
                .map(bounds)
                .reduce_with(widen)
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

    fn frame(&self) -> SwarmFrame {
        SwarmFrame {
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
    ///
    /// The points are cut into one contiguous part per thread. Each part counts
    /// its own cells; the prefix over cells, and within a cell over the parts,
    /// gives every part its own slots in every cell, so each scatters alone and
    /// in index order: the entries come out as the serial sort leaves them,
    /// whatever the number of parts, with no counter shared between threads.
    fn sort_spread(&mut self, points: &[Point]) {
        use rayon::prelude::*;
        let (n, cells, frame) = (points.len(), self.nx * self.ny, self.frame());
        let parts = rayon::current_num_threads()
            .min(MAX_PARTS)
            .clamp(1, n.div_ceil(crate::parallel::PIECE_VEHICLES).max(1));
        let per = n.div_ceil(parts).max(1);
        // As many parts as chunks of `per` points (fewer when n is small).
        let parts = n.div_ceil(per);
        let Scratch {
            counts,
            sums,
            scattered,
        } = &mut self.scratch;
        counts.resize_with(parts, Vec::new);
        counts.truncate(parts);
        sums.resize_with(parts, Vec::new);
        sums.truncate(parts);
        self.cell_of.resize(n, 0);
        self.coords_of.resize(n, (0, 0));
        // Each part's cells and their counts.
        self.cell_of
            .par_chunks_mut(per)
            .zip(self.coords_of.par_chunks_mut(per))
            .zip(points.par_chunks(per))
            .zip(counts.par_iter_mut().zip(sums.par_iter_mut()))
            .for_each(|(((cell_of, coords_of), points), (count, sum))| {
                count.clear();
                count.resize(cells, 0);
                sum.clear();
                sum.resize(cells.div_ceil(CELL_CHUNK), 0);
                for ((c, xy), p) in cell_of.iter_mut().zip(coords_of.iter_mut()).zip(points) {
                    let (cx, cy) = frame.coords(p);
                    *xy = (cx as u32, cy as u32);
                    *c = (cy * frame.nx + cx) as u32;
                    count[*c as usize] += 1;
                    sum[*c as usize / CELL_CHUNK] += 1;
                }
            });
        // starts[c + 1] = the counts of cells 0..=c, in chunks of cells: each
        // chunk's sum (counted above), their prefix, then each chunk's own
        // prefix from it, which also turns every part's count into the part's
        // first slot in the cell.
        let mut offset = 0;
        let mut chunks: Vec<(u32, Vec<&mut [u32]>)> = (0..cells.div_ceil(CELL_CHUNK))
            .map(|k| {
                let o = offset;
                offset += sums.iter().map(|s| s[k]).sum::<u32>();
                (o, Vec::with_capacity(parts))
            })
            .collect();
        for count in counts.iter_mut() {
            for (k, c) in count.chunks_mut(CELL_CHUNK).enumerate() {
                chunks[k].1.push(c);
            }
        }
        self.starts.clear();
        self.starts.resize(cells + 1, 0);
        self.starts[1..]
            .par_chunks_mut(CELL_CHUNK)
            .zip(chunks.into_par_iter())
            .for_each(|(starts, (offset, mut counts))| {
                let mut acc = offset;
                for (c, s) in starts.iter_mut().enumerate() {
                    for count in &mut counts {
                        // From here on, the part's next free slot in the cell.
                        let k = count[c];
                        count[c] = acc;
                        acc += k;
                    }
                    *s = acc;
                }
            });
        scattered.clear();
        scattered.resize_with(n, || AtomicU32::new(0));
        self.cell_of
            .par_chunks(per)
            .zip(counts.par_iter_mut())
            .enumerate()
            .for_each(|(part, (cell_of, next))| {
                for (i, &c) in (part * per..).zip(cell_of) {
                    let slot = &mut next[c as usize];
                    scattered[*slot as usize].store(i as u32, Relaxed);
                    *slot += 1;
                }
            });
        self.entries.resize(n, 0);
        self.sorted.resize(n, Point::default());
        self.entries
            .par_iter_mut()
            .zip(self.sorted.par_iter_mut())
            .zip(scattered.par_iter())
            .with_min_len(crate::parallel::PIECE_VEHICLES)
            .with_max_len(crate::parallel::PIECE_VEHICLES)
            .for_each(|((e, p), s)| {
                *e = s.load(Relaxed);
                *p = points[*e as usize];
            });
    }

    /// Entries and points in cell order (index k of a run from [`SpatialGrid::near_runs`]).
    pub(crate) fn sorted(&self) -> (&[u32], &[Point]) {
        (&self.entries, &self.sorted)
    }

    /// The contiguous runs (ranges into [`SpatialGrid::sorted`]) of the 3×3 cells around
    /// point i: every point within `cell()` of it, itself included.
    #[inline(always)]
    pub(crate) fn near_runs(&self, i: usize) -> [std::ops::Range<usize>; 3] {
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
    #[inline(always)]
    pub(crate) fn for_each_in_outer_ring(&self, i: usize, mut visit: impl FnMut(usize, Point)) {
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
            // Twice, so the second build reuses the first's memory (spread
            // too, from fewer points in other cells).
            g.build(
                &points[points.len() - crate::parallel::SPREAD_FROM_VEHICLES..],
                None,
                5.0,
            );
            g.build(points, None, 5.0);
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
        let n = crate::parallel::SPREAD_FROM_VEHICLES + 3 * crate::parallel::PIECE_VEHICLES + 17;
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
        for threads in [2, 3, 4] {
            assert!(
                built(&points, threads) == one,
                "{threads} threads built another grid"
            );
        }
        // Bounds handed in (as the world's advance takes them) change nothing.
        let known = points.iter().fold(NO_BOUNDS, |b, &p| widen(b, (p, p)));
        let mut g = SpatialGrid::default();
        g.build(&points, Some(known), 5.0);
        assert!((g.starts, g.entries, g.sorted, g.coords_of) == one);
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
            grid.build(&points, None, 10.0);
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
