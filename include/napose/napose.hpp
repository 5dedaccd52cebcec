// napose/napose.hpp: the whole public C++ API. napose estimates the pose cam_from_world (R, t) of a
// calibrated camera from n 2D-3D correspondences, after J. McInroy, "Nearly Analytical Pose
// Estimation" (Theorems 4, 5 and 6), with Lu-Hager-Mjolsness as the baseline.
//
// Entry points and shared types are the headers beside this one; the solvers they call (one per
// theorem or method) are in napose/solvers/; napose/detail/ is private.
#pragma once

#include "napose/batch.hpp"
#include "napose/camera.hpp"
#include "napose/correspondences.hpp"
#include "napose/cost.hpp"
#include "napose/estimate.hpp"
#include "napose/estimate_camera.hpp"
#include "napose/names.hpp"
#include "napose/pose.hpp"
#include "napose/refine.hpp"
#include "napose/refine_focal.hpp"
#include "napose/significance.hpp"
#include "napose/so3.hpp"
#include "napose/solve.hpp"
#include "napose/solve_camera.hpp"
#include "napose/solve_focal.hpp"
#include "napose/solve_upright.hpp"
#include "napose/solvers/certificate.hpp"
#include "napose/solvers/lhm.hpp"
#include "napose/solvers/moments.hpp"
#include "napose/solvers/p3p.hpp"
#include "napose/solvers/p4pf.hpp"
#include "napose/solvers/planar.hpp"
#include "napose/solvers/theorem4_affine.hpp"
#include "napose/solvers/theorem5_perspective.hpp"
#include "napose/solvers/theorem6_iteration.hpp"
#include "napose/solvers/up2p.hpp"
#include "napose/solvers/upright.hpp"
#include "napose/status.hpp"
#include "napose/types.hpp"
#include "napose/validate.hpp"
