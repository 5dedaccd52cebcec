// napose/detail/eigen_instances.hpp: the Eigen decompositions of fixed size that the solvers use,
// declared explicitly instantiated elsewhere when NAPOSE_EXTERN_EIGEN_INSTANCES is defined.
//
// Compile time: instantiating these decompositions is about half of what every translation unit
// that includes the solvers' headers spends (minutes each, whatever it calls). The builds of this
// repository (the Python extension, the C++ tests) define NAPOSE_EXTERN_EIGEN_INSTANCES and
// compile their definitions once, in src/eigen_instances.cpp, which defines
// NAPOSE_DEFINE_EIGEN_INSTANCES before including this header. Without either macro (a header-only
// user) this header declares nothing and each unit instantiates what it uses, as Eigen does.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>

#include "napose/types.hpp"

#if defined(NAPOSE_DEFINE_EIGEN_INSTANCES)
#define NAPOSE_DETAIL_EIGEN_INSTANCE template
#elif defined(NAPOSE_EXTERN_EIGEN_INSTANCES)
#define NAPOSE_DETAIL_EIGEN_INSTANCE extern template
#endif

#ifdef NAPOSE_DETAIL_EIGEN_INSTANCE
namespace napose::detail {
using Matrix23d = Eigen::Matrix<double, 2, 3>;
}  // namespace napose::detail

// Each class, and the compute() of the decompositions whose compute() is a member template (which
// the instantiation of the class leaves out), for an argument of the decomposed type.
#define NAPOSE_DETAIL_EIGEN_SOLVER(M)                                  \
  NAPOSE_DETAIL_EIGEN_INSTANCE class Eigen::SelfAdjointEigenSolver<M>; \
  NAPOSE_DETAIL_EIGEN_INSTANCE Eigen::SelfAdjointEigenSolver<M>&       \
  Eigen::SelfAdjointEigenSolver<M>::compute<M>(const Eigen::EigenBase<M>&, int)
NAPOSE_DETAIL_EIGEN_SOLVER(Eigen::Matrix3d);
NAPOSE_DETAIL_EIGEN_SOLVER(Eigen::Matrix4d);
NAPOSE_DETAIL_EIGEN_SOLVER(napose::Matrix6d);
NAPOSE_DETAIL_EIGEN_SOLVER(napose::Matrix9d);
NAPOSE_DETAIL_EIGEN_INSTANCE class Eigen::LLT<napose::Matrix6d>;
NAPOSE_DETAIL_EIGEN_INSTANCE Eigen::LLT<napose::Matrix6d>&
Eigen::LLT<napose::Matrix6d>::compute<napose::Matrix6d>(const Eigen::EigenBase<napose::Matrix6d>&);
NAPOSE_DETAIL_EIGEN_INSTANCE class Eigen::FullPivLU<Eigen::Matrix3d>;
NAPOSE_DETAIL_EIGEN_INSTANCE Eigen::FullPivLU<Eigen::Matrix3d>& Eigen::FullPivLU<
    Eigen::Matrix3d>::compute<Eigen::Matrix3d>(const Eigen::EigenBase<Eigen::Matrix3d>&);
NAPOSE_DETAIL_EIGEN_INSTANCE class Eigen::JacobiSVD<Eigen::Matrix3d>;
NAPOSE_DETAIL_EIGEN_INSTANCE class Eigen::JacobiSVD<napose::detail::Matrix23d>;
NAPOSE_DETAIL_EIGEN_INSTANCE class Eigen::JacobiSVD<napose::Matrix32d>;

#undef NAPOSE_DETAIL_EIGEN_SOLVER
#undef NAPOSE_DETAIL_EIGEN_INSTANCE
#endif
