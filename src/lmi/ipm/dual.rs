//! The dual point tsfc-ipm proposes for a certified lower bound on the optimum
//! ([`crate::lmi::dual`], docs/theory.md §13).
//!
//! Why not the last iterate's Z: near the optimum the HKM update of Z loses accuracy, and
//! the dual residual `c − A* Z` jumps from 1e-10 to 1e-6 once the Schur matrix is
//! numerically indefinite (the online attitude MPC step: every one of 12 steps), while Z's
//! smallest eigenvalues fall to the gap's size. A least-squares correction of that residual
//! then leaves the PSD cone. An iterate a few steps earlier is further inside the cone with
//! a smaller residual, and its corrected Z certifies nearly as much: the candidates are
//! tried from the highest dual objective down.
use super::dense::{SchurFactor, axpy, cholesky_inverse_factor, identity, matmul};
use super::par::Plan;
use super::{Block, pinned_factor};
use faer::Mat;

/// A dual iterate kept for [`proposed`]: Z per block, its residual `c − A* Z` and its dual
/// objective.
pub struct Candidate {
    z: Vec<Vec<f64>>,
    rp: Vec<f64>,
    dobj: f64,
}

/// How many of the last iterates are kept. On the 12 online attitude steps of the quad test
/// the corrected Z left the cone on the last 1 to 4 iterates (the ones after the jump).
const KEPT: usize = 12;

/// Keeps `z` as the newest candidate, dropping the oldest beyond [`KEPT`].
pub fn keep(candidates: &mut Vec<Candidate>, z: &[Vec<f64>], rp: &[f64], dobj: f64) {
    if candidates.len() == KEPT {
        candidates.remove(0);
    }
    candidates.push(Candidate {
        z: z.to_vec(),
        rp: rp.to_vec(),
        dobj,
    });
}

/// The candidate of the highest dual objective that a correction onto `A* Z = c` keeps
/// positive definite; returned in the problem's scaling ([`in_problem_scaling`]). `None`
/// when no candidate stays positive definite.
///
/// The correction is the least-squares one, `Z + A(w)` with `G w = r` and
/// `G_kj = Σ_b ⟨F_bk, F_bj⟩` (factored once). When that leaves the cone for every candidate,
/// it is the one in Z's own metric, `Z + Z A(w) Z` with `G_kj = Σ_b ⟨F_bk, Z_b F_bj Z_b⟩`,
/// which changes the small dual blocks of inactive constraints only as much as they are
/// small (`specs/quad.toml`'s `altitude_tw` needs it). It is tried second because its system
/// is as ill-conditioned as Z and its bounds are often weaker (the quad's `attitude_mpc35`:
/// 5.5e-2 below the objective, against 1.2e-7 with the first). When both leave the cone
/// for every candidate, the highest candidate's least-squares correction is proposed as it
/// is: the checker moves its blocks onto the cone and counts the move against the bound
/// ([`crate::lmi::dual`]), so a block indefinite by round-off costs as little (`altitude_tw`
/// of `specs/quad.toml` on one build: by 3e-11 in a block of norm 1e-2, where the bound
/// would otherwise be missing).
pub fn proposed(blocks: &[&Block], nvar: usize, candidates: &[Candidate]) -> Option<Vec<Mat<f64>>> {
    if candidates.is_empty() {
        return None;
    }
    let plain = gram_factor(blocks, nvar, None);
    let mut order: Vec<&Candidate> = candidates.iter().collect();
    order.sort_by(|a, b| b.dobj.total_cmp(&a.dobj));
    let z = order
        .iter()
        .find_map(|cand| corrected(blocks, cand, plain.as_ref()?, None, true))
        .or_else(|| {
            order.iter().find_map(|cand| {
                let g = gram_factor(blocks, nvar, Some(&cand.z))?;
                corrected(blocks, cand, &g, Some(&cand.z), true)
            })
        })
        .or_else(|| corrected(blocks, order[0], plain.as_ref()?, None, false))?;
    Some(in_problem_scaling(blocks, &z))
}

/// A dual point of the solver's blocks as one symmetric matrix per constraint, in the
/// problem's scaling (the data of a [`Block::capped`] block was scaled by `k`, so its dual
/// is `k Z`).
pub fn in_problem_scaling(blocks: &[&Block], z: &[Vec<f64>]) -> Vec<Mat<f64>> {
    blocks
        .iter()
        .zip(z)
        .map(|(b, zb)| Mat::from_fn(b.n, b.n, |i, j| b.scale * 0.5 * (zb[i + j * b.n] + zb[j + i * b.n])))
        .collect()
}

/// `Z + W A(w) W` per block with `G w = r` (`W = I`, or `W = Z` when `weight` is given);
/// `None` when a block leaves the cone and `in_cone` asks that none does.
fn corrected(
    blocks: &[&Block],
    cand: &Candidate,
    g: &SchurFactor,
    weight: Option<&[Vec<f64>]>,
    in_cone: bool,
) -> Option<Vec<Vec<f64>>> {
    let w = g.solve_refined(&cand.rp, None);
    let margin = 1e-12
        * cand
            .z
            .iter()
            .zip(blocks)
            .map(|(z, b)| largest_diagonal(z, b.n))
            .fold(0.0, f64::max);
    let mut out = Vec::with_capacity(blocks.len());
    for (i, (b, zb)) in blocks.iter().zip(&cand.z).enumerate() {
        let mut z = b.linear(&w);
        if let Some(wt) = weight {
            z = matmul(&matmul(&wt[i], &z, b.n), &wt[i], b.n);
        }
        axpy(&mut z, 1.0, zb);
        if in_cone && !nearly_psd(&z, b.n, margin) {
            return None;
        }
        out.push(z);
    }
    Some(out)
}

/// `Z + margin I ≻ 0`, with a margin of 1e-12 times the largest diagonal entry of all
/// blocks. Why: the dual block of an inactive constraint tends to 0 and to rank one, and a
/// correction of round-off size makes it indefinite by as much (`examples/pendulum.toml`'s
/// `tw`: by 7e-14 in a block of norm 3e-8, the others of norm 1). The checker shifts such a
/// block onto the cone and counts the shift in the residual ([`crate::lmi::dual`]).
fn nearly_psd(z: &[f64], n: usize, margin: f64) -> bool {
    let mut shifted = z.to_vec();
    (0..n).for_each(|i| shifted[i + i * n] += margin);
    cholesky_inverse_factor(&shifted, n).is_some()
}

fn largest_diagonal(z: &[f64], n: usize) -> f64 {
    (0..n).map(|i| z[i + i * n]).fold(0.0, f64::max)
}

/// The Cholesky factor of `G_kj = Σ_b ⟨F_bk, W_b F_bj W_b⟩` (the Schur matrix at `S⁻¹ = Z =
/// W`; `W = I` without `weight`), factored as the Newton system's ([`pinned_factor`]).
fn gram_factor(blocks: &[&Block], nvar: usize, weight: Option<&[Vec<f64>]>) -> Option<SchurFactor> {
    let mut g = vec![0.0; nvar * nvar];
    // the candidate's Z is used in place; only the identities are built
    let identities: Vec<Vec<f64>>;
    let w = match weight {
        Some(wt) => wt,
        None => {
            identities = blocks.iter().map(|b| identity(b.n, 1.0)).collect();
            &identities
        }
    };
    let w_refs: Vec<&[f64]> = w.iter().map(Vec::as_slice).collect();
    Plan::new(blocks, nvar).schur_into(blocks, &w_refs, w, &mut g, nvar);
    pinned_factor(g, nvar)
}
