//! The nonlinear solver: Newton-Raphson and BFGS (quasi-Newton) solution of
//! the quasi-static equilibrium R(u, t) = 0 with load (time) stepping, line
//! search, automatic increment cutting and transactions over its
//! algorithmic memory. The residual and tangent come from the
//! [`Assembler`] ([`crate::engine::assembly`]); the linear systems from
//! [`crate::engine::linsolve`].
//!
//! * Newton: **K**(**u**_k) Δ**u** = −**R**(**u**_k), **u**_{k+1} = **u**_k + η Δ**u**.
//!   The symbolic factorisation is computed once when the solver is built;
//!   every tangent is refactorised numerically into preallocated storage.
//! * Quasi-Newton (Matthies and Strang 1979): Δ**u** = −**H** **R** with
//!   **H** the BFGS update of the last factorised tangent **K**₀⁻¹ by the
//!   pairs **s**_j = η_j Δ**u**_j, **y**_j = **R**_{j+1} − **R**_j,
//!   ρ_j = 1/(**y**_jᵀ**s**_j) (two-loop recursion); the tangent is re-formed
//!   after `max_updates` pairs, when an iteration reduces ‖**R**‖ by less
//!   than `reform_ratio`, or when the direction is not one of descent.
//! * Convergence: the residual test
//!   ‖R_free‖ ≤ `residual_tolerance` · F_ref, F_ref = max(‖f_int‖, ‖f_ext‖)
//!   (all dofs, reactions included; not less than 1e-3 of the largest F_ref
//!   of the run, so that unloading does not ask for less than round-off) and, after a correction, the energy test
//!   |ηΔu_{k−1} · R_k| ≤ `energy_tolerance` · E₀, the work of the new
//!   residual on the last correction relative to the largest first-iteration
//!   energy |Δu₀ · R₀| of the run (a step-independent scale). A residual
//!   already within tolerance before any correction, or a thousand times
//!   below it, needs no energy test. The two run-wide scales are the
//!   [`ConvergenceScales`].
//! * Line search (Crisfield 1991, §9.3): if |s(η)| > ρ|s(0)| with
//!   s(η) = Δu · R(u + ηΔu), η is updated by the secant rule
//!   η ← η s(0)/(s(0) − s(η)) clamped to [0.1η, 1] (or halved after an
//!   inverted element), at most `line_search_max` times. It needs no
//!   potential energy (the assembled energies are not used), so
//!   non-conservative interactions (follower loads, friction) need no other
//!   merit function; the "energy" of the convergence test is ηΔu · R too.
//!   Only the full step η = 1 of full Newton is evaluated with the tangent
//!   (it is accepted as a rule); shorter trials assemble the residual
//!   alone, and the tangent at an accepted shorter step is assembled when
//!   the next iteration needs it (the same iterates, fewer assemblies).
//! * Rate-dependent interactions (friction) see the start of the increment,
//!   the last converged state, as [`crate::engine::problem::Configuration::u_old`]
//!   with the increment's Δt; [`Solver::linear_response`] and
//!   [`Solver::assemble_tangent`] linearise about a converged state as the
//!   start of an increment (u_old = u: a friction contact answers with its
//!   stick stiffness).
//! * Divergence ([`Divergence`]: too many iterations, or a residual falling
//!   too slowly to reach the tolerance within them (the optional stall test,
//!   [`SolverSettings::stall_window`]), non-finite numbers, an
//!   inverted element that line search cannot avoid, a diverging residual;
//!   or a singular tangent) restores the last converged state and retries
//!   with half the increment, up to `max_cuts` times.
//! * Transactions: [`Solver::checkpoint`], [`Solver::commit`] and
//!   [`Solver::rollback`] bracket a model step, so that a rolled-back step
//!   leaves the kept factorisation as it was.
//!
//! Allocation: on one assembly thread and the Cholesky path, a Newton
//! iteration (assembly with contact, factorisation, BFGS direction, line
//! search, solve) allocates nothing; an increment (each attempt) allocates
//! exactly one block, its [`IncrementReport::residuals`] vector; [`Solver::advance`]
//! adds the growth of [`StepReport::increments`]. Threaded assembly spawns
//! (allocating) scoped threads, and faer's numeric LU allocates a few small
//! blocks per factorisation. `tests/no_allocation.rs` proves these claims.

use crate::engine::assembly::{Assembler, Evaluation, Norms};
use crate::engine::element::{ElementGeometry, KernelError, Want};
use crate::engine::linsolve::{FactorCopy, Factorization, Ordering, SparseSolver};
use crate::engine::problem::Problem;
use crate::error::{Divergence, Error, Result};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Tolerances and limits of the nonlinear solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverSettings {
    /// Relative residual tolerance (default 1e-9).
    pub residual_tolerance: f64,
    /// Relative energy tolerance (default 1e-14; energy norms are quadratic
    /// in the error, so this matches a residual ratio of about 1e-7).
    pub energy_tolerance: f64,
    /// Newton iterations per increment before it counts as diverged (default 25).
    pub max_iterations: usize,
    /// Enable the line search (default true).
    pub line_search: bool,
    /// Line search acceptance ratio ρ (default 0.8).
    pub line_search_ratio: f64,
    /// Maximum line-search updates per iteration (default 6).
    pub line_search_max: usize,
    /// Maximum number of successive increment halvings (default 12).
    pub max_cuts: usize,
    /// Absolute residual floor, N (default 1e-10): a residual below it is
    /// converged whatever the reference force (an unloaded model).
    pub absolute_tolerance: f64,
    /// Largest change of a rigid-body angle in one Newton iteration, rad
    /// (default 0.05): a trust region that keeps a hinged body from swinging
    /// through a contact it has not yet felt.
    pub max_rotation_increment: f64,
    /// Quasi-Newton: how many BFGS rank-two updates (Matthies and Strang
    /// 1979) of the last factorised tangent an increment may use before the
    /// tangent is re-formed. 0 (the default) is the full Newton method, a new
    /// tangent and factorisation every iteration. With updates, the
    /// factorisation is also kept from one increment to the next.
    pub max_updates: usize,
    /// Quasi-Newton: re-form the tangent after an iteration that reduced the
    /// residual norm by less than this factor (default 0.5).
    pub reform_ratio: f64,
    /// Quasi-Newton: keep the factorisation from one increment to the next
    /// (default true); false re-forms the tangent at the start of every
    /// increment and uses BFGS updates within it.
    pub reuse_across_increments: bool,
    /// Threads for the element loop of the assembly (default 1). Contiguous
    /// element ranges, summed in a fixed order, so results are reproducible
    /// for a given count (not bit-identical across counts).
    pub threads: usize,
    /// Work budget of one [`Solver::advance`]: the most Newton iterations it
    /// may spend, counted over every increment it tries (converged, failed
    /// and cut, and the full-Newton retry of a quasi-Newton failure).
    /// When the budget is spent the call stops at once, cutting no further,
    /// with [`Error::NoConvergence`] of reason
    /// [`Divergence::IterationBudget`] (the converged state untouched).
    /// Default `usize::MAX`: no budget (the cutting limits alone).
    pub max_step_iterations: usize,
    /// Quasi-Newton stall test (0 = off, the default): from iteration
    /// 3·`stall_window` on, a quasi-Newton increment whose residual, falling
    /// at the rate of its last `stall_window` iterations, would not reach
    /// the tolerance within `max_iterations` fails at once (it would fail at
    /// `max_iterations` anyway unless convergence speeds up) and is retried
    /// by full Newton from the same state, which keeps the whole budget.
    /// Off in the model: measured on the discover example's friction runs
    /// (`tests/contact_friction.rs`, `friction_cost_of_the_discover_example`;
    /// BENCHMARKS.md, the discover section) it saves 4 to 10 % at best, and
    /// a false alarm whose Newton retry fails cuts the increment, which
    /// moves a path-dependent (friction, relaxation) result by more than
    /// the solver tolerance.
    pub stall_window: usize,
    /// Secant predictor (default false): an increment of length Δt after a
    /// converged one of length Δt₋ starts from
    /// **u**₀ = **u**ₙ + (Δt/Δt₋)(**u**ₙ − **u**ₙ₋₁) instead of **u**ₙ, so that
    /// a rate-dependent law (friction's slip rate, relaxation) starts near
    /// the last increment's rates. The previous state is not part of a
    /// snapshot: [`Solver::set_state`] forgets it (the next increment starts
    /// from **u**ₙ).
    pub secant_predictor: bool,
    /// Take the elements' internal forces ([`Norms::element_force`]) into
    /// the residual test's reference force too (default false). Without
    /// prescribed dofs (a tongue held by elastic attachments, as the
    /// calibrated patients are) the assembled ‖**f**_int‖ and ‖**f**_ext‖
    /// both vanish at an equilibrium, the blade's load being an interaction,
    /// so the relative test falls to its floor, 1e-3 of the largest
    /// reference seen: the tolerance times a thousandth of the run's
    /// largest force, instead of times the force through the tongue. Off by
    /// default, so that every pinned output stays as it is; measured on the
    /// calibrated default's 17-s run (`tests/quasi_newton.rs`, `larynx
    /// bench --only solver`): 177 → 159 iterations, the views within
    /// 6.2e-11 m.
    pub element_force_reference: bool,
    /// Fill-reducing ordering of the Cholesky factor, used when the solver
    /// is built ([`Solver::new`]: the symbolic analysis is done once).
    /// Default [`Ordering::Amd`]; [`Ordering::NestedDissection`] needs the
    /// cargo feature `metis`.
    pub ordering: Ordering,
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            residual_tolerance: 1e-9,
            energy_tolerance: 1e-14,
            max_iterations: 25,
            line_search: true,
            line_search_ratio: 0.8,
            line_search_max: 6,
            max_cuts: 12,
            absolute_tolerance: 1e-10,
            max_rotation_increment: 0.05,
            max_updates: 0,
            reform_ratio: 0.5,
            reuse_across_increments: true,
            threads: 1,
            max_step_iterations: usize::MAX,
            stall_window: 0,
            secant_predictor: false,
            element_force_reference: false,
            ordering: Ordering::Amd,
        }
    }
}

impl SolverSettings {
    /// The fast preset used by the laryngoscopy model: BFGS updates of a
    /// factorisation kept across increments (re-formed when convergence
    /// slows). Same tolerances as the default, so the converged states agree
    /// with full Newton to within them. (A secant predictor of the increment
    /// was tried and measured worse on the 17-s laryngoscopy, 81 → 113
    /// iterations, as contact bends the load path; increments start from
    /// the last converged state.)
    pub fn quasi_newton() -> Self {
        Self {
            max_updates: 12,
            reform_ratio: 0.5,
            ..Self::default()
        }
    }
}

/// The solver's algorithmic memory between increments: the factorisation a
/// quasi-Newton solver keeps. Part of a model's snapshot, so that a restored
/// model continues exactly as the original did. Serialised as the Cholesky
/// factor's values, or, for an LU factorisation (an unsymmetric tangent:
/// friction, follower loads), as the values of the matrix it factorises,
/// which the deserialised solver factorises again (the same sequential LU of
/// the same numbers: the same factors bit for bit).
#[derive(Debug, Clone, Default)]
pub struct SolverMemory {
    /// The kept factorisation (quasi-Newton only).
    pub factor: Option<FactorCopy>,
}

#[derive(Serialize, Deserialize)]
enum FactorRepr {
    Cholesky(Vec<f64>),
    LuMatrix(Vec<f64>),
}

#[derive(Serialize, Deserialize)]
struct SolverMemoryRepr {
    factor: Option<FactorRepr>,
}

impl Serialize for SolverMemory {
    fn serialize<S: serde::Serializer>(&self, ser: S) -> std::result::Result<S::Ok, S::Error> {
        SolverMemoryRepr {
            factor: self.factor.as_ref().map(|f| match f {
                FactorCopy::Cholesky(v) => FactorRepr::Cholesky(v.clone()),
                FactorCopy::Lu { matrix, .. } => FactorRepr::LuMatrix(matrix.clone()),
            }),
        }
        .serialize(ser)
    }
}

impl<'de> Deserialize<'de> for SolverMemory {
    fn deserialize<D: serde::Deserializer<'de>>(de: D) -> std::result::Result<Self, D::Error> {
        let r = SolverMemoryRepr::deserialize(de)?;
        Ok(Self {
            factor: r.factor.map(|f| match f {
                FactorRepr::Cholesky(v) => FactorCopy::Cholesky(v),
                FactorRepr::LuMatrix(matrix) => FactorCopy::Lu {
                    matrix,
                    numeric: None,
                },
            }),
        })
    }
}

/// Equal when both hold no factor, the same Cholesky values bit for bit, or
/// LU factorisations of the same matrix bit for bit (its factors follow).
impl PartialEq for SolverMemory {
    fn eq(&self, other: &Self) -> bool {
        let same = |a: &[f64], b: &[f64]| {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
        };
        match (&self.factor, &other.factor) {
            (None, None) => true,
            (Some(FactorCopy::Cholesky(a)), Some(FactorCopy::Cholesky(b))) => same(a, b),
            (Some(FactorCopy::Lu { matrix: a, .. }), Some(FactorCopy::Lu { matrix: b, .. })) => {
                same(a, b)
            }
            _ => false,
        }
    }
}

/// What one converged increment took.
#[derive(Debug, Clone, PartialEq)]
pub struct IncrementReport {
    /// End time of the increment.
    pub time: f64,
    /// Newton iterations (numeric factorisations).
    pub iterations: usize,
    /// Free-residual norm at each iteration, the last one converged.
    pub residuals: Vec<f64>,
    /// Factorisation used in the last iteration.
    pub factorization: Option<Factorization>,
}

/// Result of advancing to a target time, possibly in several increments.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepReport {
    /// The converged increments.
    pub increments: Vec<IncrementReport>,
    /// Increments that diverged and were cut.
    pub cuts: usize,
}

impl StepReport {
    /// Total Newton iterations.
    pub fn iterations(&self) -> usize {
        self.increments.iter().map(|i| i.iterations).sum()
    }
}

/// Cumulative counters.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SolverStats {
    /// Tangent assemblies.
    pub assemblies: usize,
    /// Residual-only assemblies.
    pub residual_assemblies: usize,
    /// Newton iterations.
    pub iterations: usize,
    /// Increment cuts.
    pub cuts: usize,
    /// Quasi-Newton increments that failed and were retried with full
    /// Newton ([`Solver::advance`]).
    pub fallbacks: usize,
    /// Cuts that gave the very increment that had just failed (after a
    /// success the increment doubles and is clipped at the target), counted
    /// as cuts and not solved again ([`Solver::advance`]).
    pub repeats_skipped: usize,
}

/// The two run-wide scales of the convergence tests; part of a model's state,
/// so that a restored model converges exactly as the original did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ConvergenceScales {
    /// Largest first-iteration energy |Δu₀ · R₀| seen (scale of the energy test).
    pub energy: f64,
    /// Largest reference force seen (floor of the residual test's reference).
    pub force: f64,
}

impl Default for ConvergenceScales {
    /// The scales of a new solver: nothing seen yet.
    fn default() -> Self {
        Self {
            energy: f64::MIN_POSITIVE,
            force: 0.0,
        }
    }
}

/// One BFGS pair of the current increment.
#[derive(Debug, Clone)]
struct BfgsPair {
    /// **s** = η Δ**u**.
    s: Vec<f64>,
    /// **y** = **R**ₖ₊₁ − **R**ₖ.
    y: Vec<f64>,
    /// ρ = 1/(**y**ᵀ**s**).
    rho: f64,
}

/// An open transaction over the algorithmic memory.
#[derive(Debug, Clone, Copy)]
struct Checkpoint {
    /// The factorisation was a usable quasi-Newton base at the start.
    factor_valid: bool,
    /// The transaction has re-formed it and saved a copy in `backup`.
    saved: bool,
}

/// The nonlinear solver and the state of one problem.
pub struct Solver {
    /// The problem being solved.
    pub problem: Problem,
    /// Tolerances.
    pub settings: SolverSettings,
    assembler: Assembler,
    linear: SparseSolver,
    /// Current time (of the last converged state).
    pub time: f64,
    /// Global dof vector of the last converged state.
    pub u: Vec<f64>,
    u_trial: Vec<f64>,
    u_conv: Vec<f64>,
    /// The converged state before the last one, and the last increment's
    /// length (0: none), for [`SolverSettings::secant_predictor`].
    u_prev: Vec<f64>,
    dt_prev: f64,
    hist_old: Vec<f64>,
    hist_new: Vec<f64>,
    du: Vec<f64>,
    scales: ConvergenceScales,
    /// Cumulative counters.
    pub stats: SolverStats,
    /// The linear solver's factorisation is a usable quasi-Newton base.
    factor_valid: bool,
    /// BFGS pairs of the current increment (the first `n_updates` are in use).
    bfgs: Vec<BfgsPair>,
    n_updates: usize,
    rhs_old: Vec<f64>,
    alpha: Vec<f64>,
    checkpoint: Option<Checkpoint>,
    backup: Option<FactorCopy>,
    /// Within one [`Solver::advance`]: a quasi-Newton increment failed, so
    /// the rest of the call uses full Newton.
    newton_fallback: bool,
    /// `stats.iterations` at the start of the current [`Solver::advance`]
    /// (None outside it): the base of its iteration budget.
    budget_start: Option<usize>,
}

impl std::fmt::Debug for Solver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Solver")
            .field("equations", &self.assembler.n_equations())
            .field("time", &self.time)
            .field("linear", &self.linear)
            .finish()
    }
}

impl Solver {
    /// Validates the problem, numbers the equations, builds the sparsity
    /// pattern, the slot maps ([`Assembler::new`]) and the symbolic
    /// factorisation.
    pub fn new(problem: Problem, settings: SolverSettings) -> Result<Self> {
        problem.validate()?;
        let assembler = Assembler::new(&problem)?;
        let ndof = problem.n_dofs();
        let neq = assembler.n_equations();
        let pattern = assembler.pattern().clone();
        let linear = SparseSolver::with_ordering(
            neq,
            pattern.col_ptr,
            pattern.row_idx,
            assembler.symmetry(),
            settings.ordering,
        )?;
        let hist_offsets = assembler.history_offsets();
        let mut hist_old = vec![0.0; hist_offsets[hist_offsets.len() - 1]];
        for (e, &m) in problem.element_material.iter().enumerate() {
            let mat = &problem.materials[m];
            let hl = mat.history_len();
            for g in 0..8 {
                let s = hist_offsets[e] + g * hl;
                mat.init_history(&mut hist_old[s..s + hl]);
            }
        }
        let u = vec![0.0; ndof];
        // the BFGS pairs, made here so that the Newton loop allocates nothing
        // (more are made on first use if `max_updates` is raised later)
        let bfgs = (0..settings.max_updates)
            .map(|_| BfgsPair {
                s: vec![0.0; neq],
                y: vec![0.0; neq],
                rho: 0.0,
            })
            .collect();
        Ok(Self {
            settings,
            assembler,
            linear,
            time: 0.0,
            u_trial: u.clone(),
            u_conv: u.clone(),
            u_prev: u.clone(),
            dt_prev: 0.0,
            u,
            hist_new: hist_old.clone(),
            hist_old,
            du: vec![0.0; neq],
            stats: SolverStats::default(),
            factor_valid: false,
            bfgs,
            n_updates: 0,
            rhs_old: vec![0.0; neq],
            alpha: vec![0.0; settings.max_updates],
            checkpoint: None,
            backup: None,
            newton_fallback: false,
            budget_start: None,
            scales: ConvergenceScales::default(),
            problem,
        })
    }

    /// Number of equations (free dofs).
    pub fn n_equations(&self) -> usize {
        self.assembler.n_equations()
    }

    /// Stored entries of the tangent pattern.
    pub fn nnz(&self) -> usize {
        self.assembler.nnz()
    }

    /// The sparse solver (counters, factor size).
    pub fn linear_solver(&self) -> &SparseSolver {
        &self.linear
    }

    /// The assembler (equation numbering, pattern, the last assembly's
    /// forces, residual and tangent).
    pub fn assembler(&self) -> &Assembler {
        &self.assembler
    }

    /// Offsets of the body angles in [`Solver::u`].
    pub fn body_offsets(&self) -> &[usize] {
        self.assembler.body_offsets()
    }

    /// Displacement of a node in the converged state.
    pub fn displacement(&self, node: usize) -> Vector3<f64> {
        Vector3::new(self.u[3 * node], self.u[3 * node + 1], self.u[3 * node + 2])
    }

    /// Element volume ratios θ = v/V at the last assembly.
    pub fn element_volume_ratios(&self) -> &[f64] {
        self.assembler.element_volume_ratios()
    }

    /// Converged history variables (material state) of all Gauss points.
    pub fn history(&self) -> &[f64] {
        &self.hist_old
    }

    /// History of element `e` (8 Gauss points).
    pub fn element_history(&self, e: usize) -> &[f64] {
        let off = self.assembler.history_offsets();
        &self.hist_old[off[e]..off[e + 1]]
    }

    /// Element geometry (reference gradients, volumes).
    pub fn element_geometry(&self, e: usize) -> &ElementGeometry {
        self.assembler.element_geometry(e)
    }

    /// Nodal internal forces of the last assembly (reactions at prescribed dofs).
    pub fn internal_forces(&self) -> &[f64] {
        self.assembler.internal_forces()
    }

    /// The convergence scales (largest first-iteration energy, largest
    /// reference force seen); part of the state for an exact restore.
    pub fn convergence_scales(&self) -> ConvergenceScales {
        self.scales
    }

    /// Sets the convergence scales (see [`Solver::convergence_scales`]).
    pub fn set_convergence_scales(&mut self, scales: ConvergenceScales) {
        self.scales = scales;
    }

    /// Replaces the state (time, dofs, history), e.g. to roll back.
    pub fn set_state(&mut self, time: f64, u: &[f64], history: &[f64]) -> Result<()> {
        if u.len() != self.u.len() || history.len() != self.hist_old.len() {
            return Err(Error::Definition("state of the wrong size".into()));
        }
        self.time = time;
        self.u.copy_from_slice(u);
        self.hist_old.copy_from_slice(history);
        self.dt_prev = 0.0;
        Ok(())
    }

    /// The algorithmic memory (the kept factorisation, Cholesky or LU) for a
    /// snapshot; none when increments do not reuse it
    /// (`reuse_across_increments` false).
    pub fn memory(&self) -> SolverMemory {
        SolverMemory {
            factor: if self.factor_valid && self.settings.reuse_across_increments {
                self.linear.factor_copy()
            } else {
                None
            },
        }
    }

    /// Reinstates the algorithmic memory of a snapshot (with
    /// [`Solver::set_state`] this restores the solver exactly).
    pub fn set_memory(&mut self, m: &SolverMemory) -> Result<()> {
        self.checkpoint = None;
        self.linear.set_factor(m.factor.as_ref())?;
        self.factor_valid = m.factor.is_some();
        Ok(())
    }

    /// Opens a transaction over the algorithmic memory (a model step): a
    /// later [`Solver::rollback`] puts the kept factorisation back as it was
    /// here, copying it only if the transaction re-forms it.
    pub fn checkpoint(&mut self) {
        self.checkpoint = Some(Checkpoint {
            factor_valid: self.factor_valid,
            saved: false,
        });
    }

    /// Closes the transaction, keeping what it did.
    pub fn commit(&mut self) {
        self.checkpoint = None;
    }

    /// Undoes the transaction's changes to the kept factorisation (the
    /// caller restores the physical state with [`Solver::set_state`]).
    pub fn rollback(&mut self) -> Result<()> {
        if let Some(cp) = self.checkpoint.take() {
            if cp.saved {
                self.linear.set_factor(self.backup.as_ref())?;
            }
            self.factor_valid = cp.factor_valid;
        }
        Ok(())
    }

    /// Numeric factorisation of `values`, saving the kept one first when a
    /// transaction needs it back on rollback.
    fn refactorize(&mut self) -> Result<Factorization> {
        if let Some(cp) = &mut self.checkpoint {
            if cp.factor_valid && !cp.saved {
                self.linear.copy_factor_into(&mut self.backup);
                cp.saved = true;
            }
        }
        self.linear.factorize(self.assembler.values())
    }

    /// BFGS direction −H **R** by the two-loop recursion over the stored
    /// pairs, with the factorised tangent as H₀ (`du` ← `rhs`).
    fn quasi_newton_direction(&mut self) -> Result<()> {
        self.du.copy_from_slice(self.assembler.residual());
        let m = self.n_updates;
        if self.alpha.len() < m {
            self.alpha.resize(m, 0.0);
        }
        for i in (0..m).rev() {
            let BfgsPair { s: sv, y: yv, rho } = &self.bfgs[i];
            let a = rho * dot(sv, &self.du);
            self.alpha[i] = a;
            self.du.iter_mut().zip(yv).for_each(|(q, y)| *q -= a * y);
        }
        self.linear.solve(&mut self.du)?;
        for i in 0..m {
            let BfgsPair { s: sv, y: yv, rho } = &self.bfgs[i];
            let b = rho * dot(yv, &self.du);
            let c = self.alpha[i] - b;
            self.du.iter_mut().zip(sv).for_each(|(r, s)| *r += c * s);
        }
        self.du.iter_mut().for_each(|v| *v = -*v);
        Ok(())
    }

    /// Stores the BFGS pair of the last iteration: s = η Δu, y = **R**ₖ₊₁ − **R**ₖ.
    /// Returns false (no update stored) when yᵀs is not safely positive.
    fn push_update(&mut self, eta: f64) -> bool {
        let k = self.n_updates;
        if k >= self.settings.max_updates {
            return false;
        }
        let n = self.du.len();
        if self.bfgs.len() <= k {
            self.bfgs.push(BfgsPair {
                s: vec![0.0; n],
                y: vec![0.0; n],
                rho: 0.0,
            });
        }
        let BfgsPair { s: sv, y: yv, rho } = &mut self.bfgs[k];
        let rhs = self.assembler.residual();
        let mut ys = 0.0;
        let (mut yy, mut ss) = (0.0, 0.0);
        for i in 0..n {
            sv[i] = eta * self.du[i];
            yv[i] = rhs[i] - self.rhs_old[i];
            ys += yv[i] * sv[i];
            yy += yv[i] * yv[i];
            ss += sv[i] * sv[i];
        }
        if !(ys > 1e-12 * (yy * ss).sqrt()) {
            return false;
        }
        *rho = 1.0 / ys;
        self.n_updates += 1;
        true
    }

    fn apply_dirichlet(&self, u: &mut [f64], t: f64) {
        for d in &self.problem.dirichlet {
            let s = d.curve.eval(t);
            for &(n, c, v) in &d.dofs {
                u[3 * n + c] = v * s;
            }
        }
        let body_offsets = self.assembler.body_offsets();
        for d in &self.problem.body_dirichlet {
            u[body_offsets[d.body] + d.axis] = d.value * d.curve.eval(t);
        }
    }

    /// Assembles internal and external forces (and the tangent) at `u_trial`.
    fn assemble(&mut self, t: f64, dt: f64, want: Want) -> std::result::Result<Norms, KernelError> {
        if want == Want::Tangent {
            self.stats.assemblies += 1;
        } else {
            self.stats.residual_assemblies += 1;
        }
        self.assembler.assemble(
            Evaluation {
                problem: &self.problem,
                u: &self.u_trial,
                u_old: &self.u_conv,
                history_old: &self.hist_old,
                history_new: &mut self.hist_new,
                time: t,
                dt,
                threads: self.settings.threads,
            },
            want,
        )
    }

    fn set_trial(&mut self, eta: f64) {
        // u_trial = u_base + η Δu on free dofs; u_base is kept in `u_trial` minus last step
        for (k, &g) in self.assembler.free().iter().enumerate() {
            self.u_trial[g] = self.u[g] + eta * self.du[k];
        }
    }

    fn dot_du_r(&self) -> f64 {
        self.du
            .iter()
            .zip(self.assembler.residual())
            .map(|(a, b)| a * b)
            .sum()
    }

    /// One increment from the current time to `t_new` (no cutting). On
    /// failure the converged state is left untouched.
    pub fn increment(&mut self, t_new: f64) -> Result<IncrementReport> {
        let dt = t_new - self.time;
        self.u_trial.copy_from_slice(&self.u);
        if self.settings.secant_predictor && self.dt_prev > 0.0 && dt > 0.0 {
            let r = dt / self.dt_prev;
            for ((x, &u), &p) in self.u_trial.iter_mut().zip(&self.u).zip(&self.u_prev) {
                *x = u + r * (u - p);
            }
        }
        let mut ut = std::mem::take(&mut self.u_trial);
        self.apply_dirichlet(&mut ut, t_new);
        self.u_trial = ut;
        // the base for line search is the current iterate: keep it in `u`
        self.u_conv.copy_from_slice(&self.u);
        let res = self.newton(t_new, dt);
        match res {
            Ok(rep) => {
                self.u_prev.copy_from_slice(&self.u_conv);
                self.dt_prev = dt;
                self.u.copy_from_slice(&self.u_trial);
                std::mem::swap(&mut self.hist_old, &mut self.hist_new);
                self.time = t_new;
                Ok(rep)
            }
            Err(e) => {
                // the factorisation may come from a diverging iterate
                self.factor_valid = false;
                self.u.copy_from_slice(&self.u_conv);
                self.u_trial.copy_from_slice(&self.u_conv);
                Err(e)
            }
        }
    }

    fn newton(&mut self, t: f64, dt: f64) -> Result<IncrementReport> {
        let fail = |reason: Divergence| Error::NoConvergence {
            time: t,
            cuts: 0,
            reason,
        };
        let s = self.settings;
        let qn = s.max_updates > 0 && !self.newton_fallback;
        // `u` holds the current iterate base from here on.
        self.u.copy_from_slice(&self.u_trial);
        self.n_updates = 0;
        // Full Newton, or a quasi-Newton solver without a usable
        // factorisation, forms the tangent at the first iterate.
        let mut reform = !qn || !self.factor_valid || !s.reuse_across_increments;
        let first = if reform {
            Want::Tangent
        } else {
            Want::Residual
        };
        let mut norms = self
            .assemble(t, dt, first)
            .map_err(|e| fail(Divergence::Kernel(e)))?;
        // whether `values` holds the tangent at the current iterate
        let mut have_tangent = first == Want::Tangent;
        // the full-step evaluation: full Newton needs the tangent at the
        // accepted point for its next iteration, quasi-Newton only residuals
        let ls_want = if qn { Want::Residual } else { Want::Tangent };
        // capacity for every iteration: the only allocation of an increment
        let mut residuals = Vec::with_capacity(s.max_iterations + 1);
        residuals.push(norms.residual);
        let mut last_energy = f64::INFINITY;
        // iterations spent when the loop gives up (the stall test may stop early)
        let mut spent = s.max_iterations;
        for k in 0..=s.max_iterations {
            // Reference force: this configuration's, but not less than 1e-3 of
            // the largest seen in the run, so that an unloaded state after a
            // loaded one is not held to a tolerance below round-off.
            let reference = if s.element_force_reference {
                norms.reference.max(norms.element_force)
            } else {
                norms.reference
            };
            self.scales.force = self.scales.force.max(reference);
            let tol = s.residual_tolerance * reference.max(1e-3 * self.scales.force);
            // Converged when the residual test holds and either no correction
            // was needed (k = 0), or the energy of the last correction is
            // small against the largest first-iteration energy seen so far
            // (a step-independent scale, so steps that start near
            // equilibrium can converge), or the residual is at round-off.
            let energy_ok = last_energy <= s.energy_tolerance * self.scales.energy;
            if norms.residual <= s.absolute_tolerance
                || (norms.residual <= tol && (k == 0 || energy_ok || norms.residual <= 1e-3 * tol))
            {
                return Ok(IncrementReport {
                    time: t,
                    iterations: k,
                    residuals,
                    factorization: self.linear.current(),
                });
            }
            if k == s.max_iterations {
                break;
            }
            let w = s.stall_window;
            if w > 0 && qn && k >= w.saturating_mul(3) {
                // the rate of the last `w` iterations, extrapolated
                let rate = (norms.residual / residuals[k - w]).powf(1.0 / w as f64);
                let left = (s.max_iterations - k) as f64;
                if rate < 1.0 && norms.residual * rate.powf(left) > tol {
                    spent = k;
                    break;
                }
            }
            if let Some(start) = self.budget_start {
                if self.stats.iterations - start >= s.max_step_iterations {
                    return Err(fail(Divergence::IterationBudget {
                        budget: s.max_step_iterations,
                    }));
                }
            }
            self.stats.iterations += 1;
            // Direction: Newton with a fresh tangent, or BFGS on the kept
            // factorisation; a stale direction that is not one of descent
            // is replaced by a fresh Newton direction.
            let mut s0;
            reform |= !qn;
            loop {
                let fresh = reform;
                if reform {
                    if !have_tangent {
                        self.assemble(t, dt, Want::Tangent)
                            .map_err(|e| fail(Divergence::Kernel(e)))?;
                        have_tangent = true;
                    }
                    self.factor_valid = false;
                    self.refactorize()?;
                    self.factor_valid = qn;
                    self.n_updates = 0;
                    reform = false;
                }
                self.quasi_newton_direction()?;
                s0 = self.dot_du_r();
                if fresh || s0 < 0.0 {
                    break;
                }
                reform = true;
            }
            if k == 0 {
                self.scales.energy = self.scales.energy.max(s0.abs());
            }
            // Trial η = 1 (or less, to keep body rotations within the trust
            // region), then line search on s(η) = Δu · R(u + ηΔu).
            let mut eta: f64 = 1.0;
            let n_nodes_dofs = 3 * self.problem.mesh.n_nodes();
            for (k, &g) in self.assembler.free().iter().enumerate() {
                if g >= n_nodes_dofs {
                    let d = self.du[k].abs();
                    if d > s.max_rotation_increment {
                        eta = eta.min(s.max_rotation_increment / d);
                    }
                }
            }
            // the line search never steps past the trust region either
            let eta_max = eta;
            if qn {
                self.rhs_old.copy_from_slice(self.assembler.residual());
            }
            let mut best: Option<(Norms, f64, f64)> = None;
            let mut last_ok = false;
            // whether the last evaluation assembled the tangent: full Newton
            // assembles it with its first trial (the full step, accepted as
            // a rule), a shorter trial only the residual (issue 14: a
            // tangent per trial cost a failing Newton increment four
            // tangent assemblies an iteration); the tangent at an accepted
            // shorter step is assembled when the next iteration needs it
            let mut last_tangent = false;
            for ls in 0..=s.line_search_max {
                self.set_trial(eta);
                let want = if ls == 0 { ls_want } else { Want::Residual };
                last_tangent = want == Want::Tangent;
                match self.assemble(t, dt, want) {
                    Ok(n) => {
                        let s_eta = self.dot_du_r();
                        best = Some((n, s_eta, eta));
                        last_ok = true;
                        if !s.line_search || s_eta.abs() <= s.line_search_ratio * s0.abs() {
                            break;
                        }
                        let e = eta * s0 / (s0 - s_eta);
                        eta = if e.is_finite() && e > 0.0 {
                            e.clamp(0.1 * eta, eta_max)
                        } else {
                            0.5 * eta
                        };
                    }
                    Err(_) => {
                        last_ok = false;
                        eta *= 0.5;
                    }
                }
                if ls == s.line_search_max {
                    break;
                }
            }
            let Some((mut n, mut s_eta, best_eta)) = best else {
                return Err(fail(Divergence::InvertedInLineSearch));
            };
            if !last_ok {
                // re-evaluate at the last admissible step length
                self.set_trial(best_eta);
                n = self
                    .assemble(t, dt, Want::Residual)
                    .map_err(|e| fail(Divergence::Kernel(e)))?;
                last_tangent = false;
                s_eta = self.dot_du_r();
            }
            have_tangent = last_tangent;
            let eta = best_eta;
            let previous = norms.residual;
            norms = n;
            last_energy = (eta * s_eta).abs();
            self.u.copy_from_slice(&self.u_trial);
            residuals.push(norms.residual);
            if norms.residual > 1e8 * residuals[0].max(norms.reference) {
                return Err(fail(Divergence::ResidualDiverged));
            }
            if qn {
                // keep the pair for the next direction; re-form the tangent
                // when convergence slows or the update would not be safe
                let stored = self.push_update(eta);
                if !stored || norms.residual > s.reform_ratio * previous {
                    reform = true;
                }
            }
        }
        Err(fail(Divergence::IterationLimit {
            iterations: spent,
            residual: norms.residual,
            reference: norms.reference,
        }))
    }

    /// Advances to `t_target` in one increment, halving it on divergence (and
    /// growing it back after success), at most `max_cuts` successive times.
    ///
    /// A quasi-Newton solver whose increment fails first retries it with
    /// full Newton (a fresh tangent every iteration) for the rest of the
    /// call before it cuts: the kept factorisation can miss a contact that
    /// has just closed (the blade meeting the incisor), where Newton still
    /// converges.
    pub fn advance(&mut self, t_target: f64) -> Result<StepReport> {
        self.newton_fallback = false;
        self.budget_start = Some(self.stats.iterations);
        let r = self.advance_inner(t_target);
        self.budget_start = None;
        self.newton_fallback = false;
        r
    }

    fn advance_inner(&mut self, t_target: f64) -> Result<StepReport> {
        let mut report = StepReport::default();
        let full = t_target - self.time;
        if !(full >= 0.0) {
            return Err(Error::invalid(
                "target time",
                t_target,
                format!("≥ the current time {}", self.time),
            ));
        }
        let mut dt = full;
        let mut cuts = 0;
        let eps = 1e-12 * t_target.abs().max(1.0);
        // Smallest increment worth trying, and a cap on the cuts of one call,
        // so that a load the model cannot carry fails instead of creeping on
        // in ever smaller increments.
        let min_dt = (full * 0.5f64.powi(self.settings.max_cuts as i32)).max(4.0 * eps);
        let max_total_cuts = 4 * self.settings.max_cuts.max(1);
        while self.time < t_target - eps || report.increments.is_empty() {
            let t_new = if self.time + dt >= t_target - eps {
                t_target
            } else {
                self.time + dt
            };
            match self.increment(t_new) {
                Ok(rep) => {
                    report.increments.push(rep);
                    cuts = 0;
                    dt = (2.0 * dt).min(full.max(dt));
                    if full == 0.0 {
                        break;
                    }
                }
                Err(Error::NoConvergence {
                    time,
                    reason: reason @ Divergence::IterationBudget { .. },
                    ..
                }) => {
                    // the work budget is spent: no further cut or retry
                    return Err(Error::NoConvergence {
                        time,
                        cuts: report.cuts,
                        reason,
                    });
                }
                Err(_) if self.settings.max_updates > 0 && !self.newton_fallback => {
                    self.newton_fallback = true;
                    self.stats.fallbacks += 1;
                }
                Err(e) => loop {
                    cuts += 1;
                    report.cuts += 1;
                    self.stats.cuts += 1;
                    if cuts > self.settings.max_cuts
                        || full == 0.0
                        || report.cuts > max_total_cuts
                        || 0.5 * dt < min_dt
                    {
                        return Err(match e {
                            Error::NoConvergence { time, reason, .. } => Error::NoConvergence {
                                time,
                                cuts: report.cuts,
                                reason,
                            },
                            other => other,
                        });
                    }
                    dt *= 0.5;
                    // After a success dt doubles, and the increment is then
                    // clipped at the target: halving dt can give the very
                    // increment that just failed, which would fail again
                    // the same way (the same state, the same full-Newton
                    // retry). It counts as a cut, as before, but is not
                    // solved again (issue 14: 12 % of the factorisations of
                    // the collapsed runs of a 100-run study subset were
                    // such repeats, 3,390 → 2,979).
                    if self.time + dt < t_target - eps || t_new != t_target {
                        break;
                    }
                    self.stats.repeats_skipped += 1;
                },
            }
        }
        Ok(report)
    }

    /// Position of a point given by reference coordinates inside element `e`
    /// (isoparametric ξ), displaced: interpolates the displacement.
    pub fn interpolate_displacement(&self, e: usize, xi: [f64; 3]) -> Vector3<f64> {
        let n = crate::engine::reference_cell::shape(xi);
        let conn = self.problem.mesh.elements[e];
        (0..8).map(|a| self.displacement(conn[a]) * n[a]).sum()
    }

    /// Reference coordinates of the nodes of element e (for callers that
    /// locate points).
    pub fn element_reference_nodes(&self, e: usize) -> [crate::engine::mesh::Point; 8] {
        self.problem.mesh.elements[e].map(|i| self.problem.mesh.nodes[i])
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl Solver {
    /// Assembles the residual and the tangent at the converged state (time
    /// [`Solver::time`], Δt = 0) into the assembler's buffers
    /// ([`Assembler::residual`], [`Assembler::values`]). The converged state
    /// is not changed. With [`Solver::factorize_tangent`] and
    /// [`Solver::solve_tangent`] this is the work of one Newton iteration
    /// (the benchmarks time the three apart).
    pub fn assemble_tangent(&mut self) -> Result<Norms> {
        let t = self.time;
        self.u_trial.copy_from_slice(&self.u);
        self.u_conv.copy_from_slice(&self.u);
        self.assemble(t, 0.0, Want::Tangent)
            .map_err(|e| Error::NoConvergence {
                time: t,
                cuts: 0,
                reason: Divergence::Kernel(e),
            })
    }

    /// Numeric factorisation of the last assembled tangent. It replaces the
    /// quasi-Newton solver's kept factorisation, so the next increment
    /// re-forms its tangent.
    pub fn factorize_tangent(&mut self) -> Result<Factorization> {
        self.factor_valid = false;
        self.refactorize()
    }

    /// Solves **K** **x** = **b** in place (`x` holds **b** on the free
    /// dofs, [`Solver::n_equations`] long) with the current factorisation.
    pub fn solve_tangent(&mut self, x: &mut [f64]) -> Result<()> {
        self.linear.solve(x)
    }
}

impl Solver {
    /// First-order response of the converged state to a load perturbation:
    /// solves **K** δ**u** = δ**f** with the consistent tangent **K** at the
    /// current state (time step `dt` for rate-dependent materials) for a
    /// perturbation δ**f** of the external forces given on all dofs;
    /// returns δ**u** on all dofs (zero where prescribed). This is the exact
    /// derivative of the equilibrium with respect to a load parameter.
    pub fn linear_response(&mut self, dt: f64, delta_f: &[f64]) -> Result<Vec<f64>> {
        self.linear_response_impl(dt, delta_f, false)
    }

    /// [`Solver::linear_response`] that keeps the fresh factorisation of the
    /// converged state as the quasi-Newton base of the next increments
    /// (haptic stepping: the next full solve starts from the best tangent).
    pub fn linear_response_reform(&mut self, dt: f64, delta_f: &[f64]) -> Result<Vec<f64>> {
        self.linear_response_impl(dt, delta_f, true)
    }

    fn linear_response_impl(&mut self, dt: f64, delta_f: &[f64], reform: bool) -> Result<Vec<f64>> {
        if delta_f.len() != self.u.len() {
            return Err(Error::Definition(
                "load perturbation of the wrong size".into(),
            ));
        }
        let t = self.time;
        self.u_trial.copy_from_slice(&self.u);
        // rate-dependent interactions see the converged state as the start
        // of an increment of length `dt` (no rate): a friction contact
        // answers with its stick stiffness
        self.u_conv.copy_from_slice(&self.u);
        self.assemble(t, dt, Want::Tangent)
            .map_err(|e| Error::NoConvergence {
                time: t,
                cuts: 0,
                reason: Divergence::Kernel(e),
            })?;
        // the quasi-Newton solver's kept factorisation is put back afterwards,
        // so that asking for derivatives does not change later results
        let kept = if self.factor_valid && !reform {
            self.linear.factor_copy()
        } else {
            None
        };
        self.factor_valid = false;
        self.refactorize()?;
        for (k, &g) in self.assembler.free().iter().enumerate() {
            self.du[k] = delta_f[g];
        }
        let solved = self.linear.solve(&mut self.du);
        if reform {
            self.factor_valid = self.settings.max_updates > 0;
        } else if kept.is_some() {
            self.linear.set_factor(kept.as_ref())?;
            self.factor_valid = true;
        }
        solved?;
        let mut out = vec![0.0; self.u.len()];
        for (k, &g) in self.assembler.free().iter().enumerate() {
            out[g] = self.du[k];
        }
        Ok(out)
    }
}
