#include "model/skeleton.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

#include "model/humanoid_fixture.h"

namespace scanrig {
namespace {

std::string message(const Status& s) { return std::string(s.message()); }

TEST(SkeletonTest, NamesAreHAnimAndRoundTrip) {
  std::set<std::string> names;
  for (int j = 0; j < kJointCount; ++j) {
    const std::string name(joint_name(j));
    EXPECT_EQ(joint_by_name(name), j) << "joint_by_name does not invert joint_name for " << name;
    EXPECT_TRUE(names.insert(name).second) << "joint name repeated: " << name;
    EXPECT_FALSE(segment_name(j).empty()) << "joint " << name << " has no segment name";
  }
  EXPECT_EQ(joint_name(kRoot), "humanoid_root") << "H-Anim root name";
  EXPECT_EQ(joint_name(kLElbow), "l_elbow") << "H-Anim elbow name";
  EXPECT_EQ(segment_name(kLElbow), "l_forearm") << "the elbow drives the forearm";
  EXPECT_EQ(joint_by_name("nonsense"), -1) << "unknown names map to -1";
  EXPECT_EQ(length_group_name(kShank), "shank") << "length group names";
}

TEST(SkeletonTest, DofLayoutMatchesThePaper) {
  const Skeleton s = testing::make_test_skeleton();
  ASSERT_TRUE(validate_skeleton(s).ok()) << message(validate_skeleton(s));
  EXPECT_EQ(s.dof_count(), 35) << "the paper's skeleton has 35 rotational DOFs";
  EXPECT_EQ(s.dof_offset(kRoot), 0) << "root DOFs come first";
  EXPECT_EQ(s.dof_offset(kVl1), 3) << "vl1 follows the root's 3 DOFs";
  EXPECT_EQ(s.dof_offset(kLShoulder), 3 + 3 + 3 + 2) << "after root, vl1, skullbase, l_sc";
  const Pose rest = Pose::rest(s);
  EXPECT_EQ(rest.parameter_count(), 3 + 35 + 9) << "flat parameter vector size";
  std::vector<double> lo, hi;
  parameter_bounds(s, &lo, &hi);
  ASSERT_EQ(static_cast<int>(lo.size()), rest.parameter_count()) << "one lower bound per param";
  ASSERT_EQ(static_cast<int>(hi.size()), rest.parameter_count()) << "one upper bound per param";
  const std::vector<double> v = rest.to_vector();
  for (size_t i = 0; i < v.size(); ++i) {
    EXPECT_LE(lo[i], v[i]) << "rest pose below bound at " << i;
    EXPECT_GE(hi[i], v[i]) << "rest pose above bound at " << i;
  }
  EXPECT_TRUE(check_pose_in_bounds(s, rest).ok()) << "the rest pose is in bounds";
}

TEST(SkeletonTest, PoseVectorRoundTrip) {
  const Skeleton s = testing::make_test_skeleton();
  std::mt19937 rng(7);
  const Pose p = testing::random_pose(s, rng);
  const Pose q = Pose::from_vector(s, p.to_vector());
  EXPECT_EQ(q.root_translation, p.root_translation) << "translation survives the flat vector";
  EXPECT_EQ(q.dofs, p.dofs) << "angles survive the flat vector";
  EXPECT_EQ(q.lengths_m, p.lengths_m) << "lengths survive the flat vector";
}

TEST(SkeletonTest, OutOfBoundsMessagesNameTheParameter) {
  const Skeleton s = testing::make_test_skeleton();
  Pose p = Pose::rest(s);
  p.dofs[s.dof_offset(kLElbow)] = 3.5;
  Status st = check_pose_in_bounds(s, p);
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << message(st);
  EXPECT_NE(message(st).find("l_elbow.flexion = 3.5 rad is above its bound"), std::string::npos)
      << message(st);

  p = Pose::rest(s);
  p.lengths_m[kThigh] = 0.01;
  st = check_pose_in_bounds(s, p);
  EXPECT_NE(message(st).find("thigh length = 0.01 m is below its bound"), std::string::npos)
      << message(st);

  p = Pose::rest(s);
  p.root_translation.y = std::nan("");
  st = check_pose_in_bounds(s, p);
  EXPECT_NE(message(st).find("root translation y is not finite"), std::string::npos) << message(st);

  p = Pose::rest(s);
  p.dofs.pop_back();
  st = check_pose_in_bounds(s, p);
  EXPECT_NE(message(st).find("34 joint angles"), std::string::npos) << message(st);
}

TEST(SkeletonTest, ValidateRejectsBrokenSkeletons) {
  const Skeleton good = testing::make_test_skeleton();
  {
    Skeleton s = good;
    s.joints[kLElbow].dofs.push_back(s.joints[kLElbow].dofs[0]);
    const Status st = validate_skeleton(s);
    EXPECT_NE(message(st).find("l_elbow has 2 degrees of freedom"), std::string::npos)
        << message(st);
  }
  {
    Skeleton s = good;
    s.joints[kLKnee].parent = kRHip;
    EXPECT_NE(message(validate_skeleton(s)).find("l_knee has parent"), std::string::npos)
        << message(validate_skeleton(s));
  }
  {
    Skeleton s = good;
    s.joints[kLKnee].dofs[0].axis = {2, 0, 0};
    EXPECT_NE(message(validate_skeleton(s)).find("not a unit vector"), std::string::npos)
        << message(validate_skeleton(s));
  }
  {
    Skeleton s = good;
    s.joints[kLKnee].dofs[0].lower_rad = 0.2;
    EXPECT_NE(message(validate_skeleton(s)).find("contain the rest pose 0"), std::string::npos)
        << message(validate_skeleton(s));
  }
  {
    Skeleton s = good;
    s.length_groups[kFoot].rest_length_m = 10;
    EXPECT_NE(message(validate_skeleton(s)).find("length group foot"), std::string::npos)
        << message(validate_skeleton(s));
  }
  {
    Skeleton s = good;
    s.joints[kLHip].length_group = kShank;
    EXPECT_NE(message(validate_skeleton(s)).find("l_hip drives a segment of length group shank"),
              std::string::npos)
        << message(validate_skeleton(s));
  }
  {
    Skeleton s = good;
    s.joints[kVl1].dofs[2].axis = s.joints[kVl1].dofs[0].axis;
    EXPECT_NE(message(validate_skeleton(s)).find("linearly dependent"), std::string::npos)
        << message(validate_skeleton(s));
  }
  {
    Skeleton s = good;
    s.sites[0].joint = 99;
    EXPECT_NE(message(validate_skeleton(s)).find("site head_top"), std::string::npos)
        << message(validate_skeleton(s));
  }
}

}  // namespace
}  // namespace scanrig
