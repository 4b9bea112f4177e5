//! Broad phase: a uniform cell grid over the balls' bounding box. It lists every pair whose gap is below the
//! Verlet skin, so the list stays valid until some ball has moved more than half the skin.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::space::{Space, Vector};

/// Cells per ball at most; beyond it the cells grow, so a few far-flung balls cannot blow up the memory.
const MAX_CELLS_PER_BALL: f64 = 4.0;

/// A scene wider than this many neighbour cells is refused: its cell indices would overflow, and positions so
/// far apart (relative to the ball size) are past the precision a contact needs anyway.
const MAX_SPAN_IN_CELLS: f64 = 1e15;

struct Grid {
    origin: [f64; 3],
    cell: f64,
    dims: [usize; 3],
    /// Balls sorted by cell, each cell's in ascending index (`near_pairs` relies on it), and where each
    /// cell's run starts.
    start: Vec<u32>,
    order: Vec<u32>,
}

impl Grid {
    fn coords(&self, x: &[f64; 3]) -> [usize; 3] {
        std::array::from_fn(|k| {
            (((x[k] - self.origin[k]) / self.cell) as usize).min(self.dims[k] - 1)
        })
    }

    fn linear(&self, c: [usize; 3]) -> usize {
        c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])
    }

    fn build(points: &[[f64; 3]], min_cell: f64) -> Result<Grid> {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in points {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let extent: [f64; 3] = std::array::from_fn(|k| (hi[k] - lo[k]).max(0.0));
        let span = extent.iter().copied().fold(0.0, f64::max);
        // Written so a NaN or infinite span (coordinates whose difference overflows) is refused too.
        let within = span / min_cell <= MAX_SPAN_IN_CELLS;
        if !within {
            return Err(Error::invalid(
                "ball.position",
                format!(
                    "the balls span {span:e} m, more than {MAX_SPAN_IN_CELLS:e} neighbour cells of {min_cell:e} m: \
                     double precision cannot resolve a contact that far from the origin"
                ),
            ));
        }
        let mut cell = min_cell;
        let count =
            |cell: f64| -> [usize; 3] { std::array::from_fn(|k| (extent[k] / cell) as usize + 1) };
        let mut dims = count(cell);
        let budget = MAX_CELLS_PER_BALL * points.len() as f64 + 64.0;
        while dims.iter().map(|&d| d as f64).product::<f64>() > budget {
            cell *= 1.5;
            dims = count(cell);
        }
        let mut grid = Grid {
            origin: lo,
            cell,
            dims,
            start: vec![0; dims.iter().product::<usize>() + 1],
            order: vec![],
        };
        let cells: Vec<usize> = points.iter().map(|p| grid.linear(grid.coords(p))).collect();
        for &c in &cells {
            grid.start[c + 1] += 1;
        }
        for c in 1..grid.start.len() {
            grid.start[c] += grid.start[c - 1];
        }
        // Filled in ball order, so each cell lists its balls by ascending index.
        let mut fill = grid.start.clone();
        grid.order = vec![0; points.len()];
        for (i, &c) in cells.iter().enumerate() {
            grid.order[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        Ok(grid)
    }
}

fn padded<S: Space>(x: S::V) -> [f64; 3] {
    std::array::from_fn(|k| if k < S::DIM { x.get(k) } else { 0.0 })
}

/// All pairs `(i, j)`, `i < j`, with `|x_j - x_i| < r_i + r_j + skin` (their gap below the skin), sorted by `i`
/// then `j`. The order does not depend on the thread count.
pub fn near_pairs<S: Space>(
    position: &[S::V],
    radius: &[f64],
    skin: f64,
) -> Result<Vec<(u32, u32)>> {
    if position.len() < 2 {
        return Ok(vec![]);
    }
    let points: Vec<[f64; 3]> = position.iter().map(|&x| padded::<S>(x)).collect();
    let max_r = radius.iter().copied().fold(0.0, f64::max);
    let grid = Grid::build(&points, 2.0 * max_r + skin)?;
    let reach: [usize; 3] = std::array::from_fn(|k| usize::from(k < S::DIM));
    Ok(pairs_by_ball(position.len(), |i, found| {
        let first = found.len();
        let c = grid.coords(&points[i]);
        let lo: [usize; 3] = std::array::from_fn(|k| c[k].saturating_sub(reach[k]));
        let hi: [usize; 3] = std::array::from_fn(|k| (c[k] + reach[k]).min(grid.dims[k] - 1));
        for cz in lo[2]..=hi[2] {
            for cy in lo[1]..=hi[1] {
                for cx in lo[0]..=hi[0] {
                    let cell = grid.linear([cx, cy, cz]);
                    let run = &grid.order[grid.start[cell] as usize..grid.start[cell + 1] as usize];
                    // A cell lists its balls by index, so the ones after `i` are its tail: no branch on
                    // `j <= i` per ball, which would go the wrong way about half the time.
                    let after = &run[run.partition_point(|&j| j as usize <= i)..];
                    for &j in after {
                        let within = radius[i] + radius[j as usize] + skin;
                        // Squared, so no root: the same pairs as `dist - r_i - r_j < skin`, to rounding (a
                        // negative sum, from a caller's negative skin, would square to a false reach).
                        if (position[j as usize] - position[i]).norm2() < within * within
                            && within > 0.0
                        {
                            found.push((i as u32, j));
                        }
                    }
                }
            }
        }
        found[first..].sort_unstable();
    }))
}

/// The pairs `append_pairs(i, list)` appends for each ball `i` of `0..balls`, in ball order, worked out in
/// parallel: one list per run of balls rather than one per ball, so a rebuild allocates a few dozen times.
pub fn pairs_by_ball<F>(balls: usize, append_pairs: F) -> Vec<(u32, u32)>
where
    F: Fn(usize, &mut Vec<(u32, u32)>) + Sync,
{
    let runs: Vec<Vec<(u32, u32)>> = (0..balls)
        .into_par_iter()
        .with_min_len(256)
        .fold(Vec::new, |mut list, i| {
            append_pairs(i, &mut list);
            list
        })
        .collect();
    runs.concat()
}

/// Bits per axis of the Morton key: 3 x 21 fit in 64.
const MORTON_BITS: u32 = 21;

/// Spreads the low MORTON_BITS bits of `v` three apart (bit k to bit 3k).
fn spread(v: u64) -> u64 {
    (0..MORTON_BITS as u64).fold(0, |acc, k| acc | (((v >> k) & 1) << (3 * k)))
}

/// The ball indices ordered along the Morton (Z-order) curve of their positions on a 2^21 grid over their
/// bounding box, ties by index: consecutive balls are near each other in space.
pub fn morton_order<S: Space>(position: &[S::V]) -> Vec<u32> {
    let points: Vec<[f64; 3]> = position.iter().map(|&x| padded::<S>(x)).collect();
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in &points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let top = ((1u64 << MORTON_BITS) - 1) as f64;
    let scale: [f64; 3] = std::array::from_fn(|k| {
        let extent = hi[k] - lo[k];
        if extent > 0.0 {
            top / extent
        } else {
            0.0
        }
    });
    let mut keyed: Vec<(u64, u32)> = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let key = (0..3).fold(0, |acc, k| {
                let cell = ((p[k] - lo[k]) * scale[k]).clamp(0.0, top) as u64;
                acc | (spread(cell) << k)
            });
            (key, i as u32)
        })
        .collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use crate::space::{Vec3, D3};

    #[test]
    fn grid_finds_exactly_the_brute_force_pairs() {
        let mut rng = Rng::new(3);
        let n = 500;
        let x: Vec<Vec3> = (0..n)
            .map(|_| Vec3::from_fn(|_| rng.range(0.0, 10.0)))
            .collect();
        let r: Vec<f64> = (0..n).map(|_| rng.range(0.1, 0.5)).collect();
        let skin = 0.05;
        let mut brute = vec![];
        for i in 0..n {
            for j in i + 1..n {
                if (x[j] - x[i]).norm2() < (r[i] + r[j] + skin).powi(2) {
                    brute.push((i as u32, j as u32));
                }
            }
        }
        assert!(!brute.is_empty());
        assert_eq!(near_pairs::<D3>(&x, &r, skin).unwrap(), brute);
    }
}
