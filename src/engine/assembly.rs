//! Assembly of the discrete equilibrium into a fixed compressed-column
//! pattern.
//!
//! The global dof vector **u** holds three displacements per node followed
//! by the rigid-body angles ([`Problem::body_offsets`]). Prescribed dofs
//! (Dirichlet conditions on nodes and on body angles) get no equation; the
//! others are numbered in dof order, equation k ↔ dof `free[k]`.
//!
//! At a configuration **u** (time t, step Δt) the [`Assembler`] computes
//!
//! * the internal forces **f**_int = Σ_e **A**_eᵀ **f**_e(**u**_e) + Σ_i
//!   **A**_iᵀ **f**_i(**u**) (elements, then interactions: springs, body
//!   forces, contact), on all dofs, so that the entries at prescribed dofs
//!   are the reactions;
//! * the external forces **f**_ext: nodal loads **F**·c(t) and surface loads
//!   ([`crate::engine::surface`]);
//! * the residual **R** = (**f**_int − **f**_ext) restricted to the free dofs,
//!   and its norm ‖**R**‖ with the reference force
//!   F_ref = max(‖**f**_int‖, ‖**f**_ext‖);
//! * on request, the tangent **K** = ∂**R**/∂**u** over the free dofs:
//!   Σ_e **A**_eᵀ **K**_e **A**_e + Σ_i **A**_iᵀ **K**_i **A**_i − Σ_f
//!   **A**_fᵀ (∂**f**_f/∂**u**) **A**_f (the last term only for follower
//!   pressures).
//!
//! The pattern is the union of the element, interaction and loaded-face
//! couplings, built once; every local matrix entry has a precomputed slot
//! (its index in the values array, or none for a prescribed row or column),
//! so assembling is a scatter-add into preallocated storage. The element
//! loop runs on one thread or on contiguous element ranges, one per thread,
//! each into its own buffers, summed in a fixed order.

use crate::engine::element::{
    hex8_kernel, ElementGeometry, ElementOutput, KernelError, Want, HEX8_DOFS, HEX8_TANGENT_LEN,
};
use crate::engine::linsolve::Symmetry;
use crate::engine::material::TimeStep;
use crate::engine::problem::{Configuration, LocalContribution, Problem, SurfaceLoadKind};
use crate::engine::surface::{pressure_face, traction_face, FACE_DOFS, FACE_TANGENT_LEN};
use crate::error::{Error, Result};
use nalgebra::Vector3;

/// No equation (a prescribed dof), or no slot (a prescribed row or column).
pub(crate) const NONE: u32 = u32::MAX;

/// Norms of one assembly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Norms {
    /// ‖**R**‖ over the free dofs.
    pub residual: f64,
    /// Reference force F_ref = max(‖**f**_int‖, ‖**f**_ext‖) over all dofs.
    pub reference: f64,
    /// ‖Σ_e **A**_eᵀ **f**_e‖ over all dofs: the elements' internal forces
    /// alone. At an equilibrium they balance the interactions (contact,
    /// springs, the blade's load), which ‖**f**_int‖ does not show when no
    /// dof is prescribed (no reactions): the scale of
    /// [`crate::engine::solver::SolverSettings::element_force_reference`].
    pub element_force: f64,
}

/// What one assembly is evaluated at.
pub struct Evaluation<'a> {
    /// The problem.
    pub problem: &'a Problem,
    /// The global dof vector (prescribed values included).
    pub u: &'a [f64],
    /// The dof vector of the last converged state, the start of the
    /// increment (seen by rate-dependent interactions as
    /// [`Configuration::u_old`]); `u` outside an increment.
    pub u_old: &'a [f64],
    /// Converged history of all Gauss points (read).
    pub history_old: &'a [f64],
    /// Updated history of all Gauss points (written).
    pub history_new: &'a mut [f64],
    /// Time t (load curves).
    pub time: f64,
    /// Time step Δt (rate-dependent materials).
    pub dt: f64,
    /// Threads for the element loop (used only for enough work).
    pub threads: usize,
}

/// The compressed-column sparsity pattern of the tangent (sorted rows per
/// column, both triangles).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Pattern {
    /// Column pointers (n + 1).
    pub col_ptr: Vec<usize>,
    /// Row indices.
    pub row_idx: Vec<usize>,
}

/// The equation numbering, the fixed pattern with its slot maps, and the
/// force, residual and tangent buffers of the assembly.
pub struct Assembler {
    geometry: Vec<ElementGeometry>,
    free: Vec<usize>,
    pattern: Pattern,
    symmetry: Symmetry,
    values: Vec<f64>,
    elem_slots: Vec<u32>,
    inter_dofs: Vec<Vec<usize>>,
    inter_slots: Vec<Vec<u32>>,
    face_slots: Vec<Vec<[u32; FACE_TANGENT_LEN]>>,
    body_offsets: Vec<usize>,
    hist_offsets: Vec<usize>,
    fint: Vec<f64>,
    fext: Vec<f64>,
    rhs: Vec<f64>,
    local: Vec<f64>,
    local_k: Vec<f64>,
    theta: Vec<f64>,
    eout: ElementOutput,
    par_bufs: Vec<ParBuf>,
}

impl std::fmt::Debug for Assembler {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Assembler")
            .field("equations", &self.free.len())
            .field("nnz", &self.values.len())
            .field("symmetry", &self.symmetry)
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
                let slots = &self.slots[e * HEX8_TANGENT_LEN..(e + 1) * HEX8_TANGENT_LEN];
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
    fn finish(mut self) -> Pattern {
        let mut cp = vec![0];
        let mut ri = vec![];
        for c in &mut self.cols {
            c.sort_unstable();
            c.dedup();
            ri.extend_from_slice(c);
            cp.push(ri.len());
        }
        Pattern {
            col_ptr: cp,
            row_idx: ri,
        }
    }
}

impl Pattern {
    /// The slot of entry (row, col), or [`NONE`] for a prescribed row or column.
    fn slot(&self, row: u32, col: u32) -> u32 {
        if row == NONE || col == NONE {
            return NONE;
        }
        let (s, e) = (self.col_ptr[col as usize], self.col_ptr[col as usize + 1]);
        let k = self.row_idx[s..e]
            .binary_search(&(row as usize))
            .expect("entry in pattern");
        (s + k) as u32
    }

    /// Slots of a local matrix over equations `eqs`, row-major.
    fn slots_for(&self, eqs: &[u32]) -> Vec<u32> {
        let m = eqs.len();
        let mut v = vec![NONE; m * m];
        for i in 0..m {
            for j in 0..m {
                v[i * m + j] = self.slot(eqs[i], eqs[j]);
            }
        }
        v
    }
}

impl Assembler {
    /// Numbers the equations, builds the pattern and the slot maps and
    /// allocates every buffer of the assembly. The problem must be valid.
    pub fn new(problem: &Problem) -> Result<Self> {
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
        for d in &problem.body_dirichlet {
            prescribed[body_offsets[d.body] + d.axis] = true;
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
        let elem_eqs: Vec<[u32; HEX8_DOFS]> = mesh
            .elements
            .iter()
            .map(|conn| {
                let mut v = [NONE; HEX8_DOFS];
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
            u_old: &u,
            dt: 0.0,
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
        let face_eqs: Vec<Vec<[u32; FACE_DOFS]>> = problem
            .surface_loads
            .iter()
            .map(|l| {
                l.faces
                    .iter()
                    .map(|&f| {
                        let nodes = mesh.face_nodes(f);
                        let mut v = [NONE; FACE_DOFS];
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
        let pattern = pb.finish();
        let elem_slots: Vec<u32> = elem_eqs.iter().flat_map(|e| pattern.slots_for(e)).collect();
        let inter_slots = inter_eqs.iter().map(|e| pattern.slots_for(e)).collect();
        let face_slots = face_eqs
            .iter()
            .map(|l| {
                l.iter()
                    .map(|f| {
                        let v = pattern.slots_for(f);
                        let mut a = [NONE; FACE_TANGENT_LEN];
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
        let nnz = pattern.row_idx.len();
        let mut hist_offsets = Vec::with_capacity(mesh.n_elements() + 1);
        let mut off = 0;
        for &m in &problem.element_material {
            hist_offsets.push(off);
            off += 8 * problem.materials[m].history_len();
        }
        hist_offsets.push(off);
        let max_local = inter_dofs.iter().map(Vec::len).max().unwrap_or(0);
        let n_el = mesh.n_elements();
        Ok(Self {
            geometry,
            free,
            pattern,
            symmetry: if symmetric {
                Symmetry::Symmetric
            } else {
                Symmetry::Unsymmetric
            },
            values: vec![0.0; nnz],
            elem_slots,
            inter_dofs,
            inter_slots,
            face_slots,
            body_offsets,
            hist_offsets,
            fint: vec![0.0; ndof],
            fext: vec![0.0; ndof],
            rhs: vec![0.0; neq],
            local: vec![0.0; max_local],
            local_k: vec![0.0; max_local * max_local],
            theta: vec![1.0; n_el],
            eout: ElementOutput::default(),
            par_bufs: vec![],
        })
    }

    /// Number of equations (free dofs).
    pub fn n_equations(&self) -> usize {
        self.free.len()
    }

    /// The dof of each equation (equation k ↔ dof `free()[k]`).
    pub fn free(&self) -> &[usize] {
        &self.free
    }

    /// The sparsity pattern of the tangent.
    pub fn pattern(&self) -> &Pattern {
        &self.pattern
    }

    /// Whether the tangent is symmetric (no follower pressure, every
    /// interaction symmetric).
    pub fn symmetry(&self) -> Symmetry {
        self.symmetry
    }

    /// Stored entries of the tangent pattern.
    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    /// Offsets of the body angles in the global dof vector.
    pub fn body_offsets(&self) -> &[usize] {
        &self.body_offsets
    }

    /// Offsets of each element's history in the history array (n_el + 1).
    pub fn history_offsets(&self) -> &[usize] {
        &self.hist_offsets
    }

    /// Element geometry (reference gradients, volumes).
    pub fn element_geometry(&self, e: usize) -> &ElementGeometry {
        &self.geometry[e]
    }

    /// The tangent's values of the last tangent assembly (pattern order).
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// The residual **R** over the free dofs of the last assembly.
    pub fn residual(&self) -> &[f64] {
        &self.rhs
    }

    /// Nodal internal forces of the last assembly (reactions at prescribed dofs).
    pub fn internal_forces(&self) -> &[f64] {
        &self.fint
    }

    /// External forces of the last assembly, on all dofs.
    pub fn external_forces(&self) -> &[f64] {
        &self.fext
    }

    /// Element volume ratios θ = v/V at the last assembly.
    pub fn element_volume_ratios(&self) -> &[f64] {
        &self.theta
    }

    /// Assembles internal and external forces and the residual (and, for
    /// [`Want::Tangent`], the tangent) at `at`. Allocation-free on one
    /// thread.
    pub fn assemble(
        &mut self,
        at: Evaluation<'_>,
        want: Want,
    ) -> std::result::Result<Norms, KernelError> {
        let Evaluation {
            problem,
            u,
            u_old,
            history_old,
            history_new,
            time: t,
            dt,
            threads,
        } = at;
        if want == Want::Tangent {
            self.values.iter_mut().for_each(|v| *v = 0.0);
        }
        self.fint.iter_mut().for_each(|v| *v = 0.0);
        self.fext.iter_mut().for_each(|v| *v = 0.0);
        let step = TimeStep { dt };
        let n_el = problem.mesh.n_elements();
        // threads pay off only for enough work: a tangent of some hundred
        // elements, a residual of some thousands (spawning costs tens of µs)
        let work = n_el * if want == Want::Tangent { 8 } else { 1 };
        let threads = if work >= 2000 {
            threads.clamp(1, n_el.max(1))
        } else {
            1
        };
        let ctx = ElementPass {
            problem,
            geometry: &self.geometry,
            slots: &self.elem_slots,
            hist_offsets: &self.hist_offsets,
            hist_old: history_old,
            u,
            step,
            want,
        };
        if threads == 1 {
            ctx.clone().elements(
                0..n_el,
                0,
                history_new,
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
            let (h_first, mut h_rest) = history_new.split_at_mut(self.hist_offsets[bounds[1]]);
            let (t_first, mut t_rest) = self.theta.split_at_mut(bounds[1]);
            let hist_offsets = &self.hist_offsets;
            let results: Vec<std::result::Result<(), KernelError>> = std::thread::scope(|sc| {
                let mut handles = vec![];
                for (k, buf) in self.par_bufs.iter_mut().enumerate() {
                    let (e0, e1) = (bounds[k + 1], bounds[k + 2]);
                    let (h, hr) = std::mem::take(&mut h_rest)
                        .split_at_mut(hist_offsets[e1] - hist_offsets[e0]);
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
        let element_force = self.fint.iter().map(|v| v * v).sum::<f64>().sqrt();
        let p = problem;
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
        for (li, l) in p.surface_loads.iter().enumerate() {
            let s = l.curve.eval(t);
            for (fi, &face) in l.faces.iter().enumerate() {
                let nodes = p.mesh.face_nodes(face);
                let xr = nodes.map(|n| p.mesh.nodes[n]);
                let mut kl = [0.0; FACE_TANGENT_LEN];
                let fl = match l.kind {
                    SurfaceLoadKind::Pressure {
                        magnitude,
                        follower: false,
                    } => pressure_face(&xr, magnitude * s, None),
                    SurfaceLoadKind::Pressure {
                        magnitude,
                        follower: true,
                    } => {
                        let xc = nodes.map(|n| {
                            p.mesh.nodes[n] + Vector3::new(u[3 * n], u[3 * n + 1], u[3 * n + 2])
                        });
                        let tangent = if want == Want::Tangent {
                            Some(&mut kl)
                        } else {
                            None
                        };
                        pressure_face(&xc, magnitude * s, tangent)
                    }
                    SurfaceLoadKind::Traction(tv) => traction_face(&xr, &(tv * s)),
                };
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
            u_old,
            dt,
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
            element_force,
        })
    }
}
