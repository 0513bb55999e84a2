//! How an array's cells are cut into Zarr chunks so that every chunk is one
//! contiguous range of flat (row-major) cell indices: leading dimensions
//! get chunk length 1, one dimension is split into blocks, the trailing
//! ones are whole. A sweep computes and writes one chunk at a time.

/// The chunk grid of one array.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChunkLayout {
    /// Array shape.
    pub shape: Vec<u64>,
    /// Zarr chunk shape (same length as `shape`).
    pub chunk: Vec<u64>,
    /// The split dimension (`shape.len()` for a 0-d array).
    split: usize,
    /// Cells per index step of the split dimension (product of the trailing lengths).
    inner: u64,
}

impl ChunkLayout {
    /// Chunks of at most `cells` cells (at least one whole row of the last
    /// dimension's block, and at least 1 cell).
    pub fn new(shape: &[u64], cells: u64) -> ChunkLayout {
        let cells = cells.max(1);
        let d = shape.len();
        let mut chunk = vec![1u64; d];
        let mut inner = 1u64;
        let mut split = d;
        for k in (0..d).rev() {
            let n = shape[k].max(1);
            match inner.checked_mul(n) {
                Some(p) if p <= cells => {
                    chunk[k] = n;
                    inner = p;
                    split = k;
                }
                _ => {
                    chunk[k] = (cells / inner).clamp(1, n);
                    split = k;
                    break;
                }
            }
        }
        // When every dimension fit whole, the split dimension is the first
        // one (or none for 0-d): its "block" is its whole length.
        if split < d && chunk[split] == shape[split].max(1) {
            inner = shape[split + 1..].iter().map(|&n| n.max(1)).product();
        }
        ChunkLayout {
            shape: shape.to_vec(),
            chunk,
            split,
            inner,
        }
    }

    /// Number of chunks (the work units).
    pub fn count(&self) -> u64 {
        self.shape
            .iter()
            .zip(&self.chunk)
            .map(|(&n, &c)| n.div_ceil(c))
            .product()
    }

    /// Cells in a whole chunk (the edge ones are padded to this).
    pub fn chunk_cells(&self) -> u64 {
        self.chunk.iter().product()
    }

    /// Zarr chunk-grid indices of chunk number `c` (row-major over the grid).
    pub fn indices(&self, mut c: u64) -> Vec<u64> {
        let mut idx = vec![0u64; self.shape.len()];
        for k in (0..self.shape.len()).rev() {
            let g = self.shape[k].div_ceil(self.chunk[k]);
            idx[k] = c % g;
            c /= g;
        }
        idx
    }

    /// Flat cell range (start, count) of chunk number `c`: the cells that
    /// lie inside the array, first in the chunk's row-major order.
    pub fn cells(&self, c: u64) -> (u64, u64) {
        let idx = self.indices(c);
        let d = self.shape.len();
        if self.split >= d {
            return (0, 1);
        }
        let mut start = 0u64;
        for k in 0..d {
            let origin = idx[k] * self.chunk[k];
            start = start * self.shape[k] + origin;
        }
        let s = self.split;
        let rows = self.chunk[s].min(self.shape[s] - idx[s] * self.chunk[s]);
        (start, rows * self.inner)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every cell lies in exactly one chunk, chunks are contiguous ranges,
    /// and no chunk holds more than asked.
    #[test]
    fn chunks_tile_the_flat_range() {
        for (shape, cells) in [
            (vec![5u64, 7, 3], 10u64),
            (vec![5, 7, 3], 21),
            (vec![5, 7, 3], 1000),
            (vec![4, 1, 9], 4),
            (vec![13], 5),
            (vec![2, 3], 1),
            (vec![], 7),
        ] {
            let l = ChunkLayout::new(&shape, cells);
            let total: u64 = shape.iter().product();
            let mut next = 0u64;
            for c in 0..l.count() {
                let (s, n) = l.cells(c);
                assert_eq!(s, next, "{shape:?} {cells} chunk {c}");
                assert!(n >= 1 && n <= l.chunk_cells().max(1));
                assert!(l.chunk_cells() <= cells.max(1) || l.chunk_cells() == 1);
                next += n;
            }
            assert_eq!(next, total.max(1), "{shape:?} {cells}");
        }
        let l = ChunkLayout::new(&[5, 7, 3], 10);
        assert_eq!(l.chunk, vec![1, 3, 3]);
        assert_eq!(l.count(), 15);
        assert_eq!(l.cells(2), (18, 3));
    }
}
