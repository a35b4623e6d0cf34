#include "register/face_warp.h"

#include <Eigen/Dense>

#include "absl/strings/str_cat.h"

namespace scanrig {

Vec3 RbfWarp::operator()(Vec3 p) const {
  Vec3 f = p.x * affine[0] + p.y * affine[1] + p.z * affine[2] + affine[3];
  for (size_t k = 0; k < centres.size(); ++k) {
    const double r = distance(p, centres[k]);
    f += (r * r * r) * weights[k];
  }
  return f;
}

StatusOr<RbfWarp> fit_rbf_warp(const std::vector<Vec3>& centres, const std::vector<Vec3>& values) {
  const int n = static_cast<int>(centres.size());
  if (values.size() != centres.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("RBF warp: ", centres.size(), " centres but ", values.size(), " values"));
  }
  if (n < 4) {
    return absl::InvalidArgumentError(
        absl::StrCat("RBF warp needs at least 4 centres for its affine part, got ", n));
  }
  // The affine part is determined only if the centres span 3D.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Vec3& c : centres) mean += Eigen::Vector3d(c.x, c.y, c.z);
  mean /= n;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  double scale2 = 0;
  for (const Vec3& c : centres) {
    const Eigen::Vector3d d = Eigen::Vector3d(c.x, c.y, c.z) - mean;
    cov += d * d.transpose();
    scale2 += d.squaredNorm();
  }
  const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvalues();
  if (!(ev(0) > 1e-10 * scale2)) {
    return absl::InvalidArgumentError("RBF warp centres lie in one plane (or line)");
  }
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      if (distance(centres[i], centres[j]) < 1e-9) {
        return absl::InvalidArgumentError(
            absl::StrCat("RBF warp centres ", i, " and ", j, " coincide"));
      }
    }
  }

  const int m = n + 4;
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(m, m);
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(m, 3);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const double r = distance(centres[i], centres[j]);
      a(i, j) = r * r * r;
    }
    for (int k = 0; k < 3; ++k) {
      a(i, n + k) = a(n + k, i) = centres[i][k];
      b(i, k) = values[i][k];
    }
    a(i, n + 3) = a(n + 3, i) = 1.0;
  }
  const Eigen::MatrixXd x = a.partialPivLu().solve(b);
  // Partial-pivot LU reports nothing on a singular matrix; the residual does.
  const double residual = (a * x - b).cwiseAbs().maxCoeff();
  const double value_scale = std::max(1e-3, b.cwiseAbs().maxCoeff());
  if (!x.allFinite() || residual > 1e-9 * value_scale) {
    return absl::InvalidArgumentError(
        absl::StrCat("RBF warp system is singular (solve residual ", residual, ")"));
  }
  RbfWarp warp;
  warp.centres = centres;
  warp.weights.resize(n);
  for (int i = 0; i < n; ++i) warp.weights[i] = {x(i, 0), x(i, 1), x(i, 2)};
  for (int k = 0; k < 4; ++k) warp.affine[k] = {x(n + k, 0), x(n + k, 1), x(n + k, 2)};
  return warp;
}

}  // namespace scanrig
