//! 2 1/2-D visual servoing (thesis 3.2, appendices A, B): a pure library, no
//! I/O, no clocks.
//!
//! # Pipeline
//!
//! 1. [`homography`]: H of the virtual plane pi through three chosen points
//!    ([`plane::select_plane_triple`]: the triple maximising the smaller of
//!    its two image triangles' areas, 3.4.2), from correspondences in
//!    NORMALIZED coordinates (m = C^-1 p, eq. 3.2): by the virtual parallax
//!    for non-planar points (A.3, 3 plane points + at least 5 more) or by the
//!    linear system of eq. A.2 for a planar target (at least 4 points), or
//!    by [`MethodChoice::Auto`]: the planar fit whenever all points fit one
//!    homography to the noise level (a planar target, or no translation:
//!    the start of a pure rotation, where the virtual parallax is
//!    degenerate), else the virtual parallax.
//!    H maps desired to current coordinates, m ∝ H m*, and is the Euclidean
//!    homography H = cRc* + (ct_c*/d*) n*^T (sigma_2 = 1, det H = d/d*).
//! 2. [`decomposition`]: every (R, t/d*, n*) of H (B.1-B.2, 8 solutions),
//!    the visibility filter (B.3, down to 2) and the choice for servoing
//!    (B.4: a second virtual plane at the first step, then the solution
//!    nearest to the previous one).
//! 3. [`law`]: e = [x - x*, y - y*, log(Z/Z*), theta r] (eq. 3.4) for a
//!    reference point ([`plane::select_reference`]: the one nearest the
//!    centroid of the desired image), rho_1 = Z/d* and Z/Z* from H (eqs.
//!    3.17, 3.18; off pi through its parallax), the
//!    interaction matrix L_2.5D (eqs. 3.6-3.11) and v_c = -lambda L^-1 e
//!    (eqs. 3.13, 3.15), d* given by the caller (taught off-line).
//! 4. [`servo::vs25d_twist`]: all of it in one call, carrying the B.4
//!    memory from step to step.
//! 5. [`Vs25dLaw`]: the law on the controller runtime's inputs (pixels per
//!    model point, joint state): d* from the taught view, model indices
//!    kept across lost features, qd = J_c^+ v_c (eq. 3.14).
//!
//! # Conventions
//!
//! - Twists `v_c = [v (m/s); omega (rad/s)]`: the camera's, in current
//!   camera coordinates, as `common::camera::interaction_matrix`.
//! - R = cRc* (X = R X* + t), t = ct_c*, n* the unit normal of pi in F*
//!   pointing from the camera to the plane (d* > 0).
//! - theta r is that of c*Rc = R^T (the law's sign: see [`law`]).
//!
//! # Errata of the printed thesis found here
//!
//! - Eqs. 3.16 / B.8 / B.9: H = d* R + t n*^T is d* times the Euclidean
//!   homography; det H = d/d* (eqs. 3.17, 3.18) needs H = R + (t/d*) n*^T.
//! - Eq. A.17: the unknowns are the cubic monomials h1^2 h2, h2^2 h1, ...,
//!   h1 h2 h3 (the squares are dropped in print); eq. A.19 row 4 `x t_1`
//!   reads x_1.
//! - Eq. B.31: the denominator of cos(theta) is (l1 + l3) l2, not (l1 + l3) l3.
//! - Eq. B.36: Z* > 0 reads n*^T m* / d* > 0 (desired coordinates).
//! - Eq. 3.10 with theta r of cRc* (3.2.2): in the project's twist
//!   convention the law then diverges; theta r of c*Rc with
//!   L_omega = I + (theta/2)[r]x + ... is consistent (and 3.15's law becomes
//!   omega = -lambda theta r(c*Rc)).
//! - Eqs. 3.17 / 3.18 hold for a reference point on pi only; off pi the
//!   parallax generalisation of [`law::parallax_depth_ratios`] is used.
//! - Eq. 3.9 is correct as printed (eq. 3.23's swap is not repeated).

pub mod decomposition;
pub mod error;
pub mod homography;
pub mod law;
mod linalg;
pub mod plane;
pub mod servo;

pub use decomposition::{
    HomographyDecomposition, choose_by_prior_normal, choose_by_second_plane, choose_nearest,
    decompose, visibility_filter,
};
pub use error::Vs25dError;
pub use homography::{
    Homography, HomographyMethod, MethodChoice, estimate, estimate_auto, estimate_planar,
    estimate_virtual_parallax, transfer_rms,
};
pub use law::{
    DepthRatios, ReferencePoint, camera_twist, error_25d, interaction_matrix, l_omega,
    parallax_depth_ratios, plane_depth_ratios,
};
pub use plane::{second_plane_triple, select_plane_triple, select_reference};
pub use servo::{
    ChoiceRule, Diagnostics, ReferenceDepth, ServoMemory, Vs25dConfig, Vs25dInput, Vs25dOutput,
    vs25d_twist,
};

mod control_law;
pub use control_law::{Vs25dGains, Vs25dLaw, Vs25dModel, plane_distance};

#[cfg(test)]
mod tests;
