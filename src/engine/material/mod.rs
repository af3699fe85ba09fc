//! Constitutive models behind one trait.
//!
//! # Conventions
//! * Total Lagrangian: every material receives the deformation gradient
//!   **F** at a quadrature point and returns the second Piola-Kirchhoff stress
//!   **S** and the material tangent ℂ = 2 ∂**S**/∂**C** = ∂**S**/∂**E**.
//! * Voigt order `[11, 22, 33, 12, 23, 13]`. Stresses are stored as tensor
//!   components; strains carry engineering shears (2E₁₂, …), so that
//!   `δS = D · δE` with `D[I][J] = ℂ_{ijkl}` for `I = (ij)`, `J = (kl)`.
//! * Every material is *uncoupled*: ψ(**C**) = ψ_iso(**C̄**) + U(J) with
//!   **C̄** = J^{-2/3} **C**. The isochoric part is evaluated at each Gauss
//!   point by [`Material::isochoric`]; the volumetric function U(J)
//!   ([`Volumetric`]) is evaluated by the element, either at each Gauss point
//!   (displacement formulation) or once per element on the mean dilatation
//!   θ = v/V (the Q1/P0 three-field formulation of Simo, Taylor and Pister 1985).
//! * The small-strain linear model uses the same split: the deviatoric
//!   stress 2μ dev **ε** from [`Material::isochoric`] and the volumetric
//!   stress K tr **ε** from [`Volumetric`] with θ = 1 + tr **ε**, which is
//!   the B-bar method (Hughes 1980) when θ is averaged over the element.
//! * St Venant–Kirchhoff ([`StVenantKirchhoff`]) is coupled; it supplies
//!   ψ_SVK(**C**) − U(J) as its Gauss-point part and the quadratic U(J), so
//!   that the displacement element is exactly SVK and the mean-dilatation
//!   element moves only the κ-part of the volume change onto θ (its module
//!   documentation). The elements' force and tangent are exact derivatives
//!   for any Gauss-point energy of **C**; they never use that it depends on
//!   **C̄** alone.

mod linear;
mod mooney_rivlin;
mod st_venant_kirchhoff;
pub mod tensor;
mod viscoelastic;
mod volumetric;
mod yeoh;

pub use linear::LinearElastic;
pub use mooney_rivlin::MooneyRivlin;
pub use st_venant_kirchhoff::{StVenantKirchhoff, UncoupledStVenantKirchhoff};
pub use viscoelastic::{PronyTerm, SimoViscoelastic};
pub use volumetric::{Volumetric, VolumetricKind};
pub use yeoh::Stiffened;

use nalgebra::{Matrix3, Matrix6, Vector6};

/// Second Piola-Kirchhoff stress (or Cauchy stress for small strain) in Voigt order.
pub type Stress = Vector6<f64>;
/// Material tangent ℂ in Voigt form (see the module conventions).
pub type Tangent = Matrix6<f64>;

/// Whether the element must use the finite-strain (total Lagrangian) or the
/// small-strain (linearised, reference configuration) kinematics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kinematics {
    /// Green-Lagrange strain, geometric stiffness, deformed-geometry loads.
    Finite,
    /// Infinitesimal strain ε = sym(∇u); no geometric stiffness.
    Small,
}

/// Response of the isochoric (deviatoric) part at one quadrature point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IsoResponse {
    /// Stored energy density ψ_iso; for viscoelastic materials the incremental
    /// potential of the step, whose derivative is the algorithmic stress.
    pub energy: f64,
    /// Isochoric second Piola-Kirchhoff stress **S**_iso.
    pub stress: Stress,
    /// Consistent tangent ℂ_iso = ∂**S**_iso/∂**E** (algorithmic for
    /// viscoelasticity, i.e. the derivative of the time-discrete update).
    pub tangent: Tangent,
}

/// Time step information handed to rate-dependent materials.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeStep {
    /// Step size Δt = t_{n+1} - t_n in seconds (0 for an instantaneous response).
    pub dt: f64,
}

/// A hyperelastic or viscoelastic material model, split as
/// ψ = ψ_iso(**C̄**) + U(J).
///
/// History variables live outside the material, in a flat `f64` array per
/// quadrature point (length [`Material::history_len`]): the element passes the
/// converged values of step n (`history_old`) and a buffer for step n+1
/// (`history_new`). The material never keeps mutable state itself, so one
/// instance serves every element and thread.
pub trait Material: Send + Sync + std::fmt::Debug {
    /// Short name for reports.
    fn name(&self) -> &'static str;

    /// Kinematics this material expects.
    fn kinematics(&self) -> Kinematics {
        Kinematics::Finite
    }

    /// Volumetric function U(J) with its bulk modulus.
    fn volumetric(&self) -> &Volumetric;

    /// Initial shear modulus μ₀ (small-strain limit of the instantaneous response).
    fn shear_modulus(&self) -> f64;

    /// Number of history variables per quadrature point.
    fn history_len(&self) -> usize {
        0
    }

    /// Initial (undeformed, relaxed) values of the history variables.
    fn init_history(&self, history: &mut [f64]) {
        debug_assert_eq!(history.len(), self.history_len());
    }

    /// Isochoric response at deformation gradient `f`, given the history of the
    /// last converged step; writes the updated history into `history_new`
    /// (ignored for elastic materials).
    fn isochoric(
        &self,
        f: &Matrix3<f64>,
        step: TimeStep,
        history_old: &[f64],
        history_new: &mut [f64],
    ) -> IsoResponse;

    /// Energy and stress of [`Material::isochoric`] without the tangent: the
    /// residual evaluations of a quasi-Newton iteration need no more. Writes
    /// the same `history_new`. The default drops the tangent of
    /// [`Material::isochoric`]; materials override it when the stress alone
    /// is much cheaper.
    fn isochoric_stress(
        &self,
        f: &Matrix3<f64>,
        step: TimeStep,
        history_old: &[f64],
        history_new: &mut [f64],
    ) -> (f64, Stress) {
        let r = self.isochoric(f, step, history_old, history_new);
        (r.energy, r.stress)
    }
}

/// A shared material is the material: the wrappers ([`Stiffened`],
/// [`SimoViscoelastic`]) take the model's `Arc<dyn Material>` as their base.
impl<T: Material + ?Sized> Material for std::sync::Arc<T> {
    fn name(&self) -> &'static str {
        (**self).name()
    }
    fn kinematics(&self) -> Kinematics {
        (**self).kinematics()
    }
    fn volumetric(&self) -> &Volumetric {
        (**self).volumetric()
    }
    fn shear_modulus(&self) -> f64 {
        (**self).shear_modulus()
    }
    fn history_len(&self) -> usize {
        (**self).history_len()
    }
    fn init_history(&self, history: &mut [f64]) {
        (**self).init_history(history)
    }
    fn isochoric(
        &self,
        f: &Matrix3<f64>,
        step: TimeStep,
        history_old: &[f64],
        history_new: &mut [f64],
    ) -> IsoResponse {
        (**self).isochoric(f, step, history_old, history_new)
    }
    fn isochoric_stress(
        &self,
        f: &Matrix3<f64>,
        step: TimeStep,
        history_old: &[f64],
        history_new: &mut [f64],
    ) -> (f64, Stress) {
        (**self).isochoric_stress(f, step, history_old, history_new)
    }
}

/// Full (coupled) response ψ, **S**, ℂ of a material at one point, with the
/// volumetric part evaluated at the local J (displacement formulation).
///
/// Finite strain:
/// **S** = **S**_iso + J U'(J) **C**⁻¹,
/// ℂ = ℂ_iso + J (U' + J U'') **C**⁻¹ ⊗ **C**⁻¹ − 2 J U' **C**⁻¹ ⊙ **C**⁻¹,
/// where (**A** ⊙ **A**)_{ijkl} = ½(A_ik A_jl + A_il A_jk).
///
/// Small strain: **σ** = **σ**_dev + U'(1 + tr **ε**) **I**,
/// ℂ = ℂ_dev + U'' **I** ⊗ **I**.
pub fn full_response(
    material: &dyn Material,
    f: &Matrix3<f64>,
    step: TimeStep,
    history_old: &[f64],
    history_new: &mut [f64],
) -> IsoResponse {
    let iso = material.isochoric(f, step, history_old, history_new);
    let vol = material.volumetric();
    match material.kinematics() {
        Kinematics::Finite => {
            let j = f.determinant();
            let c = f.transpose() * f;
            let cinv = match c.try_inverse() {
                Some(ci) if j > 0.0 => ci,
                // inverted or singular: no admissible response
                _ => Matrix3::from_element(f64::NAN),
            };
            let (u, du, ddu) = vol.eval(j);
            let ci = tensor::to_voigt_stress(&cinv);
            let stress = iso.stress + ci * (j * du);
            let tangent = iso.tangent + ci * ci.transpose() * (j * (du + j * ddu))
                - tensor::odot(&cinv) * (2.0 * j * du);
            IsoResponse {
                energy: iso.energy + u,
                stress,
                tangent,
            }
        }
        Kinematics::Small => {
            let theta = 1.0 + (f.trace() - 3.0);
            let (u, du, ddu) = vol.eval(theta);
            let m = tensor::identity_voigt();
            IsoResponse {
                energy: iso.energy + u,
                stress: iso.stress + m * du,
                tangent: iso.tangent + m * m.transpose() * ddu,
            }
        }
    }
}
