// napose/napose.hpp: the whole public C++ API. napose estimates the pose cam_from_world (R, t) of a
// calibrated camera from n 2D-3D correspondences, after J. McInroy, "Nearly Analytical Pose
// Estimation" (Theorems 4, 5 and 6), with Lu-Hager-Mjolsness as the baseline.
#pragma once

#include "napose/affine.hpp"
#include "napose/camera.hpp"
#include "napose/correspondences.hpp"
#include "napose/cost.hpp"
#include "napose/estimate.hpp"
#include "napose/estimate_camera.hpp"
#include "napose/lhm.hpp"
#include "napose/ml_refine.hpp"
#include "napose/moments.hpp"
#include "napose/p3p.hpp"
#include "napose/perspective.hpp"
#include "napose/pose.hpp"
#include "napose/refine.hpp"
#include "napose/so3.hpp"
#include "napose/solve.hpp"
#include "napose/status.hpp"
#include "napose/validate.hpp"
