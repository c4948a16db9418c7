//! Parameterization of a meso-geometry tile and its geometry images.
//!
//! A tile (a disk-topology sheet over x, y in [0, 1] whose boundary loop lies on the tile box
//! sides, possibly with folds and overhangs) is parameterized onto the unit square with mean
//! value coordinates (Floater 2003): the boundary goes to the square's sides by 3D arc length,
//! corners to corners, and the interior solves one sparse linear system (faer sparse LU, two
//! right-hand sides). The parameterization is intrinsic to the surface, never a projection.
//! [`distortion()`] measures its area stretch, conformal distortion, Sander et al. (2001) L2 and
//! L∞ stretch and flips, and [`geometry_image()`] rasterizes position, normal, albedo and
//! triangle id per Flat-BTF texel in parameter space.
//!
//! A second parameterization, [`stretch_minimizing()`] (`parameterization = "stretch"`, see
//! [`ParamMethod`]), lowers Sander's L2 stretch by the iterative reweighting of Yoshizawa,
//! Belyaev and Seidel (2004), starting from the mean value map: every weight w_ij is divided by
//! the current stretch of vertex j to the power eta and the same sparse system is re-solved
//! (symbolic LU reused) with the same boundary, keeping the iterate of lowest L2 stretch. The
//! weights stay positive, so it is flip-free like the mean value map (each iterate is checked);
//! it is deterministic. Its [`StretchParams`]:
//!
//! | parameter | default | range | meaning |
//! | --- | --- | --- | --- |
//! | `iterations` | 10 | 0..=1000 | most re-solves after the mean value map |
//! | `exponent` | 0.5 | 0.0..=4.0 | eta in `w_ij / sigma(v_j)^eta` |
//! | `min_improvement` | 1e-3 | 0.0..1.0 | stop once one iteration lowers L2 by less than this fraction |
//!
//! It also stops at the first iteration that does not lower L2. Measured at 100 352
//! triangles (release, 2 shared cores): 0.5 to 1.3 s against 0.3 to 0.4 s for the mean value map.
//!
//! Architecture invariant: boundary vertices lie exactly on the unit square's sides, s grows
//! with x and t with y, and two opposite tile sides that are translates of each other get
//! bit-identical parameters along them, so (s, t) is continuous across the periodic seam.
//!
//! Architecture invariant: a geometry image has no holes; texel (col, row) has its centre at
//! s = (col + 0.5) / N, t = (row + 0.5) / N and index `row * N + col`.
//!
//! Architecture invariant: this crate knows nothing of rays or codecs.
//!
//! ```
//! use btf_meso::{Albedo, Mesh};
//! use btf_param::{distortion, geometry_image, mean_value};
//!
//! // A flat tile: two triangles over the unit square.
//! let mesh = Mesh {
//!     positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]],
//!     normals: vec![[0.0, 0.0, 1.0]; 4],
//!     uvs: None,
//!     triangles: vec![[0, 1, 2], [0, 2, 3]],
//! };
//! let param = mean_value(&mesh)?;
//! assert_eq!(param.uv[2], [1.0, 1.0]);
//! let report = distortion(&mesh, &param);
//! assert_eq!(report.flipped, 0);
//! assert!((report.l2_stretch - 1.0).abs() < 1e-12);
//! assert_eq!(btf_param::stretch_minimizing(&mesh, &Default::default())?, param);
//! let gi = geometry_image(&mesh, &param, &Albedo::Constant([0.5; 3]), 8, 1)?;
//! assert_eq!(gi.coverage, 1.0);
//! assert!((gi.position[gi.index(3, 5)][1] - 5.5 / 8.0).abs() < 1e-12);
//! # Ok::<(), btf_param::ParamError>(())
//! ```
pub mod boundary;
pub mod distortion;
pub mod error;
pub mod geometry_image;
mod mesh_check;
pub mod mvc;
pub mod stretch;
pub mod uv_locator;

pub use boundary::{boundary_loop, boundary_uv};
pub use distortion::{DistortionReport, TriangleDistortion, distortion, triangle_distortion};
pub use error::ParamError;
pub use geometry_image::{GeometryImage, geometry_image, normal_map_rgb};
pub use mvc::{Parameterization, mean_value};
pub use stretch::{
    ParamMethod, StretchParams, StretchResult, StretchStop, stretch_minimizing,
    stretch_minimizing_report,
};
