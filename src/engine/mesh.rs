//! Hexahedral meshes: 8-node trilinear bricks, node sets, face sets and a
//! structured mapped-mesh generator for (curved) blocks.
//!
//! Node ordering of an element follows VTK_HEXAHEDRON (and most FE codes):
//! nodes 0-3 are the ζ = −1 face counter-clockwise seen from +ζ, nodes 4-7 the
//! ζ = +1 face in the same order. Local faces are listed in [`HEX_FACES`] with
//! their nodes ordered so that the right-hand rule gives the outward normal.

use crate::engine::reference_cell::{gauss_points, reference_jacobian, HEX_FACES};
use crate::error::{Error, Result};
use nalgebra::Vector3;
use std::collections::BTreeMap;

/// A point or vector in 3-D.
pub type Point = Vector3<f64>;

/// One face of one element.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Face {
    /// Element index.
    pub element: usize,
    /// Local face index into [`HEX_FACES`].
    pub local: usize,
}

/// An unstructured mesh of 8-node hexahedra with named node and face sets.
#[derive(Debug, Clone, Default)]
pub struct Mesh {
    /// Reference coordinates of the nodes.
    pub nodes: Vec<Point>,
    /// Connectivity, eight node indices per element.
    pub elements: Vec<[usize; 8]>,
    /// Named node sets (sorted, unique indices).
    pub node_sets: BTreeMap<String, Vec<usize>>,
    /// Named face sets.
    pub face_sets: BTreeMap<String, Vec<Face>>,
}

impl Mesh {
    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }

    /// Number of elements.
    pub fn n_elements(&self) -> usize {
        self.elements.len()
    }

    /// The four global node indices of a face, outward-ordered.
    pub fn face_nodes(&self, face: Face) -> [usize; 4] {
        let e = &self.elements[face.element];
        HEX_FACES[face.local].map(|l| e[l])
    }

    /// A node set by name.
    pub fn node_set(&self, name: &str) -> Result<&[usize]> {
        self.node_sets
            .get(name)
            .map(Vec::as_slice)
            .ok_or_else(|| Error::Definition(format!("no node set named `{name}`")))
    }

    /// A face set by name.
    pub fn face_set(&self, name: &str) -> Result<&[Face]> {
        self.face_sets
            .get(name)
            .map(Vec::as_slice)
            .ok_or_else(|| Error::Definition(format!("no face set named `{name}`")))
    }

    /// Adds (or replaces) a node set; indices are sorted and deduplicated.
    pub fn add_node_set(&mut self, name: impl Into<String>, mut nodes: Vec<usize>) {
        nodes.sort_unstable();
        nodes.dedup();
        self.node_sets.insert(name.into(), nodes);
    }

    /// Nodes of a face set (sorted, unique).
    pub fn face_set_nodes(&self, name: &str) -> Result<Vec<usize>> {
        let mut v: Vec<usize> = self
            .face_set(name)?
            .iter()
            .flat_map(|&f| self.face_nodes(f))
            .collect();
        v.sort_unstable();
        v.dedup();
        Ok(v)
    }

    /// The nodes whose reference position satisfies a predicate.
    pub fn nodes_where(&self, pred: impl Fn(&Point) -> bool) -> Vec<usize> {
        (0..self.nodes.len())
            .filter(|&i| pred(&self.nodes[i]))
            .collect()
    }

    /// Faces on the boundary (belonging to exactly one element).
    pub fn boundary_faces(&self) -> Vec<Face> {
        let mut map: BTreeMap<[usize; 4], (Face, usize)> = BTreeMap::new();
        for (e, _) in self.elements.iter().enumerate() {
            for local in 0..6 {
                let f = Face { element: e, local };
                let mut key = self.face_nodes(f);
                key.sort_unstable();
                map.entry(key).and_modify(|v| v.1 += 1).or_insert((f, 1));
            }
        }
        map.into_values()
            .filter(|v| v.1 == 1)
            .map(|v| v.0)
            .collect()
    }

    /// Checks indices, set membership and that every element has a positive
    /// Jacobian at its eight Gauss points, where the element is evaluated (a
    /// negative corner Jacobian alone is allowed: the MacNeal-Harder patch
    /// has one).
    pub fn validate(&self) -> Result<()> {
        let n = self.nodes.len();
        for (e, conn) in self.elements.iter().enumerate() {
            if conn.iter().any(|&i| i >= n) {
                return Err(Error::Mesh(format!("element {e} references a node ≥ {n}")));
            }
            let x = conn.map(|i| self.nodes[i]);
            for (g, xi) in gauss_points().iter().enumerate() {
                let j = reference_jacobian(&x, *xi).determinant();
                if !(j > 0.0) {
                    return Err(Error::Mesh(format!(
                        "element {e} has a non-positive Jacobian ({j:e}) at its Gauss point {g}"
                    )));
                }
            }
        }
        for (name, set) in &self.node_sets {
            if set.iter().any(|&i| i >= n) {
                return Err(Error::Mesh(format!(
                    "node set `{name}` references a node ≥ {n}"
                )));
            }
        }
        for (name, set) in &self.face_sets {
            if set
                .iter()
                .any(|f| f.element >= self.elements.len() || f.local >= 6)
            {
                return Err(Error::Mesh(format!(
                    "face set `{name}` references a missing face"
                )));
            }
        }
        Ok(())
    }
}

/// A structured block of `nx × ny × nz` bricks, the image of the unit cube
/// \[0,1\]³ under a mapping (identity scaling for a box, any smooth map for a
/// curved block).
///
/// Node (i, j, k), 0 ≤ i ≤ nx, …, has index `i + (nx+1)(j + (ny+1)k)`.
/// Named sets, both as node and face sets: `xmin`, `xmax`, `ymin`, `ymax`,
/// `zmin`, `zmax` (the faces of the parameter cube).
pub struct StructuredBlock<'a> {
    /// Number of elements along the three parameter directions.
    pub counts: [usize; 3],
    /// Mapping from the parameter cube \[0,1\]³ to space.
    pub map: Box<dyn Fn(Point) -> Point + 'a>,
}

impl<'a> StructuredBlock<'a> {
    /// A rectangular box `[0,lx] × [0,ly] × [0,lz]` with `counts` bricks.
    pub fn boxed(lengths: [f64; 3], counts: [usize; 3]) -> Self {
        Self {
            counts,
            map: Box::new(move |p| {
                Point::new(p.x * lengths[0], p.y * lengths[1], p.z * lengths[2])
            }),
        }
    }

    /// A curved block given by a mapping of the unit cube.
    pub fn mapped(counts: [usize; 3], map: impl Fn(Point) -> Point + 'a) -> Self {
        Self {
            counts,
            map: Box::new(map),
        }
    }

    /// Multiplies every element count by `factor` (refinement by an integer factor).
    pub fn refined(mut self, factor: usize) -> Self {
        for c in &mut self.counts {
            *c *= factor.max(1);
        }
        self
    }

    /// Index of node (i, j, k).
    pub fn node_index(&self, i: usize, j: usize, k: usize) -> usize {
        let [nx, ny, _] = self.counts;
        i + (nx + 1) * (j + (ny + 1) * k)
    }

    /// Generates the mesh.
    pub fn build(&self) -> Result<Mesh> {
        let [nx, ny, nz] = self.counts;
        if nx == 0 || ny == 0 || nz == 0 {
            return Err(Error::invalid(
                "element counts",
                format!("{nx} x {ny} x {nz}"),
                "at least one element in every direction",
            ));
        }
        let mut mesh = Mesh::default();
        for k in 0..=nz {
            for j in 0..=ny {
                for i in 0..=nx {
                    let p = Point::new(
                        i as f64 / nx as f64,
                        j as f64 / ny as f64,
                        k as f64 / nz as f64,
                    );
                    mesh.nodes.push((self.map)(p));
                }
            }
        }
        let id = |i, j, k| self.node_index(i, j, k);
        let mut faces: BTreeMap<&str, Vec<Face>> = BTreeMap::new();
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let e = mesh.elements.len();
                    mesh.elements.push([
                        id(i, j, k),
                        id(i + 1, j, k),
                        id(i + 1, j + 1, k),
                        id(i, j + 1, k),
                        id(i, j, k + 1),
                        id(i + 1, j, k + 1),
                        id(i + 1, j + 1, k + 1),
                        id(i, j + 1, k + 1),
                    ]);
                    let mut add = |name, local, cond: bool| {
                        if cond {
                            faces
                                .entry(name)
                                .or_default()
                                .push(Face { element: e, local });
                        }
                    };
                    add("xmin", 0, i == 0);
                    add("xmax", 1, i + 1 == nx);
                    add("ymin", 2, j == 0);
                    add("ymax", 3, j + 1 == ny);
                    add("zmin", 4, k == 0);
                    add("zmax", 5, k + 1 == nz);
                }
            }
        }
        for (name, f) in faces {
            mesh.face_sets.insert(name.to_string(), f);
            let nodes = mesh.face_set_nodes(name)?;
            mesh.node_sets.insert(name.to_string(), nodes);
        }
        mesh.validate()?;
        Ok(mesh)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_counts_and_sets() {
        let m = StructuredBlock::boxed([6.5, 6.0, 6.0], [7, 8, 5])
            .build()
            .unwrap();
        assert_eq!(m.n_elements(), 280);
        assert_eq!(m.n_nodes(), 8 * 9 * 6);
        assert_eq!(m.node_set("zmin").unwrap().len(), 8 * 9);
        assert_eq!(m.face_set("zmax").unwrap().len(), 7 * 8);
        assert_eq!(m.boundary_faces().len(), 2 * (7 * 8 + 8 * 5 + 7 * 5));
        let r = StructuredBlock::boxed([1.0; 3], [7, 8, 5])
            .refined(2)
            .build()
            .unwrap();
        assert_eq!(r.n_elements(), 280 * 8);
    }

    #[test]
    fn face_normals_point_outward() {
        let m = StructuredBlock::boxed([1.0; 3], [1, 1, 1]).build().unwrap();
        let centre = Point::new(0.5, 0.5, 0.5);
        for local in 0..6 {
            let n = m.face_nodes(Face { element: 0, local }).map(|i| m.nodes[i]);
            let normal = (n[1] - n[0]).cross(&(n[3] - n[0]));
            let mid = (n[0] + n[1] + n[2] + n[3]) / 4.0;
            assert!(normal.dot(&(mid - centre)) > 0.0, "face {local}");
        }
    }

    #[test]
    fn inverted_element_is_rejected() {
        let mut m = StructuredBlock::boxed([1.0; 3], [1, 1, 1]).build().unwrap();
        m.elements[0].swap(0, 1);
        assert!(matches!(m.validate(), Err(Error::Mesh(_))));
    }
}
