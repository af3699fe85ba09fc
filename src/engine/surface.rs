//! Surface-load kernels on one bilinear quad face: the nodal forces of a
//! pressure (dead or follower) and of a dead traction, and the tangent of
//! the follower pressure. The assembly ([`crate::engine::assembly`]) calls
//! them face by face and adds the results into the global vectors and the
//! fixed pattern.
//!
//! A face with nodes **x**_a (a = 0…3, counter-clockwise seen from outside,
//! [`crate::engine::reference_cell::HEX_FACES`]) is mapped from the square
//! (ξ, η) ∈ [−1, 1]² by the bilinear shape functions N_a
//! ([`crate::engine::reference_cell::face_shape`]). With the tangent vectors
//! **g**₁ = Σ_a **x**_a N_a,ξ and **g**₂ = Σ_a **x**_a N_a,η, the area
//! element is da = |**g**₁ × **g**₂| dξ dη and **g**₁ × **g**₂ dξ dη is the
//! outward area vector. All integrals use the 2×2 Gauss rule
//! ([`crate::engine::reference_cell::FACE_GAUSS_POINTS`], weights 1).
//!
//! * Pressure p (positive pushes inwards):
//!
//!   **f**_a = −p ∫ N_a (**g**₁ × **g**₂) dξ dη.
//!
//!   A dead pressure takes **x** = **X** (the reference face, constant
//!   forces); a follower pressure the current face **x** = **X** + **u**,
//!   whose forces depend on **u** with
//!
//!   ∂**f**_a/∂**x**_b = −p ∫ N_a (\[**g**₁\]× N_b,η − \[**g**₂\]× N_b,ξ) dξ dη,
//!
//!   \[**v**\]× the cross-product matrix (\[**v**\]× **w** = **v** × **w**). The
//!   tangent is not symmetric (a follower load is not conservative on an
//!   open surface).
//! * Dead traction **t** (force per reference area):
//!
//!   **f**_a = **t** ∫ N_a |**G**₁ × **G**₂| dξ dη, on the reference face.
//!
//! Forces are external (they enter R = f_int − f_ext with a minus sign), node
//! major: entry 3a + i is component i at face node a; tangents are row-major
//! [`FACE_DOFS`] × [`FACE_DOFS`], entry (3a + i, 3b + k).

use crate::engine::reference_cell::{face_shape, FACE_GAUSS_POINTS};
use nalgebra::{Matrix3, Vector3};

/// Degrees of freedom of a quad face: 4 nodes × 3 displacements.
pub const FACE_DOFS: usize = 12;

/// Entries of a face tangent ([`FACE_DOFS`]², row-major).
pub const FACE_TANGENT_LEN: usize = FACE_DOFS * FACE_DOFS;

/// The cross-product matrix \[**a**\]×: \[**a**\]× **w** = **a** × **w**.
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// Nodal forces of the pressure `p` on the face with nodes `x` (the reference
/// nodes for a dead pressure, the current ones for a follower pressure), and,
/// if `tangent` is given, adds their derivative ∂**f**/∂**x** (the follower
/// pressure's load stiffness; the assembly subtracts it from the tangent,
/// K = ∂f_int/∂u − ∂f_ext/∂u).
pub fn pressure_face(
    x: &[Vector3<f64>; 4],
    p: f64,
    mut tangent: Option<&mut [f64; FACE_TANGENT_LEN]>,
) -> [f64; FACE_DOFS] {
    let mut fl = [0.0; FACE_DOFS];
    for &[xi, eta] in &FACE_GAUSS_POINTS {
        let (n, d) = face_shape(xi, eta);
        let mut g1 = Vector3::zeros();
        let mut g2 = Vector3::zeros();
        for a in 0..4 {
            g1 += x[a] * d[a][0];
            g2 += x[a] * d[a][1];
        }
        let normal = g1.cross(&g2);
        for a in 0..4 {
            for i in 0..3 {
                fl[3 * a + i] -= p * n[a] * normal[i];
            }
        }
        if let Some(kl) = tangent.as_deref_mut() {
            let (s1, s2) = (skew(&g1), skew(&g2));
            for a in 0..4 {
                for b in 0..4 {
                    // ∂f_a/∂x_b = −p N_a ([g1]× N_b,η − [g2]× N_b,ξ)
                    let m = (s1 * d[b][1] - s2 * d[b][0]) * (-p * n[a]);
                    for i in 0..3 {
                        for k in 0..3 {
                            kl[(3 * a + i) * FACE_DOFS + 3 * b + k] += m[(i, k)];
                        }
                    }
                }
            }
        }
    }
    fl
}

/// Nodal forces of the dead traction `t` (force per reference area) on the
/// reference face with nodes `x_ref`. They do not depend on the displacement
/// (no tangent).
pub fn traction_face(x_ref: &[Vector3<f64>; 4], t: &Vector3<f64>) -> [f64; FACE_DOFS] {
    let mut fl = [0.0; FACE_DOFS];
    for &[xi, eta] in &FACE_GAUSS_POINTS {
        let (n, d) = face_shape(xi, eta);
        let mut g1 = Vector3::zeros();
        let mut g2 = Vector3::zeros();
        for a in 0..4 {
            g1 += x_ref[a] * d[a][0];
            g2 += x_ref[a] * d[a][1];
        }
        let da = g1.cross(&g2).norm();
        for a in 0..4 {
            for i in 0..3 {
                fl[3 * a + i] += t[i] * n[a] * da;
            }
        }
    }
    fl
}
