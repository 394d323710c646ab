#pragma once

/// @file
/// Eigen aliases used across primer. Geometry and per-node blocks are fixed-size; only stacked
/// trajectories and parameter-sized quantities are dynamic.

#include <Eigen/Core>

namespace primer {

using Vector2d = Eigen::Vector2d;
using Vector3d = Eigen::Vector3d;
using Vector4d = Eigen::Vector4d;
using Matrix2d = Eigen::Matrix2d;
using Matrix3d = Eigen::Matrix3d;
using VectorX = Eigen::VectorXd;
using RowVectorX = Eigen::RowVectorXd;
using MatrixX = Eigen::MatrixXd;
/// Two rows, one column per parameter: the derivative of a planar point.
using Matrix2X = Eigen::Matrix<double, 2, Eigen::Dynamic>;

template <typename T>
using Vector2 = Eigen::Matrix<T, 2, 1>;
template <typename T>
using Vector3 = Eigen::Matrix<T, 3, 1>;
template <typename T>
using Matrix3 = Eigen::Matrix<T, 3, 3>;

}  // namespace primer
