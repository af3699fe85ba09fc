//! Newton-Raphson solution of the quasi-static equilibrium R(u, t) = 0 with
//! load (time) stepping, line search and automatic increment cutting.
//!
//! * Assembly goes into a fixed compressed-column pattern through precomputed
//!   element → slot maps; nothing is allocated inside the Newton loop.
//! * The symbolic factorisation is computed once when the solver is built;
//!   every iteration refactorises numerically ([`crate::engine::linsolve`]).
//! * Convergence: the residual test
//!   ‖R_free‖ ≤ `residual_tolerance` · F_ref, F_ref = max(‖f_int‖, ‖f_ext‖)
//!   (all dofs, reactions included; not less than 1e-3 of the largest F_ref
//!   of the run, so that unloading does not ask for less than round-off) and, after a correction, the energy test
//!   |ηΔu_{k−1} · R_k| ≤ `energy_tolerance` · E₀, the work of the new
//!   residual on the last correction relative to the largest first-iteration
//!   energy |Δu₀ · R₀| of the run (a step-independent scale). A residual
//!   already within tolerance before any correction, or a thousand times
//!   below it, needs no energy test.
//! * Line search (Crisfield 1991, §9.3): if |s(η)| > ρ|s(0)| with
//!   s(η) = Δu · R(u + ηΔu), η is updated by the secant rule (or halved
//!   after an inverted element), at most `line_search_max` times.
//! * Divergence (too many iterations, non-finite numbers, an inverted element
//!   that line search cannot avoid, a singular tangent) restores the last
//!   converged state and retries with half the increment, up to `max_cuts`
//!   times.

use crate::engine::element::{hex8_kernel, ElementGeometry, ElementOutput, KernelError, Want};
use crate::engine::linsolve::{FactorCopy, Factorization, SparseSolver, Symmetry};
use crate::engine::material::TimeStep;
use crate::engine::problem::{Configuration, LocalContribution, Problem, SurfaceLoadKind};
use crate::engine::reference_cell::HEX_NODE_COORDS;
use crate::error::{Error, Result};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

const NONE: u32 = u32::MAX;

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
/// factor's values; an LU factorisation is not serialised (the deserialised
/// solver re-forms its tangent, converging to the same state within the
/// tolerances).
#[derive(Debug, Clone, Default)]
pub struct SolverMemory {
    /// The kept factorisation (quasi-Newton only).
    pub factor: Option<FactorCopy>,
}

#[derive(Serialize, Deserialize)]
struct SolverMemoryRepr {
    cholesky: Option<Vec<f64>>,
}

impl Serialize for SolverMemory {
    fn serialize<S: serde::Serializer>(&self, ser: S) -> std::result::Result<S::Ok, S::Error> {
        SolverMemoryRepr {
            cholesky: match &self.factor {
                Some(FactorCopy::Cholesky(v)) => Some(v.clone()),
                _ => None,
            },
        }
        .serialize(ser)
    }
}

impl<'de> Deserialize<'de> for SolverMemory {
    fn deserialize<D: serde::Deserializer<'de>>(de: D) -> std::result::Result<Self, D::Error> {
        let r = SolverMemoryRepr::deserialize(de)?;
        Ok(Self {
            factor: r.cholesky.map(FactorCopy::Cholesky),
        })
    }
}

/// Equal when both hold no factor, or the same Cholesky values bit for bit
/// (LU copies are not compared: unequal).
impl PartialEq for SolverMemory {
    fn eq(&self, other: &Self) -> bool {
        match (&self.factor, &other.factor) {
            (None, None) => true,
            (Some(FactorCopy::Cholesky(a)), Some(FactorCopy::Cholesky(b))) => {
                a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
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
}

#[derive(Debug, Clone, Copy)]
struct Norms {
    residual: f64,
    reference: f64,
}

/// The nonlinear solver and the state of one problem.
pub struct Solver {
    /// The problem being solved.
    pub problem: Problem,
    /// Tolerances.
    pub settings: SolverSettings,
    geometry: Vec<ElementGeometry>,
    free: Vec<usize>,
    linear: SparseSolver,
    values: Vec<f64>,
    elem_slots: Vec<u32>,
    inter_dofs: Vec<Vec<usize>>,
    inter_slots: Vec<Vec<u32>>,
    face_slots: Vec<Vec<[u32; 144]>>,
    body_offsets: Vec<usize>,
    hist_offsets: Vec<usize>,
    /// Current time (of the last converged state).
    pub time: f64,
    /// Global dof vector of the last converged state.
    pub u: Vec<f64>,
    u_trial: Vec<f64>,
    u_conv: Vec<f64>,
    hist_old: Vec<f64>,
    hist_new: Vec<f64>,
    fint: Vec<f64>,
    fext: Vec<f64>,
    rhs: Vec<f64>,
    du: Vec<f64>,
    local: Vec<f64>,
    local_k: Vec<f64>,
    theta: Vec<f64>,
    eout: ElementOutput,
    /// Largest first-iteration energy |Δu₀ · R₀| seen (scale of the energy test).
    energy_scale: f64,
    /// Largest reference force seen (floor of the residual test's reference).
    force_scale: f64,
    /// Cumulative counters.
    pub stats: SolverStats,
    /// The linear solver's factorisation is a usable quasi-Newton base.
    factor_valid: bool,
    /// BFGS pairs (s, y, 1/yᵀs) of the current increment.
    bfgs: Vec<(Vec<f64>, Vec<f64>, f64)>,
    n_updates: usize,
    rhs_old: Vec<f64>,
    alpha: Vec<f64>,
    /// An open transaction: whether the factorisation was a usable base at
    /// its start, and a copy of it once the transaction re-forms it.
    checkpoint: Option<(bool, bool)>,
    backup: Option<FactorCopy>,
    par_bufs: Vec<ParBuf>,
    /// Within one [`Solver::advance`]: a quasi-Newton increment failed, so
    /// the rest of the call uses full Newton.
    newton_fallback: bool,
}

impl std::fmt::Debug for Solver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Solver")
            .field("equations", &self.free.len())
            .field("time", &self.time)
            .field("linear", &self.linear)
            .finish()
    }
}

/// One thread's assembly buffers.
struct ParBuf {
    fint: Vec<f64>,
    values: Vec<f64>,
    eout: ElementOutput,
}

/// What the element loop reads (shared between assembly threads).
#[derive(Clone)]
struct ElementPass<'a> {
    problem: &'a Problem,
    geometry: &'a [ElementGeometry],
    slots: &'a [u32],
    hist_offsets: &'a [usize],
    hist_old: &'a [f64],
    u: &'a [f64],
    step: TimeStep,
    want: Want,
}

impl ElementPass<'_> {
    /// Elements `range`; `hist_new` and `theta` hold the elements from
    /// `first` on (the whole arrays for `first` = 0).
    #[allow(clippy::too_many_arguments)]
    fn elements(
        &mut self,
        range: std::ops::Range<usize>,
        first: usize,
        hist_new: &mut [f64],
        theta: &mut [f64],
        fint: &mut [f64],
        values: &mut [f64],
        eout: &mut ElementOutput,
    ) -> std::result::Result<(), KernelError> {
        let p = self.problem;
        let u = self.u;
        let base = self.hist_offsets[first];
        for e in range {
            let conn = &p.mesh.elements[e];
            let mat = &*p.materials[p.element_material[e]];
            let ue = conn.map(|n| [u[3 * n], u[3 * n + 1], u[3 * n + 2]]);
            let (h0, h1) = (self.hist_offsets[e], self.hist_offsets[e + 1]);
            hex8_kernel(
                &self.geometry[e],
                &ue,
                mat,
                p.formulation,
                self.step,
                &self.hist_old[h0..h1],
                &mut hist_new[h0 - base..h1 - base],
                self.want,
                eout,
            )?;
            theta[e - first] = eout.theta;
            for a in 0..8 {
                for i in 0..3 {
                    fint[3 * conn[a] + i] += eout.force[3 * a + i];
                }
            }
            if self.want == Want::Tangent {
                let slots = &self.slots[e * 576..(e + 1) * 576];
                for (k, &s) in slots.iter().enumerate() {
                    if s != NONE {
                        values[s as usize] += eout.stiffness[k];
                    }
                }
            }
        }
        Ok(())
    }
}

/// Sparsity pattern builder: sorted unique rows per column.
struct PatternBuilder {
    cols: Vec<Vec<usize>>,
}

impl PatternBuilder {
    fn add(&mut self, eqs: &[u32]) {
        for &j in eqs.iter().filter(|&&j| j != NONE) {
            let col = &mut self.cols[j as usize];
            col.extend(eqs.iter().filter(|&&i| i != NONE).map(|&i| i as usize));
        }
    }
    fn finish(mut self) -> (Vec<usize>, Vec<usize>) {
        let mut cp = vec![0];
        let mut ri = vec![];
        for c in &mut self.cols {
            c.sort_unstable();
            c.dedup();
            ri.extend_from_slice(c);
            cp.push(ri.len());
        }
        (cp, ri)
    }
}

fn slot(cp: &[usize], ri: &[usize], row: u32, col: u32) -> u32 {
    if row == NONE || col == NONE {
        return NONE;
    }
    let (s, e) = (cp[col as usize], cp[col as usize + 1]);
    let k = ri[s..e]
        .binary_search(&(row as usize))
        .expect("entry in pattern");
    (s + k) as u32
}

fn slots_for(cp: &[usize], ri: &[usize], eqs: &[u32]) -> Vec<u32> {
    let m = eqs.len();
    let mut v = vec![NONE; m * m];
    for i in 0..m {
        for j in 0..m {
            v[i * m + j] = slot(cp, ri, eqs[i], eqs[j]);
        }
    }
    v
}

/// Bilinear shape functions and derivatives of a quad face at (ξ, η).
fn quad_shape(xi: f64, eta: f64) -> ([f64; 4], [[f64; 2]; 4]) {
    let c = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
    let mut n = [0.0; 4];
    let mut d = [[0.0; 2]; 4];
    for a in 0..4 {
        n[a] = 0.25 * (1.0 + c[a][0] * xi) * (1.0 + c[a][1] * eta);
        d[a] = [
            0.25 * c[a][0] * (1.0 + c[a][1] * eta),
            0.25 * c[a][1] * (1.0 + c[a][0] * xi),
        ];
    }
    (n, d)
}

fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

impl Solver {
    /// Validates the problem, numbers the equations, builds the sparsity
    /// pattern, the slot maps and the symbolic factorisation.
    pub fn new(problem: Problem, settings: SolverSettings) -> Result<Self> {
        problem.validate()?;
        let mesh = &problem.mesh;
        let ndof = problem.n_dofs();
        let geometry = mesh
            .elements
            .iter()
            .enumerate()
            .map(|(e, conn)| {
                ElementGeometry::new(&conn.map(|i| mesh.nodes[i]))
                    .ok_or_else(|| Error::Mesh(format!("element {e} is inverted or degenerate")))
            })
            .collect::<Result<Vec<_>>>()?;
        // Equation numbering: prescribed dofs get none.
        let mut prescribed = vec![false; ndof];
        for d in &problem.dirichlet {
            for &(n, c, _) in &d.dofs {
                prescribed[3 * n + c] = true;
            }
        }
        let body_offsets = problem.body_offsets();
        for &(b, j, _, _) in &problem.body_dirichlet {
            prescribed[body_offsets[b] + j] = true;
        }
        let mut eq = vec![NONE; ndof];
        let mut free = vec![];
        for (i, p) in prescribed.iter().enumerate() {
            if !p {
                eq[i] = free.len() as u32;
                free.push(i);
            }
        }
        let neq = free.len();
        if neq == 0 {
            return Err(Error::Definition(
                "every degree of freedom is prescribed".into(),
            ));
        }
        let u = vec![0.0; ndof];
        // Pattern
        let mut pb = PatternBuilder {
            cols: vec![vec![]; neq],
        };
        let elem_eqs: Vec<[u32; 24]> = mesh
            .elements
            .iter()
            .map(|conn| {
                let mut v = [NONE; 24];
                for a in 0..8 {
                    for i in 0..3 {
                        v[3 * a + i] = eq[3 * conn[a] + i];
                    }
                }
                v
            })
            .collect();
        for e in &elem_eqs {
            pb.add(e);
        }
        let config = Configuration {
            time: 0.0,
            mesh,
            bodies: &problem.bodies,
            u: &u,
            body_offsets: &body_offsets,
        };
        let inter_dofs: Vec<Vec<usize>> = problem
            .interactions
            .iter()
            .map(|i| i.dofs(&config))
            .collect();
        let inter_eqs: Vec<Vec<u32>> = inter_dofs
            .iter()
            .map(|d| d.iter().map(|&g| eq[g]).collect())
            .collect();
        for e in &inter_eqs {
            pb.add(e);
        }
        let face_eqs: Vec<Vec<[u32; 12]>> = problem
            .surface_loads
            .iter()
            .map(|l| {
                l.faces
                    .iter()
                    .map(|&f| {
                        let nodes = mesh.face_nodes(f);
                        let mut v = [NONE; 12];
                        for a in 0..4 {
                            for i in 0..3 {
                                v[3 * a + i] = eq[3 * nodes[a] + i];
                            }
                        }
                        v
                    })
                    .collect()
            })
            .collect();
        for l in &face_eqs {
            for f in l {
                pb.add(f);
            }
        }
        let (cp, ri) = pb.finish();
        let elem_slots: Vec<u32> = elem_eqs
            .iter()
            .flat_map(|e| slots_for(&cp, &ri, e))
            .collect();
        let inter_slots = inter_eqs.iter().map(|e| slots_for(&cp, &ri, e)).collect();
        let face_slots = face_eqs
            .iter()
            .map(|l| {
                l.iter()
                    .map(|f| {
                        let v = slots_for(&cp, &ri, f);
                        let mut a = [NONE; 144];
                        a.copy_from_slice(&v);
                        a
                    })
                    .collect()
            })
            .collect();
        let symmetric = problem.interactions.iter().all(|i| i.symmetric_in(&config))
            && problem
                .surface_loads
                .iter()
                .all(|l| !matches!(l.kind, SurfaceLoadKind::Pressure { follower: true, .. }));
        let nnz = ri.len();
        let linear = SparseSolver::new(
            neq,
            cp,
            ri,
            if symmetric {
                Symmetry::Symmetric
            } else {
                Symmetry::Unsymmetric
            },
        )?;
        let mut hist_offsets = Vec::with_capacity(mesh.n_elements() + 1);
        let mut off = 0;
        for &m in &problem.element_material {
            hist_offsets.push(off);
            off += 8 * problem.materials[m].history_len();
        }
        hist_offsets.push(off);
        let mut hist_old = vec![0.0; off];
        for (e, &m) in problem.element_material.iter().enumerate() {
            let mat = &problem.materials[m];
            let hl = mat.history_len();
            for g in 0..8 {
                let s = hist_offsets[e] + g * hl;
                mat.init_history(&mut hist_old[s..s + hl]);
            }
        }
        let max_local = inter_dofs.iter().map(Vec::len).max().unwrap_or(0);
        let n_el = mesh.n_elements();
        Ok(Self {
            settings,
            geometry,
            free,
            linear,
            values: vec![0.0; nnz],
            elem_slots,
            inter_dofs,
            inter_slots,
            face_slots,
            body_offsets,
            hist_offsets,
            time: 0.0,
            u_trial: u.clone(),
            u_conv: u.clone(),
            u,
            hist_new: hist_old.clone(),
            hist_old,
            fint: vec![0.0; ndof],
            fext: vec![0.0; ndof],
            rhs: vec![0.0; neq],
            du: vec![0.0; neq],
            local: vec![0.0; max_local],
            local_k: vec![0.0; max_local * max_local],
            theta: vec![1.0; n_el],
            eout: ElementOutput::default(),
            stats: SolverStats::default(),
            factor_valid: false,
            bfgs: vec![],
            n_updates: 0,
            rhs_old: vec![0.0; neq],
            alpha: vec![],
            checkpoint: None,
            backup: None,
            par_bufs: vec![],
            newton_fallback: false,
            energy_scale: f64::MIN_POSITIVE,
            force_scale: 0.0,
            problem,
        })
    }

    /// Number of equations (free dofs).
    pub fn n_equations(&self) -> usize {
        self.free.len()
    }

    /// Stored entries of the tangent pattern.
    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    /// The sparse solver (counters, factor size).
    pub fn linear_solver(&self) -> &SparseSolver {
        &self.linear
    }

    /// Offsets of the body angles in [`Solver::u`].
    pub fn body_offsets(&self) -> &[usize] {
        &self.body_offsets
    }

    /// Displacement of a node in the converged state.
    pub fn displacement(&self, node: usize) -> Vector3<f64> {
        Vector3::new(self.u[3 * node], self.u[3 * node + 1], self.u[3 * node + 2])
    }

    /// Element volume ratios θ = v/V at the last assembly.
    pub fn element_volume_ratios(&self) -> &[f64] {
        &self.theta
    }

    /// Converged history variables (material state) of all Gauss points.
    pub fn history(&self) -> &[f64] {
        &self.hist_old
    }

    /// History of element `e` (8 Gauss points).
    pub fn element_history(&self, e: usize) -> &[f64] {
        &self.hist_old[self.hist_offsets[e]..self.hist_offsets[e + 1]]
    }

    /// Element geometry (reference gradients, volumes).
    pub fn element_geometry(&self, e: usize) -> &ElementGeometry {
        &self.geometry[e]
    }

    /// Nodal internal forces of the last assembly (reactions at prescribed dofs).
    pub fn internal_forces(&self) -> &[f64] {
        &self.fint
    }

    /// The convergence scales (largest first-iteration energy, largest
    /// reference force seen); part of the state for an exact restore.
    pub fn convergence_scales(&self) -> (f64, f64) {
        (self.energy_scale, self.force_scale)
    }

    /// Sets the convergence scales (see [`Solver::convergence_scales`]).
    pub fn set_convergence_scales(&mut self, scales: (f64, f64)) {
        self.energy_scale = scales.0;
        self.force_scale = scales.1;
    }

    /// Replaces the state (time, dofs, history), e.g. to roll back.
    pub fn set_state(&mut self, time: f64, u: &[f64], history: &[f64]) -> Result<()> {
        if u.len() != self.u.len() || history.len() != self.hist_old.len() {
            return Err(Error::Definition("state of the wrong size".into()));
        }
        self.time = time;
        self.u.copy_from_slice(u);
        self.hist_old.copy_from_slice(history);
        Ok(())
    }

    /// The algorithmic memory (the kept factorisation) for a snapshot.
    pub fn memory(&self) -> SolverMemory {
        SolverMemory {
            factor: if self.factor_valid {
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
        self.checkpoint = Some((self.factor_valid, false));
    }

    /// Closes the transaction, keeping what it did.
    pub fn commit(&mut self) {
        self.checkpoint = None;
    }

    /// Undoes the transaction's changes to the kept factorisation (the
    /// caller restores the physical state with [`Solver::set_state`]).
    pub fn rollback(&mut self) -> Result<()> {
        if let Some((valid, saved)) = self.checkpoint.take() {
            if saved {
                self.linear.set_factor(self.backup.as_ref())?;
            }
            self.factor_valid = valid;
        }
        Ok(())
    }

    /// Numeric factorisation of `values`, saving the kept one first when a
    /// transaction needs it back on rollback.
    fn refactorize(&mut self) -> Result<Factorization> {
        if let Some((valid, saved)) = &mut self.checkpoint {
            if *valid && !*saved {
                self.linear.copy_factor_into(&mut self.backup);
                *saved = true;
            }
        }
        self.linear.factorize(&self.values)
    }

    /// BFGS direction −H **R** by the two-loop recursion over the stored
    /// pairs, with the factorised tangent as H₀ (`du` ← `rhs`).
    fn quasi_newton_direction(&mut self) -> Result<()> {
        self.du.copy_from_slice(&self.rhs);
        let m = self.n_updates;
        if self.alpha.len() < m {
            self.alpha.resize(m, 0.0);
        }
        for i in (0..m).rev() {
            let (sv, yv, rho) = &self.bfgs[i];
            let a = rho * dot(sv, &self.du);
            self.alpha[i] = a;
            self.du.iter_mut().zip(yv).for_each(|(q, y)| *q -= a * y);
        }
        self.linear.solve(&mut self.du)?;
        for i in 0..m {
            let (sv, yv, rho) = &self.bfgs[i];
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
            self.bfgs.push((vec![0.0; n], vec![0.0; n], 0.0));
        }
        let (sv, yv, rho) = &mut self.bfgs[k];
        let mut ys = 0.0;
        let (mut yy, mut ss) = (0.0, 0.0);
        for i in 0..n {
            sv[i] = eta * self.du[i];
            yv[i] = self.rhs[i] - self.rhs_old[i];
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
        for &(b, j, v, ref curve) in &self.problem.body_dirichlet {
            u[self.body_offsets[b] + j] = v * curve.eval(t);
        }
    }

    /// Assembles internal and external forces (and the tangent) at `u_trial`.
    fn assemble(&mut self, t: f64, dt: f64, want: Want) -> std::result::Result<Norms, KernelError> {
        if want == Want::Tangent {
            self.stats.assemblies += 1;
            self.values.iter_mut().for_each(|v| *v = 0.0);
        } else {
            self.stats.residual_assemblies += 1;
        }
        self.fint.iter_mut().for_each(|v| *v = 0.0);
        self.fext.iter_mut().for_each(|v| *v = 0.0);
        let step = TimeStep { dt };
        let n_el = self.problem.mesh.n_elements();
        // threads pay off only for enough work: a tangent of some hundred
        // elements, a residual of some thousands (spawning costs tens of µs)
        let work = n_el * if want == Want::Tangent { 8 } else { 1 };
        let threads = if work >= 2000 {
            self.settings.threads.clamp(1, n_el.max(1))
        } else {
            1
        };
        let ctx = ElementPass {
            problem: &self.problem,
            geometry: &self.geometry,
            slots: &self.elem_slots,
            hist_offsets: &self.hist_offsets,
            hist_old: &self.hist_old,
            u: &self.u_trial,
            step,
            want,
        };
        if threads == 1 {
            ctx.clone().elements(
                0..n_el,
                0,
                &mut self.hist_new,
                &mut self.theta,
                &mut self.fint,
                &mut self.values,
                &mut self.eout,
            )?;
        } else {
            // Contiguous element ranges, one per thread, each into its own
            // force and tangent buffers, summed in a fixed order: the same
            // result for the same number of threads.
            let ndof = self.fint.len();
            let nnz = self.values.len();
            self.par_bufs.resize_with(threads - 1, || ParBuf {
                fint: vec![0.0; ndof],
                values: vec![0.0; nnz],
                eout: ElementOutput::default(),
            });
            let bounds: Vec<usize> = (0..=threads).map(|k| k * n_el / threads).collect();
            let (h_first, mut h_rest) = self.hist_new.split_at_mut(self.hist_offsets[bounds[1]]);
            let (t_first, mut t_rest) = self.theta.split_at_mut(bounds[1]);
            let results: Vec<std::result::Result<(), KernelError>> = std::thread::scope(|sc| {
                let mut handles = vec![];
                for (k, buf) in self.par_bufs.iter_mut().enumerate() {
                    let (e0, e1) = (bounds[k + 1], bounds[k + 2]);
                    let (h, hr) = std::mem::take(&mut h_rest)
                        .split_at_mut(self.hist_offsets[e1] - self.hist_offsets[e0]);
                    h_rest = hr;
                    let (th, tr) = std::mem::take(&mut t_rest).split_at_mut(e1 - e0);
                    t_rest = tr;
                    let mut c = ctx.clone();
                    handles.push(sc.spawn(move || {
                        buf.fint.iter_mut().for_each(|v| *v = 0.0);
                        if want == Want::Tangent {
                            buf.values.iter_mut().for_each(|v| *v = 0.0);
                        }
                        c.elements(
                            e0..e1,
                            e0,
                            h,
                            th,
                            &mut buf.fint,
                            &mut buf.values,
                            &mut buf.eout,
                        )
                    }));
                }
                let mut c = ctx.clone();
                let first = c.elements(
                    0..bounds[1],
                    0,
                    h_first,
                    t_first,
                    &mut self.fint,
                    &mut self.values,
                    &mut self.eout,
                );
                let mut r = vec![first];
                r.extend(
                    handles
                        .into_iter()
                        .map(|h| h.join().expect("assembly thread")),
                );
                r
            });
            for r in results {
                r?;
            }
            for buf in &self.par_bufs {
                self.fint
                    .iter_mut()
                    .zip(&buf.fint)
                    .for_each(|(a, b)| *a += b);
                if want == Want::Tangent {
                    self.values
                        .iter_mut()
                        .zip(&buf.values)
                        .for_each(|(a, b)| *a += b);
                }
            }
        }
        let p = &self.problem;
        let u = &self.u_trial;
        // Nodal loads
        for l in &p.nodal_loads {
            let f = l.force * l.curve.eval(t);
            for &n in &l.nodes {
                for i in 0..3 {
                    self.fext[3 * n + i] += f[i];
                }
            }
        }
        // Surface loads (2×2 Gauss on each quad face)
        let gp = crate::engine::reference_cell::GAUSS_2;
        for (li, l) in p.surface_loads.iter().enumerate() {
            let s = l.curve.eval(t);
            for (fi, &face) in l.faces.iter().enumerate() {
                let nodes = p.mesh.face_nodes(face);
                let xr = nodes.map(|n| p.mesh.nodes[n]);
                let xc = nodes
                    .map(|n| p.mesh.nodes[n] + Vector3::new(u[3 * n], u[3 * n + 1], u[3 * n + 2]));
                let mut fl = [0.0; 12];
                let mut kl = [0.0; 144];
                for &(xi, eta) in &[(-gp, -gp), (gp, -gp), (gp, gp), (-gp, gp)] {
                    let (n, d) = quad_shape(xi, eta);
                    match l.kind {
                        SurfaceLoadKind::Pressure {
                            magnitude,
                            follower,
                        } => {
                            let x = if follower { &xc } else { &xr };
                            let mut g1 = Vector3::zeros();
                            let mut g2 = Vector3::zeros();
                            for a in 0..4 {
                                g1 += x[a] * d[a][0];
                                g2 += x[a] * d[a][1];
                            }
                            let pr = magnitude * s;
                            let normal = g1.cross(&g2);
                            for a in 0..4 {
                                for i in 0..3 {
                                    fl[3 * a + i] -= pr * n[a] * normal[i];
                                }
                            }
                            if follower && want == Want::Tangent {
                                let (s1, s2) = (skew(&g1), skew(&g2));
                                for a in 0..4 {
                                    for b in 0..4 {
                                        // ∂f_a/∂x_b = −p N_a ([g1]× N_b,η − [g2]× N_b,ξ)
                                        let m = (s1 * d[b][1] - s2 * d[b][0]) * (-pr * n[a]);
                                        for i in 0..3 {
                                            for k in 0..3 {
                                                kl[(3 * a + i) * 12 + 3 * b + k] += m[(i, k)];
                                            }
                                        }
                                    }
                                }
                            }
                        }
                        SurfaceLoadKind::Traction(tv) => {
                            let mut g1 = Vector3::zeros();
                            let mut g2 = Vector3::zeros();
                            for a in 0..4 {
                                g1 += xr[a] * d[a][0];
                                g2 += xr[a] * d[a][1];
                            }
                            let da = g1.cross(&g2).norm();
                            for a in 0..4 {
                                for i in 0..3 {
                                    fl[3 * a + i] += tv[i] * s * n[a] * da;
                                }
                            }
                        }
                    }
                }
                for a in 0..4 {
                    for i in 0..3 {
                        self.fext[3 * nodes[a] + i] += fl[3 * a + i];
                    }
                }
                if want == Want::Tangent {
                    if let SurfaceLoadKind::Pressure { follower: true, .. } = l.kind {
                        for (k, &sl) in self.face_slots[li][fi].iter().enumerate() {
                            if sl != NONE {
                                // K = ∂f_int/∂u − ∂f_ext/∂u
                                self.values[sl as usize] -= kl[k];
                            }
                        }
                    }
                }
            }
        }
        // Interactions
        let config = Configuration {
            time: t,
            mesh: &p.mesh,
            bodies: &p.bodies,
            u,
            body_offsets: &self.body_offsets,
        };
        let mut energy = 0.0;
        for (ii, inter) in p.interactions.iter().enumerate() {
            let dofs = &self.inter_dofs[ii];
            let m = dofs.len();
            let fl = &mut self.local[..m];
            fl.iter_mut().for_each(|v| *v = 0.0);
            let kl = &mut self.local_k[..m * m];
            kl.iter_mut().for_each(|v| *v = 0.0);
            inter.evaluate(
                &config,
                LocalContribution {
                    energy: &mut energy,
                    force: fl,
                    tangent: if want == Want::Tangent {
                        Some(kl)
                    } else {
                        None
                    },
                },
            );
            for (k, &g) in dofs.iter().enumerate() {
                self.fint[g] += self.local[k];
            }
            if want == Want::Tangent {
                for (k, &sl) in self.inter_slots[ii].iter().enumerate() {
                    if sl != NONE {
                        self.values[sl as usize] += self.local_k[k];
                    }
                }
            }
        }
        let mut r2 = 0.0;
        for (k, &g) in self.free.iter().enumerate() {
            let r = self.fint[g] - self.fext[g];
            self.rhs[k] = r;
            r2 += r * r;
        }
        let nf = self.fint.iter().map(|v| v * v).sum::<f64>().sqrt();
        let ne = self.fext.iter().map(|v| v * v).sum::<f64>().sqrt();
        let residual = r2.sqrt();
        if !residual.is_finite() {
            return Err(KernelError::NonFinite);
        }
        Ok(Norms {
            residual,
            reference: nf.max(ne),
        })
    }

    fn set_trial(&mut self, eta: f64) {
        // u_trial = u_base + η Δu on free dofs; u_base is kept in `u_trial` minus last step
        for (k, &g) in self.free.iter().enumerate() {
            self.u_trial[g] = self.u[g] + eta * self.du[k];
        }
    }

    fn dot_du_r(&self) -> f64 {
        self.du.iter().zip(&self.rhs).map(|(a, b)| a * b).sum()
    }

    /// One increment from the current time to `t_new` (no cutting). On
    /// failure the converged state is left untouched.
    pub fn increment(&mut self, t_new: f64) -> Result<IncrementReport> {
        let dt = t_new - self.time;
        self.u_trial.copy_from_slice(&self.u);
        let mut ut = std::mem::take(&mut self.u_trial);
        self.apply_dirichlet(&mut ut, t_new);
        self.u_trial = ut;
        // the base for line search is the current iterate: keep it in `u`
        self.u_conv.copy_from_slice(&self.u);
        let res = self.newton(t_new, dt);
        match res {
            Ok(rep) => {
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
        let fail = |reason: String| Error::NoConvergence {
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
            .map_err(|e| fail(format!("{e:?}")))?;
        // whether `values` holds the tangent at the current iterate
        let mut have_tangent = first == Want::Tangent;
        // line-search evaluations: full Newton needs the tangent at the
        // accepted point for its next iteration, quasi-Newton only residuals
        let ls_want = if qn { Want::Residual } else { Want::Tangent };
        let mut residuals = vec![norms.residual];
        let mut last_energy = f64::INFINITY;
        for k in 0..=s.max_iterations {
            // Reference force: this configuration's, but not less than 1e-3 of
            // the largest seen in the run, so that an unloaded state after a
            // loaded one is not held to a tolerance below round-off.
            self.force_scale = self.force_scale.max(norms.reference);
            let tol = s.residual_tolerance * norms.reference.max(1e-3 * self.force_scale);
            // Converged when the residual test holds and either no correction
            // was needed (k = 0), or the energy of the last correction is
            // small against the largest first-iteration energy seen so far
            // (a step-independent scale, so steps that start near
            // equilibrium can converge), or the residual is at round-off.
            let energy_ok = last_energy <= s.energy_tolerance * self.energy_scale;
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
                            .map_err(|e| fail(format!("{e:?}")))?;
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
                self.energy_scale = self.energy_scale.max(s0.abs());
            }
            // Trial η = 1 (or less, to keep body rotations within the trust
            // region), then line search on s(η) = Δu · R(u + ηΔu).
            let mut eta: f64 = 1.0;
            let n_nodes_dofs = 3 * self.problem.mesh.n_nodes();
            for (k, &g) in self.free.iter().enumerate() {
                if g >= n_nodes_dofs {
                    let d = self.du[k].abs();
                    if d > s.max_rotation_increment {
                        eta = eta.min(s.max_rotation_increment / d);
                    }
                }
            }
            if qn {
                self.rhs_old.copy_from_slice(&self.rhs);
            }
            let mut best: Option<(Norms, f64, f64)> = None;
            let mut last_ok = false;
            for ls in 0..=s.line_search_max {
                self.set_trial(eta);
                match self.assemble(t, dt, ls_want) {
                    Ok(n) => {
                        let s_eta = self.dot_du_r();
                        best = Some((n, s_eta, eta));
                        last_ok = true;
                        if !s.line_search || s_eta.abs() <= s.line_search_ratio * s0.abs() {
                            break;
                        }
                        let e = eta * s0 / (s0 - s_eta);
                        eta = if e.is_finite() && e > 0.0 {
                            e.clamp(0.1 * eta, 1.0)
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
                return Err(fail(
                    "inverted element that line search could not avoid".into(),
                ));
            };
            if !last_ok {
                // re-evaluate at the last admissible step length
                self.set_trial(best_eta);
                n = self
                    .assemble(t, dt, ls_want)
                    .map_err(|e| fail(format!("{e:?}")))?;
                s_eta = self.dot_du_r();
            }
            have_tangent = ls_want == Want::Tangent;
            let eta = best_eta;
            let previous = norms.residual;
            norms = n;
            last_energy = (eta * s_eta).abs();
            self.u.copy_from_slice(&self.u_trial);
            residuals.push(norms.residual);
            if norms.residual > 1e8 * residuals[0].max(norms.reference) {
                return Err(fail("residual diverged".into()));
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
        Err(fail(format!(
            "{} iterations, residual {:.3e} (reference {:.3e})",
            s.max_iterations, norms.residual, norms.reference
        )))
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
        let r = self.advance_inner(t_target);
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
                Err(_) if self.settings.max_updates > 0 && !self.newton_fallback => {
                    self.newton_fallback = true;
                }
                Err(e) => {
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
                }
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

/// Isoparametric coordinates of element corners (re-exported for locating points).
pub const CORNERS: [[f64; 3]; 8] = HEX_NODE_COORDS;

/// Wall-clock split of one Newton iteration.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IterationTiming {
    /// Element and load assembly into the fixed pattern (s).
    pub assembly: f64,
    /// Numeric factorisation (s).
    pub factorization: f64,
    /// Forward/back substitution (s).
    pub solve: f64,
}

impl Solver {
    /// Performs (and times) the work of one Newton iteration at the current
    /// state — tangent assembly, numeric factorisation, solve — without
    /// changing the state. Used by the benchmarks.
    pub fn time_iteration(&mut self) -> Result<IterationTiming> {
        use std::time::Instant;
        let t = self.time;
        self.u_trial.copy_from_slice(&self.u);
        let t0 = Instant::now();
        self.assemble(t, 0.0, Want::Tangent)
            .map_err(|e| Error::NoConvergence {
                time: t,
                cuts: 0,
                reason: format!("{e:?}"),
            })?;
        let t1 = Instant::now();
        self.factor_valid = false;
        self.refactorize()?;
        let t2 = Instant::now();
        self.du.copy_from_slice(&self.rhs);
        self.linear.solve(&mut self.du)?;
        let t3 = Instant::now();
        Ok(IterationTiming {
            assembly: (t1 - t0).as_secs_f64(),
            factorization: (t2 - t1).as_secs_f64(),
            solve: (t3 - t2).as_secs_f64(),
        })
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
        self.assemble(t, dt, Want::Tangent)
            .map_err(|e| Error::NoConvergence {
                time: t,
                cuts: 0,
                reason: format!("{e:?}"),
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
        for (k, &g) in self.free.iter().enumerate() {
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
        for (k, &g) in self.free.iter().enumerate() {
            out[g] = self.du[k];
        }
        Ok(out)
    }
}
