//! Theorem 3, circular D-region (theory.md §5, thesis eqs. 2.21–2.23): Theorem 1 plus, for
//! every rule, `[−ρX, qX + A_i X − B_i M_i; *, −ρX] ≺ 0`, which places the eigenvalues of
//! each local loop `A_i − B_i K_i` in the disk of center `−q`, radius `ρ`. Cross loops
//! `A_i − B_i K_j` are not constrained (they are reported by verification).
//! Normalized like Theorem 1: each disk condition `⪯ −I` (constrained: `⪯ −margin I`).
use super::ellipsoid::{self, EllipsoidDesign};
use super::tanaka_wang::{build_base, certificate_base, required_base};
use super::{BuiltProblem, Certificate, Condition, Definiteness, Disk, RequiredLmi, block2, fro};
use crate::lmi::AffineMat;
use crate::model::TsModel;
use crate::spec::Relaxation;
use faer::Mat;

/// Theorem 3 (theory.md §5): local poles in a disk, with Theorem 1's conditions.
pub struct DRegion {
    /// The disk center is `−q` (q > 0).
    pub q: f64,
    /// The disk's radius.
    pub rho: f64,
    /// Guaranteed decay rate of the Theorem 1 part (theory.md §10; 0: none).
    pub alpha: f64,
    /// The invariant-ellipsoid constraints and objective (theory.md §10), if constrained.
    pub ellipsoid: Option<EllipsoidDesign>,
}

impl Condition for DRegion {
    fn id(&self) -> crate::spec::Theorem {
        crate::spec::Theorem::DRegion
    }

    fn build(&self, model: &TsModel) -> BuiltProblem {
        let e = self.ellipsoid.as_ref();
        let mut built = build_base(model, Relaxation::TanakaWang, self.alpha, e);
        let n = model.states.len();
        let eye2 = Mat::<f64>::identity(2 * n, 2 * n) * faer::Scale(ellipsoid::margin(model, e));
        for (i, v) in model.rules.iter().enumerate() {
            let p = &built.problem;
            let x = p.var(built.var("X"));
            // qX + A_i X − B_i M_i
            let off = x
                .scale_by(self.q)
                .plus(&x.lmul(&v.a))
                .minus(&p.var(built.var(&format!("M{}", i + 1))).lmul(&v.b));
            let diag = x.scale_by(-self.rho);
            let blk = AffineMat::block(&[vec![diag.clone(), off.clone()], vec![off.t(), diag]]);
            built.problem.require_nsd(
                format!("rule {}: disk block + margin I <= 0", i + 1),
                blk.plus_const(&eye2),
            );
            built.lmis += 1;
        }
        built
    }

    fn required(&self, model: &TsModel, cert: &Certificate) -> Vec<RequiredLmi> {
        let mut out = required_base(model, cert, Relaxation::TanakaWang, self.alpha, self.ellipsoid.as_ref());
        let Some(x) = cert.x() else { return out };
        for (i, v) in model.rules.iter().enumerate() {
            let m = &cert.gains[i] * x;
            let ax = &v.a * x;
            let bm = &v.b * &m;
            let off = x * faer::Scale(self.q) + &ax - &bm;
            let d = x * faer::Scale(-self.rho);
            let blk = block2(&d, &off, &d);
            let scale = 2.0 * (fro(x) * (self.q + self.rho) + fro(&ax) + fro(&bm));
            out.push(RequiredLmi {
                label: format!("rule {}: [-rho X, qX + A{0} X - B{0} M{0}; *, -rho X] < 0", i + 1),
                matrix: blk,
                kind: Definiteness::NegativeDefinite,
                scale,
            });
        }
        out
    }

    fn certificate(&self, built: &BuiltProblem, x: &[f64]) -> Option<Certificate> {
        certificate_base(built, x, built.vars.iter().filter(|(n, _)| n.starts_with('M')).count())
    }

    fn disk(&self) -> Option<Disk> {
        Some(Disk {
            center: -self.q,
            radius: self.rho,
        })
    }

    fn claimed(&self) -> super::Claimed {
        super::Claimed::DRegion {
            center: -self.q,
            radius: self.rho,
            alpha: self.alpha,
            ellipsoid: self.ellipsoid.as_ref().map(|e| e.limits.clone()),
        }
    }
}
