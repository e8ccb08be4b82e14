//! Coefficient matrices as sums of "arrows" `u e_a' + e_a u'` for the Schur assembly.
//!
//! The Schur complement needs `T = S⁻¹ F Z` for every coefficient `F` of a block. Formed from
//! F's nonzeros one rank-one term at a time it costs `nnz(F) · n²`. A symmetric F whose
//! nonzeros all lie in the rows and columns of a few indices `a` (a vertex cover of its
//! pattern) is `Σ_a u_a e_a' + e_a u_a'`, and then
//! `T = Σ_a (S⁻¹ u_a) Z[a, :] + S⁻¹[:, a] (Z u_a)'`: two rank-one terms per index, whatever
//! the number of nonzeros in the arrow. LMI coefficients are such arrows: a matrix variable's
//! entry `X_pq` enters `A X + X A'` through the columns and rows p and q only.

/// The coefficients of one block: coefficient `l` has the arrows `first[l]..first[l + 1]`;
/// arrow `t` is centred at `centre[t]` and its vector `u` is the entries
/// `u_off[t]..u_off[t + 1]` of (`pos`, `val`), where `pos = i + centre · n` is u_i's place in
/// a column-major `n × n` matrix (and `mirror = centre + i · n` its transposed place). A
/// coefficient's arrows are consecutive, so its entries are one contiguous run, and every
/// nonzero of its lower triangle is exactly one entry: this is the block's only copy of its
/// coefficients, 16 bytes per lower-triangle nonzero (the two triangles as `(u16, u16, f64)`
/// took 24).
/// `entries[l]..entries[l + 1]` is coefficient l's run (= `u_off[first[l]]..`, kept to
/// spare the double lookup in the loops that only stream the entries).
#[derive(Debug, Clone)]
pub struct Arrows {
    n: usize,
    first: Vec<u32>,
    entries: Vec<u32>,
    centre: Vec<u16>,
    u_off: Vec<u32>,
    pos: Vec<u32>,
    /// `a + i · n`, u_i's mirror place
    mirror: Vec<u32>,
    val: Vec<f64>,
}

/// One arrow: its centre and the entries of `u` (places in the block, values).
pub struct Arrow<'a> {
    pub centre: usize,
    pub pos: &'a [u32],
    pub val: &'a [f64],
}

/// One coefficient matrix `F_k` of a block: its arrows, and their entries as one run.
#[derive(Clone, Copy)]
pub struct Coef<'a> {
    arrows: &'a Arrows,
    first: usize,
    end: usize,
    pos: &'a [u32],
    mirror: &'a [u32],
    val: &'a [f64],
}

impl Arrows {
    /// No coefficients yet, for a block of size `n` (below 2¹⁶, so that a place fits 32 bits).
    pub fn new(n: usize) -> Self {
        Arrows {
            n,
            first: vec![0],
            entries: vec![0],
            centre: Vec::new(),
            u_off: vec![0],
            pos: Vec::new(),
            mirror: Vec::new(),
            val: Vec::new(),
        }
    }

    /// Appends one symmetric coefficient given by its lower triangle's nonzeros
    /// `(row, column, value)`, row ≥ column. Greedy cover: the index with the most uncovered
    /// nonzeros in its row and column becomes the next centre. `degree` is scratch space of
    /// the block's size, all zero on entry and on return; `left` is emptied (its buffer is
    /// reused for the next coefficient).
    pub fn push(&mut self, left: &mut Vec<(u16, u16, f64)>, degree: &mut [u32]) {
        for &(p, q, _) in left.iter() {
            degree[p as usize] += 1;
            if p != q {
                degree[q as usize] += 1;
            }
        }
        while !left.is_empty() {
            let a = left
                .iter()
                .flat_map(|&(p, q, _)| [p, q])
                .max_by_key(|&i| (degree[i as usize], std::cmp::Reverse(i)))
                .unwrap_or(0);
            left.retain(|&(p, q, v)| {
                if p != a && q != a {
                    return true;
                }
                let other = if p == a { q } else { p };
                self.pos.push(other as u32 + a as u32 * self.n as u32);
                self.mirror.push(a as u32 + other as u32 * self.n as u32);
                // F_aa = 2 u_a
                self.val.push(if other == a { 0.5 * v } else { v });
                degree[p as usize] -= 1;
                if p != q {
                    degree[q as usize] -= 1;
                }
                false
            });
            self.centre.push(a);
            self.u_off.push(self.val.len() as u32);
        }
        self.first.push(self.centre.len() as u32);
        self.entries.push(self.val.len() as u32);
    }

    /// Every coefficient in order, as [`Coef`]s.
    pub fn coefs(&self) -> impl Iterator<Item = Coef<'_>> + '_ {
        self.coefs_in(0..self.first.len() - 1)
    }

    /// Whether inner products of one G with coefficients `0..=l` read enough entries
    /// (more than `2 n²`) that [`Coef::dot_sym`] pays for forming `G + G'` (n² sums, about
    /// as many instructions as two entries save). Measured: with `G + G'` always, the online
    /// attitude MPC step (21×21 blocks whose scalars have a few entries each) took 3.7–3.8 ms
    /// at the median of the hybrid run against 3.1–3.3 ms before; with this test, callgrind
    /// counts per solve against the build before `dot_sym` were: attitude_pdlf 185.5 M →
    /// 175.7 M, the cold online step 94.9 M → 91.8 M, a random 16-rule Tanaka–Wang model
    /// 1,045 M → 977 M (the same counts with `3 n²`).
    pub fn sym_pays(&self, l: usize) -> bool {
        self.entries[l + 1] as usize > 2 * self.n * self.n
    }

    /// Coefficients `local` in order.
    pub fn coefs_in(&self, local: std::ops::Range<usize>) -> impl Iterator<Item = Coef<'_>> + '_ {
        let (first, entries) = (
            &self.first[local.start..=local.end],
            &self.entries[local.start..=local.end],
        );
        first.windows(2).zip(entries.windows(2)).map(|(f, e)| {
            let r = e[0] as usize..e[1] as usize;
            Coef {
                arrows: self,
                first: f[0] as usize,
                end: f[1] as usize,
                pos: &self.pos[r.clone()],
                mirror: &self.mirror[r.clone()],
                val: &self.val[r],
            }
        })
    }

    /// Releases the spare capacity of the arrays once every coefficient is in. Why: they
    /// grow by doubling, and on a 64-rule model (1.3 M nonzeros in 2,082 blocks) the slack
    /// was a few MB of the peak (issue 16's memory target).
    pub fn shrink_to_fit(&mut self) {
        self.first.shrink_to_fit();
        self.entries.shrink_to_fit();
        self.centre.shrink_to_fit();
        self.u_off.shrink_to_fit();
        self.pos.shrink_to_fit();
        self.mirror.shrink_to_fit();
        self.val.shrink_to_fit();
    }

    /// Multiplies every coefficient by `k` (as the block's data is scaled).
    pub fn scale(&mut self, k: f64) {
        self.val.iter_mut().for_each(|v| *v *= k);
    }
}

impl<'a> Coef<'a> {
    /// The arrows of the coefficient.
    pub fn arrows(self) -> impl Iterator<Item = Arrow<'a>> {
        let all = self.arrows;
        (self.first..self.end).map(move |t| {
            let r = all.u_off[t] as usize..all.u_off[t + 1] as usize;
            Arrow {
                centre: all.centre[t] as usize,
                pos: &all.pos[r.clone()],
                val: &all.val[r],
            }
        })
    }

    /// How many arrows it has.
    pub fn arrow_count(self) -> usize {
        self.end - self.first
    }

    /// How many entries its arrows have (the nonzeros of its lower triangle).
    pub fn entries(self) -> usize {
        self.val.len()
    }

    /// `⟨F, G⟩ = Σ u_i (G[i, a] + G[a, i])` for any column-major G.
    pub fn dot(self, g: &[f64]) -> f64 {
        self.pos
            .iter()
            .zip(self.mirror)
            .zip(self.val)
            .map(|((&p, &q), v)| v * (g[p as usize] + g[q as usize]))
            .sum()
    }

    /// [`Coef::dot`] from `g_sym = G + G'` ([`sym_sum`]), bit for bit: each term is `u_i`
    /// times `G[i, a] + G[a, i]`, added in the same order. Why: where a block's inner
    /// products with one G read many entries (the Schur assembly of a block with many
    /// scalars, [`Arrows::sym_pays`]), forming `G + G'` once and reading one place of it per
    /// entry costs less than reading two.
    pub fn dot_sym(self, g_sym: &[f64]) -> f64 {
        self.pos.iter().zip(self.val).map(|(&p, v)| v * g_sym[p as usize]).sum()
    }

    /// `out += d H` for the half `H = Σ_a u_a e_a'` of `F = H + H'` (column-major); the
    /// caller adds the transpose once.
    pub fn add_half(self, d: f64, out: &mut [f64]) {
        for (&p, v) in self.pos.iter().zip(self.val) {
            out[p as usize] += d * v;
        }
    }

    /// The Frobenius norm: an off-diagonal `u_i` is two entries of F, a diagonal one is
    /// half of `F_aa`.
    pub fn norm(self) -> f64 {
        let n = self.arrows.n;
        let sq: f64 = self
            .pos
            .iter()
            .zip(self.val)
            .map(|(&p, v)| {
                let (i, a) = (p as usize % n, p as usize / n);
                if i == a { 4.0 * v * v } else { 2.0 * v * v }
            })
            .sum();
        sq.sqrt()
    }
}

/// `g + g'` for a column-major `n × n` matrix `g`, into `out`.
pub fn sym_sum(g: &[f64], n: usize, out: &mut Vec<f64>) {
    out.clear();
    for a in 0..n {
        out.extend((0..n).map(|i| g[i + a * n] + g[a + i * n]));
    }
}

/// Column `i` of a column-major matrix with `n` rows.
fn col_of(m: &[f64], i: usize, n: usize) -> &[f64] {
    &m[i * n..(i + 1) * n]
}

/// Adds `S⁻¹ (u e_a' + e_a u') Z` to the column-major `n × n` matrix `t` (writes it over `t`
/// when `FIRST`: a coefficient's first arrow, so that `t` needs no zeroing), for symmetric
/// `S⁻¹` and `Z`; `su` and `zu` are scratch vectors of length n.
pub fn add_product<const FIRST: bool>(
    t: &mut [f64],
    arrow: &Arrow,
    s_inv: &[f64],
    z: &[f64],
    n: usize,
    su: &mut [f64],
    zu: &mut [f64],
) {
    let a = arrow.centre;
    let (sa, za) = (col_of(s_inv, a, n), col_of(z, a, n));
    if let ([p], [v]) = (arrow.pos, arrow.val) {
        let i = *p as usize - a * n;
        if i == a {
            // a diagonal entry alone: S⁻¹ e_a (2 u_a) e_a' Z, one rank-one term
            let w = 2.0 * v;
            for (col, &zp) in t.chunks_exact_mut(n).zip(za) {
                let c = w * zp;
                col.iter_mut().zip(sa).for_each(|(x, s)| put::<FIRST>(x, c * s));
            }
        } else {
            // one entry: v S⁻¹[:, i] Z[a, :] + v S⁻¹[:, a] Z[i, :], without forming S⁻¹u
            let (si, zi) = (col_of(s_inv, i, n), col_of(z, i, n));
            for ((col, &zap), &zip) in t.chunks_exact_mut(n).zip(za).zip(zi) {
                let (c1, c2) = (v * zap, v * zip);
                for ((x, &s1), &s2) in col.iter_mut().zip(si).zip(sa) {
                    put::<FIRST>(x, c1 * s1 + c2 * s2);
                }
            }
        }
        return;
    }
    su.iter_mut().for_each(|v| *v = 0.0);
    zu.iter_mut().for_each(|v| *v = 0.0);
    for (&p, &v) in arrow.pos.iter().zip(arrow.val) {
        let i = p as usize - a * n;
        su.iter_mut().zip(col_of(s_inv, i, n)).for_each(|(x, s)| *x += v * s);
        zu.iter_mut().zip(col_of(z, i, n)).for_each(|(x, s)| *x += v * s);
    }
    // column p of T gains Z[a, p] S⁻¹u + (Z u)[p] S⁻¹[:, a]
    for ((col, &zap), &zup) in t.chunks_exact_mut(n).zip(za).zip(zu.iter()) {
        for ((x, &s1), &s2) in col.iter_mut().zip(su.iter()).zip(sa) {
            put::<FIRST>(x, zap * s1 + zup * s2);
        }
    }
}

/// `x = v` for a coefficient's first arrow, `x += v` after it.
#[inline(always)]
fn put<const FIRST: bool>(x: &mut f64, v: f64) {
    if FIRST { *x = v } else { *x += v }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lmi::ipm::dense::{add_transpose, identity, lcg, matmul};

    fn spd(n: usize, seed: u64) -> Vec<f64> {
        let mut next = lcg(seed);
        let g: Vec<f64> = (0..n * n).map(|_| next()).collect();
        let gt: Vec<f64> = (0..n * n).map(|i| g[i / n + (i % n) * n]).collect();
        let mut a = matmul(&g, &gt, n);
        a.iter_mut().zip(identity(n, 0.5)).for_each(|(x, d)| *x += d);
        a
    }

    /// Sparse symmetric patterns (a diagonal entry alone, an off-diagonal pair alone,
    /// `A E + E A'` of a matrix entry, the same with a diagonal entry added, a dense matrix):
    /// the arrows' product equals `S⁻¹ F Z` formed densely, `A E_pq + E_pq A'` needs two
    /// arrows, and the arrows give back F, ⟨F, G⟩ for a G that is not symmetric, and ‖F‖.
    #[test]
    fn arrows_reproduce_the_product_with_few_centres() {
        let n = 7;
        let mut next = lcg(3);
        let a_mat: Vec<f64> = (0..n * n).map(|_| next()).collect();
        let mut patterns: Vec<Vec<f64>> = Vec::new();
        let mut diag = vec![0.0; n * n];
        diag[3 + 3 * n] = 1.5;
        patterns.push(diag);
        let mut pair = vec![0.0; n * n];
        pair[1 + 4 * n] = -0.7;
        pair[4 + n] = -0.7;
        patterns.push(pair);
        // A E_25 + E_52 A' (E_pq: a single one at (p, q)), symmetrized as the blocks are
        let (p, q) = (2, 5);
        let mut e = vec![0.0; n * n];
        e[p + q * n] = 1.0;
        let ae = matmul(&a_mat, &e, n);
        let mut ax: Vec<f64> = (0..n * n).map(|i| ae[i] + ae[i / n + (i % n) * n]).collect();
        patterns.push(ax.clone());
        ax[1 + n] += 2.0;
        patterns.push(ax);
        let dense: Vec<f64> = spd(n, 5);
        patterns.push(dense);
        let (s_inv, z) = (spd(n, 7), spd(n, 8));
        for (k, f) in patterns.iter().enumerate() {
            let mut lower = (0..n * n)
                .filter(|&i| f[i] != 0.0 && i % n >= i / n)
                .map(|i| ((i % n) as u16, (i / n) as u16, f[i]))
                .collect();
            let mut arrows = Arrows::new(n);
            let mut degree = vec![0u32; n];
            arrows.push(&mut lower, &mut degree);
            assert!(lower.is_empty());
            assert!(degree.iter().all(|&d| d == 0));
            let coef = arrows.coefs().next().unwrap();
            let centres = coef.arrows().count();
            let mut t = vec![0.0; n * n];
            let (mut su, mut zu) = (vec![0.0; n], vec![0.0; n]);
            for arrow in coef.arrows() {
                add_product::<false>(&mut t, &arrow, &s_inv, &z, n, &mut su, &mut zu);
            }
            let want = matmul(&matmul(&s_inv, f, n), &z, n);
            let err = t.iter().zip(&want).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
            assert!(err < 1e-12, "pattern {k}: error {err}");
            let most = [1, 1, 2, 3, n][k];
            assert!(centres <= most, "pattern {k}: {centres} centres");
            // the same coefficient back: as a matrix, its inner product and norm
            let mut back = vec![0.0; n * n];
            coef.add_half(2.0, &mut back);
            add_transpose(&mut back, n);
            assert!(
                back.iter().zip(f).all(|(x, y)| (x - 2.0 * y).abs() < 1e-15),
                "pattern {k}"
            );
            // ⟨F, G⟩ for a G that is not symmetric
            let g = matmul(&s_inv, &z, n);
            let fg: f64 = f.iter().zip(&g).map(|(x, y)| x * y).sum();
            assert!((coef.dot(&g) - fg).abs() < 1e-12 * (1.0 + fg.abs()), "pattern {k}");
            let mut g_sym = Vec::new();
            sym_sum(&g, n, &mut g_sym);
            assert_eq!(coef.dot_sym(&g_sym).to_bits(), coef.dot(&g).to_bits(), "pattern {k}");
            let fro = f.iter().map(|x| x * x).sum::<f64>().sqrt();
            assert!((coef.norm() - fro).abs() < 1e-12 * fro, "pattern {k}");
        }
    }
}
