//! Voigt-notation helpers for symmetric second- and fourth-order tensors.
//!
//! Order `[11, 22, 33, 12, 23, 13]`; see the conventions in [`crate::engine::material`].

use nalgebra::{Matrix3, Matrix6, Vector6};

/// Index pairs (i, j) of the six Voigt components.
pub const VOIGT_PAIRS: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (0, 2)];

/// Symmetric tensor → Voigt vector of tensor components (stress-like).
#[inline]
pub fn to_voigt_stress(a: &Matrix3<f64>) -> Vector6<f64> {
    Vector6::new(
        a[(0, 0)],
        a[(1, 1)],
        a[(2, 2)],
        a[(0, 1)],
        a[(1, 2)],
        a[(0, 2)],
    )
}

/// Symmetric tensor → Voigt vector with engineering shears (strain-like).
#[inline]
pub fn to_voigt_strain(a: &Matrix3<f64>) -> Vector6<f64> {
    Vector6::new(
        a[(0, 0)],
        a[(1, 1)],
        a[(2, 2)],
        2.0 * a[(0, 1)],
        2.0 * a[(1, 2)],
        2.0 * a[(0, 2)],
    )
}

/// Voigt stress vector → symmetric tensor.
#[inline]
pub fn from_voigt_stress(v: &Vector6<f64>) -> Matrix3<f64> {
    Matrix3::new(v[0], v[3], v[5], v[3], v[1], v[4], v[5], v[4], v[2])
}

/// Voigt strain vector (engineering shears) → symmetric tensor.
#[inline]
pub fn from_voigt_strain(v: &Vector6<f64>) -> Matrix3<f64> {
    Matrix3::new(
        v[0],
        0.5 * v[3],
        0.5 * v[5],
        0.5 * v[3],
        v[1],
        0.5 * v[4],
        0.5 * v[5],
        0.5 * v[4],
        v[2],
    )
}

/// The fourth-order tensor (**A** ⊙ **A**)_{ijkl} = ½(A_ik A_jl + A_il A_jk)
/// for a symmetric **A**, in Voigt form. For **A** = **C**⁻¹ it is
/// −∂**C**⁻¹/∂**C**.
pub fn odot(a: &Matrix3<f64>) -> Matrix6<f64> {
    let mut m = Matrix6::zeros();
    for (ii, &(i, j)) in VOIGT_PAIRS.iter().enumerate() {
        for (jj, &(k, l)) in VOIGT_PAIRS.iter().enumerate() {
            m[(ii, jj)] = 0.5 * (a[(i, k)] * a[(j, l)] + a[(i, l)] * a[(j, k)]);
        }
    }
    m
}

/// Symmetric identity 𝕀 in Voigt form (maps an engineering-shear strain to
/// the tensor-component stress of the same tensor).
pub fn sym_identity() -> Matrix6<f64> {
    Matrix6::from_diagonal(&Vector6::new(1.0, 1.0, 1.0, 0.5, 0.5, 0.5))
}

/// Second-order identity as a Voigt vector.
pub fn identity_voigt() -> Vector6<f64> {
    Vector6::new(1.0, 1.0, 1.0, 0.0, 0.0, 0.0)
}

/// Von Mises equivalent of a Cauchy stress tensor.
pub fn von_mises(sigma: &Matrix3<f64>) -> f64 {
    let p = sigma.trace() / 3.0;
    let dev = sigma - Matrix3::identity() * p;
    (1.5 * dev.component_mul(&dev).sum()).sqrt()
}

/// Cauchy stress σ = J⁻¹ **F S Fᵀ** from a PK2 Voigt vector.
pub fn cauchy_from_pk2(f: &Matrix3<f64>, s: &Vector6<f64>) -> Matrix3<f64> {
    let j = f.determinant();
    f * from_voigt_stress(s) * f.transpose() / j
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn odot_of_identity_is_symmetric_identity() {
        let m = odot(&Matrix3::identity());
        assert!((m - sym_identity()).norm() < 1e-15);
    }

    #[test]
    fn voigt_round_trip() {
        let a = Matrix3::new(1.0, 2.0, 3.0, 2.0, 4.0, 5.0, 3.0, 5.0, 6.0);
        assert_eq!(from_voigt_stress(&to_voigt_stress(&a)), a);
        assert_eq!(from_voigt_strain(&to_voigt_strain(&a)), a);
    }
}
