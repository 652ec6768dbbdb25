//! Splitting a point set into small spatial cells by recursive median bisection: each
//! set larger than the limit is cut across its wider side at the median (a k-d tree's
//! cut), until every cell holds at most the limit. The brain uses it to plan and to
//! perceive at scale; it depends only on the points, so every robot computes the same
//! cells from the same view.

/// The cells of `points`: lists of point indices, each in increasing order and at most
/// `max` long (and at least `max / 2`, unless all the points fit in one), in the tree's
/// order, lower half first; none for no points. Ties along an axis go by index.
pub fn median_cells(points: &[[f64; 2]], max: usize) -> Vec<Vec<usize>> {
    let mut cells = Vec::new();
    if points.is_empty() {
        return cells;
    }
    bisect((0..points.len()).collect(), points, max.max(1), &mut cells);
    cells
}

fn bisect(mut members: Vec<usize>, points: &[[f64; 2]], max: usize, cells: &mut Vec<Vec<usize>>) {
    if members.len() <= max {
        members.sort_unstable();
        cells.push(members);
        return;
    }
    let extent = |axis: usize| {
        let along = members.iter().map(|&p| points[p][axis]);
        along.clone().fold(f64::NEG_INFINITY, f64::max) - along.fold(f64::INFINITY, f64::min)
    };
    let axis = usize::from(extent(1) > extent(0));
    members.sort_by(|&a, &b| points[a][axis].total_cmp(&points[b][axis]).then(a.cmp(&b)));
    let upper = members.split_off(members.len() / 2);
    bisect(members, points, max, cells);
    bisect(upper, points, max, cells);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` points on a grid of 1 m, 10 to a row.
    fn grid(n: usize) -> Vec<[f64; 2]> {
        (0..n)
            .map(|i| [(i % 10) as f64 + 0.5, (i / 10) as f64 + 0.5])
            .collect()
    }

    #[test]
    fn cells_cover_every_point_once_and_stay_between_half_and_the_limit() {
        for n in [0, 1, 24, 25, 60, 200, 1000] {
            let cells = median_cells(&grid(n), 24);
            assert_eq!(cells.is_empty(), n == 0, "{n} points");
            assert_eq!(cells.len() <= 1, n <= 24, "{n} points");
            let mut all: Vec<usize> = cells.concat();
            all.sort_unstable();
            assert_eq!(all, (0..n).collect::<Vec<_>>(), "{n} points");
            for cell in &cells {
                assert!(cell.len() <= 24);
                assert!(cell.len() >= 12 || n <= 24, "{n} points: {}", cell.len());
                assert!(cell.windows(2).all(|w| w[0] < w[1]));
            }
        }
    }

    #[test]
    fn a_cut_runs_across_the_wider_side() {
        // 50 points in one row: the cells are runs along x.
        let row: Vec<[f64; 2]> = (0..50).map(|i| [i as f64, 0.0]).collect();
        for cell in median_cells(&row, 24) {
            let (first, last) = (cell[0], *cell.last().unwrap());
            assert_eq!(last - first + 1, cell.len(), "contiguous: {cell:?}");
        }
    }
}
