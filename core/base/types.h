// The Eigen vocabulary used across crirl (one header, as in Ceres' types).
#ifndef CRIRL_CORE_BASE_TYPES_H_
#define CRIRL_CORE_BASE_TYPES_H_

#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace crirl {

using Vector = Eigen::VectorXd;
using Matrix = Eigen::MatrixXd;
using IntVector = Eigen::VectorXi;
using ConstVectorRef = const Eigen::Ref<const Eigen::VectorXd>&;
using ConstMatrixRef = const Eigen::Ref<const Eigen::MatrixXd>&;
using SparseMatrix = Eigen::SparseMatrix<double>;  // operators over D (A, Gamma)
using RowSparseMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor>;

}  // namespace crirl

#endif  // CRIRL_CORE_BASE_TYPES_H_
