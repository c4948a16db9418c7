//! Mean value coordinates parameterization (Floater 2003).
//!
//! For an interior vertex i with neighbours j, the parameter u_i solves
//! `sum_j w_ij (u_j - u_i) = 0` with
//! `w_ij = (tan(a_ij^- / 2) + tan(a_ij^+ / 2)) / |x_j - x_i|`, where a_ij^-, a_ij^+ are the
//! angles at x_i of the two triangles adjacent to edge ij. The boundary loop is pinned to the
//! unit square by arc length ([`crate::boundary::boundary_uv`]). The weights are positive
//! (every angle is below pi), so with a convex boundary the map is one-to-one (Tutte/Floater):
//! no triangle flips, whatever the 3D shape (folds and overhangs included).

use btf_meso::Mesh;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::LuError;
use faer::sparse::linalg::lu::{NumericLu, SymbolicLu, factorize_symbolic_lu};
use faer::sparse::{Argsort, Pair, SparseColMat, SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, Mat, MatMut, Par};
use glam::DVec3;

use crate::ParamError;
use crate::boundary::{boundary_loop, boundary_uv};
use crate::mesh_check::check_mesh;

/// Per-vertex parameter coordinates (s, t) in [0, 1]^2 of a mesh.
///
/// Architecture invariant: boundary vertices lie on the unit square's sides (by arc length,
/// corners on corners), so (s, t) is continuous across the periodic seam of the tile.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameterization {
    /// (s, t) per vertex of the mesh.
    pub uv: Vec<[f64; 2]>,
}

impl Parameterization {
    /// The parameterization stored in a mesh's `uvs` (e.g. read from an OBJ `vt`), if any.
    pub fn from_mesh_uvs(mesh: &Mesh) -> Option<Self> {
        mesh.uvs
            .as_ref()
            .map(|uv| Parameterization { uv: uv.clone() })
    }

    /// Number of vertices parameterized.
    pub fn len(&self) -> usize {
        self.uv.len()
    }

    /// True when no vertex is parameterized.
    pub fn is_empty(&self) -> bool {
        self.uv.is_empty()
    }

    /// Stores the coordinates as the mesh's `uvs` (what an OBJ export writes as `vt`).
    pub fn apply_to(&self, mesh: &mut Mesh) {
        mesh.uvs = Some(self.uv.clone());
    }
}

/// Directed mean value weight contributions `(i, j, w)` of every triangle corner: the triangle
/// (i, j, l) adds `tan(alpha_i / 2) / |x_j - x_i|` to w_ij and `tan(alpha_i / 2) / |x_l - x_i|`
/// to w_il. Summing over the triangles gives Floater's weights.
pub fn weight_contributions(mesh: &Mesh) -> Result<Vec<(u32, u32, f64)>, ParamError> {
    check_mesh(mesh, false)?;
    let mut out = Vec::with_capacity(mesh.triangles.len() * 6);
    for (triangle, t) in mesh.triangles.iter().enumerate() {
        let degenerate = || ParamError::DegenerateTriangle {
            triangle,
            vertices: *t,
        };
        for k in 0..3 {
            let (i, j, l) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
            let xi = DVec3::from(mesh.positions[i as usize]);
            let a = DVec3::from(mesh.positions[j as usize]) - xi;
            let b = DVec3::from(mesh.positions[l as usize]) - xi;
            let (la, lb) = (a.length(), b.length());
            let c = a.cross(b).length();
            let denom = la * lb + a.dot(b);
            // tan(alpha / 2) = sin / (1 + cos) = |a x b| / (|a||b| + a.b), stable near 0.
            if la <= 0.0 || lb <= 0.0 || c <= 1e-14 * la * lb || denom <= 0.0 {
                return Err(degenerate());
            }
            let th = c / denom;
            out.push((i, j, th / la));
            out.push((i, l, th / lb));
        }
    }
    Ok(out)
}

/// Mean value coordinates parameterization of a tile onto the unit square.
///
/// The boundary loop is mapped by 3D arc length onto the square's sides, corners to corners
/// (s grows with x, t with y), then the interior solves the mean value system with one sparse
/// LU factorization (faer) and two right-hand sides (s and t).
///
/// Errors: structural errors of the mesh, an isolated vertex, a degenerate triangle, the
/// boundary errors of [`boundary_loop`] and [`boundary_uv`], a singular system or a non-finite
/// result.
pub fn mean_value(mesh: &Mesh) -> Result<Parameterization, ParamError> {
    let system = InteriorSystem::new(mesh)?;
    if system.interior.is_empty() {
        return Ok(Parameterization {
            uv: system.uv_fixed,
        });
    }
    let contributions = weight_contributions(mesh)?;
    let mut solver = InteriorSolver::new(&system, &contributions)?;
    solver.solve(&system, &contributions)
}

/// The fixed part of a tile's parameterization: the boundary pinned to the unit square and the
/// numbering of the interior vertices (the unknowns of the linear system).
pub(crate) struct InteriorSystem {
    /// (s, t) per vertex: the boundary's from [`boundary_uv`], (0, 0) for interior vertices.
    pub(crate) uv_fixed: Vec<[f64; 2]>,
    /// Row of each interior vertex in the system, `usize::MAX` for boundary vertices.
    pub(crate) row_of: Vec<usize>,
    /// Interior vertices in row order.
    pub(crate) interior: Vec<usize>,
}

impl InteriorSystem {
    /// Checks the mesh, finds its boundary loop and pins it to the unit square.
    pub(crate) fn new(mesh: &Mesh) -> Result<Self, ParamError> {
        check_mesh(mesh, true)?;
        let boundary = boundary_loop(mesh)?;
        let fixed = boundary_uv(mesh, &boundary)?;
        let n = mesh.positions.len();
        let mut uv_fixed = vec![[0.0f64; 2]; n];
        let mut row_of: Vec<usize> = vec![usize::MAX; n];
        let mut is_boundary = vec![false; n];
        for &(v, p) in &fixed {
            uv_fixed[v as usize] = p;
            is_boundary[v as usize] = true;
        }
        let mut interior: Vec<usize> = Vec::new();
        for v in 0..n {
            if !is_boundary[v] {
                row_of[v] = interior.len();
                interior.push(v);
            }
        }
        Ok(InteriorSystem {
            uv_fixed,
            row_of,
            interior,
        })
    }
}

/// The sparse system `u_i - sum_j (w_ij / sum_k w_ik) u_j = 0` of the interior vertices for a
/// fixed list of directed weights `(i, j, w)` (the pairs fixed, the weights free): its sparsity
/// pattern and symbolic LU are computed once, so that re-solving with new weights (the
/// stretch-minimizing iterations) only refactorizes numerically.
///
/// Bit-identical to assembling the matrix from triplets in the order (diagonal, then the
/// weights in list order) and solving it with faer's sparse LU, which is what
/// [`mean_value`] did before this structure existed.
pub(crate) struct InteriorSolver {
    symbolic: SymbolicSparseColMat<usize>,
    argsort: Argsort<usize>,
    lu_symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, f64>,
    /// Per weight: the index of its matrix value (after the m diagonal ones), or `usize::MAX`
    /// when its row is a boundary vertex (skipped) or its column is one (right-hand side).
    slot: Vec<usize>,
    values: Vec<f64>,
    row_sum: Vec<f64>,
}

impl InteriorSolver {
    /// Builds the sparsity pattern and the symbolic LU of the system for the pairs of
    /// `contributions` (the weights themselves are not read).
    pub(crate) fn new(
        system: &InteriorSystem,
        contributions: &[(u32, u32, f64)],
    ) -> Result<Self, ParamError> {
        let m = system.interior.len();
        let mut indices: Vec<Pair<usize, usize>> = Vec::with_capacity(contributions.len() + m);
        for r in 0..m {
            indices.push(Pair::new(r, r));
        }
        let mut slot = Vec::with_capacity(contributions.len());
        for &(i, j, _) in contributions {
            let r = system.row_of[i as usize];
            let c = system.row_of[j as usize];
            if r == usize::MAX || c == usize::MAX {
                slot.push(usize::MAX);
            } else {
                slot.push(indices.len());
                indices.push(Pair::new(r, c));
            }
        }
        let (symbolic, argsort) = SymbolicSparseColMat::try_new_from_indices(m, m, &indices)
            .map_err(|e| ParamError::SingularSystem {
                detail: format!("could not assemble the {m}x{m} matrix: {e:?}"),
            })?;
        let lu_symbolic = factorize_symbolic_lu(symbolic.as_ref(), Default::default())
            .map_err(|e| lu_failed(m, LuError::from(e)))?;
        Ok(InteriorSolver {
            symbolic,
            argsort,
            lu_symbolic,
            numeric: NumericLu::new(),
            slot,
            values: vec![0.0; indices.len()],
            row_sum: vec![0.0; system.uv_fixed.len()],
        })
    }

    /// Solves the system for the weights of `contributions` (the same pairs, in the same order,
    /// as given to [`InteriorSolver::new`]) and returns (s, t) per vertex, the boundary's as
    /// fixed by `system`.
    pub(crate) fn solve(
        &mut self,
        system: &InteriorSystem,
        contributions: &[(u32, u32, f64)],
    ) -> Result<Parameterization, ParamError> {
        let m = system.interior.len();
        debug_assert_eq!(contributions.len(), self.slot.len());
        let mut uv = system.uv_fixed.clone();
        self.row_sum.iter_mut().for_each(|s| *s = 0.0);
        for &(i, _, w) in contributions {
            self.row_sum[i as usize] += w;
        }
        let mut rhs = Mat::<f64>::zeros(m, 2);
        self.values[..m].iter_mut().for_each(|v| *v = 1.0);
        for (&(i, j, w), &slot) in contributions.iter().zip(&self.slot) {
            let r = system.row_of[i as usize];
            if r == usize::MAX {
                continue;
            }
            let lambda = w / self.row_sum[i as usize];
            if slot == usize::MAX {
                let p = uv[j as usize];
                rhs[(r, 0)] += lambda * p[0];
                rhs[(r, 1)] += lambda * p[1];
            } else {
                self.values[slot] = -lambda;
            }
        }
        let a = SparseColMat::<usize, f64>::new_from_argsort(
            self.symbolic.clone(),
            &self.argsort,
            &self.values,
        )
        .map_err(|e| ParamError::SingularSystem {
            detail: format!("could not assemble the {m}x{m} matrix: {e:?}"),
        })?;
        // Sequential on purpose: faer's rayon-parallel sparse LU left the rayon pool about 1.7x
        // slower for every later job of the process (measured: the reference BTF after
        // `mean_value`, BENCHMARKS.md), and this system takes milliseconds either way.
        self.lu_solve(a.as_ref(), rhs.as_mut(), Par::Seq)
            .map_err(|e| lu_failed(m, e))?;
        for (r, &v) in system.interior.iter().enumerate() {
            let p = [rhs[(r, 0)], rhs[(r, 1)]];
            if !p[0].is_finite() || !p[1].is_finite() {
                return Err(ParamError::NonFiniteResult { vertex: v, uv: p });
            }
            uv[v] = p;
        }
        Ok(Parameterization { uv })
    }

    /// Solves `a x = rhs` in place by faer's sparse LU (what `SparseColMat::sp_lu` and `solve`
    /// do) with the stored symbolic factorization and the parallelism `par` given here instead
    /// of faer's process-wide setting.
    fn lu_solve(
        &mut self,
        a: SparseColMatRef<'_, usize, f64>,
        rhs: MatMut<'_, f64>,
        par: Par,
    ) -> Result<(), LuError> {
        let symbolic = &self.lu_symbolic;
        let lu = symbolic.factorize_numeric_lu(
            &mut self.numeric,
            a,
            par,
            MemStack::new(&mut MemBuffer::try_new(
                symbolic.factorize_numeric_lu_scratch::<f64>(par, Default::default()),
            )?),
            Default::default(),
        )?;
        let scratch = symbolic.solve_in_place_scratch::<f64>(rhs.ncols(), par);
        lu.solve_in_place_with_conj(
            Conj::No,
            rhs,
            par,
            MemStack::new(&mut MemBuffer::new(scratch)),
        );
        Ok(())
    }
}

fn lu_failed(m: usize, e: LuError) -> ParamError {
    ParamError::SingularSystem {
        detail: format!("sparse LU of the {m}x{m} matrix failed: {e}"),
    }
}
