//! Broad phase: sort-and-sweep along x over swept boxes, O(N log N + K) for K candidate pairs.

/// A swept box: the extent a grain covers (its radius included) over a time window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweptBox {
    /// Grain index.
    pub id: usize,
    /// Streamwise extent (m).
    pub x_min: f64,
    /// Streamwise extent (m).
    pub x_max: f64,
    /// Vertical extent (m).
    pub z_min: f64,
    /// Vertical extent (m).
    pub z_max: f64,
}

impl SweptBox {
    /// The empty box of grain `id` (every extent inverted: the first point sets it).
    pub fn empty(id: usize) -> Self {
        Self {
            id,
            x_min: f64::INFINITY,
            x_max: f64::NEG_INFINITY,
            z_min: f64::INFINITY,
            z_max: f64::NEG_INFINITY,
        }
    }

    /// Grows the box to hold the point `p = (x, z)`.
    #[inline]
    pub fn add(&mut self, p: [f64; 2]) {
        self.x_min = self.x_min.min(p[0]);
        self.x_max = self.x_max.max(p[0]);
        self.z_min = self.z_min.min(p[1]);
        self.z_max = self.z_max.max(p[1]);
    }

    /// The box widened by `m` on every side (the grain's radius and a margin).
    pub fn widened(mut self, m: f64) -> Self {
        self.x_min -= m;
        self.x_max += m;
        self.z_min -= m;
        self.z_max += m;
        self
    }
}

/// Candidate pairs `(a, b)`, `a < b`, whose boxes overlap, appended to `out` in a
/// deterministic order (sorted). `order` is scratch space (reused between calls).
pub fn sweep(boxes: &[SweptBox], order: &mut Vec<usize>, out: &mut Vec<(usize, usize)>) {
    out.clear();
    order.clear();
    order.extend(0..boxes.len());
    order.sort_unstable_by(|&i, &j| {
        boxes[i]
            .x_min
            .total_cmp(&boxes[j].x_min)
            .then(boxes[i].id.cmp(&boxes[j].id))
    });
    for (k, &i) in order.iter().enumerate() {
        let a = boxes[i];
        for &j in &order[k + 1..] {
            let b = boxes[j];
            if b.x_min > a.x_max {
                break;
            }
            if b.z_min <= a.z_max && a.z_min <= b.z_max {
                out.push((a.id.min(b.id), a.id.max(b.id)));
            }
        }
    }
    out.sort_unstable();
}

/// [`sweep`] over boxes already sorted by `(x_min, id)`: `sorted[k] = (x_min, id)` with
/// `boxes[id]` the box (`None`: no box). Candidate pairs `(a, b)`, `a < b`, are appended to
/// `out` in sweep order (by the first box's place in `sorted`, then the second's): the same
/// for any thread count. The scan runs in parallel over `sorted`.
pub fn sweep_sorted(
    sorted: &[(f64, usize)],
    boxes: &[Option<SweptBox>],
    out: &mut Vec<(usize, usize)>,
) {
    use rayon::prelude::*;
    out.clear();
    let pairs = sorted
        .par_iter()
        .enumerate()
        .with_min_len(512)
        .flat_map_iter(|(k, &(_, i))| {
            let a = boxes[i].expect("a sorted box");
            sorted[k + 1..]
                .iter()
                .take_while(move |&&(x, _)| x <= a.x_max)
                .filter_map(move |&(_, j)| {
                    let b = boxes[j].expect("a sorted box");
                    (b.z_min <= a.z_max && a.z_min <= b.z_max).then_some((i.min(j), i.max(j)))
                })
        });
    out.par_extend(pairs);
}
