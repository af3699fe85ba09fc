//! The "tongue block": a benchmark other solvers can run too.
//!
//! A block 6.5 × 6.0 × 6.0 cm (x, y, z) of 7 × 8 × 5 hex8 (280 elements, the
//! paper's tongue element count), bottom face (z = 0) fixed, uniform pressure
//! on the top face (z = 6 cm) ramped to 10 kPa in equal steps; Mooney-Rivlin
//! with E = 4.5e5 Pa, ν = 0.49 (C10 + C01 = μ/2, μ = E/(2(1+ν)), κ =
//! E/(3(1−2ν))) and U(J) = κ/2 (J − 1)². The output is the vertical
//! displacement of the centre of the top face.

use crate::engine::element::Formulation;
use crate::engine::material::{Material, MooneyRivlin, SimoViscoelastic, VolumetricKind};
use crate::engine::mesh::StructuredBlock;
use crate::engine::problem::{Curve, Dirichlet, Problem, SurfaceLoad, SurfaceLoadKind};
use crate::engine::solver::{Solver, SolverSettings};
use crate::error::{check_range, Error, Result};
use std::sync::Arc;

/// Parameters of the tongue-block benchmark (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct BlockSpec {
    /// Edge lengths (m): 0.065 × 0.060 × 0.060.
    pub lengths: [f64; 3],
    /// Elements per direction: 7 × 8 × 5.
    pub counts: [usize; 3],
    /// Refinement factor applied to `counts`.
    pub refinement: usize,
    /// Young's modulus (Pa): 4.5e5.
    pub youngs_modulus: f64,
    /// Poisson's ratio: 0.49.
    pub poisson_ratio: f64,
    /// C01 / C10 (0 = neo-Hookean).
    pub c01_ratio: f64,
    /// Final top pressure (Pa): 1e4.
    pub pressure: f64,
    /// Follower (true) or dead pressure.
    pub follower: bool,
    /// Element technology.
    pub formulation: Formulation,
    /// Viscoelastic Prony series (long-term ratio, relaxation times), if any.
    pub visco: Option<(f64, Vec<f64>)>,
    /// Time at which the pressure reaches its final value (s).
    pub ramp_time: f64,
    /// Nonlinear solver settings (default: full Newton).
    pub solver: SolverSettings,
}

impl Default for BlockSpec {
    fn default() -> Self {
        Self {
            lengths: [0.065, 0.060, 0.060],
            counts: [7, 8, 5],
            refinement: 1,
            youngs_modulus: 4.5e5,
            poisson_ratio: 0.49,
            c01_ratio: 0.0,
            pressure: 1e4,
            follower: true,
            formulation: Formulation::MeanDilatation,
            visco: None,
            ramp_time: 1.0,
            solver: SolverSettings::default(),
        }
    }
}

/// One output row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlockRow {
    /// Step number (0 = unloaded).
    pub step: usize,
    /// Time (s).
    pub time: f64,
    /// Top pressure (Pa).
    pub pressure: f64,
    /// Vertical displacement of the top-face centre (m).
    pub uz_top_centre: f64,
    /// Newton iterations of the step.
    pub iterations: usize,
}

/// The block problem and the index of its top-centre evaluation point.
pub struct Block {
    /// The solver holding the problem.
    pub solver: Solver,
    spec: BlockSpec,
    /// Element and local coordinates at which the top centre is interpolated.
    top_centre: (usize, [f64; 3]),
}

impl Block {
    /// Builds the block.
    pub fn new(spec: BlockSpec) -> Result<Self> {
        check_range(
            "youngs_modulus",
            spec.youngs_modulus,
            0.0,
            f64::INFINITY,
            (true, false),
        )?;
        check_range("poisson_ratio", spec.poisson_ratio, -1.0, 0.5, (true, true))?;
        check_range(
            "c01_ratio",
            spec.c01_ratio,
            0.0,
            f64::INFINITY,
            (false, false),
        )?;
        check_range(
            "pressure",
            spec.pressure,
            f64::NEG_INFINITY,
            f64::INFINITY,
            (false, false),
        )?;
        check_range(
            "ramp_time",
            spec.ramp_time,
            0.0,
            f64::INFINITY,
            (true, false),
        )?;
        if spec.refinement == 0 {
            return Err(Error::invalid("refinement", 0, "an integer ≥ 1"));
        }
        let counts = spec.counts.map(|c| c * spec.refinement);
        let mesh = StructuredBlock::boxed(spec.lengths, counts).build()?;
        let mr = MooneyRivlin::from_young(
            spec.youngs_modulus,
            spec.poisson_ratio,
            spec.c01_ratio,
            VolumetricKind::Quadratic,
        )?;
        let material: Arc<dyn Material> = match &spec.visco {
            None => Arc::new(mr),
            Some((g_inf, taus)) => Arc::new(SimoViscoelastic::equal_terms(mr, *g_inf, taus)?),
        };
        let mut problem = Problem::new(mesh, material);
        problem.formulation = spec.formulation;
        let bottom = problem.mesh.node_set("zmin")?.to_vec();
        problem
            .dirichlet
            .push(Dirichlet::fixed(&bottom, &[0, 1, 2]));
        problem.surface_loads.push(SurfaceLoad {
            faces: problem.mesh.face_set("zmax")?.to_vec(),
            kind: SurfaceLoadKind::Pressure {
                magnitude: spec.pressure,
                follower: spec.follower,
            },
            curve: Curve::ramp(spec.ramp_time),
        });
        // The top centre: element containing (lx/2, ly/2, lz) at its top face.
        let [nx, ny, nz] = counts;
        let (fx, fy) = (0.5 * nx as f64, 0.5 * ny as f64);
        let (ix, iy) = (
            (fx.floor() as usize).min(nx - 1),
            (fy.floor() as usize).min(ny - 1),
        );
        let xi = 2.0 * (fx - ix as f64) - 1.0;
        let eta = 2.0 * (fy - iy as f64) - 1.0;
        let e = ix + nx * (iy + ny * (nz - 1));
        let solver = Solver::new(problem, spec.solver)?;
        Ok(Self {
            solver,
            spec,
            top_centre: (e, [xi, eta, 1.0]),
        })
    }

    /// Vertical displacement of the top-face centre (m).
    pub fn uz_top_centre(&self) -> f64 {
        self.solver
            .interpolate_displacement(self.top_centre.0, self.top_centre.1)
            .z
    }

    /// Solves at the given times, returning one row per time (plus step 0).
    pub fn run(&mut self, times: &[f64]) -> Result<Vec<BlockRow>> {
        let mut rows = vec![BlockRow {
            step: 0,
            time: self.solver.time,
            pressure: 0.0,
            uz_top_centre: self.uz_top_centre(),
            iterations: 0,
        }];
        let curve = Curve::ramp(self.spec.ramp_time);
        for (k, &t) in times.iter().enumerate() {
            let rep = self.solver.advance(t)?;
            rows.push(BlockRow {
                step: k + 1,
                time: t,
                pressure: self.spec.pressure * curve.eval(t),
                uz_top_centre: self.uz_top_centre(),
                iterations: rep.iterations(),
            });
        }
        Ok(rows)
    }
}

/// Solves the elastic block with the pressure ramped in `steps` equal steps
/// (time = load fraction, 0 to 1).
pub fn solve_elastic(spec: BlockSpec, steps: usize) -> Result<Vec<BlockRow>> {
    if steps == 0 {
        return Err(Error::invalid("steps", 0, "an integer ≥ 1"));
    }
    let spec = BlockSpec {
        ramp_time: 1.0,
        ..spec
    };
    let mut b = Block::new(spec)?;
    let times: Vec<f64> = (1..=steps).map(|k| k as f64 / steps as f64).collect();
    b.run(&times)
}
