#include "core/status.h"

#include <gtest/gtest.h>

#include "core/log.h"

namespace scanrig {
namespace {

StatusOr<int> parse_positive(int v) {
  if (v <= 0) return absl::InvalidArgumentError("value must be positive");
  return v;
}

Status doubled(int v, int* out) {
  SCANRIG_ASSIGN_OR_RETURN(const int parsed, parse_positive(v));
  *out = 2 * parsed;
  return absl::OkStatus();
}

TEST(Status, AssignOrReturnPropagatesTheError) {
  int out = 0;
  EXPECT_TRUE(doubled(3, &out).ok());
  EXPECT_EQ(out, 6);
  const Status s = doubled(-1, &out);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
}

TEST(Status, AnnotateKeepsTheCodeAndPrefixesTheMessage) {
  const Status s = annotate(absl::NotFoundError("no such file"), "reading scan.ply");
  EXPECT_EQ(s.code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(s.message(), "reading scan.ply: no such file");
  EXPECT_TRUE(annotate(absl::OkStatus(), "x").ok()) << "annotating OK must stay OK";
}

TEST(Log, LevelsParseAndUnknownLevelsAreRejected) {
  EXPECT_TRUE(set_log_level("debug").ok());
  EXPECT_TRUE(set_log_level("off").ok());
  EXPECT_EQ(set_log_level("loud").code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(set_log_level("info").ok());
}

}  // namespace
}  // namespace scanrig
