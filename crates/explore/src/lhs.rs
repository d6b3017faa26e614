//! A deterministic Latin-hypercube design of `n` points: in every coordinate, the `n` points
//! fall one in each of the `n` equal intervals of `[0, 1)`, at a random place inside it.
//!
//! Point `i` is a pure function of `(i, n, seed)`, computed without storing a permutation: the
//! interval of point `i` in dimension `d` is `π_d(i)`, a permutation of `0..n` built as a
//! four-round Feistel network on the smallest even-width bit domain holding `n`, walked until
//! it lands inside `0..n` (cycle walking; the domain is under `4n`, so a few steps on average,
//! and at most the domain's size since `i` itself lies on the cycle). So design `i` is the same
//! on every machine and shard split, and a shard needs no memory beyond its own points.

/// SplitMix64 finaliser: a bijective 64-bit mix.
fn splitmix64(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

/// The design: `n` points in `dims` dimensions, scrambled by `seed`.
#[derive(Clone, Debug)]
pub struct LatinHypercube {
    n: u64,
    dims: usize,
    seed: u64,
    /// Bits of each Feistel half: the domain is `0..2^(2·half)`.
    half: u32,
}

impl LatinHypercube {
    /// `None` unless `1 ≤ n ≤ 2⁴⁰` and `dims ≥ 1`.
    pub fn new(dims: usize, n: u64, seed: u64) -> Option<Self> {
        if dims == 0 || n == 0 || n > 1 << 40 {
            return None;
        }
        let bits = (64 - (n - 1).leading_zeros()).max(2);
        Some(LatinHypercube {
            n,
            dims,
            seed,
            half: bits.div_ceil(2),
        })
    }

    /// Round key `r` of dimension `d`.
    fn key(&self, d: usize, r: u64) -> u64 {
        splitmix64(self.seed ^ splitmix64((d as u64) << 8 | r))
    }

    /// One pass of the Feistel permutation of `0..2^(2·half)`.
    fn feistel(&self, d: usize, x: u64) -> u64 {
        let mask = (1u64 << self.half) - 1;
        let (mut l, mut r) = (x >> self.half, x & mask);
        for round in 0..4 {
            let f = splitmix64(r ^ self.key(d, round)) & mask;
            (l, r) = (r, l ^ f);
        }
        l << self.half | r
    }

    /// `π_d(i)`: the interval of point `i` in dimension `d` (a permutation of `0..n`).
    pub fn interval(&self, d: usize, i: u64) -> u64 {
        let mut x = i;
        // Bounded: the walk returns to `i` (inside 0..n) within the domain's size.
        for _ in 0..(1u64 << (2 * self.half)) {
            x = self.feistel(d, x);
            if x < self.n {
                return x;
            }
        }
        i
    }

    /// Point `i < n`, each coordinate in `[0, 1)`.
    pub fn point(&self, i: u64) -> Vec<f64> {
        (0..self.dims)
            .map(|d| {
                let jitter = (splitmix64(self.key(d, 99) ^ i) >> 11) as f64 / (1u64 << 53) as f64;
                (self.interval(d, i) as f64 + jitter) / self.n as f64
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every coordinate's intervals are a permutation of `0..n` (one point per interval), for
    /// sizes on and off a power of two; points lie in `[0, 1)`; seeds and dimensions differ.
    #[test]
    fn one_point_per_interval_in_every_coordinate() {
        let mut checked = 0;
        for n in [1u64, 2, 3, 7, 64, 1000, 1025] {
            let lhs = LatinHypercube::new(3, n, 11).expect("design");
            for d in 0..3 {
                let mut seen = vec![false; n as usize];
                for i in 0..n {
                    let u = lhs.point(i)[d];
                    assert!((0.0..1.0).contains(&u), "{u}");
                    let k = (u * n as f64).floor() as usize;
                    assert_eq!(k as u64, lhs.interval(d, i));
                    assert!(!seen[k], "n {n} dim {d}: interval {k} twice");
                    seen[k] = true;
                }
                assert!(seen.iter().all(|&s| s));
                checked += 1;
            }
        }
        assert_eq!(checked, 21);
        let a = LatinHypercube::new(2, 1000, 1).expect("a");
        let b = LatinHypercube::new(2, 1000, 2).expect("b");
        let same = (0..1000)
            .filter(|&i| a.interval(0, i) == b.interval(0, i))
            .count();
        assert!(same < 20, "seeds give nearly the same permutation ({same})");
        let moved = (0..1000).filter(|&i| a.interval(0, i) != i).count();
        assert!(moved > 950, "close to the identity ({moved} moved)");
        let corr = (0..1000)
            .filter(|&i| a.interval(0, i) == a.interval(1, i))
            .count();
        assert!(corr < 20, "dimensions share a permutation ({corr})");
    }
}
