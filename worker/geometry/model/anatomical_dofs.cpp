#include "model/anatomical_dofs.h"

#include <array>
#include <numbers>
#include <string>

namespace scanrig {
namespace {

DofSpec dof(const std::string& name, Vec3 axis, double lo_deg, double hi_deg) {
  return DofSpec{name, normalized(axis), lo_deg * std::numbers::pi / 180,
                 hi_deg * std::numbers::pi / 180};
}

// The limb joints of one side (0 left, 1 right): sternoclavicular, shoulder, elbow, wrist, hip,
// knee, ankle.
std::array<int, 7> side_joints(int side) {
  if (side == 0) return {kLSternoclavicular, kLShoulder, kLElbow, kLWrist, kLHip, kLKnee, kLAnkle};
  return {kRSternoclavicular, kRShoulder, kRElbow, kRWrist, kRHip, kRKnee, kRAnkle};
}

}  // namespace

// Anatomical DOF axes (rest-pose world frame, derived from the limb directions) and ranges.
void set_anatomical_dofs(Skeleton* sk) {
  auto& j = sk->joints;
  const Vec3 x{1, 0, 0}, y{0, 1, 0}, z{0, 0, 1};
  auto dir = [&](int a, int b) { return normalized(j[b].rest_position - j[a].rest_position); };
  j[kRoot].dofs = {dof("humanoid_root.x", x, -180, 180), dof("humanoid_root.y", y, -180, 180),
                   dof("humanoid_root.z", z, -180, 180)};
  j[kVl1].dofs = {dof("vl1.flexion", x, -30, 60), dof("vl1.torsion", y, -40, 40),
                  dof("vl1.lateral", z, -35, 35)};
  j[kSkullbase].dofs = {dof("skullbase.flexion", x, -50, 60), dof("skullbase.torsion", y, -70, 70),
                        dof("skullbase.lateral", z, -40, 40)};
  for (int side = 0; side < 2; ++side) {
    const double s = side == 0 ? 1.0 : -1.0;
    const std::string p = side == 0 ? "l_" : "r_";
    const auto [sc, sh, el, wr, hp, kn, an] = side_joints(side);
    j[sc].dofs = {dof(p + "sternoclavicular.elevation", s * z, -15, 35),
                  dof(p + "sternoclavicular.protraction", s * y, -25, 25)};
    j[sh].dofs = {dof(p + "shoulder.flexion", -1.0 * x, -60, 170),
                  dof(p + "shoulder.twist", s * y, -90, 90),
                  dof(p + "shoulder.abduction", s * z, -40, 150)};
    // Elbow flexion brings the forearm forward: axis = upper-arm direction x forward.
    j[el].dofs = {dof(p + "elbow.flexion", cross(dir(sh, el), z), -5, 150)};
    j[wr].dofs = {dof(p + "wrist.flexion", cross(dir(el, wr), z), -70, 70),
                  dof(p + "wrist.deviation", s * z, -20, 35)};
    j[hp].dofs = {dof(p + "hip.flexion", -1.0 * x, -20, 120), dof(p + "hip.twist", s * y, -40, 40),
                  dof(p + "hip.abduction", s * z, -25, 45)};
    j[kn].dofs = {dof(p + "knee.flexion", x, -5, 140)};
    j[an].dofs = {dof(p + "ankle.flexion", x, -45, 30)};
  }
}

void set_segment_axes(Skeleton* sk, const SegmentEnds& ends) {
  auto& j = sk->joints;
  auto axis = [&](int from, Vec3 to) { return normalized(to - j[from].rest_position); };
  j[kRoot].segment_axis = axis(kRoot, j[kVl1].rest_position);
  j[kVl1].segment_axis = axis(kVl1, j[kSkullbase].rest_position);
  j[kSkullbase].segment_axis = axis(kSkullbase, ends.head_top);
  for (int side = 0; side < 2; ++side) {
    const auto [sc, sh, el, wr, hp, kn, an] = side_joints(side);
    j[sc].segment_axis = axis(sc, j[sh].rest_position);
    j[sh].segment_axis = axis(sh, j[el].rest_position);
    j[el].segment_axis = axis(el, j[wr].rest_position);
    j[wr].segment_axis = axis(wr, side ? ends.r_hand_tip : ends.l_hand_tip);
    j[hp].segment_axis = axis(hp, j[kn].rest_position);
    j[kn].segment_axis = axis(kn, j[an].rest_position);
    j[an].segment_axis = axis(an, side ? ends.r_toe_tip : ends.l_toe_tip);
  }
}

}  // namespace scanrig
