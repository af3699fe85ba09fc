//! # The anaesthetist's hand: a view-seeking force controller
//!
//! A model of the hand that holds the laryngoscope: it pushes the blade
//! harder while the view of the vocal cords is short of a target view, as
//! a human operator closes a loop on what they see. It is a plain,
//! pointer-free type with no FMI in it; the FMI 2.0 unit
//! `HandForceController` (`crate::fmi2::hand_force_controller`) wraps it.
//!
//! ## The law
//! With the view v (m; the tongue model's output `view`) and the target
//! view v* (`target_view`):
//!
//! * view error: e = v* − v (m; positive while the view is too short);
//! * PI demand: u = clamp(Kp·e + I, 0, F_max) (N), with
//!   `proportional_gain` Kp (N/m), the integrator I (N) and `force_limit`
//!   F_max (N). The hand only pushes (u ≥ 0) and never harder than F_max;
//! * integrator: dI/dt = Ki·e (`integral_gain` Ki, N/(m·s)), with
//!   **anti-windup by conditional integration**: the integrator is frozen
//!   while the unclamped demand v_u = Kp·e + I is saturated and e pushes it
//!   further into the saturation (v_u ≥ F_max and e > 0, or v_u ≤ 0 and
//!   e < 0). Chosen over back-calculation because it has no extra gain to
//!   tune and keeps I bounded by the limits: after a long saturation the
//!   demand leaves the limit as soon as e changes sign, instead of after
//!   the wound-up integral has been worked off. With e held over a
//!   substep, the integrator's trajectory is integrated exactly: it moves
//!   at Ki·e until v_u reaches the limit, and stops there;
//! * hand force F (N, the output `blade_force`): a first-order
//!   neuromuscular lag τ dF/dt = u − F (`neuromuscular_time_constant` τ,
//!   s; McRuer and Jex 1967: ≈ 0.1 s for the human operator), with the rate
//!   limited, |dF/dt| ≤ R (`force_rate_limit`, N/s): a rate-limited lag.
//!   τ = 0 means F follows u at the rate limit. Since u ∈ [0, F_max] and F
//!   starts in [0, F_max], F stays in [0, F_max].
//!
//! At the start, F = I = `initial_force` F₀ (≤ F_max): a hand already
//! pressing with F₀ keeps pressing while the view is on target (a
//! bumpless start: u = F₀ at e = 0).
//!
//! ## Integration
//! Within a step of length h ([`HandForceController::step`]) the view is
//! held. The step is cut into n = ⌈h / [`MAX_SUBSTEP`]⌉ equal substeps
//! δ = h/n ≤ 1 ms; over each, with u computed from the state at its start:
//!
//! 1. the lag exactly: F_lag = u + (F − u)·exp(−δ/τ) (F_lag = u for τ = 0);
//! 2. the rate limit: F ← F + clamp(F_lag − F, −R δ, R δ);
//! 3. the integrator exactly for the held e, stopped at the saturation
//!    boundary (above).
//!
//! For a constant demand the result is exact at every substep point (the
//! lag's exponential composes); when u moves with I within a step, the
//! error is first order in δ, so the results converge as h shrinks and do
//! not depend on how a master splits a step beyond the rounding of the
//! substeps (two steps of 0.05 s are the same 100 substeps of 1 ms as one
//! of 0.1 s). A zero-length step changes nothing.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// The longest internal substep, s.
pub const MAX_SUBSTEP: f64 = 1.0e-3;

/// The most internal substeps of one step, so that a step returns in
/// bounded time: h ≤ `MAX_SUBSTEPS` · [`MAX_SUBSTEP`] = 1,000 s (50 times
/// the default experiment's 20 s) takes at most 10⁶ substeps, about 50 ms.
/// A longer step is refused: with h = 1e300 (found by the `fmi_calls`
/// fuzzer) the count n = ⌈h/δ⌉ saturated to 2⁶⁴ and the step never
/// returned.
pub const MAX_SUBSTEPS: f64 = 1.0e6;

/// The parameters of the law (module documentation), SI units. The field
/// names are the FMU's variable names.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Parameters {
    /// Target view v*, m.
    pub target_view: f64,
    /// Proportional gain Kp, N/m.
    pub proportional_gain: f64,
    /// Integral gain Ki, N/(m·s).
    pub integral_gain: f64,
    /// Force limit F_max, N (> 0).
    pub force_limit: f64,
    /// Rate limit R of the force, N/s (> 0).
    pub force_rate_limit: f64,
    /// Neuromuscular time constant τ, s (≥ 0).
    pub neuromuscular_time_constant: f64,
    /// Initial force F₀ (and initial integrator), N, in [0, F_max].
    pub initial_force: f64,
}

impl Parameters {
    /// Checks the domain of the law: every value finite, Kp, Ki, τ, F_max,
    /// R ≥ 0 and 0 ≤ F₀ ≤ F_max; the error names the field.
    pub fn validate(&self) -> Result<()> {
        let finite = |name: &str, x: f64| {
            if x.is_finite() {
                Ok(())
            } else {
                Err(Error::invalid(name, x, "a finite number"))
            }
        };
        let at_least = |name: &str, x: f64, strict: bool| {
            let ok = if strict { x > 0.0 } else { x >= 0.0 };
            if ok && x.is_finite() {
                Ok(())
            } else {
                let what = if strict { "> 0" } else { "≥ 0" };
                Err(Error::invalid(name, x, format!("a finite number {what}")))
            }
        };
        finite("target_view", self.target_view)?;
        at_least("proportional_gain", self.proportional_gain, false)?;
        at_least("integral_gain", self.integral_gain, false)?;
        at_least("force_limit", self.force_limit, false)?;
        at_least("force_rate_limit", self.force_rate_limit, false)?;
        at_least(
            "neuromuscular_time_constant",
            self.neuromuscular_time_constant,
            false,
        )?;
        at_least("initial_force", self.initial_force, false)?;
        if self.initial_force > self.force_limit {
            return Err(Error::invalid(
                "initial_force",
                self.initial_force,
                format!("a force ≤ force_limit = {} N", self.force_limit),
            ));
        }
        Ok(())
    }
}

/// The state of the law: the integrator I and the force F, N.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Integrator I, N.
    pub integral: f64,
    /// Hand force F, N.
    pub force: f64,
}

/// The outputs at one instant (module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outputs {
    /// Hand force F, N.
    pub blade_force: f64,
    /// Saturated PI demand u, N.
    pub force_demand: f64,
    /// View error e = v* − v, m.
    pub view_error: f64,
    /// The unclamped demand Kp·e + I is at or above F_max.
    pub at_force_limit: bool,
}

/// The controller: its parameters and state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandForceController {
    parameters: Parameters,
    state: State,
}

fn finite_view(view: f64) -> Result<f64> {
    if view.is_finite() {
        Ok(view)
    } else {
        Err(Error::invalid("view", view, "a finite view, m"))
    }
}

impl HandForceController {
    /// A controller at its start: F = I = `initial_force`.
    pub fn new(parameters: Parameters) -> Result<Self> {
        parameters.validate()?;
        Ok(Self {
            parameters,
            state: State {
                integral: parameters.initial_force,
                force: parameters.initial_force,
            },
        })
    }

    /// A controller with `parameters` in `state` (a restored FMU state):
    /// the state must be finite with F in [0, F_max].
    pub fn with_state(parameters: Parameters, state: State) -> Result<Self> {
        let mut c = Self::new(parameters)?;
        c.set_state(state)?;
        Ok(c)
    }

    /// The parameters.
    pub fn parameters(&self) -> &Parameters {
        &self.parameters
    }

    /// Changes the parameters between steps (the state is kept); checked
    /// like [`HandForceController::new`], and a force limit below the
    /// current force is refused (naming `force_limit`). Unchanged on error.
    pub fn set_parameters(&mut self, parameters: Parameters) -> Result<()> {
        // initial_force only matters at the start
        let mut checked = parameters;
        checked.initial_force = checked.initial_force.min(checked.force_limit);
        checked.validate()?;
        if self.state.force > parameters.force_limit {
            return Err(Error::invalid(
                "force_limit",
                parameters.force_limit,
                format!("a limit ≥ the current force {} N", self.state.force),
            ));
        }
        self.parameters = parameters;
        Ok(())
    }

    /// The state.
    pub fn state(&self) -> State {
        self.state
    }

    /// Sets the state: finite, with F in [0, F_max] (unchanged on error).
    pub fn set_state(&mut self, state: State) -> Result<()> {
        if !state.integral.is_finite() {
            return Err(Error::invalid(
                "integrator state",
                state.integral,
                "a finite force, N",
            ));
        }
        let f = state.force;
        if !(f.is_finite() && (0.0..=self.parameters.force_limit).contains(&f)) {
            return Err(Error::invalid(
                "blade_force",
                f,
                format!("a force in [0, {}] N", self.parameters.force_limit),
            ));
        }
        self.state = state;
        Ok(())
    }

    /// The unclamped demand Kp·e + I.
    fn unclamped(&self, e: f64) -> f64 {
        self.parameters.proportional_gain * e + self.state.integral
    }

    /// The outputs at the view `view` (m).
    pub fn outputs(&self, view: f64) -> Result<Outputs> {
        let e = self.parameters.target_view - finite_view(view)?;
        let v = self.unclamped(e);
        let limit = self.parameters.force_limit;
        Ok(Outputs {
            blade_force: self.state.force,
            force_demand: v.clamp(0.0, limit),
            view_error: e,
            at_force_limit: v >= limit,
        })
    }

    /// Advances by `h` ≥ 0 s with the view `view` (m) held (module
    /// documentation). Unchanged on error.
    pub fn step(&mut self, view: f64, h: f64) -> Result<()> {
        let e = self.parameters.target_view - finite_view(view)?;
        if !(h >= 0.0 && h.is_finite()) {
            return Err(Error::invalid(
                "communicationStepSize",
                h,
                "a finite step ≥ 0",
            ));
        }
        if h == 0.0 {
            return Ok(());
        }
        // n = ceil(h / MAX_SUBSTEP), not one more for a rounding error of h
        let n = ((h / MAX_SUBSTEP) * (1.0 - 1e-12)).ceil().max(1.0);
        if n > MAX_SUBSTEPS {
            return Err(Error::invalid(
                "communicationStepSize",
                h,
                format!(
                    "a finite step ≥ 0 and ≤ {} s (at most {MAX_SUBSTEPS:e} substeps of {MAX_SUBSTEP} s)",
                    MAX_SUBSTEPS * MAX_SUBSTEP
                ),
            ));
        }
        let dt = h / n;
        for _ in 0..n as u64 {
            self.substep(e, dt);
        }
        Ok(())
    }

    fn substep(&mut self, e: f64, dt: f64) {
        let p = self.parameters;
        let limit = p.force_limit;
        let v = self.unclamped(e);
        let u = v.clamp(0.0, limit);
        // 1. the lag, exactly for the held demand
        let tau = p.neuromuscular_time_constant;
        let f = self.state.force;
        let lagged = if tau > 0.0 {
            u + (f - u) * (-dt / tau).exp()
        } else {
            u
        };
        // 2. the rate limit
        let max_change = p.force_rate_limit * dt;
        let force = (f + (lagged - f).clamp(-max_change, max_change)).clamp(0.0, limit);
        // 3. the integrator, conditional: exact for the held e, stopped at
        //    the boundary of the saturation it moves towards
        let di = p.integral_gain * e * dt;
        let boundary_high = limit - p.proportional_gain * e;
        let boundary_low = -p.proportional_gain * e;
        let i = self.state.integral;
        let integral = if e > 0.0 {
            if v >= limit {
                i
            } else {
                (i + di).min(boundary_high)
            }
        } else if e < 0.0 {
            if v <= 0.0 {
                i
            } else {
                (i + di).max(boundary_low)
            }
        } else {
            i
        };
        self.state = State { integral, force };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> Parameters {
        Parameters {
            target_view: 0.016,
            proportional_gain: 500.0,
            integral_gain: 250.0,
            force_limit: 52.0,
            force_rate_limit: 10.0,
            neuromuscular_time_constant: 0.1,
            initial_force: 0.0,
        }
    }

    /// Runs `t_end` s in steps of `h` with the view `view(t)` held over
    /// each step; the force at the end.
    fn run(p: Parameters, h: f64, t_end: f64, view: impl Fn(f64) -> f64) -> HandForceController {
        let mut c = HandForceController::new(p).unwrap();
        let n = (t_end / h).round() as usize;
        for k in 0..n {
            c.step(view(k as f64 * h), h).unwrap();
        }
        c
    }

    #[test]
    fn pure_proportional_without_lag_is_the_clamped_demand() {
        let p = Parameters {
            integral_gain: 0.0,
            neuromuscular_time_constant: 0.0,
            force_rate_limit: 1e4,
            ..params()
        };
        for view in [0.016, 0.0, -0.01, -0.05, 0.03, 0.0159] {
            let c = run(p, 0.1, 1.0, |_| view);
            let e = 0.016 - view;
            let expected = (500.0 * e).clamp(0.0, 52.0);
            assert!(
                (c.state().force - expected).abs() < 1e-12,
                "view {view}: {} vs {expected}",
                c.state().force
            );
            let o = c.outputs(view).unwrap();
            assert!((o.force_demand - expected).abs() < 1e-12);
            assert!((o.view_error - e).abs() < 1e-15);
            assert_eq!(o.at_force_limit, 500.0 * e >= 52.0, "view {view}");
        }
    }

    #[test]
    fn integral_only_ramps_at_ki_e() {
        let p = Parameters {
            proportional_gain: 0.0,
            neuromuscular_time_constant: 0.0,
            force_rate_limit: 1e4,
            ..params()
        };
        let e = 0.016 - 0.006; // 1 cm short
        let mut c = HandForceController::new(p).unwrap();
        for k in 1..=100 {
            c.step(0.006, 0.01).unwrap();
            let t = k as f64 * 0.01;
            // the demand lags the integrator by one substep (explicit)
            let expected = 250.0 * e * (t - 1e-3);
            assert!(
                (c.state().force - expected).abs() < 1e-9,
                "t {t}: {} vs {expected}",
                c.state().force
            );
            assert!((c.state().integral - 250.0 * e * t).abs() < 1e-9);
        }
    }

    #[test]
    fn lag_step_response_is_exact_at_substep_points() {
        let p = Parameters {
            integral_gain: 0.0,
            force_rate_limit: 1e4,
            neuromuscular_time_constant: 0.1,
            ..params()
        };
        let view = 0.0; // e = 0.016: u = 8 N
        let u = 500.0 * 0.016;
        let mut c = HandForceController::new(p).unwrap();
        let mut t = 0.0;
        for k in 0..600 {
            let h = if k % 3 == 0 { 1e-3 } else { 2.5e-4 };
            c.step(view, h).unwrap();
            t += h;
            let expected = u * (1.0 - (-t / 0.1_f64).exp());
            assert!(
                (c.state().force - expected).abs() < 1e-9,
                "t {t}: {} vs {expected}",
                c.state().force
            );
        }
    }

    #[test]
    fn rate_limit_gives_a_slope_of_exactly_the_limit() {
        for tau in [0.0, 0.1] {
            let p = Parameters {
                integral_gain: 0.0,
                neuromuscular_time_constant: tau,
                ..params()
            };
            // e = 0.066: u = 33 N, far above what 10 N/s reaches in 1 s
            let mut c = HandForceController::new(p).unwrap();
            let mut last = 0.0;
            for k in 1..=100 {
                c.step(-0.05, 0.01).unwrap();
                let f = c.state().force;
                assert!(
                    ((f - last) / 0.01 - 10.0).abs() < 1e-9,
                    "tau {tau}, step {k}: slope {}",
                    (f - last) / 0.01
                );
                last = f;
            }
            assert!((last - 10.0).abs() < 1e-9);
        }
    }

    #[test]
    fn force_stays_in_its_limits() {
        let p = Parameters {
            force_rate_limit: 1e4,
            ..params()
        };
        let c = run(p, 0.1, 30.0, |_| -0.05);
        assert!((c.state().force - 52.0).abs() < 1e-9 && c.state().force <= 52.0);
        assert!(c.outputs(-0.05).unwrap().at_force_limit);
        let c = run(p, 0.1, 30.0, |_| 0.05);
        assert_eq!(c.state().force, 0.0);
        assert_eq!(c.outputs(0.05).unwrap().force_demand, 0.0);
    }

    /// An integrator without anti-windup: I += Ki e δ always (the same
    /// substeps, lag and rate limit).
    fn unclamped_run(p: Parameters, views: &[(f64, f64)]) -> (f64, f64) {
        let (mut i, mut f) = (p.initial_force, p.initial_force);
        for &(duration, view) in views {
            let e = p.target_view - view;
            let n = (duration / 1e-3).round() as usize;
            for _ in 0..n {
                let u = (p.proportional_gain * e + i).clamp(0.0, p.force_limit);
                let lag = u + (f - u) * (-1e-3 / p.neuromuscular_time_constant).exp();
                let m = p.force_rate_limit * 1e-3;
                f += (lag - f).clamp(-m, m);
                i += p.integral_gain * e * 1e-3;
            }
        }
        (i, f)
    }

    #[test]
    fn anti_windup_leaves_the_limit_as_soon_as_the_error_changes_sign() {
        let p = params();
        // 20 s with the view 2 cm short: saturated at 52 N
        let mut c = HandForceController::new(p).unwrap();
        for _ in 0..200 {
            c.step(-0.004, 0.1).unwrap();
        }
        assert!((c.state().force - 52.0).abs() < 1e-9);
        assert!(c.outputs(-0.004).unwrap().at_force_limit);
        // the integrator stopped at the boundary: Kp e + I = F_max
        assert!((500.0 * 0.02 + c.state().integral - 52.0).abs() < 1e-9);
        // the view overshoots the target: e < 0
        let over = 0.020;
        let o = c.outputs(over).unwrap();
        assert!(!o.at_force_limit);
        assert!(o.force_demand < 52.0);
        c.step(over, 0.1).unwrap();
        assert!(c.state().force < 52.0 - 0.1, "{}", c.state().force);

        // the same without anti-windup stays at the limit for seconds
        let (i, f) = unclamped_run(p, &[(20.0, -0.004), (0.1, over)]);
        assert!(i > 52.0 + 500.0 * 0.004, "wound up: I = {i}");
        assert!((f - 52.0).abs() < 1e-9, "{f}");
        let (_, f) = unclamped_run(p, &[(20.0, -0.004), (2.0, over)]);
        assert!(
            (f - 52.0).abs() < 1e-9,
            "still saturated 2 s after the sign change: {f}"
        );
    }

    #[test]
    fn converges_as_the_step_shrinks_and_split_steps_agree() {
        // a view that moves with time: the error changes within the run
        let view = |t: f64| -0.01 + 0.002 * t;
        let p = Parameters {
            force_rate_limit: 100.0,
            ..params()
        };
        let reference = run(p, 1e-5, 10.0, view).state().force;
        let mut errors = Vec::new();
        for h in [1e-2, 1e-3, 1e-4] {
            errors.push((run(p, h, 10.0, view).state().force - reference).abs());
        }
        assert!(errors[0] > errors[1] && errors[1] > errors[2], "{errors:?}");
        assert!(errors[2] < 1e-3, "{errors:?}");
        // 0.1 s as 0.05 + 0.05: the same 1-ms substeps
        let mut a = HandForceController::new(p).unwrap();
        let mut b = a;
        for _ in 0..50 {
            a.step(-0.01, 0.1).unwrap();
            b.step(-0.01, 0.05).unwrap();
            b.step(-0.01, 0.05).unwrap();
        }
        let (fa, fb) = (a.state().force, b.state().force);
        assert!((fa - fb).abs() < 1e-9, "{fa} vs {fb}");
    }

    #[test]
    fn zero_steps_change_nothing_and_bad_values_are_named() {
        let mut c = HandForceController::new(params()).unwrap();
        c.step(-0.01, 0.5).unwrap();
        let before = c;
        c.step(-0.01, 0.0).unwrap();
        assert_eq!(c, before);
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let e = c.step(bad, 0.1).unwrap_err().to_string();
            assert!(e.contains("`view`"), "{e}");
            assert!(c.outputs(bad).is_err());
        }
        assert!(c.step(0.0, -0.1).is_err());
        assert!(c.step(0.0, f64::NAN).is_err());
        assert_eq!(c, before);
        let e = HandForceController::new(Parameters {
            initial_force: 60.0,
            ..params()
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("`initial_force`") && e.contains("52"), "{e}");
        let e = HandForceController::new(Parameters {
            integral_gain: f64::NAN,
            ..params()
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("`integral_gain`"), "{e}");
        // a state outside the limits is refused
        assert!(c
            .set_state(State {
                integral: 0.0,
                force: 53.0
            })
            .is_err());
        assert_eq!(c, before);
    }

    #[test]
    fn initial_force_is_a_bumpless_start() {
        let p = Parameters {
            initial_force: 20.0,
            ..params()
        };
        let c = run(p, 0.1, 5.0, |_| 0.016);
        assert!((c.state().force - 20.0).abs() < 1e-12);
        assert!((c.outputs(0.016).unwrap().force_demand - 20.0).abs() < 1e-12);
    }
}
