//! Volumetric strain-energy functions U(J).

use serde::{Deserialize, Serialize};

/// The form of U(J). All satisfy U(1) = U'(1) = 0 and U''(1) = κ, so they
/// agree in the small-strain limit and differ only at finite volume change.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum VolumetricKind {
    /// U(J) = κ/2 (J − 1)²: the default of this project (also FElupe's
    /// `NearlyIncompressible`/`volumetric` and Bonet & Wood's mean-dilatation
    /// example), linear pressure p = κ(J − 1).
    #[default]
    Quadratic,
    /// U(J) = κ/2 (ln J)² (FEBio's uncoupled materials; Simo & Taylor 1982).
    LogSquared,
    /// U(J) = κ/4 (J² − 1 − 2 ln J) (Simo & Taylor 1991, ABAQUS-like).
    SimoTaylor,
    /// U(J) = 9κ/8 (J^{2/3} − 1)²: the St Venant–Kirchhoff energy of the pure
    /// dilatation **F** = J^{1/3} **I** (E = ½(J^{2/3} − 1) **I**, ψ_SVK =
    /// (9λ/8 + 3μ/4)(J^{2/3} − 1)²); the volumetric part of
    /// [`super::StVenantKirchhoff`].
    StVenantKirchhoff,
}

/// A volumetric energy U(J) with bulk modulus κ.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Volumetric {
    /// Bulk modulus κ in Pa.
    pub bulk_modulus: f64,
    /// Functional form.
    pub kind: VolumetricKind,
}

impl Volumetric {
    /// A validated volumetric function (κ finite and > 0).
    pub fn new(kappa: f64, kind: VolumetricKind) -> crate::error::Result<Self> {
        crate::error::check_range("bulk_modulus", kappa, 0.0, f64::INFINITY, (true, false))?;
        Ok(Self {
            bulk_modulus: kappa,
            kind,
        })
    }

    /// The default quadratic form with bulk modulus `kappa` (unchecked; see [`Volumetric::new`]).
    pub fn quadratic(kappa: f64) -> Self {
        Self {
            bulk_modulus: kappa,
            kind: VolumetricKind::Quadratic,
        }
    }

    /// (U, U', U'') at volume ratio `j`. For J ≤ 0 the logarithmic forms are
    /// undefined; they return NaN, which the solver treats as divergence.
    #[inline]
    pub fn eval(&self, j: f64) -> (f64, f64, f64) {
        self.eval_jm1(j - 1.0)
    }

    /// (U, U', U'') from the volume change J − 1, computed without the
    /// cancellation of forming J first (matters at strains near 1e-7, where
    /// κ ε_mach would otherwise dominate the pressure).
    #[inline]
    pub fn eval_jm1(&self, d: f64) -> (f64, f64, f64) {
        let k = self.bulk_modulus;
        let j = 1.0 + d;
        match self.kind {
            VolumetricKind::Quadratic => (0.5 * k * d * d, k * d, k),
            VolumetricKind::LogSquared => {
                if j <= 0.0 {
                    return (f64::NAN, f64::NAN, f64::NAN);
                }
                let l = d.ln_1p();
                (0.5 * k * l * l, k * l / j, k * (1.0 - l) / (j * j))
            }
            VolumetricKind::SimoTaylor => {
                if j <= 0.0 {
                    return (f64::NAN, f64::NAN, f64::NAN);
                }
                (
                    0.25 * k * (d * (2.0 + d) - 2.0 * d.ln_1p()),
                    0.5 * k * d * (2.0 + d) / j,
                    0.5 * k * (1.0 + 1.0 / (j * j)),
                )
            }
            VolumetricKind::StVenantKirchhoff => {
                if j <= 0.0 {
                    return (f64::NAN, f64::NAN, f64::NAN);
                }
                // x − 1 = J^{2/3} − 1 without cancellation; r = J^{-1/3}
                let l = d.ln_1p();
                let xm1 = (2.0 / 3.0 * l).exp_m1();
                let r = (-l / 3.0).exp();
                (
                    1.125 * k * xm1 * xm1,
                    1.5 * k * xm1 * r,
                    k * (r * r - 0.5 * xm1 * r.powi(4)),
                )
            }
        }
    }
}

/// Bulk modulus κ = E / (3(1 − 2ν)) from Young's modulus and Poisson's ratio.
pub fn bulk_modulus(e: f64, nu: f64) -> f64 {
    e / (3.0 * (1.0 - 2.0 * nu))
}

/// Shear modulus μ = E / (2(1 + ν)).
pub fn shear_modulus(e: f64, nu: f64) -> f64 {
    e / (2.0 * (1.0 + nu))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_finite_differences() {
        for kind in [
            VolumetricKind::Quadratic,
            VolumetricKind::LogSquared,
            VolumetricKind::SimoTaylor,
            VolumetricKind::StVenantKirchhoff,
        ] {
            let v = Volumetric {
                bulk_modulus: 3.0,
                kind,
            };
            for &j in &[0.7, 1.0, 1.3] {
                let h = 1e-6;
                let (_, d, dd) = v.eval(j);
                let fd1 = (v.eval(j + h).0 - v.eval(j - h).0) / (2.0 * h);
                let fd2 = (v.eval(j + h).1 - v.eval(j - h).1) / (2.0 * h);
                assert!((fd1 - d).abs() < 1e-8 * (1.0 + d.abs()), "{kind:?} U'");
                assert!((fd2 - dd).abs() < 1e-8 * (1.0 + dd.abs()), "{kind:?} U''");
            }
            let (u, d, dd) = v.eval(1.0);
            assert_eq!((u, d), (0.0, 0.0));
            assert!((dd - 3.0).abs() < 1e-14);
        }
    }
}
