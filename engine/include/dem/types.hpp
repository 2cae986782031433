#pragma once
// Basic value types shared by the whole engine. SI units throughout.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>

namespace dem {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
// Periodic image index k: particle j seen at x_j + H k.
using Image = Eigen::Matrix<int32_t, 3, 1>;

enum class Kind : uint8_t { grain = 0, wall = 1 };

}  // namespace dem
