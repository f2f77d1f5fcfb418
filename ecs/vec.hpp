#pragma once
// Math types shared by the component stores. Storage is float32 (DESIGN 0);
// kernels are templated on the scalar so tests can evaluate them in double.
#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products
#include <array>
#include <cstdint>

namespace crease {

using Vec3f = Eigen::Vector3f;
using Vec3d = Eigen::Vector3d;
using Vec4f = Eigen::Vector4f;  // 16-byte aligned: (x, y, z, w) in one SIMD load
template <class T>
using Vec3T = Eigen::Matrix<T, 3, 1>;

static_assert(sizeof(Vec3f) == 12, "positions are packed float triples");
static_assert(sizeof(Vec4f) == 16 && alignof(Vec4f) == 16, "hot particle state is one aligned float4");

}  // namespace crease
