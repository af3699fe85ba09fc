//! Model Exchange of the laryngoscopy model: the viscoelastic internal
//! variables as continuous states, their derivatives from the current
//! equilibrium.
//!
//! # The states
//! The viscoelastic material ([`crate::engine::material::SimoViscoelastic`]) stores
//! per Gauss point **H**ᵢ (6 Voigt components per Prony term), then **S**₀,
//! the last instantaneous isochoric PK2 stress, with
//! **S**_iso = g∞ **S**₀ + Σ gᵢ **H**ᵢ and, over a step,
//! **H**ᵢⁿ⁺¹ = aᵢ **H**ᵢⁿ + γᵢ (**S**₀ⁿ⁺¹ − **S**₀ⁿ). With
//! **Q**ᵢ = **S**₀ − **H**ᵢ the continuous model is
//!
//! ```text
//! dQᵢ/dt = (S₀(u) − Qᵢ)/τᵢ,     S_iso = S₀ − Σᵢ gᵢ Qᵢ,
//! ```
//!
//! and the displacement **u** is the quasi-static equilibrium of the current
//! load and **Q** (an algebraic constraint solved inside the FMU). These
//! **Q** are the Model Exchange states.
//!
//! # A reduced set of fixed size
//! Per Gauss point there would be 6 × 8 × 280 = 13 440 states at refinement
//! 1, more when refined; fmpy's CVode uses a dense Jacobian by difference
//! quotients (one right-hand side per state per Jacobian), and FMI 2.0 fixes
//! the number of states in `modelDescription.xml`, whatever `material` and
//! `mesh_refinement`. The FMU therefore uses one **Q** (6 Voigt
//! components, Pa) per *zone*: the tongue's parametric block (dorsum ×
//! width × depth) is divided into [`ZONES`] = 7 × 8 × 10 zones, so at
//! refinement 1 a zone is the upper or the lower half (in depth) of a brick,
//! holding its 4 Gauss points on that side; at refinement r the Gauss
//! points of the r³ child bricks in that half share it, and a patient file
//! with another grid maps each Gauss point to the zone containing its
//! parametric position. Every Gauss point of a zone shares its **Q**; its
//! derivative uses the zone's volume-weighted mean of **S**₀:
//!
//! ```text
//! dQ_z/dt = (⟨S₀⟩_z − Q_z)/τ,   ⟨S₀⟩_z = Σ_{gp ∈ z} S₀ dV / Σ_{gp ∈ z} dV.
//! ```
//!
//! Because the evolution is linear, the zone's **Q** is exactly the mean of
//! the per-Gauss-point **Q** the full model would carry; what the reduction
//! loses is the variation of **Q** inside a zone (the relaxation of the
//! bending stress inside a brick). Measured against Co-Simulation (easy
//! case, built-in 35-N curve, τ = 11 s, g∞ = 0.7, 1-s outputs; the ignored
//! test `zoning_accuracy` integrates the reduced model with 0.1-s Heun
//! steps, fmpy's CVode gives the same figures), the largest deviation of
//! the view is, of max|view| = 1.77 cm:
//!
//! | zones | states | max \|Δ view\| | of max\|view\| | calibrated default (session 10) |
//! |---|---:|---:|---:|---:|
//! | 14 × 16 × 10 (one per Gauss point) | 13 440 | 0.0072 mm | 0.04 % | 0.017 mm, 0.09 % |
//! | 7 × 8 × 10 (half bricks in depth, **used**) | 3 360 | 0.122 mm | 0.69 % | 0.436 mm, **2.47 %** |
//! | 14 × 8 × 5 / 7 × 16 × 5 (half bricks along / across) | 3 360 | 0.169 / 0.173 mm | 0.95 / 0.98 % | 0.616 / 0.771 mm, 3.48 / 4.36 % |
//! | 7 × 8 × 5 (one per brick) | 1 680 | 0.224 mm | 1.27 % | 0.879 mm, 4.98 % |
//! | 4 × 4 × 5 | 480 | 0.561 mm | 3.2 % | 1.61 mm, 9.1 % |
//! | 2 × 2 × 2 | 48 | 1.17 mm | 6.6 % | 4.06 mm, 23 % |
//!
//! The first columns are for `plausible-v1-faded`, the default when the
//! zoning was chosen; the last for the calibrated default (max|view|
//! 1.77 cm as well; Co-Simulation 1-s against 0.1-s steps 0.017 mm), which
//! bends more inside a brick: the used zoning is still the best of the
//! 3 360-state sets, but 2.5 % from Co-Simulation, above the 1 % target
//! (HARDENING.md). `zoning_accuracy` runs on the default patient.
//!
//! (Co-Simulation itself, 1-s against 0.1-s steps: 0.0072 mm; the
//! per-Gauss-point set reproduces it, which validates the frozen-state
//! equilibrium.) The split in depth is the best of the 3 360-state sets, as
//! the tongue bends through its depth under the blade. fmpy's CVode run of
//! the used set takes 3.8 s on the shared 2-core machine (median of 3,
//! `scripts/me_speed.py --protocol builtin`; 17.5 s before the
//! difference-quotient columns were made free by [`STATE_RESOLUTION`]:
//! the dense Jacobian costs one right-hand side per state; with the
//! full-Newton solver of before the quasi-Newton one it took 38–114 s); the 13 440-state set would need a dense
//! 13 440² Jacobian (1.4 GB) and is not offered.
//!
//! The model has one Prony term (τ = `relaxation_time`, g = 1 − g∞). For
//! the elastic materials (linear, Mooney-Rivlin, St Venant–Kirchhoff) the
//! states exist (their number is fixed) but are inert: value 0, derivative
//! 0 — the elastic materials have no active states. With
//! `relaxation_strength` = g₁ > 0 an elastic material carries the same
//! single Prony term (τ = `relaxation_time`, g = g₁, the same history
//! layout **H**, **S**₀; for the small-strain material 1 on its deviatoric
//! stress), and its states are active and evolve by the same equations:
//! Model Exchange works for it unchanged.
//!
//! # The equilibrium at frozen states
//! With the existing material and solver, unchanged: each Gauss point's
//! history is set to **H** := −**Q**_z and **S**₀ := 0 and an increment with
//! Δt = 0 is solved ([`Model::step`] to the current time). For Δt = 0,
//! a = γ = 1, so the material computes **H**ⁿ⁺¹ = **S**₀(u) − **Q**, the
//! stress **S**₀ − g **Q** and the tangent ℂ₀ — exactly the frozen-**Q**
//! problem. **S**₀ per Gauss point is read back from the updated history
//! (its last 6 components), and **S**₀ − **H**ⁿ⁺¹ = **Q** still holds there,
//! so the model's history always encodes the current states. Newton starts
//! from the last equilibrium; when a jump in load or states is too large
//! for one Newton solve, the change is split in halves (continuation) up to
//! [`MAX_CONTINUATION_DEPTH`] times.

use crate::error::{Error, Result};
use crate::model::{Model, Outputs};

/// Zones of the reduced state set along the tongue grid's three directions
/// (dorsum, width, depth): at refinement 1, the two halves in depth of each
/// of the 7 × 8 × 5 bricks (module documentation).
pub const ZONES: [usize; 3] = [7, 8, 10];

/// Voigt components per zone.
pub const COMPONENTS: usize = 6;

/// Number of Model Exchange continuous states: 6 per zone.
pub const fn state_count() -> usize {
    COMPONENTS * ZONES[0] * ZONES[1] * ZONES[2]
}

/// Nominal value of a state, Pa (a stress scale of the tongue under the
/// blade: its viscous stresses are of order 10² to 10⁴ Pa), so that CVode's
/// absolute tolerance (nominal × relative tolerance) is meaningful.
pub const STATE_NOMINAL: f64 = 1.0e3;

/// Resolution of the states of one equilibrium: at the same time and load,
/// states x with Σᵢ |xᵢ − x̂ᵢ| / (|x̂ᵢ| + [`STATE_NOMINAL`]) ≤
/// `STATE_RESOLUTION` from the states x̂ an equilibrium was solved for are
/// given that equilibrium's displacements (and outputs), and derivatives
/// (⟨S₀⟩_z − Q_z)/τ with their own Q_z. At fixed **u** the residual is
/// affine in **Q** (stress **S**₀ − g**Q**), so such a change moves the
/// residual by a few 1e-8 of a zone's viscous force, at the Newton
/// tolerance (1e-9 of the reference force): a full solve accepts the old
/// displacements at its first test or corrects them by one iteration far
/// below their resolution. CVode's difference-quotient Jacobian perturbs
/// one state by √ε ≈ 1.5e-8 of it, so its 3360 columns per Jacobian cost
/// no equilibrium solve. The unit test
/// `within_resolution_is_what_a_full_solve_gives` checks that the held
/// derivatives are a full solve's to 1e-9 of their largest value (one
/// state at 1.5e-8 and at the bound, all states together at the bound).
/// The bound was 1e-7 until the calibrated patient became the default
/// (issue 10): it deforms 4 times more, and at 1e-7 the held derivatives
/// differed from a full solve's by 1.1e-9 of their largest value.
pub const STATE_RESOLUTION: f64 = 5.0e-8;

/// Whether `x` is within [`STATE_RESOLUTION`] of `solved` (see there).
pub fn within_resolution(solved: &[f64], x: &[f64]) -> bool {
    solved.len() == x.len()
        && solved
            .iter()
            .zip(x)
            .map(|(a, b)| (a - b).abs() / (a.abs() + STATE_NOMINAL))
            .sum::<f64>()
            <= STATE_RESOLUTION
}

/// Halvings of a load or state jump tried when one Newton solve fails.
pub const MAX_CONTINUATION_DEPTH: usize = 6;

/// Names of the six Voigt components of a zone's state.
pub const COMPONENT_NAMES: [&str; 6] = ["xx", "yy", "zz", "xy", "yz", "xz"];

impl Model {
    /// Whether the material has active Model Exchange states: material 3,
    /// or another one with `relaxation_strength` > 0 (the same single Prony
    /// term of time `relaxation_time` and the same history layout).
    pub fn has_active_states(&self) -> bool {
        self.parameters().relaxes()
    }

    /// Per Gauss point (element by element), its zone in a division of the
    /// tongue's parametric block into `zones`: the zone containing the
    /// point's parametric position.
    pub(crate) fn gauss_zones(&self, zones: [usize; 3]) -> Vec<usize> {
        let base = self.patient().tongue.elements;
        let r = self.parameters().mesh_refinement;
        let n = base.map(|c| c * r);
        let gps = crate::engine::reference_cell::gauss_points();
        let mut out = Vec::with_capacity(n[0] * n[1] * n[2] * gps.len());
        let zone = |i: usize, xi: f64, n: usize, z: usize| {
            let f = (i as f64 + 0.5 * (1.0 + xi)) / n as f64;
            ((f * z as f64) as usize).min(z - 1)
        };
        for k in 0..n[2] {
            for j in 0..n[1] {
                for i in 0..n[0] {
                    for g in &gps {
                        let (a, b, c) = (
                            zone(i, g[0], n[0], zones[0]),
                            zone(j, g[1], n[1], zones[1]),
                            zone(k, g[2], n[2], zones[2]),
                        );
                        out.push(a + zones[0] * (b + zones[1] * c));
                    }
                }
            }
        }
        out
    }

    fn gauss_layout(&self) -> (usize, usize) {
        // (history length per Gauss point, Gauss points per element)
        let s = &self.solver;
        let per_element = s.element_history(0).len();
        let gp = s.element_geometry(0).dv.len();
        (per_element / gp, gp)
    }

    /// Per zone and Voigt component, the volume-weighted mean over the
    /// zone's Gauss points of `value(history of the point, component)`.
    fn zone_means(&self, zones: [usize; 3], value: impl Fn(&[f64], usize) -> f64) -> Vec<f64> {
        let nz = zones[0] * zones[1] * zones[2];
        let mut x = vec![0.0; COMPONENTS * nz];
        let (hl, ngp) = self.gauss_layout();
        let gz = self.gauss_zones(zones);
        let mut vol = vec![0.0; nz];
        for (e, zs) in gz.chunks(ngp).enumerate() {
            let dv = &self.solver.element_geometry(e).dv;
            for (g, (&w, &z)) in dv.iter().zip(zs).enumerate() {
                let off = (e * ngp + g) * hl;
                let h = &self.state.history[off..off + hl];
                for c in 0..COMPONENTS {
                    x[COMPONENTS * z + c] += w * value(h, c);
                }
                vol[z] += w;
            }
        }
        for z in 0..nz {
            for c in 0..COMPONENTS {
                x[COMPONENTS * z + c] /= vol[z];
            }
        }
        x
    }

    /// The states encoded in the current history: per zone the
    /// volume-weighted mean of **S**₀ − **H** (equal to the zone's **Q** at
    /// a Model Exchange equilibrium); zeros for the elastic materials.
    pub fn me_states_with(&self, zones: [usize; 3]) -> Vec<f64> {
        if !self.has_active_states() {
            return vec![0.0; COMPONENTS * zones[0] * zones[1] * zones[2]];
        }
        let hl = self.gauss_layout().0;
        self.zone_means(zones, |h, c| h[hl - 6 + c] - h[c])
    }

    /// [`Model::me_states_with`] for the FMU's [`ZONES`].
    pub fn me_states(&self) -> Vec<f64> {
        self.me_states_with(ZONES)
    }

    /// The derivatives of the states at the current equilibrium:
    /// (⟨S₀⟩_z − Q_z)/τ; zeros for the elastic materials.
    pub fn me_derivatives_with(&self, zones: [usize; 3]) -> Vec<f64> {
        if !self.has_active_states() {
            return vec![0.0; COMPONENTS * zones[0] * zones[1] * zones[2]];
        }
        let tau = self.parameters().relaxation_time_s;
        let q = self.me_states_with(zones);
        let hl = self.gauss_layout().0;
        let s0 = self.zone_means(zones, |h, c| h[hl - 6 + c]);
        s0.iter().zip(&q).map(|(s, q)| (s - q) / tau).collect()
    }

    /// Per zone of `zones` and Voigt component, the volume-weighted mean
    /// ⟨S₀⟩_z of the instantaneous isochoric stress at the current
    /// equilibrium (Pa), so that dQ_z/dt = (⟨S₀⟩_z − Q_z)/τ for any states
    /// Q that this equilibrium holds for; zeros for the elastic materials.
    pub fn me_stress_means_with(&self, zones: [usize; 3]) -> Vec<f64> {
        if !self.has_active_states() {
            return vec![0.0; COMPONENTS * zones[0] * zones[1] * zones[2]];
        }
        let hl = self.gauss_layout().0;
        self.zone_means(zones, |h, c| h[hl - 6 + c])
    }

    /// [`Model::me_stress_means_with`] for the FMU's [`ZONES`].
    pub fn me_stress_means(&self) -> Vec<f64> {
        self.me_stress_means_with(ZONES)
    }

    /// [`Model::me_derivatives_with`] for the FMU's [`ZONES`].
    pub fn me_derivatives(&self) -> Vec<f64> {
        self.me_derivatives_with(ZONES)
    }

    /// One Newton solve of the equilibrium at time `t`, load `force` and
    /// frozen states `x` (ignored for the elastic materials), from the
    /// current displacements; `gz` is [`Model::gauss_zones`] of the zoning.
    /// On failure the model is left as it was.
    fn me_solve_once(&mut self, t: f64, x: &[f64], force: f64, gz: &[usize]) -> Result<()> {
        let history = if self.has_active_states() {
            let (hl, _) = self.gauss_layout();
            let mut history = vec![0.0; self.state.history.len()];
            for (h, &z) in history.chunks_exact_mut(hl).zip(gz) {
                // one Prony term: H := −Q, S₀ := 0
                for c in 0..COMPONENTS {
                    h[c] = -x[COMPONENTS * z + c];
                }
            }
            history
        } else {
            self.state.history.clone()
        };
        // what a failed solve puts back (u is left unchanged by one)
        let (time0, start0, scales0) = (self.state.time, self.state.step_start, self.state.scales);
        self.solver.set_state(t, &self.state.u, &history)?;
        self.state.time = t;
        self.state.step_start = t;
        let history0 = std::mem::replace(&mut self.state.history, history);
        match self.step(t, force) {
            Ok(_) => Ok(()),
            Err(e) => {
                self.solver.set_state(time0, &self.state.u, &history0)?;
                self.solver.set_convergence_scales(scales0);
                self.state.time = time0;
                self.state.step_start = start0;
                self.state.scales = scales0;
                self.state.history = history0;
                Err(e)
            }
        }
    }

    /// The Model Exchange equilibrium at time `t`, states `x` (Pa, 6 per
    /// zone of `zones`) and blade load `force` (N): afterwards the outputs
    /// are those of that equilibrium and [`Model::me_derivatives_with`]
    /// gives the state derivatives. A jump too large for one Newton solve
    /// is split in halves (at most [`MAX_CONTINUATION_DEPTH`] levels). On
    /// failure the model is left as it was.
    pub fn me_equilibrium_with(
        &mut self,
        t: f64,
        x: &[f64],
        force: f64,
        zones: [usize; 3],
    ) -> Result<&Outputs> {
        let n = COMPONENTS * zones[0] * zones[1] * zones[2];
        if x.len() != n {
            return Err(Error::invalid(
                "continuous states",
                x.len(),
                format!("{n} values"),
            ));
        }
        if let Some(k) = x.iter().position(|v| !v.is_finite()) {
            return Err(Error::invalid(
                "continuous states",
                format!("x[{k}] = {}", x[k]),
                "finite values",
            ));
        }
        if !t.is_finite() {
            return Err(Error::invalid("time", t, "a finite time"));
        }
        self.me_check_friction()?;
        let gz = self.gauss_zones(zones);
        // the whole change in one solve (the usual case: an integrator's
        // steps are small), then continuation
        if self.me_solve_once(t, x, force, &gz).is_ok() {
            return Ok(self.outputs());
        }
        // the failed solve left the model as it was
        let x0 = self.me_states_with(zones);
        let f0 = self.force();
        let saved = self.snapshot();
        // Continuation from (x0, f0) to (x, force): s in (0, 1].
        let mut done = 0.0_f64;
        let mut h = 0.5_f64;
        let min_h = 0.5_f64.powi(MAX_CONTINUATION_DEPTH as i32);
        while done < 1.0 {
            let s = (done + h).min(1.0);
            let xs: Vec<f64> = x0.iter().zip(x).map(|(a, b)| a + s * (b - a)).collect();
            let xs = if s == 1.0 { x.to_vec() } else { xs };
            let fs = if s == 1.0 {
                force
            } else {
                f0 + s * (force - f0)
            };
            match self.me_solve_once(t, &xs, fs, &gz) {
                Ok(()) => {
                    done = s;
                    h = (2.0 * h).min(1.0);
                }
                Err(e) => {
                    h *= 0.5;
                    if h < min_h {
                        self.restore(&saved)?;
                        return Err(e);
                    }
                }
            }
        }
        Ok(self.outputs())
    }

    /// Model Exchange has no slip rate: its equilibria are zero-time steps
    /// of a quasi-static tongue (the viscous states carry the time), so the
    /// rate-dependent blade friction cannot act there. A model with
    /// `blade_friction_coefficient` > 0 is refused instead of silently
    /// solved frictionless.
    pub fn me_check_friction(&self) -> Result<()> {
        let mu = self.parameters().blade_friction_coefficient;
        if mu > 0.0 {
            return Err(Error::invalid(
                "blade_friction_coefficient",
                mu,
                "0 under Model Exchange: blade friction depends on the slip rate over a \
                 time step, which the Model Exchange equilibria (zero-time steps) do not \
                 have; use Co-Simulation for a model with friction",
            ));
        }
        Ok(())
    }

    /// [`Model::me_equilibrium_with`] for the FMU's [`ZONES`].
    pub fn me_equilibrium(&mut self, t: f64, x: &[f64], force: f64) -> Result<&Outputs> {
        self.me_equilibrium_with(t, x, force, ZONES)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::anatomy::Patient;
    use crate::model::{MaterialKind, ModelParameters};

    fn visco() -> ModelParameters {
        ModelParameters {
            material: MaterialKind::Viscoelastic,
            ..ModelParameters::default()
        }
    }

    /// At zero states and the same load, the Model Exchange equilibrium of
    /// an elastic material is the Co-Simulation one, and the states are
    /// inert.
    #[test]
    fn elastic_states_are_inert() {
        let mut cs = Model::new(Patient::default(), ModelParameters::default()).unwrap();
        let o_cs = *cs.step(1.0, 10.0).unwrap();
        let mut me = Model::new(Patient::default(), ModelParameters::default()).unwrap();
        let x = vec![0.0; state_count()];
        let o_me = *me.me_equilibrium(1.0, &x, 10.0).unwrap();
        assert!(
            (o_me.view_m - o_cs.view_m).abs() <= 1e-9,
            "{o_me:?} {o_cs:?}"
        );
        assert!(me.me_derivatives().iter().all(|&d| d == 0.0));
        assert!(me.me_states().iter().all(|&d| d == 0.0));
    }

    /// The history encodes the frozen states after a solve, and Q = 0 with
    /// the load applied suddenly is the instantaneous elastic response
    /// (a Co-Simulation step of Δt → 0 from rest).
    #[test]
    fn frozen_states_round_trip_and_instantaneous_response() {
        let mut m = Model::new(Patient::default(), visco()).unwrap();
        let x = vec![0.0; state_count()];
        let o = *m.me_equilibrium(0.0, &x, 10.0).unwrap();
        let mut mr = Model::new(Patient::default(), ModelParameters::default()).unwrap();
        let o_mr = *mr.step(0.0, 10.0).unwrap();
        assert!((o.view_m - o_mr.view_m).abs() <= 1e-9);
        let d = m.me_derivatives();
        assert!(d.iter().any(|&v| v.abs() > 0.0));
        // non-zero states survive the solve exactly in the history
        let x2: Vec<f64> = d.iter().map(|v| v * 0.5).collect();
        m.me_equilibrium(0.5, &x2, 12.0).unwrap();
        let back = m.me_states();
        for (a, b) in back.iter().zip(&x2) {
            assert!((a - b).abs() <= 1e-9 * (1.0 + b.abs()), "{a} {b}");
        }
    }

    /// States within [`STATE_RESOLUTION`] of a solved equilibrium: a full
    /// solve there accepts the old displacements at its first convergence
    /// test (no Newton iteration; the old default patient), or corrects them
    /// by one iteration that moves them by less than 1e-10 of their largest
    /// value (the calibrated default, which deforms 4 times more: 1.4e-13 m
    /// of 2 cm at 1.5e-8 on state 17), so the held equilibrium with the new
    /// states' derivatives (⟨S₀⟩ − Q)/τ, which the FMU returns without a
    /// solve, is what a full solve gives. Checked at CVode's
    /// difference-quotient size (1.5e-8 relative) and at the bound, one
    /// state and all states sharing it, loaded and deformed (20 N, relaxed
    /// states).
    #[test]
    fn within_resolution_is_what_a_full_solve_gives() {
        let mut m = Model::new(Patient::default(), visco()).unwrap();
        let n = state_count();
        m.me_equilibrium(0.0, &vec![0.0; n], 20.0).unwrap();
        let x: Vec<f64> = m.me_derivatives().iter().map(|d| 3.0 * d).collect();
        m.me_equilibrium(3.0, &x, 20.0).unwrap();
        let s0 = m.me_stress_means();
        let tau = m.parameters().relaxation_time_s;
        let scale = m
            .me_derivatives()
            .iter()
            .fold(0.0_f64, |a, d| a.max(d.abs()));
        assert!(scale > 0.0);
        let u0 = m.state.u.clone();
        for (rel, which) in [
            (1.5e-8, Some(17)),
            (1.5e-8, Some(2000)),
            // (just inside the bound, against rounding)
            (0.999 * STATE_RESOLUTION, Some(17)),
            (0.999 * STATE_RESOLUTION, None),
        ] {
            let mut xp = x.clone();
            let moved = if which.is_some() { 1.0 } else { n as f64 };
            for (k, v) in xp.iter_mut().enumerate() {
                if which.is_none_or(|j| j == k) {
                    let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
                    *v += sign * rel / moved * (v.abs() + STATE_NOMINAL);
                }
            }
            assert!(within_resolution(&x, &xp));
            let snap = m.snapshot();
            let full = &mut m;
            let it0 = full.solver.stats.iterations;
            full.me_equilibrium(3.0, &xp, 20.0).unwrap();
            let iterations = full.solver.stats.iterations - it0;
            let d_full = full.me_derivatives();
            let d_held: Vec<f64> = s0.iter().zip(&xp).map(|(s, q)| (s - q) / tau).collect();
            let dev = d_full
                .iter()
                .zip(&d_held)
                .fold(0.0_f64, |a, (p, q)| a.max((p - q).abs()));
            let du = full
                .state
                .u
                .iter()
                .zip(&u0)
                .fold(0.0_f64, |a, (p, q)| a.max((p - q).abs()));
            eprintln!(
                "rel {rel:e}, state {which:?}: {iterations} Newton iterations, \
                 max |u change| {du:.3e} m, max |dx/dt full - held| {dev:.3e} \
                 (of max |dx/dt| {scale:.3e})"
            );
            // the full solve accepts the held displacements, or corrects
            // them by one iteration far below the solution's resolution
            let u_scale = u0.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            assert!(
                iterations <= 1 && du <= 1e-10 * u_scale,
                "a full solve iterated {iterations} times and moved u by {du:e} m at rel {rel:e}"
            );
            assert!(dev <= 1e-9 * scale, "{dev:e}");
            m.restore(&snap).unwrap();
        }
    }

    /// relaxation_strength = 0.3 (τ = 5 s) on materials 1 and 2: the states
    /// are active and Model Exchange follows Co-Simulation. Load 20 N
    /// suddenly at t = 0 (Q = 0: the instantaneous elastic response; in
    /// Co-Simulation a step of Δt = 0), then hold for 5 s; Model Exchange
    /// integrates the states with Heun's method (0.25-s steps), Co-Simulation
    /// steps 0.25 s. Both creep by more than 1 % of the blade angle. With one
    /// state set per Gauss point (14 × 16 × 10 zones) the creep agrees to
    /// 0.1 % (measured 0.01 %: the physics of the states is the
    /// Co-Simulation one); with the FMU's reduced [`ZONES`] to 10 %
    /// (measured 5.5 % and 5.9 %: the zoning error of the module
    /// documentation, which on this difference of two angles is larger than
    /// on the view).
    #[test]
    fn relaxation_strength_states_follow_co_simulation() {
        for material in [MaterialKind::Linear, MaterialKind::MooneyRivlin] {
            let p = ModelParameters {
                material,
                relaxation_strength: 0.3,
                relaxation_time_s: 5.0,
                ..ModelParameters::default()
            };
            let dt = 0.25;
            let mut cs = Model::new(Patient::default(), p.clone()).unwrap();
            let cs0 = cs.step(0.0, 20.0).unwrap().blade_angle_rad;
            let mut cs_end = cs0;
            for k in 1..=20 {
                cs_end = cs.step(k as f64 * dt, 20.0).unwrap().blade_angle_rad;
            }
            let creep_cs = cs_end - cs0;
            assert!(creep_cs > 0.01 * cs0, "{material:?}: {cs0} -> {cs_end}");
            for (zones, tol) in [([14, 16, 10], 1e-3), (ZONES, 0.1)] {
                let mut me = Model::new(Patient::default(), p.clone()).unwrap();
                assert!(me.has_active_states());
                let n = COMPONENTS * zones[0] * zones[1] * zones[2];
                let mut x = vec![0.0; n];
                let me0 = me
                    .me_equilibrium_with(0.0, &x, 20.0, zones)
                    .unwrap()
                    .blade_angle_rad;
                assert!((me0 - cs0).abs() <= 1e-9 * cs0, "{me0} {cs0}");
                for k in 1..=20 {
                    let t0 = (k - 1) as f64 * dt;
                    me.me_equilibrium_with(t0, &x, 20.0, zones).unwrap();
                    let d1 = me.me_derivatives_with(zones);
                    let xp: Vec<f64> = x.iter().zip(&d1).map(|(a, b)| a + dt * b).collect();
                    me.me_equilibrium_with(t0 + dt, &xp, 20.0, zones).unwrap();
                    let d2 = me.me_derivatives_with(zones);
                    for i in 0..n {
                        x[i] += 0.5 * dt * (d1[i] + d2[i]);
                    }
                }
                let me_end = me
                    .me_equilibrium_with(5.0, &x, 20.0, zones)
                    .unwrap()
                    .blade_angle_rad;
                let creep_me = me_end - me0;
                let rel = (creep_me - creep_cs).abs() / creep_cs;
                eprintln!(
                    "{material:?}, zones {zones:?}: creep over 5 s: CS {creep_cs:.6e} rad, \
                     ME {creep_me:.6e} rad ({:.2} % apart)",
                    100.0 * rel
                );
                assert!(rel < tol, "{material:?}, zones {zones:?}: {rel:e}");
            }
        }
    }

    /// Accuracy of the reduced state set against Co-Simulation (explicit
    /// Heun integration of the states with 0.1-s steps, built-in 35-N
    /// curve, τ = 11 s); prints the view deviation for several zonings
    /// (the table of the module documentation).
    #[test]
    #[ignore]
    fn zoning_accuracy() {
        let zonings: Vec<[usize; 3]> = vec![
            [14, 16, 10],
            [7, 8, 10],
            [14, 8, 5],
            [7, 16, 5],
            [7, 8, 5],
            [4, 4, 5],
            [2, 2, 2],
        ];
        let p = visco();
        let cs_run = |sub: usize| {
            let mut cs = Model::new(Patient::default(), p.clone()).unwrap();
            let mut v = vec![cs.outputs().view_m];
            for k in 1..=17 * sub {
                let t = k as f64 / sub as f64;
                let o = cs
                    .step(t, 35.0 * crate::model::loading::paper_shape(t))
                    .unwrap();
                if k % sub == 0 {
                    v.push(o.view_m);
                }
            }
            v
        };
        let views_cs = cs_run(1);
        for sub in [4, 10] {
            let fine = cs_run(sub);
            let dev = fine
                .iter()
                .zip(&views_cs)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            eprintln!("CS dt = 1/{sub} s vs 1 s: max |Δview| {dev:.3e} m\n  {fine:?}");
        }
        for zones in zonings {
            let start = std::time::Instant::now();
            let mut m = Model::new(Patient::default(), p.clone()).unwrap();
            let n = COMPONENTS * zones[0] * zones[1] * zones[2];
            let mut x = vec![0.0; n];
            let dt = 0.1;
            let mut views = vec![m.outputs().view_m];
            let f = |t: f64| 35.0 * crate::model::loading::paper_shape(t);
            let mut t = 0.0;
            for k in 1..=170 {
                m.me_equilibrium_with(t, &x, f(t), zones).unwrap();
                let d1 = m.me_derivatives_with(zones);
                let xp: Vec<f64> = x.iter().zip(&d1).map(|(a, b)| a + dt * b).collect();
                m.me_equilibrium_with(t + dt, &xp, f(t + dt), zones)
                    .unwrap();
                let d2 = m.me_derivatives_with(zones);
                for i in 0..n {
                    x[i] += 0.5 * dt * (d1[i] + d2[i]);
                }
                t = k as f64 * dt;
                if k % 10 == 0 {
                    views.push(m.me_equilibrium_with(t, &x, f(t), zones).unwrap().view_m);
                }
            }
            let scale = views_cs.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            let dev = views
                .iter()
                .zip(&views_cs)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            eprintln!(
                "zones {zones:?}: {n} states, max |Δview| {dev:.3e} m = {:.2} % of max|view| {scale:.3e}; {:.1} s",
                100.0 * dev / scale,
                start.elapsed().as_secs_f64()
            );
            eprintln!("  cs {views_cs:?}\n  me {views:?}");
        }
    }
}
