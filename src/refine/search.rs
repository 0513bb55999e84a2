//! The operating point by search on the finest `freq` grid (issue 19,
//! item 2), the pure core: for one design, the index of the frequency
//! sample with the largest criterion (L/D or φ_pp at κ = 0.5), found in
//! rounds that the sweep batches over every design of a level.
//!
//! L/D(f) is not always unimodal: on the stop-hinge design map some
//! designs have two humps two samples apart, or a narrow peak one to three
//! samples from the low edge beside a broad one mid-scan (BENCHMARKS.md
//! §8). So the search keeps several candidates at every resolution:
//!
//! 1. **Bracket scan**: every `stride`-th sample and the last one (about
//!    [`BRACKET`] samples); the step h = stride.
//! 2. **Refine**, while h > 1: h halves; every candidate c is probed at
//!    c ± h. The candidates are the [`CANDIDATES`] best local maxima of the
//!    known samples' scores, plus the first and last known sample (a peak
//!    hidden next to an edge must be told apart from an edge design). A
//!    sample's score is its value, or the vertex of the parabola through
//!    it and its known neighbours when that parabola is concave and peaks
//!    between them (a maximum hidden between two samples).
//! 3. **Verify**: the best sample overall is probed at ± 1 and ± 2 (and
//!    climbs to a better one, repeatedly) until all four are known, so the
//!    answer is a maximum of the finest grid over five samples with both
//!    neighbours simulated, as a full scan's `operating_point` reduction
//!    needs to call it inside (not on the edge).
//!
//! A heuristic, not a proof: a peak narrower than the probes around every
//! candidate can still be missed (the full scan is the only certainty);
//! near a flat top the answer may be a neighbour equal within its error
//! bar. A sample that is not ok counts as −∞. The cost is at most about
//! BRACKET + 1 + 2·(CANDIDATES + 2)·log₂(stride) + 4 samples.

use std::collections::BTreeMap;

/// Samples of the first round (about this many).
pub const BRACKET: usize = 9;
/// Local maxima refined in parallel at each resolution (besides the edges).
pub const CANDIDATES: usize = 3;
/// The verify phase's reach around the best sample.
const VERIFY: usize = 2;

/// Where a search is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    Start,
    Refine,
    Verify,
    Done,
}

/// One design's search over `n` frequency samples.
#[derive(Clone, Debug)]
pub struct Search {
    n: usize,
    stride: usize,
    h: usize,
    known: BTreeMap<usize, f64>,
    phase: Phase,
}

impl Search {
    pub fn new(n: usize) -> Search {
        let s = stride(n);
        Search {
            n,
            stride: s,
            h: s,
            known: BTreeMap::new(),
            phase: Phase::Start,
        }
    }

    /// The best sample so far (largest value, lowest index on ties).
    pub fn best(&self) -> Option<usize> {
        self.known
            .iter()
            .filter(|(_, v)| v.is_finite())
            .max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(a.0)))
            .map(|(&i, _)| i)
    }

    /// Record sample `i`'s criterion (NaN or −∞: not usable).
    pub fn tell(&mut self, i: usize, v: f64) {
        self.known
            .insert(i, if v.is_nan() { f64::NEG_INFINITY } else { v });
    }

    /// The samples to simulate next (none: finished).
    pub fn next_round(&mut self) -> Vec<usize> {
        loop {
            match self.phase {
                Phase::Start => {
                    self.phase = Phase::Refine;
                    let mut v: Vec<usize> = (0..self.n).step_by(self.stride).collect();
                    if v.last() != Some(&(self.n - 1)) {
                        v.push(self.n - 1);
                    }
                    return v;
                }
                Phase::Refine if self.h <= 1 => self.phase = Phase::Verify,
                Phase::Refine => {
                    self.h = (self.h / 2).max(1);
                    let probe = self.unknown(self.candidates().into_iter(), self.h);
                    if !probe.is_empty() {
                        return probe;
                    }
                }
                Phase::Verify => {
                    let probe = match self.best() {
                        Some(b) => (1..=VERIFY)
                            .flat_map(|d| self.unknown([b].into_iter(), d))
                            .collect(),
                        None => Vec::new(),
                    };
                    if probe.is_empty() {
                        self.phase = Phase::Done;
                    }
                    return probe;
                }
                Phase::Done => return Vec::new(),
            }
        }
    }

    /// The samples c ± d of `centres` that are inside and not yet known,
    /// increasing, once each.
    fn unknown(&self, centres: impl Iterator<Item = usize>, d: usize) -> Vec<usize> {
        let mut v: Vec<usize> = centres
            .flat_map(|c| [c.checked_sub(d), Some(c + d)])
            .flatten()
            .filter(|&i| i < self.n && !self.known.contains_key(&i))
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// This round's candidates: the best [`CANDIDATES`] local maxima of the
    /// known samples' [`score`]s, and the first and last known sample.
    fn candidates(&self) -> Vec<usize> {
        let ks: Vec<(usize, f64)> = self.known.iter().map(|(&i, &v)| (i, v)).collect();
        if ks.iter().all(|k| !k.1.is_finite()) {
            return Vec::new();
        }
        let sc: Vec<f64> = (0..ks.len()).map(|k| score(&ks, k)).collect();
        let mut peaks: Vec<usize> = (0..ks.len())
            .filter(|&k| sc[k].is_finite())
            .filter(|&k| k == 0 || sc[k - 1] <= sc[k])
            .filter(|&k| k + 1 == ks.len() || sc[k + 1] <= sc[k])
            .collect();
        peaks.sort_by(|&a, &b| sc[b].total_cmp(&sc[a]).then(a.cmp(&b)));
        let mut c: Vec<usize> = peaks
            .into_iter()
            .take(CANDIDATES)
            .map(|k| ks[k].0)
            .collect();
        c.extend([ks[0].0, ks[ks.len() - 1].0]);
        c
    }

    /// Samples simulated.
    pub fn count(&self) -> usize {
        self.known.len()
    }
}

/// Known sample k's score: its value, or the vertex of the parabola through
/// it and its known neighbours when that is concave and peaks between them.
fn score(ks: &[(usize, f64)], k: usize) -> f64 {
    let (x1, y1) = (ks[k].0 as f64, ks[k].1);
    if !y1.is_finite() || k == 0 || k + 1 == ks.len() {
        return y1;
    }
    let ((x0, y0), (x2, y2)) = (
        (ks[k - 1].0 as f64, ks[k - 1].1),
        (ks[k + 1].0 as f64, ks[k + 1].1),
    );
    if !(y0.is_finite() && y2.is_finite()) {
        return y1;
    }
    let (d01, d12) = ((y1 - y0) / (x1 - x0), (y2 - y1) / (x2 - x1));
    let a = (d12 - d01) / (x2 - x0);
    if a >= 0.0 {
        return y1;
    }
    // p(x) = y1 + d01·(x − x1) + a·(x − x1)(x − x0): slope at x1 is d01 + a·(x1 − x0).
    let slope = d01 + a * (x1 - x0);
    let xv = x1 - slope / (2.0 * a);
    if !(x0..=x2).contains(&xv) {
        return y1;
    }
    let t = xv - x1;
    y1.max(y1 + slope * t + a * t * t)
}

/// The bracket's stride: about [`BRACKET`] samples over `n`.
fn stride(n: usize) -> usize {
    (n.saturating_sub(1) / (BRACKET - 1)).max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Run a search on `f` over `n` samples to its end.
    fn searched(n: usize, f: impl Fn(usize) -> f64) -> Search {
        let mut s = Search::new(n);
        loop {
            let next = s.next_round();
            if next.is_empty() {
                return s;
            }
            for i in next {
                s.tell(i, f(i));
            }
        }
    }

    /// The sample found and the samples simulated.
    fn find(n: usize, f: impl Fn(usize) -> f64) -> (usize, usize) {
        let s = searched(n, f);
        (s.best().unwrap(), s.count())
    }

    #[test]
    fn finds_the_full_scans_maximum_of_unimodal_curves() {
        for n in [3usize, 5, 10, 61, 129, 241, 1000] {
            for peak in [0.0, 0.13, 0.5, 0.77, 1.0] {
                let c = peak * (n - 1) as f64 + 0.3;
                // Unimodal and skewed (steeper above the peak).
                let f = |i: usize| {
                    let d = i as f64 - c;
                    -d.abs().powf(1.5) * if d > 0.0 { 3.0 } else { 1.0 }
                };
                let scan = (0..n).max_by(|&a, &b| f(a).total_cmp(&f(b))).unwrap();
                let (got, sims) = find(n, f);
                assert_eq!(got, scan, "n {n} peak {peak}");
                if n >= 129 {
                    assert!(sims * 4 < n, "n {n}: {sims} samples");
                }
            }
        }
    }

    #[test]
    fn the_answer_has_both_neighbours_or_lies_on_the_edge() {
        let n = 200;
        let f = |i: usize| -((i as f64) - 137.4).abs();
        let s = searched(n, f);
        let b = s.best().unwrap();
        assert_eq!(b, 137);
        assert!(s.known.contains_key(&136) && s.known.contains_key(&138));
        // A monotone curve: the maximum is the last sample (an edge).
        assert_eq!(find(n, |i| i as f64).0, n - 1);
        // Samples that are not ok are never chosen.
        assert_eq!(
            find(9, |i| if i == 4 {
                f64::NAN
            } else {
                -(i as f64 - 4.0).abs()
            })
            .0,
            3
        );
    }

    /// Two humps: a broad one of height `h1` at `c1` and a narrower one of
    /// height `h2` at `c2` (Gaussians of widths `w1`, `w2` samples).
    fn bimodal(c1: f64, w1: f64, h1: f64, c2: f64, w2: f64, h2: f64) -> impl Fn(usize) -> f64 {
        move |i| {
            let x = i as f64;
            h1 * (-((x - c1) / w1).powi(2)).exp() + h2 * (-((x - c2) / w2).powi(2)).exp()
        }
    }

    #[test]
    fn finds_the_full_scans_maximum_of_bimodal_curves() {
        // n = 61 (stride 7): the narrow hump's peak falls anywhere between
        // two bracket samples, so the bracket scan often ranks the lower
        // broad hump first; the full scan's maximum must still be found.
        let mut ranked_wrong = 0;
        for n in [61usize, 241] {
            let s = stride(n) as f64;
            let mut cases = 0;
            for k1 in 0..6 {
                let c1 = (0.1 + 0.12 * k1 as f64) * (n - 1) as f64;
                for k2 in 0..=40 {
                    let c2 = (0.05 + 0.9 * k2 as f64 / 40.0) * (n - 1) as f64;
                    if (c1 - c2).abs() < 4.0 * s {
                        continue;
                    }
                    for h2 in [0.95, 1.05, 1.2] {
                        let f = bimodal(c1, 2.0 * s, 1.0, c2, 0.8 * s, h2);
                        let scan = (0..n).max_by(|&a, &b| f(a).total_cmp(&f(b))).unwrap();
                        let coarse = (0..n)
                            .step_by(stride(n))
                            .chain([n - 1])
                            .max_by(|&a, &b| f(a).total_cmp(&f(b)))
                            .unwrap();
                        ranked_wrong += usize::from(coarse.abs_diff(scan) > stride(n));
                        let (got, sims) = find(n, &f);
                        assert_eq!(got, scan, "n {n} humps at {c1:.1}, {c2:.1} ({h2})");
                        let halvings = stride(n).ilog2() as usize;
                        let bound = BRACKET + 1 + 2 * (CANDIDATES + 2) * halvings + 2 * VERIFY;
                        assert!(sims <= bound, "n {n}: {sims} samples");
                        cases += 1;
                    }
                }
            }
            assert!(cases > 100, "{cases}");
        }
        // The bracket scan's best sample is in the wrong hump often enough
        // that a search of only its bracket would fail these curves.
        assert!(ranked_wrong > 50, "{ranked_wrong} curves ranked wrong");
    }
}
