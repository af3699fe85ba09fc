//! Sparse direct solution of the Newton system with faer.
//!
//! The sparsity pattern is fixed for the life of a model, so the symbolic
//! analysis (AMD / COLAMD ordering, elimination tree, supernodes) is done once
//! in [`SparseSolver::new`]; each Newton iteration only refactorises the
//! numbers into preallocated storage (`factorize`) and solves (`solve`).
//! Symmetric tangents use a Cholesky LLᵀ factorisation; when the tangent is
//! not symmetric (follower loads, contact friction) or not positive definite,
//! a sparse LU with partial pivoting over the same pattern is used; its
//! symbolic analysis is computed the first time it is needed and kept.

use crate::error::{Error, Result};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, LltRef, SymbolicCholesky, SymmetricOrdering,
};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuRef, NumericLu, SymbolicLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

/// The fill-reducing ordering of the Cholesky factorisation, chosen once
/// for a pattern in the symbolic analysis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Ordering {
    /// Approximate minimum degree (faer's AMD; the default).
    #[default]
    Amd,
    /// Nested dissection by METIS (`METIS_NodeND` on the graph of the
    /// pattern), for refined meshes (issue 14). Needs the cargo feature
    /// `metis` (METIS built from its vendored sources by the `metis-sys`
    /// crate, no bindgen); without it, asking for it is an error.
    NestedDissection,
}

/// Whether the assembled matrix is symmetric.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Symmetry {
    /// K = Kᵀ: Cholesky first, LU if K is not positive definite.
    Symmetric,
    /// General: LU.
    Unsymmetric,
}

/// Which factorisation holds the current numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Factorization {
    /// Sparse Cholesky LLᵀ.
    Cholesky,
    /// Sparse LU with partial pivoting.
    Lu,
}

/// A copy of the numbers of a factorisation (for snapshots of the solver's
/// algorithmic state: a quasi-Newton solver keeps a factorisation across
/// increments, and a restored model must continue with the same one).
#[derive(Debug, Clone)]
pub enum FactorCopy {
    /// The values of the Cholesky factor L in the symbolic layout.
    Cholesky(Vec<f64>),
    /// An LU factorisation P K Q = L U, held as the matrix K it factorises.
    ///
    /// faer's numeric LU has no serialisable form, so what is serialised is
    /// K's values in the pattern order; [`SparseSolver::set_factor`]
    /// re-factorises them (the same sequential LU of the same numbers gives
    /// the same factors bit for bit). An in-memory copy also keeps the
    /// factors themselves, so that restoring it costs no factorisation.
    Lu {
        /// Values of the factorised matrix K (pattern order, both triangles).
        matrix: Vec<f64>,
        /// The numeric factors of `matrix` (`None` after deserialisation).
        numeric: Option<Box<NumericLu<usize, f64>>>,
    },
}

/// A reusable sparse direct solver over a fixed compressed-column pattern
/// that stores both triangles.
pub struct SparseSolver {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    symmetry: Symmetry,
    llt: Option<(SymbolicCholesky<usize>, Vec<f64>)>,
    lu: Option<(SymbolicLu<usize>, NumericLu<usize, f64>)>,
    /// The values of the matrix of the last LU factorisation (a snapshot
    /// holds them, since the numeric LU does not serialise).
    lu_matrix: Vec<f64>,
    current: Option<Factorization>,
    mem: MemBuffer,
    /// Number of numeric factorisations performed.
    pub n_factorizations: usize,
    /// Number of solves performed.
    pub n_solves: usize,
}

impl std::fmt::Debug for SparseSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SparseSolver")
            .field("n", &self.n)
            .field("nnz", &self.row_idx.len())
            .field("symmetry", &self.symmetry)
            .field("current", &self.current)
            .finish()
    }
}

/// The pattern as a faer view (split from `self` so the factors can be borrowed mutably).
fn pattern<'a>(
    n: usize,
    col_ptr: &'a [usize],
    row_idx: &'a [usize],
) -> SymbolicSparseColMatRef<'a, usize> {
    SymbolicSparseColMatRef::new_checked(n, n, col_ptr, None, row_idx)
}

fn faer_err(e: impl std::fmt::Debug) -> Error {
    Error::LinearSolver(format!("{e:?}"))
}

/// A nested-dissection ordering of the symmetric pattern: METIS_NodeND on
/// its graph (the off-diagonal entries), as (forward, inverse)
/// permutations: `forward[k]` is the original index of the k-th pivot,
/// `inverse[forward[k]] = k` (METIS's `perm` and `iperm`, faer's
/// forward and inverse arrays).
#[cfg(feature = "metis")]
fn nested_dissection(
    n: usize,
    col_ptr: &[usize],
    row_idx: &[usize],
) -> Result<(Vec<usize>, Vec<usize>)> {
    use metis_sys::idx_t;
    let too_big =
        || Error::LinearSolver("the pattern is too large for METIS's 32-bit indices".into());
    let mut xadj: Vec<idx_t> = Vec::with_capacity(n + 1);
    let mut adjncy: Vec<idx_t> = Vec::with_capacity(row_idx.len());
    xadj.push(0);
    for j in 0..n {
        for &i in &row_idx[col_ptr[j]..col_ptr[j + 1]] {
            if i != j {
                adjncy.push(idx_t::try_from(i).map_err(|_| too_big())?);
            }
        }
        xadj.push(idx_t::try_from(adjncy.len()).map_err(|_| too_big())?);
    }
    let mut nv = idx_t::try_from(n).map_err(|_| too_big())?;
    let mut perm: Vec<idx_t> = vec![0; n];
    let mut iperm: Vec<idx_t> = vec![0; n];
    if n > 0 {
        // SAFETY: the arrays live for the call and have the lengths METIS
        // reads (xadj n + 1, adjncy xadj[n], perm and iperm n); null vertex
        // weights and options select METIS's defaults; METIS keeps no
        // pointer after it returns.
        let status = unsafe {
            metis_sys::METIS_NodeND(
                &mut nv,
                xadj.as_mut_ptr(),
                adjncy.as_mut_ptr(),
                std::ptr::null_mut(),
                std::ptr::null_mut(),
                perm.as_mut_ptr(),
                iperm.as_mut_ptr(),
            )
        };
        if status != metis_sys::rstatus_et_METIS_OK {
            return Err(Error::LinearSolver(format!(
                "METIS_NodeND failed (status {status})"
            )));
        }
    }
    let fwd: Vec<usize> = perm.iter().map(|&v| v as usize).collect();
    let inv: Vec<usize> = iperm.iter().map(|&v| v as usize).collect();
    // a permutation, or the ordering is refused (faer would panic)
    let mut seen = vec![false; n];
    for (k, &f) in fwd.iter().enumerate() {
        if f >= n || seen[f] || inv[f] != k {
            return Err(Error::LinearSolver(
                "METIS_NodeND returned no permutation".into(),
            ));
        }
        seen[f] = true;
    }
    Ok((fwd, inv))
}

#[cfg(not(feature = "metis"))]
fn nested_dissection(
    _n: usize,
    _col_ptr: &[usize],
    _row_idx: &[usize],
) -> Result<(Vec<usize>, Vec<usize>)> {
    Err(Error::invalid(
        "ordering",
        "nested dissection",
        "AMD (this build has no METIS: build with `--features metis`)",
    ))
}

impl SparseSolver {
    /// Symbolic analysis of the pattern (`col_ptr`, `row_idx`: sorted rows per column).
    pub fn new(
        n: usize,
        col_ptr: Vec<usize>,
        row_idx: Vec<usize>,
        symmetry: Symmetry,
    ) -> Result<Self> {
        Self::with_ordering(n, col_ptr, row_idx, symmetry, Ordering::Amd)
    }

    /// [`SparseSolver::new`] with the given fill-reducing ordering of the
    /// Cholesky factor (the LU keeps faer's COLAMD).
    pub fn with_ordering(
        n: usize,
        col_ptr: Vec<usize>,
        row_idx: Vec<usize>,
        symmetry: Symmetry,
        ordering: Ordering,
    ) -> Result<Self> {
        let mut s = Self {
            n,
            col_ptr,
            row_idx,
            symmetry,
            llt: None,
            lu: None,
            lu_matrix: Vec::new(),
            current: None,
            mem: MemBuffer::new(StackReq::empty()),
            n_factorizations: 0,
            n_solves: 0,
        };
        match symmetry {
            Symmetry::Symmetric => s.init_llt(ordering)?,
            Symmetry::Unsymmetric => s.init_lu()?,
        }
        Ok(s)
    }

    fn pattern(&self) -> SymbolicSparseColMatRef<'_, usize> {
        pattern(self.n, &self.col_ptr, &self.row_idx)
    }

    fn grow_mem(&mut self, req: StackReq) {
        let cur = StackReq::new::<u8>(self.mem.len());
        if req.size_bytes() > cur.size_bytes() || req.align_bytes() > 64 {
            self.mem = MemBuffer::new(StackReq::or(req, cur));
        }
    }

    fn init_llt(&mut self, ordering: Ordering) -> Result<()> {
        let sym = match ordering {
            Ordering::Amd => factorize_symbolic_cholesky(
                self.pattern(),
                Side::Lower,
                SymmetricOrdering::Amd,
                Default::default(),
            ),
            Ordering::NestedDissection => {
                let (fwd, inv) = nested_dissection(self.n, &self.col_ptr, &self.row_idx)?;
                let perm = faer::perm::PermRef::new_checked(&fwd, &inv, self.n);
                factorize_symbolic_cholesky(
                    self.pattern(),
                    Side::Lower,
                    SymmetricOrdering::Custom(perm),
                    Default::default(),
                )
            }
        }
        .map_err(faer_err)?;
        let req = StackReq::or(
            sym.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            sym.solve_in_place_scratch::<f64>(1, Par::Seq),
        );
        let len = sym.len_val();
        self.llt = Some((sym, vec![0.0; len]));
        self.grow_mem(req);
        Ok(())
    }

    fn init_lu(&mut self) -> Result<()> {
        let sym = factorize_symbolic_lu(self.pattern(), Default::default()).map_err(faer_err)?;
        let req = StackReq::or(
            sym.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()),
            sym.solve_in_place_scratch::<f64>(1, Par::Seq),
        );
        self.lu = Some((sym, NumericLu::new()));
        self.lu_matrix = vec![0.0; self.row_idx.len()];
        self.grow_mem(req);
        Ok(())
    }

    /// Size of the system.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of stored entries of the pattern (both triangles).
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Entries of the Cholesky factor (if analysed).
    pub fn factor_nnz(&self) -> Option<usize> {
        self.llt.as_ref().map(|(s, _)| s.len_val())
    }

    /// The factorisation in use after the last [`SparseSolver::factorize`].
    pub fn current(&self) -> Option<Factorization> {
        self.current
    }

    /// A copy of the current factorisation's numbers (`None` before the first
    /// successful factorisation).
    pub fn factor_copy(&self) -> Option<FactorCopy> {
        match self.current? {
            Factorization::Cholesky => self
                .llt
                .as_ref()
                .map(|(_, l)| FactorCopy::Cholesky(l.clone())),
            Factorization::Lu => self.lu.as_ref().map(|(_, n)| FactorCopy::Lu {
                matrix: self.lu_matrix.clone(),
                numeric: Some(Box::new(n.clone())),
            }),
        }
    }

    /// [`SparseSolver::factor_copy`] into `dst`, reusing its storage when it
    /// already holds a Cholesky factor of this pattern.
    pub fn copy_factor_into(&self, dst: &mut Option<FactorCopy>) {
        match (self.current, &mut *dst, &self.llt) {
            (Some(Factorization::Cholesky), Some(FactorCopy::Cholesky(v)), Some((_, l)))
                if v.len() == l.len() =>
            {
                v.copy_from_slice(l)
            }
            _ => *dst = self.factor_copy(),
        }
    }

    /// Reinstates a factorisation copied by [`SparseSolver::factor_copy`] from
    /// a solver of the same pattern (`None`: no factorisation).
    pub fn set_factor(&mut self, f: Option<&FactorCopy>) -> Result<()> {
        self.current = None;
        match f {
            None => {}
            Some(FactorCopy::Cholesky(v)) => {
                let (_, l) = self.llt.as_mut().ok_or_else(|| {
                    Error::LinearSolver("a Cholesky factor for an unsymmetric solver".into())
                })?;
                if l.len() != v.len() {
                    return Err(Error::LinearSolver(
                        "a Cholesky factor of another pattern".into(),
                    ));
                }
                l.copy_from_slice(v);
                self.current = Some(Factorization::Cholesky);
            }
            Some(FactorCopy::Lu { matrix, numeric }) => {
                if matrix.len() != self.row_idx.len() {
                    return Err(Error::LinearSolver(
                        "an LU factorisation of another pattern".into(),
                    ));
                }
                if self.lu.is_none() {
                    self.init_lu()?;
                }
                self.lu_matrix.copy_from_slice(matrix);
                match numeric {
                    Some(n) => {
                        let (_, num) = self.lu.as_mut().expect("LU analysed");
                        num.clone_from(n.as_ref());
                    }
                    // deserialised: the factors of the same numbers again
                    None => self.factorize_lu_kept()?,
                }
                self.current = Some(Factorization::Lu);
            }
        }
        Ok(())
    }

    /// Numeric factorisation of the matrix with the given values (in pattern order).
    pub fn factorize(&mut self, values: &[f64]) -> Result<Factorization> {
        assert_eq!(values.len(), self.row_idx.len());
        self.current = None;
        self.n_factorizations += 1;
        if self.symmetry == Symmetry::Symmetric {
            let sym_pat = pattern(self.n, &self.col_ptr, &self.row_idx);
            let a = SparseColMatRef::new(sym_pat, values);
            let (sym, l) = self
                .llt
                .as_mut()
                .expect("LLT analysed for symmetric systems");
            let stack = MemStack::new(&mut self.mem);
            if sym
                .factorize_numeric_llt(
                    l,
                    a,
                    Side::Lower,
                    LltRegularization::default(),
                    Par::Seq,
                    stack,
                    Default::default(),
                )
                .is_ok()
            {
                self.current = Some(Factorization::Cholesky);
                return Ok(Factorization::Cholesky);
            }
        }
        if self.lu.is_none() {
            self.init_lu()?;
        }
        self.lu_matrix.copy_from_slice(values);
        self.factorize_lu_kept()?;
        self.current = Some(Factorization::Lu);
        Ok(Factorization::Lu)
    }

    /// Numeric LU of the matrix held in `lu_matrix` (analysed already).
    fn factorize_lu_kept(&mut self) -> Result<()> {
        let sym_pat = pattern(self.n, &self.col_ptr, &self.row_idx);
        let a = SparseColMatRef::new(sym_pat, &self.lu_matrix);
        let (sym, num) = self.lu.as_mut().expect("LU analysed");
        let stack = MemStack::new(&mut self.mem);
        sym.factorize_numeric_lu(num, a, Par::Seq, stack, Default::default())
            .map_err(|e| Error::LinearSolver(format!("singular tangent: {e:?}")))?;
        Ok(())
    }

    /// Solves K x = b in place (b → x) with the current factorisation.
    pub fn solve(&mut self, rhs: &mut [f64]) -> Result<()> {
        assert_eq!(rhs.len(), self.n);
        self.n_solves += 1;
        let n = self.n;
        let x = MatMut::from_column_major_slice_mut(rhs, n, 1);
        let stack = MemStack::new(&mut self.mem);
        match self.current {
            Some(Factorization::Cholesky) => {
                let (sym, l) = self.llt.as_ref().expect("LLT");
                LltRef::new(sym, l).solve_in_place_with_conj(Conj::No, x, Par::Seq, stack);
            }
            Some(Factorization::Lu) => {
                let (sym, num) = self.lu.as_ref().expect("LU");
                // SAFETY-free: `num` was produced by `sym.factorize_numeric_lu` on this pattern.
                LuRef::new_unchecked(sym, num).solve_in_place_with_conj(
                    Conj::No,
                    x,
                    Par::Seq,
                    stack,
                );
            }
            None => {
                return Err(Error::LinearSolver(
                    "solve before a successful factorisation".into(),
                ))
            }
        }
        if rhs.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(Error::LinearSolver(
                "non-finite solution (singular tangent)".into(),
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 1-D Laplacian with Dirichlet ends: K x = b solved by both factorisations.
    fn laplacian(n: usize) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
        let mut cp = vec![0];
        let mut ri = vec![];
        let mut v = vec![];
        for j in 0..n {
            for i in j.saturating_sub(1)..(j + 2).min(n) {
                ri.push(i);
                v.push(if i == j { 2.0 } else { -1.0 });
            }
            cp.push(ri.len());
        }
        (cp, ri, v)
    }

    #[test]
    fn cholesky_and_lu_solve_the_same_system() {
        let n = 50;
        let (cp, ri, v) = laplacian(n);
        for sym in [Symmetry::Symmetric, Symmetry::Unsymmetric] {
            let mut s = SparseSolver::new(n, cp.clone(), ri.clone(), sym).unwrap();
            let f = s.factorize(&v).unwrap();
            assert_eq!(f == Factorization::Cholesky, sym == Symmetry::Symmetric);
            let mut b = vec![1.0; n];
            s.solve(&mut b).unwrap();
            // exact solution of -x'' = 1: x_i = (i+1)(n-i)/2
            for (i, x) in b.iter().enumerate() {
                let exact = ((i + 1) * (n - i)) as f64 / 2.0;
                assert!((x - exact).abs() < 1e-9 * exact, "{sym:?} {i}");
            }
        }
    }

    /// A 2-D grid Laplacian (5-point stencil, Dirichlet boundary): nested
    /// dissection solves the same system as AMD to round-off. (Its fill is
    /// not smaller on a grid this small, 11,678 factor entries against
    /// AMD's 10,231; on the 3-D block it is, `larynx bench` table 4b.)
    #[cfg(feature = "metis")]
    #[test]
    fn nested_dissection_solves_the_system_amd_solves() {
        let m = 30;
        let n = m * m;
        let (mut cp, mut ri, mut v) = (vec![0], vec![], vec![]);
        for j in 0..n {
            let (x, y) = (j % m, j / m);
            let mut col = vec![(j, 4.0)];
            if x > 0 {
                col.push((j - 1, -1.0));
            }
            if x + 1 < m {
                col.push((j + 1, -1.0));
            }
            if y > 0 {
                col.push((j - m, -1.0));
            }
            if y + 1 < m {
                col.push((j + m, -1.0));
            }
            col.sort_by_key(|e| e.0);
            for (i, a) in col {
                ri.push(i);
                v.push(a);
            }
            cp.push(ri.len());
        }
        let solve = |ordering| {
            let mut s = SparseSolver::with_ordering(
                n,
                cp.clone(),
                ri.clone(),
                Symmetry::Symmetric,
                ordering,
            )
            .unwrap();
            assert_eq!(s.factorize(&v).unwrap(), Factorization::Cholesky);
            let mut b: Vec<f64> = (0..n).map(|k| 1.0 + (k % 7) as f64).collect();
            s.solve(&mut b).unwrap();
            (b, s.factor_nnz().unwrap())
        };
        let (xa, nnz_amd) = solve(Ordering::Amd);
        let (xn, nnz_nd) = solve(Ordering::NestedDissection);
        assert_ne!(nnz_nd, nnz_amd, "a different ordering was used");
        let scale = xa.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        for (a, b) in xa.iter().zip(&xn) {
            assert!((a - b).abs() <= 1e-12 * scale, "{a} vs {b}");
        }
    }

    /// Without the `metis` feature, nested dissection is refused with an
    /// error naming the ordering and what this build offers.
    #[cfg(not(feature = "metis"))]
    #[test]
    fn nested_dissection_needs_the_metis_feature() {
        let (cp, ri, _) = laplacian(5);
        let e =
            SparseSolver::with_ordering(5, cp, ri, Symmetry::Symmetric, Ordering::NestedDissection)
                .unwrap_err()
                .to_string();
        assert!(
            e.contains("ordering") && e.contains("--features metis"),
            "{e}"
        );
    }

    #[test]
    fn indefinite_symmetric_falls_back_to_lu() {
        let n = 10;
        let (cp, ri, mut v) = laplacian(n);
        // flip the sign of one diagonal entry: symmetric, indefinite, non-singular
        let d = (cp[3]..cp[4]).find(|&k| ri[k] == 3).unwrap();
        v[d] = -2.0;
        let mut s = SparseSolver::new(n, cp, ri, Symmetry::Symmetric).unwrap();
        assert_eq!(s.factorize(&v).unwrap(), Factorization::Lu);
    }
}
