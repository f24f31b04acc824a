//! A uniform spatial grid over the vehicles' controlled points, rebuilt each
//! sample by counting sort in O(N + cells), so nearest-neighbour search costs
//! O(N · vehicles per block of cells) instead of O(N²). The points are copied
//! in cell order, so a query reads a few contiguous runs of memory.

use scentswarm_common::Point;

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
        if points.is_empty() {
            lo = Point::default();
            hi = Point::default();
        }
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
        let cells = self.nx * self.ny;
        self.starts.clear();
        self.starts.resize(cells + 1, 0);
        self.cell_of.clear();
        self.coords_of.clear();
        for p in points {
            let (cx, cy) = self.coords(p);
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

    fn coords(&self, p: &Point) -> (usize, usize) {
        let cx = (((p.x - self.origin.x) * self.inv_cell) as usize).min(self.nx - 1);
        let cy = (((p.y - self.origin.y) * self.inv_cell) as usize).min(self.ny - 1);
        (cx, cy)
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
