// The labelling of the principal axes that docs/design.md §2.1 prescribes: Ox_i makes an acute angle
// with the device axis Oy_i.
//
// The model is exactly invariant under relabelling the principal axes by any proper signed
// permutation P (a 180° turn about an axis, or a cyclic/odd relabelling with a sign): with body
// components v_B = P v_B', the same motion and the same measurements are given by A' = A P,
// C(Q') = C(Q) P, ω' = Pᵀ ω, the moments permuted (λ', μ' recomputed from them, I3' = 1) and
// p' = Pᵀ p · I1 / I1' (p is the dipole divided by I1), and a constant torque's axis and sign
// (ε' = ±ε about the relabelled axis). A fit can land on any of these 24
// equivalent minima; `canonicalise_body_frame` picks the P that makes A P closest to the
// identity (largest trace, so the diagonal of A is positive: the acute-angle convention) and
// rewrites the state and parameters, with γ, α, β recomputed from A P in (−π, π].
#pragma once

#include <Eigen/Core>

#include "magrec/dynamics/measurement_model.hpp"
#include "magrec/estimate/parameters.hpp"

namespace magrec {

// Returns the P used (identity when nothing changed).
Eigen::Matrix3d canonicalise_body_frame(RotationalState& state, ModelParameters& params);

// Whether a fit may be relabelled: the user fixed nothing but the attitude (`fixed`, the user's own
// set, not what the model holds), since a relabelling would change a fixed value's meaning.
bool relabelling_allowed(const FixedParameters& fixed);

// The angles (γ, α, β) of a proper orthogonal A = Ry(α) Rz(β) Rx(γ), β in [−π/2, π/2].
Eigen::Vector3d device_angles_from_matrix(const Eigen::Matrix3d& a);

}  // namespace magrec
