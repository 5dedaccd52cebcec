// The explicit instantiations of the Eigen decompositions that the solvers use
// (napose/detail/eigen_instances.hpp), compiled once into each target of this repository that
// defines NAPOSE_EXTERN_EIGEN_INSTANCES (CMakeLists.txt, napose_share_eigen_instances), with that
// target's flags.
#define NAPOSE_DEFINE_EIGEN_INSTANCES
#include "napose/detail/eigen_instances.hpp"
