/**
 * @file
 * @brief Eigen vocabulary types used across miqd.
 *
 * Matrices are column-major, and a batch of samples is stored one sample per column
 * (features x batch), so that a layer's product `W * X` reads contiguous columns.
 */
#pragma once

#include <Eigen/Core>

namespace miqd {

/// Default scalar of networks, archives and buffers: single precision.
using Scalar = float;

/// Dynamic column vector.
template <class T = Scalar>
using VectorX = Eigen::Matrix<T, Eigen::Dynamic, 1>;

/// Dynamic column-major matrix; a batch holds one sample per column.
template <class T = Scalar>
using MatrixX = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;

/// Mutable zero-copy view of a contiguous vector.
template <class T = Scalar>
using VectorMap = Eigen::Map<VectorX<T>>;

/// Read-only zero-copy view of a contiguous vector.
template <class T = Scalar>
using ConstVectorMap = Eigen::Map<const VectorX<T>>;

/// Mutable zero-copy view of a contiguous column-major matrix.
template <class T = Scalar>
using MatrixMap = Eigen::Map<MatrixX<T>>;

/// Read-only zero-copy view of a contiguous column-major matrix.
template <class T = Scalar>
using ConstMatrixMap = Eigen::Map<const MatrixX<T>>;

}  // namespace miqd
