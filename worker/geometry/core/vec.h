#pragma once
// Small fixed-size vectors and matrices for plain-data geometry types.
//
// Why not Eigen here: these types appear in nearly every header of the pipeline, and Eigen/Core
// costs about 1.6 s per translation unit to include. Algorithms that need linear algebra map
// these arrays into Eigen inside their .cpp (Vec3 is three contiguous doubles, standard layout,
// so `Eigen::Map<const Eigen::Matrix3Xd>(&v[0].x, 3, v.size())` is valid).
#include <array>
#include <cmath>

namespace scanrig {

struct Vec2 {
  double x = 0, y = 0;
  friend constexpr Vec2 operator+(Vec2 a, Vec2 b) { return {a.x + b.x, a.y + b.y}; }
  friend constexpr Vec2 operator-(Vec2 a, Vec2 b) { return {a.x - b.x, a.y - b.y}; }
  friend constexpr Vec2 operator*(double s, Vec2 a) { return {s * a.x, s * a.y}; }
  friend constexpr Vec2 operator*(Vec2 a, double s) { return {s * a.x, s * a.y}; }
  friend constexpr bool operator==(Vec2 a, Vec2 b) = default;
};

struct Vec3 {
  double x = 0, y = 0, z = 0;
  constexpr double& operator[](int i) { return i == 0 ? x : (i == 1 ? y : z); }
  constexpr double operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
  constexpr Vec3& operator+=(Vec3 b) {
    x += b.x;
    y += b.y;
    z += b.z;
    return *this;
  }
  constexpr Vec3& operator-=(Vec3 b) {
    x -= b.x;
    y -= b.y;
    z -= b.z;
    return *this;
  }
  constexpr Vec3& operator*=(double s) {
    x *= s;
    y *= s;
    z *= s;
    return *this;
  }
  friend constexpr Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
  friend constexpr Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
  friend constexpr Vec3 operator-(Vec3 a) { return {-a.x, -a.y, -a.z}; }
  friend constexpr Vec3 operator*(double s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
  friend constexpr Vec3 operator*(Vec3 a, double s) { return {s * a.x, s * a.y, s * a.z}; }
  friend constexpr Vec3 operator/(Vec3 a, double s) { return {a.x / s, a.y / s, a.z / s}; }
  friend constexpr bool operator==(Vec3 a, Vec3 b) = default;
};

constexpr double dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
constexpr double dot(Vec2 a, Vec2 b) { return a.x * b.x + a.y * b.y; }
constexpr Vec3 cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
constexpr double cross(Vec2 a, Vec2 b) { return a.x * b.y - a.y * b.x; }
constexpr double squared_norm(Vec3 a) { return dot(a, a); }
inline double norm(Vec3 a) { return std::sqrt(dot(a, a)); }
inline double norm(Vec2 a) { return std::sqrt(dot(a, a)); }
inline double distance(Vec3 a, Vec3 b) { return norm(a - b); }
/// Unit vector along `a`, or zero for a (near-)zero vector.
inline Vec3 normalized(Vec3 a) {
  const double n = norm(a);
  return n > 1e-300 ? a / n : Vec3{};
}
inline bool is_finite(Vec3 a) {
  return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z);
}

/// Row-major 3x3 matrix.
struct Mat3 {
  std::array<std::array<double, 3>, 3> m{{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
  static constexpr Mat3 identity() { return {}; }
  static constexpr Mat3 zero() { return Mat3{{{{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}}}; }
  constexpr double& operator()(int r, int c) { return m[r][c]; }
  constexpr double operator()(int r, int c) const { return m[r][c]; }
  constexpr Vec3 col(int c) const { return {m[0][c], m[1][c], m[2][c]}; }
  friend constexpr Vec3 operator*(const Mat3& a, Vec3 v) {
    return {a.m[0][0] * v.x + a.m[0][1] * v.y + a.m[0][2] * v.z,
            a.m[1][0] * v.x + a.m[1][1] * v.y + a.m[1][2] * v.z,
            a.m[2][0] * v.x + a.m[2][1] * v.y + a.m[2][2] * v.z};
  }
  friend constexpr Mat3 operator*(const Mat3& a, const Mat3& b) {
    Mat3 r = zero();
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        for (int k = 0; k < 3; ++k) r.m[i][j] += a.m[i][k] * b.m[k][j];
    return r;
  }
  friend constexpr Mat3 operator+(const Mat3& a, const Mat3& b) {
    Mat3 r = a;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r.m[i][j] += b.m[i][j];
    return r;
  }
  friend constexpr Mat3 operator*(double s, const Mat3& a) {
    Mat3 r = a;
    for (auto& row : r.m)
      for (double& v : row) v *= s;
    return r;
  }
  constexpr Mat3 transposed() const {
    Mat3 r;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r.m[i][j] = m[j][i];
    return r;
  }
};

/// [v]x, the matrix of the cross product v x (.)
constexpr Mat3 skew(Vec3 v) { return Mat3{{{{0, -v.z, v.y}, {v.z, 0, -v.x}, {-v.y, v.x, 0}}}}; }
/// v * w^T
constexpr Mat3 outer(Vec3 v, Vec3 w) {
  return Mat3{{{{v.x * w.x, v.x * w.y, v.x * w.z},
                {v.y * w.x, v.y * w.y, v.y * w.z},
                {v.z * w.x, v.z * w.y, v.z * w.z}}}};
}

/// A rigid (or, with a non-orthogonal linear part, affine) transform x -> R x + t.
struct Transform {
  Mat3 linear;
  Vec3 translation;
  constexpr Vec3 apply(Vec3 p) const { return linear * p + translation; }
  friend constexpr Transform operator*(const Transform& a, const Transform& b) {
    return {a.linear * b.linear, a.linear * b.translation + a.translation};
  }
};

}  // namespace scanrig
