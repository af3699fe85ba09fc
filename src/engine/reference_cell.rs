//! The reference cell of the trilinear hexahedron: the cube [−1, 1]³ with
//! its eight nodes and six faces, the trilinear shape functions, the 2×2×2
//! Gauss rule, and the bilinear shape functions of a face.
//!
//! Node ordering follows VTK_HEXAHEDRON (and most FE codes): nodes 0-3 are
//! the ζ = −1 face counter-clockwise seen from +ζ, nodes 4-7 the ζ = +1 face
//! in the same order. The local faces of [`HEX_FACES`] are ordered so that
//! the right-hand rule gives the outward normal.
//!
//! [`crate::engine::mesh`] and [`crate::engine::element`] both build on this
//! module (and not on each other).

use nalgebra::{Matrix3, Vector3};

/// Isoparametric coordinates (ξ, η, ζ) of the eight nodes.
pub const HEX_NODE_COORDS: [[f64; 3]; 8] = [
    [-1.0, -1.0, -1.0],
    [1.0, -1.0, -1.0],
    [1.0, 1.0, -1.0],
    [-1.0, 1.0, -1.0],
    [-1.0, -1.0, 1.0],
    [1.0, -1.0, 1.0],
    [1.0, 1.0, 1.0],
    [-1.0, 1.0, 1.0],
];

/// Local faces: `[ξ=−1, ξ=+1, η=−1, η=+1, ζ=−1, ζ=+1]`, nodes ordered
/// counter-clockwise seen from outside (outward right-hand normal).
pub const HEX_FACES: [[usize; 4]; 6] = [
    [0, 4, 7, 3],
    [1, 2, 6, 5],
    [0, 1, 5, 4],
    [3, 7, 6, 2],
    [0, 3, 2, 1],
    [4, 5, 6, 7],
];

/// Gauss abscissa 1/√3 of the 2-point rule.
pub const GAUSS_2: f64 = 0.577_350_269_189_625_8;

/// Number of quadrature points of the 2×2×2 rule.
pub const N_GAUSS: usize = 8;

/// The 2×2×2 Gauss points (weights all 1), ordered like the nodes.
pub fn gauss_points() -> [[f64; 3]; N_GAUSS] {
    HEX_NODE_COORDS.map(|c| c.map(|v| v * GAUSS_2))
}

/// The q-point Gauss–Legendre rule on [−1, 1] (q = 1 to 4; abscissae and
/// weights, the weights summing to 2), exact for polynomials of degree
/// 2q − 1; `None` for other q.
pub fn gauss_legendre(q: usize) -> Option<(Vec<f64>, Vec<f64>)> {
    let (a, b) = (0.339_981_043_584_856_3, 0.861_136_311_594_052_6);
    let (wa, wb) = (0.652_145_154_862_546_1, 0.347_854_845_137_453_9);
    let c = 0.774_596_669_241_483_4;
    Some(match q {
        1 => (vec![0.0], vec![2.0]),
        2 => (vec![-GAUSS_2, GAUSS_2], vec![1.0, 1.0]),
        3 => (vec![-c, 0.0, c], vec![5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0]),
        4 => (vec![-b, -a, a, b], vec![wb, wa, wa, wb]),
        _ => return None,
    })
}

/// Bilinear shape functions of a quadrilateral face with corners
/// (−1, −1), (1, −1), (1, 1), (−1, 1): N_a(ξ, η) = ¼(1 + ξ_a ξ)(1 + η_a η).
pub fn quad_shape(xi: f64, eta: f64) -> [f64; 4] {
    [
        0.25 * (1.0 - xi) * (1.0 - eta),
        0.25 * (1.0 + xi) * (1.0 - eta),
        0.25 * (1.0 + xi) * (1.0 + eta),
        0.25 * (1.0 - xi) * (1.0 + eta),
    ]
}

/// Trilinear shape functions N_a(ξ) = ⅛(1 + ξ_a ξ)(1 + η_a η)(1 + ζ_a ζ).
pub fn shape(xi: [f64; 3]) -> [f64; 8] {
    HEX_NODE_COORDS
        .map(|c| 0.125 * (1.0 + c[0] * xi[0]) * (1.0 + c[1] * xi[1]) * (1.0 + c[2] * xi[2]))
}

/// Derivatives ∂N_a/∂ξ_j.
pub fn shape_derivatives(xi: [f64; 3]) -> [[f64; 3]; 8] {
    HEX_NODE_COORDS.map(|c| {
        let a = 1.0 + c[0] * xi[0];
        let b = 1.0 + c[1] * xi[1];
        let d = 1.0 + c[2] * xi[2];
        [
            0.125 * c[0] * b * d,
            0.125 * c[1] * a * d,
            0.125 * c[2] * a * b,
        ]
    })
}

/// Jacobian J_ij = ∂x_i/∂ξ_j of the isoparametric map at ξ.
pub fn reference_jacobian(x: &[Vector3<f64>; 8], xi: [f64; 3]) -> Matrix3<f64> {
    let dn = shape_derivatives(xi);
    let mut j = Matrix3::zeros();
    for a in 0..8 {
        for r in 0..3 {
            for c in 0..3 {
                j[(r, c)] += x[a][r] * dn[a][c];
            }
        }
    }
    j
}

/// Reference coordinates (ξ, η) of the four corners of a face, in the order
/// of the face's nodes ([`HEX_FACES`]): counter-clockwise seen from outside.
pub const FACE_NODE_COORDS: [[f64; 2]; 4] = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];

/// Number of quadrature points of the 2×2 face rule.
pub const N_FACE_GAUSS: usize = 4;

/// The 2×2 Gauss points of a face (weights all 1), ordered like its nodes.
pub const FACE_GAUSS_POINTS: [[f64; 2]; N_FACE_GAUSS] = [
    [-GAUSS_2, -GAUSS_2],
    [GAUSS_2, -GAUSS_2],
    [GAUSS_2, GAUSS_2],
    [-GAUSS_2, GAUSS_2],
];

/// Bilinear shape functions of a quad face and their derivatives at (ξ, η):
///
/// N_a(ξ, η) = ¼(1 + ξ_a ξ)(1 + η_a η),
/// ∂N_a/∂ξ = ¼ ξ_a (1 + η_a η),  ∂N_a/∂η = ¼ η_a (1 + ξ_a ξ),
///
/// with (ξ_a, η_a) the corners of [`FACE_NODE_COORDS`]. Returns
/// `(N, [[∂N_a/∂ξ, ∂N_a/∂η]; 4])`.
pub fn face_shape(xi: f64, eta: f64) -> ([f64; 4], [[f64; 2]; 4]) {
    let c = FACE_NODE_COORDS;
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
