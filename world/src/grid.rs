//! A uniform spatial grid over the vehicles' controlled points, rebuilt each
//! sample by counting sort in O(N + cells), so nearest-neighbour search costs
//! O(N · vehicles per 3×3 cells) instead of O(N²).

use scentswarm_common::Point;

/// Grid of cells at least `min_cell` wide; every point within `cell()` of a query
/// point lies in the 3×3 cells around it.
#[derive(Debug, Default, Clone)]
pub struct SpatialGrid {
    cell: f64,
    origin: Point,
    nx: usize,
    ny: usize,
    cell_of: Vec<u32>,
    starts: Vec<u32>,
    entries: Vec<u32>,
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
        let (mut lo, mut hi) = (Point::new(f64::MAX, f64::MAX), Point::new(f64::MIN, f64::MIN));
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
        self.origin = lo;
        self.nx = (w / cell) as usize + 1;
        self.ny = (h / cell) as usize + 1;
        let cells = self.nx * self.ny;
        self.starts.clear();
        self.starts.resize(cells + 1, 0);
        self.cell_of.clear();
        for p in points {
            let c = self.cell_index(p);
            self.cell_of.push(c as u32);
            self.starts[c + 1] += 1;
        }
        for c in 0..cells {
            self.starts[c + 1] += self.starts[c];
        }
        self.entries.clear();
        self.entries.resize(points.len(), 0);
        let mut fill: Vec<u32> = self.starts[..cells].to_vec();
        for (i, &c) in self.cell_of.iter().enumerate() {
            let slot = &mut fill[c as usize];
            self.entries[*slot as usize] = i as u32;
            *slot += 1;
        }
    }

    fn coords(&self, p: &Point) -> (usize, usize) {
        let cx = (((p.x - self.origin.x) / self.cell) as usize).min(self.nx - 1);
        let cy = (((p.y - self.origin.y) / self.cell) as usize).min(self.ny - 1);
        (cx, cy)
    }

    fn cell_index(&self, p: &Point) -> usize {
        let (cx, cy) = self.coords(p);
        cy * self.nx + cx
    }

    /// Calls `visit(j)` for every point j ≠ i in the 3×3 cells around point i,
    /// in a fixed order (cells row by row, points by index).
    pub fn for_each_near(&self, i: usize, points: &[Point], mut visit: impl FnMut(usize)) {
        let (cx, cy) = self.coords(&points[i]);
        for y in cy.saturating_sub(1)..=(cy + 1).min(self.ny - 1) {
            let row = y * self.nx;
            let (x0, x1) = (cx.saturating_sub(1), (cx + 1).min(self.nx - 1));
            let (a, b) = (self.starts[row + x0] as usize, self.starts[row + x1 + 1] as usize);
            for &j in &self.entries[a..b] {
                if j as usize != i {
                    visit(j as usize);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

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
                let mut seen = vec![false; points.len()];
                grid.for_each_near(i, &points, |j| seen[j] = true);
                for j in 0..points.len() {
                    if j != i && points[i].distance(points[j]) <= grid.cell() {
                        prop_assert!(seen[j], "{i} missed {j}");
                    }
                }
            }
        }
    }
}
