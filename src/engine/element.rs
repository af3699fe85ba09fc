//! The 8-node trilinear hexahedron: shape functions, 2×2×2 Gauss quadrature,
//! and the element kernels.
//!
//! # Formulations
//! * [`Formulation::MeanDilatation`] — the Q1/P0 three-field element of
//!   Simo, Taylor & Pister (1985) (MARC's Herrmann element, FEBio's
//!   three-field hex): one pressure p and one volume ratio θ per element,
//!   condensed at the element level. With the uncoupled energy
//!   ψ_iso(**C̄**) + U(J), the stationarity conditions give
//!   θ = v/V = (1/V)∫ J dV and p = U'(θ), so the element's energy is
//!   Π_e = ∫ ψ_iso dV + V U(θ) and
//!
//!   **f**_a = ∫ **B**_aᵀ (**S**_iso + p J **C**⁻¹) dV,
//!
//!   **K** = ∫ [**B**ᵀ (ℂ_iso + p J(**C**⁻¹⊗**C**⁻¹ − 2 **C**⁻¹⊙**C**⁻¹)) **B**
//!   + **G**(**S**)] dV + (U''(θ)/V) **g gᵀ**, **g** = ∫ **B**ᵀ J **C**⁻¹ dV,
//!
//!   exactly the derivative of **f** (the tangent is symmetric). For the
//!   small-strain linear material the same construction with J**C**⁻¹ → **I**
//!   and **B** → **B**_L is the B-bar method (Hughes 1980).
//! * [`Formulation::Displacement`] — the plain (locking) displacement element,
//!   with U(J) at every Gauss point; kept for comparison.

use crate::engine::material::{tensor, Kinematics, Material, TimeStep};
use crate::engine::mesh::Point;
use crate::engine::reference_cell::{gauss_points, reference_jacobian, shape_derivatives, N_GAUSS};
use nalgebra::{Matrix3, Vector6};

/// Which element technology to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Formulation {
    /// Q1/P0 mean dilatation (B-bar for small strain). The default.
    #[default]
    MeanDilatation,
    /// Plain displacement Q1 (locks when nearly incompressible).
    Displacement,
}

/// Reference-configuration data of one element, computed once.
#[derive(Debug, Clone)]
pub struct ElementGeometry {
    /// ∇_X N_a at each Gauss point.
    pub grad: [[[f64; 3]; 8]; N_GAUSS],
    /// Quadrature weight times det J at each Gauss point (dV).
    pub dv: [f64; N_GAUSS],
    /// Reference volume V.
    pub volume: f64,
}

impl ElementGeometry {
    /// Precomputes gradients and volume weights; `None` if the element is inverted.
    pub fn new(x: &[Point; 8]) -> Option<Self> {
        let mut grad = [[[0.0; 3]; 8]; N_GAUSS];
        let mut dv = [0.0; N_GAUSS];
        for (g, xi) in gauss_points().iter().enumerate() {
            let jac = reference_jacobian(x, *xi);
            let det = jac.determinant();
            if det <= 0.0 {
                return None;
            }
            let jinv = jac.try_inverse()?;
            let dn = shape_derivatives(*xi);
            for a in 0..8 {
                for i in 0..3 {
                    // ∂N/∂X_i = ∂N/∂ξ_j ∂ξ_j/∂X_i
                    grad[g][a][i] = (0..3).map(|j| dn[a][j] * jinv[(j, i)]).sum();
                }
            }
            dv[g] = det;
        }
        Some(Self {
            grad,
            dv,
            volume: dv.iter().sum(),
        })
    }

    /// Deformation gradient **F** = **I** + Σ_a **u**_a ⊗ ∇_X N_a at Gauss point `g`.
    pub fn deformation_gradient(&self, g: usize, u: &[[f64; 3]; 8]) -> Matrix3<f64> {
        self.displacement_gradient(g, u) + Matrix3::identity()
    }

    /// Displacement gradient **H** = Σ_a **u**_a ⊗ ∇_X N_a at Gauss point `g`.
    pub fn displacement_gradient(&self, g: usize, u: &[[f64; 3]; 8]) -> Matrix3<f64> {
        let mut f = Matrix3::zeros();
        for a in 0..8 {
            let ga = self.grad[g][a];
            for i in 0..3 {
                for j in 0..3 {
                    f[(i, j)] += u[a][i] * ga[j];
                }
            }
        }
        f
    }
}

/// Degrees of freedom of the hex8 element: 8 nodes × 3 displacements.
pub const HEX8_DOFS: usize = 24;

/// Entries of the hex8 element tangent ([`HEX8_DOFS`]², row-major).
pub const HEX8_TANGENT_LEN: usize = HEX8_DOFS * HEX8_DOFS;

/// Why an element evaluation failed (the solver treats it as divergence).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum KernelError {
    /// det **F** ≤ 0 (or not finite) at a Gauss point.
    #[error("inverted element: J = {j:e} at Gauss point {gauss_point}")]
    Inverted {
        /// Gauss point index.
        gauss_point: usize,
        /// The offending J.
        j: f64,
    },
    /// The material returned a non-finite stress (or the residual is not
    /// finite).
    #[error("non-finite stress or residual")]
    NonFinite,
}

/// What the kernel computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Want {
    /// Energy and internal force only (line search).
    Residual,
    /// Energy, internal force and tangent stiffness.
    Tangent,
}

/// Element results: energy, internal force (24) and tangent (24×24 row-major).
#[derive(Debug, Clone)]
pub struct ElementOutput {
    /// Stored (incremental) energy of the element.
    pub energy: f64,
    /// Internal nodal forces, node-major (a·3 + i).
    pub force: [f64; HEX8_DOFS],
    /// Tangent stiffness ∂f/∂u, row-major, 24×24 (filled only for [`Want::Tangent`]).
    pub stiffness: [f64; HEX8_TANGENT_LEN],
    /// Element volume ratio θ = v/V (mean of J).
    pub theta: f64,
}

impl Default for ElementOutput {
    fn default() -> Self {
        Self {
            energy: 0.0,
            force: [0.0; HEX8_DOFS],
            stiffness: [0.0; HEX8_TANGENT_LEN],
            theta: 1.0,
        }
    }
}

/// J − 1 = det(**I** + **H**) − 1 = I₁(**H**) + I₂(**H**) + I₃(**H**), without
/// cancellation (small strain: tr **H**).
#[inline]
pub fn volume_change(h: &Matrix3<f64>, small: bool) -> f64 {
    let tr = h.trace();
    if small {
        tr
    } else {
        let tr2 = (h * h).trace();
        tr + 0.5 * (tr * tr - tr2) + h.determinant()
    }
}

/// Strain-displacement rows of node a: δE_voigt = B_a δu_a with
/// δ**E** = sym(**F**ᵀ ∇δ**u**) (finite) or sym(∇δ**u**) (small, **F** = **I**).
#[inline]
fn b_matrix(f: &Matrix3<f64>, g: &[f64; 3]) -> [[f64; 3]; 6] {
    let mut b = [[0.0; 3]; 6];
    for k in 0..3 {
        b[0][k] = f[(k, 0)] * g[0];
        b[1][k] = f[(k, 1)] * g[1];
        b[2][k] = f[(k, 2)] * g[2];
        b[3][k] = f[(k, 0)] * g[1] + f[(k, 1)] * g[0];
        b[4][k] = f[(k, 1)] * g[2] + f[(k, 2)] * g[1];
        b[5][k] = f[(k, 0)] * g[2] + f[(k, 2)] * g[0];
    }
    b
}

/// Pass 1 of the kernels: the deformation gradient **F** and J − 1 at each
/// Gauss point and the element's θ − 1 (mean dilatation); an inverted
/// Gauss point (finite strain) is an error.
#[allow(clippy::type_complexity)]
fn deformation(
    geom: &ElementGeometry,
    u: &[[f64; 3]; 8],
    small: bool,
) -> Result<([Matrix3<f64>; N_GAUSS], [f64; N_GAUSS], f64), KernelError> {
    let mut fs = [Matrix3::identity(); N_GAUSS];
    let mut jm1 = [0.0; N_GAUSS];
    let mut theta_m1 = 0.0;
    for g in 0..N_GAUSS {
        let h = geom.displacement_gradient(g, u);
        let d = volume_change(&h, small);
        if !(small || d > -1.0 && d.is_finite()) {
            return Err(KernelError::Inverted {
                gauss_point: g,
                j: 1.0 + d,
            });
        }
        theta_m1 += d * geom.dv[g];
        jm1[g] = d;
        fs[g] = h + Matrix3::identity();
    }
    Ok((fs, jm1, theta_m1 / geom.volume))
}

/// Evaluates one hexahedron: energy, internal force and (optionally) tangent.
///
/// `u` are the nodal displacements, `history_old`/`history_new` the material
/// history of the eight Gauss points (`8 × material.history_len()` each).
#[allow(clippy::too_many_arguments)]
pub fn hex8_kernel(
    geom: &ElementGeometry,
    u: &[[f64; 3]; 8],
    material: &dyn Material,
    formulation: Formulation,
    step: TimeStep,
    history_old: &[f64],
    history_new: &mut [f64],
    want: Want,
    out: &mut ElementOutput,
) -> Result<(), KernelError> {
    if want == Want::Residual {
        return hex8_residual(
            geom,
            u,
            material,
            formulation,
            step,
            history_old,
            history_new,
            out,
        );
    }
    let hl = material.history_len();
    let small = material.kinematics() == Kinematics::Small;
    let vol = material.volumetric();
    let mixed = formulation == Formulation::MeanDilatation;
    out.energy = 0.0;
    out.force = [0.0; HEX8_DOFS];
    if want == Want::Tangent {
        out.stiffness = [0.0; HEX8_TANGENT_LEN];
    }

    // Pass 1: deformation gradients and the element volume ratio θ.
    let (fs, jm1, theta_m1) = deformation(geom, u, small)?;
    out.theta = 1.0 + theta_m1;
    let (u_bar, p_bar, k_bar) = vol.eval_jm1(theta_m1);
    if mixed {
        out.energy += geom.volume * u_bar;
    }

    let ident = tensor::identity_voigt();
    let mut gvec = [0.0; HEX8_DOFS];
    for g in 0..N_GAUSS {
        let f = &fs[g];
        let dv = geom.dv[g];
        let hs = &history_old[g * hl..(g + 1) * hl];
        let hn = &mut history_new[g * hl..(g + 1) * hl];
        let iso = material.isochoric(f, step, hs, hn);
        let mut stress = iso.stress;
        let mut tangent = iso.tangent;
        out.energy += iso.energy * dv;
        // Volumetric stress direction: ∂J/∂E = J C⁻¹ (finite) or I (small).
        let (jci, cinv) = if small {
            (ident, Matrix3::identity())
        } else {
            let c = f.transpose() * f;
            let cinv = c.try_inverse().ok_or(KernelError::NonFinite)?;
            (tensor::to_voigt_stress(&cinv) * (1.0 + jm1[g]), cinv)
        };
        if mixed {
            stress += jci * p_bar;
            if !small && want == Want::Tangent {
                // p J (C⁻¹⊗C⁻¹ − 2 C⁻¹⊙C⁻¹) at fixed p
                let ci = tensor::to_voigt_stress(&cinv);
                let j = 1.0 + jm1[g];
                tangent += (ci * ci.transpose() - tensor::odot(&cinv) * 2.0) * (p_bar * j);
            }
        } else {
            let jg = 1.0 + jm1[g];
            let (ug, pg, kg) = vol.eval_jm1(jm1[g]);
            out.energy += ug * dv;
            stress += jci * pg;
            if want == Want::Tangent {
                if small {
                    tangent += ident * ident.transpose() * kg;
                } else {
                    let ci = tensor::to_voigt_stress(&cinv);
                    tangent += ci * ci.transpose() * (jg * (pg + jg * kg))
                        - tensor::odot(&cinv) * (2.0 * jg * pg);
                }
            }
        }
        if !stress.iter().all(|s| s.is_finite()) {
            return Err(KernelError::NonFinite);
        }
        let fb = if small { Matrix3::identity() } else { *f };
        // Bₐ (6 × 3) of each node: δE = Σₐ Bₐ δuₐ.
        let mut bs = [nalgebra::Matrix6x3::<f64>::zeros(); 8];
        for a in 0..8 {
            let ba = b_matrix(&fb, &geom.grad[g][a]);
            for r in 0..6 {
                for k in 0..3 {
                    bs[a][(r, k)] = ba[r][k];
                }
            }
            let fa = bs[a].tr_mul(&stress) * dv;
            let ga = bs[a].tr_mul(&jci) * dv;
            for k in 0..3 {
                out.force[3 * a + k] += fa[k];
                gvec[3 * a + k] += ga[k];
            }
        }
        if want == Want::Tangent {
            let d = tangent * dv;
            let s_mat = tensor::from_voigt_stress(&stress);
            let mut sg = [nalgebra::Vector3::<f64>::zeros(); 8];
            for b in 0..8 {
                sg[b] = s_mat * nalgebra::Vector3::from(geom.grad[g][b]) * dv;
            }
            for b in 0..8 {
                let db = d * bs[b];
                for a in 0..=b {
                    let mut kab = bs[a].tr_mul(&db);
                    if !small {
                        let ga = nalgebra::Vector3::from(geom.grad[g][a]);
                        let geo = ga.dot(&sg[b]);
                        for i in 0..3 {
                            kab[(i, i)] += geo;
                        }
                    }
                    for i in 0..3 {
                        let row = (3 * a + i) * HEX8_DOFS + 3 * b;
                        for k in 0..3 {
                            out.stiffness[row + k] += kab[(i, k)];
                        }
                    }
                }
            }
        }
    }
    if want == Want::Tangent {
        // Only the node blocks a ≤ b were integrated; mirror the rest.
        for i in 0..HEX8_DOFS {
            for j in 0..HEX8_DOFS {
                if i / 3 > j / 3 {
                    out.stiffness[i * HEX8_DOFS + j] = out.stiffness[j * HEX8_DOFS + i];
                }
            }
        }
        if mixed {
            // Dilatational part (U''(θ)/V) g gᵀ of the condensed pressure.
            let c = k_bar / geom.volume;
            for i in 0..HEX8_DOFS {
                for j in 0..HEX8_DOFS {
                    out.stiffness[i * HEX8_DOFS + j] += c * gvec[i] * gvec[j];
                }
            }
        }
    }
    Ok(())
}

/// The residual path of [`hex8_kernel`]: energy and internal force only
/// (`out.stiffness` untouched), with the stress of
/// [`Material::isochoric_stress`] and the first Piola-Kirchhoff form
/// **f**ₐ = Σ_g (**F** **S**_iso + p cof **F**) ∇Nₐ dV_g (finite strain;
/// p J **C**⁻¹ pulled forward is p cof **F**, so no inverse is needed), or
/// **f**ₐ = Σ_g **σ** ∇Nₐ dV_g (small strain). The same numbers as the
/// tangent path to rounding (`tests/element_tangents.rs` checks it).
#[allow(clippy::too_many_arguments)]
fn hex8_residual(
    geom: &ElementGeometry,
    u: &[[f64; 3]; 8],
    material: &dyn Material,
    formulation: Formulation,
    step: TimeStep,
    history_old: &[f64],
    history_new: &mut [f64],
    out: &mut ElementOutput,
) -> Result<(), KernelError> {
    let hl = material.history_len();
    let small = material.kinematics() == Kinematics::Small;
    let vol = material.volumetric();
    let mixed = formulation == Formulation::MeanDilatation;
    out.energy = 0.0;
    out.force = [0.0; HEX8_DOFS];
    let (fs, jm1, theta_m1) = deformation(geom, u, small)?;
    out.theta = 1.0 + theta_m1;
    let (u_bar, p_bar, _) = vol.eval_jm1(theta_m1);
    if mixed {
        out.energy += geom.volume * u_bar;
    }
    for g in 0..N_GAUSS {
        let f = &fs[g];
        let dv = geom.dv[g];
        let (e_iso, s_iso) = material.isochoric_stress(
            f,
            step,
            &history_old[g * hl..(g + 1) * hl],
            &mut history_new[g * hl..(g + 1) * hl],
        );
        out.energy += e_iso * dv;
        let p = if mixed {
            p_bar
        } else {
            let (ug, pg, _) = vol.eval_jm1(jm1[g]);
            out.energy += ug * dv;
            pg
        };
        let s = tensor::from_voigt_stress(&s_iso);
        // first Piola-Kirchhoff stress (or Cauchy for small strain)
        let pk = if small {
            s + Matrix3::identity() * p
        } else {
            let cof = Matrix3::new(
                f[(1, 1)] * f[(2, 2)] - f[(1, 2)] * f[(2, 1)],
                f[(1, 2)] * f[(2, 0)] - f[(1, 0)] * f[(2, 2)],
                f[(1, 0)] * f[(2, 1)] - f[(1, 1)] * f[(2, 0)],
                f[(0, 2)] * f[(2, 1)] - f[(0, 1)] * f[(2, 2)],
                f[(0, 0)] * f[(2, 2)] - f[(0, 2)] * f[(2, 0)],
                f[(0, 1)] * f[(2, 0)] - f[(0, 0)] * f[(2, 1)],
                f[(0, 1)] * f[(1, 2)] - f[(0, 2)] * f[(1, 1)],
                f[(0, 2)] * f[(1, 0)] - f[(0, 0)] * f[(1, 2)],
                f[(0, 0)] * f[(1, 1)] - f[(0, 1)] * f[(1, 0)],
            );
            f * s + cof * p
        };
        if !pk.iter().all(|v| v.is_finite()) {
            return Err(KernelError::NonFinite);
        }
        let pk = pk * dv;
        for a in 0..8 {
            let ga = geom.grad[g][a];
            for i in 0..3 {
                out.force[3 * a + i] +=
                    pk[(i, 0)] * ga[0] + pk[(i, 1)] * ga[1] + pk[(i, 2)] * ga[2];
            }
        }
    }
    Ok(())
}

/// Per-Gauss-point Cauchy stress and J for post-processing.
pub fn gauss_point_cauchy(
    geom: &ElementGeometry,
    u: &[[f64; 3]; 8],
    material: &dyn Material,
    formulation: Formulation,
    step: TimeStep,
    history_old: &[f64],
) -> [(f64, Matrix3<f64>); N_GAUSS] {
    let hl = material.history_len();
    let small = material.kinematics() == Kinematics::Small;
    let vol = material.volumetric();
    let mut theta_m1 = 0.0;
    let mut hs = [Matrix3::zeros(); N_GAUSS];
    let mut jm1s = [0.0; N_GAUSS];
    for g in 0..N_GAUSS {
        hs[g] = geom.displacement_gradient(g, u);
        jm1s[g] = volume_change(&hs[g], small);
        theta_m1 += jm1s[g] * geom.dv[g];
    }
    theta_m1 /= geom.volume;
    let mut stack = [0.0; 64];
    let mut heap = vec![];
    let scratch: &mut [f64] = if hl <= stack.len() {
        &mut stack[..hl]
    } else {
        heap.resize(hl, 0.0);
        &mut heap
    };
    let mut out = [(1.0, Matrix3::zeros()); N_GAUSS];
    for (g, o) in out.iter_mut().enumerate() {
        let f = hs[g] + Matrix3::identity();
        let (_, iso_stress) =
            material.isochoric_stress(&f, step, &history_old[g * hl..(g + 1) * hl], scratch);
        let jm1 = jm1s[g];
        let j = 1.0 + jm1;
        let p = if formulation == Formulation::MeanDilatation {
            vol.eval_jm1(theta_m1).1
        } else {
            vol.eval_jm1(jm1).1
        };
        if small {
            let s: Vector6<f64> = iso_stress + tensor::identity_voigt() * p;
            *o = (j, tensor::from_voigt_stress(&s));
        } else {
            let sigma_iso = tensor::cauchy_from_pk2(&f, &iso_stress);
            *o = (j, sigma_iso + Matrix3::identity() * p);
        }
    }
    out
}
