//! Stepping the model: a load increment solved in full, or linearised
//! (haptic-rate stepping), and the derivatives of the outputs with respect
//! to the blade force.

use super::*;
use crate::engine::problem::Curve;
use crate::engine::solver::SolverSettings;
use crate::error::{check_range, Divergence, Error, Result};
use serde::{Deserialize, Serialize};

/// Haptic-rate stepping: between full nonlinear solves, a step whose load
/// is close to that of the last full solve is taken as the linearisation
/// about that equilibrium, **u** = **u**ᵣ + (∂**u**/∂F)(F − Fᵣ), with
/// ∂**u**/∂F from the finite-element tangent at the equilibrium
/// ([`Solver::linear_response`]); every `max_steps`-th step, or when the
/// load has moved further than `max_force_change_n` from Fᵣ, the step is
/// solved in full (a correction from the linearised state, so errors do not
/// accumulate). The outputs of a linearised step are the first-order
/// expansion of the outputs at Fᵣ as well (their derivatives along
/// ∂**u**/∂F, as in [`Model::output_derivatives`]), so such a step costs
/// O(dofs), no element loop; Boolean outputs keep their values at Fᵣ. Elastic materials only: a viscoelastic model is always
/// solved in full, its history depending on the path, and so is a model
/// with blade friction (`blade_friction_coefficient` > 0). Off by default
/// (`max_steps` = 0); `larynx bench` measures the latency and the error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct LinearisedStepping {
    /// Most consecutive linearised steps between full solves (0 = off).
    pub max_steps: usize,
    /// Largest |F − Fᵣ| (N) a linearised step may take.
    pub max_force_change_n: f64,
}

/// The equilibrium a linearised step expands about (part of the state).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct Linearisation {
    force: f64,
    u: Vec<f64>,
    du_df: Vec<f64>,
    /// The outputs of the equilibrium and their derivatives ∂/∂F.
    outputs: Outputs,
    d_outputs: Outputs,
    steps: usize,
}

/// Most increment cuts of a step that starts past the cords (see
/// [`Error::Collapse`]).
pub const COLLAPSE_CUTS: usize = 4;

impl Model {
    /// Turns haptic-rate linearised stepping on or off (see
    /// [`LinearisedStepping`]); takes effect from the next full solve.
    pub fn set_linearised_stepping(&mut self, l: LinearisedStepping) -> Result<()> {
        check_range(
            "linearised_max_force_change",
            l.max_force_change_n,
            0.0,
            1e4,
            (false, false),
        )?;
        self.linearised = l;
        if l.max_steps == 0 {
            self.state.linearisation = None;
        }
        Ok(())
    }

    /// Replaces the nonlinear solver's settings (tolerances, full Newton or
    /// quasi-Newton; the model's default is [`SolverSettings::quasi_newton`]
    /// with a relative residual tolerance of 1e-8).
    pub fn set_solver_settings(&mut self, settings: SolverSettings) {
        self.solver.settings = settings;
    }

    /// The nonlinear solver's cumulative counters (tangent and residual
    /// assemblies, iterations, cuts).
    pub fn solver_stats(&self) -> crate::engine::solver::SolverStats {
        self.solver.stats
    }

    /// The nonlinear solver's settings.
    pub fn solver_settings(&self) -> SolverSettings {
        self.solver.settings
    }

    /// The linearised-stepping settings.
    pub fn linearised_stepping(&self) -> LinearisedStepping {
        self.linearised
    }

    /// ∂**f**_ext/∂F on all dofs: the two face loads act on the blade angle.
    pub(super) fn load_derivative(&self) -> Result<Vec<f64>> {
        let off = 3 * self.grid_nodes();
        let body = self.blade_body()?;
        let q = self.blade_angles();
        let mut df = vec![0.0; self.state.u.len()];
        for k in 0..2 {
            let p = body.point(q, &self.load_points[k]);
            let dir = body.direction(q, &(self.load_dirs[k] * 0.5));
            for j in 0..p.n {
                df[off + j] += p.jac[j].dot(&dir.x);
            }
        }
        Ok(df)
    }

    /// Whether linearised stepping applies to this model (on, elastic).
    fn linearising(&self) -> bool {
        self.linearised.max_steps > 0
            && !self.params.relaxes()
            && self.params.blade_friction_coefficient == 0.0
    }

    /// A linearised step to (t_end, force_end) if it is allowed; false when
    /// the step must be solved in full.
    fn linearised_step(&mut self, t_end: f64, force_end: f64) -> Result<bool> {
        if !self.linearising() {
            return Ok(false);
        }
        let Some(lin) = &self.state.linearisation else {
            return Ok(false);
        };
        let df = force_end - lin.force;
        if lin.steps >= self.linearised.max_steps || df.abs() > self.linearised.max_force_change_n {
            return Ok(false);
        }
        let mut lin = self.state.linearisation.take().expect("checked above");
        for ((u, a), b) in self.state.u.iter_mut().zip(&lin.u).zip(&lin.du_df) {
            *u = a + b * df;
        }
        if let Err(e) = self
            .solver
            .set_state(t_end, &self.state.u, &self.state.history)
        {
            self.state.linearisation = Some(lin);
            return Err(e);
        }
        lin.steps += 1;
        self.state.step_start = self.state.time;
        self.state.time = t_end;
        self.state.force = force_end;
        // the outputs to first order as well (no element loop); the Boolean
        // outputs keep their values at F_r
        let o = lin.outputs.combine(&lin.d_outputs, |a, b| a + b * df);
        self.outputs = Outputs {
            time_s: t_end,
            blade_force_n: force_end,
            max_penetration_m: o.max_penetration_m.max(0.0),
            newton_iterations: 0,
            converged: true,
            ..o
        };
        self.state.linearisation = Some(lin);
        Ok(true)
    }

    /// Derivatives of the continuous outputs with respect to the blade force
    /// at the current state (per N), for FMI directional derivatives. The
    /// displacement sensitivity comes from the finite-element tangent,
    /// **K** ∂**u**/∂F = ∂**f**_ext/∂F (exact, see
    /// [`Solver::linear_response`]); the outputs, geometric functions of
    /// **u**, are differentiated along it by central differences (step
    /// 1e-3 N). Integer and Boolean outputs get zero.
    pub fn output_derivatives(&mut self) -> Result<Outputs> {
        let df = self.load_derivative()?;
        let dt = (self.state.time - self.state.step_start).max(0.0);
        let du = self.solver.linear_response(dt, &df)?;
        self.outputs_along(&du)
    }

    /// Derivatives of the continuous outputs along a displacement
    /// sensitivity ∂**u**/∂F (central differences, step 1e-3 N).
    pub(super) fn outputs_along(&mut self, du: &[f64]) -> Result<Outputs> {
        let h = 1e-3;
        let base = self.state.clone();
        let eval = |m: &mut Self, s: f64| -> Result<Outputs> {
            let u: Vec<f64> = base.u.iter().zip(du).map(|(a, b)| a + s * h * b).collect();
            m.solver.set_state(base.time, &u, &base.history)?;
            m.state.u = u;
            m.compute_outputs(0, true)
        };
        let plus = eval(self, 1.0);
        let minus = eval(self, -1.0);
        self.solver.set_state(base.time, &base.u, &base.history)?;
        self.state = base;
        let (p, m) = (plus?, minus?);
        Ok(Outputs {
            time_s: self.state.time,
            blade_force_n: 1.0,
            view_beyond_cords: false,
            newton_iterations: 0,
            converged: true,
            ..p.combine(&m, |a, b| (a - b) / (2.0 * h))
        })
    }

    /// Advances to `t_end` with the blade load varying linearly from its
    /// current value to `force_end` (N). On failure (no convergence, bad
    /// input) the model is left exactly as it was.
    pub fn step(&mut self, t_end: f64, force_end: f64) -> Result<&Outputs> {
        check_range("blade_force", force_end, 0.0, 1e4, (false, false))?;
        if !(t_end >= self.state.time) || !t_end.is_finite() {
            return Err(Error::invalid(
                "time",
                t_end,
                format!("a finite time ≥ {}", self.state.time),
            ));
        }
        if self.linearised_step(t_end, force_end)? {
            return Ok(&self.outputs);
        }
        // The collapse test (below) is the tongue's, not the eye's: with a
        // prosthesis the view from its tip can stay below the cords while
        // the sight line from the bare incisors already runs past them (a
        // diagnostic: a failed line of sight here never fails the step).
        let bare = if self.outputs.view_beyond_cords {
            None
        } else {
            self.bare_incisor_view()
                .ok()
                .flatten()
                .filter(|v| v.beyond_cords)
        };
        let past_now = self.outputs.view_beyond_cords || bare.is_some();
        // once past the cords, a collapse stays a collapse: over the folded
        // tongue the sight line can come back below the cords (a blade
        // turned beyond 100°), which does not mean the tongue carries the
        // load again
        let past_cords_since = self
            .state
            .past_cords_since
            .or(past_now.then_some(self.state.time));
        let past_cords = past_cords_since.is_some();
        let (t0, f0) = (self.state.time, self.state.force);
        let (ids, dirs, pts) = (self.load_ids, self.load_dirs, self.load_points);
        let s = &mut self.solver;
        Self::set_load(s, ids, dirs, pts, (t0, f0), (t_end, force_end));
        // a transaction: on failure the solver's memory (kept
        // factorisation) is put back with the state, so that the
        // model continues exactly as if the step had not been tried
        s.checkpoint();
        // Past the cords the tongue is near its collapse: a step that finds
        // no equilibrium there is the tongue giving way, so a few cuts
        // suffice to tell (instead of the full budget, a minute or more).
        let settings = s.settings;
        if past_cords {
            s.settings.max_cuts = s.settings.max_cuts.min(COLLAPSE_CUTS);
        }
        let advanced = s.advance(t_end);
        s.settings = settings;
        let (iters, u, h) = match advanced {
            Ok(rep) => (rep.iterations(), s.u.clone(), s.history().to_vec()),
            Err(e) => {
                s.set_state(t0, &self.state.u, &self.state.history)?;
                s.set_convergence_scales(self.state.scales);
                s.rollback()?;
                return Err(match (e, past_cords_since) {
                    // a spent work budget says nothing about a collapse
                    (Error::NoConvergence { time, reason, .. }, Some(since))
                        if !matches!(reason, Divergence::IterationBudget { .. }) =>
                    {
                        Error::Collapse {
                            past_cords_since: since,
                            time,
                            force_n: f0
                                + (force_end - f0) * ((time - t0) / (t_end - t0)).clamp(0.0, 1.0),
                            last_time: t0,
                            view_cm: match &bare {
                                Some(v) => v.reported(&self.cords()) * 100.0,
                                None => self.outputs.view_m * 100.0,
                            },
                            from_bare_incisors: bare.is_some(),
                        }
                    }
                    (e, _) => e,
                });
            }
        };
        let old = std::mem::replace(
            &mut self.state,
            State {
                time: t_end,
                scales: s.convergence_scales(),
                step_start: t0,
                force: force_end,
                u,
                history: h,
                linearisation: None,
                past_cords_since,
            },
        );
        match self.compute_outputs(iters, true) {
            Ok(o) => {
                self.outputs = o;
                self.solver.commit();
                if self.linearising() {
                    // the expansion point of the next linearised steps; a
                    // failure here only means the next step is solved in full
                    let dt = (t_end - t0).max(0.0);
                    self.state.linearisation = None;
                    let lin = self
                        .load_derivative()
                        .and_then(|df| self.solver.linear_response_reform(dt, &df))
                        .and_then(|du_df| Ok((self.outputs_along(&du_df)?, du_df)));
                    self.state.linearisation = lin.ok().map(|(d_outputs, du_df)| Linearisation {
                        force: force_end,
                        u: self.state.u.clone(),
                        du_df,
                        outputs: self.outputs,
                        d_outputs,
                        steps: 0,
                    });
                }
                Ok(&self.outputs)
            }
            Err(e) => {
                self.solver.set_state(old.time, &old.u, &old.history)?;
                self.solver.set_convergence_scales(old.scales);
                self.solver.rollback()?;
                self.state = old;
                Err(e)
            }
        }
    }

    /// Runs the load curve (N) through the given output times, returning the
    /// outputs at t = 0 and at each time.
    pub fn run(&mut self, curve: &Curve, times: &[f64]) -> Result<Vec<Outputs>> {
        let mut out = vec![self.outputs];
        for &t in times {
            out.push(*self.step(t, curve.eval(t))?);
        }
        Ok(out)
    }
}
