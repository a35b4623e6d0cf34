#pragma once
// The one error model of scanrig: absl::Status / absl::StatusOr (the codes match grpc::Status).
//
// Expected failures -- bad input, a file that does not parse, a bound that is violated -- are
// values with a code and a message that says what was wrong with the input. Programmer errors
// are assertions. "Did not converge" is neither: it is a field of a stage's report.
//
// Note: Debian builds abseil without std::string_view aliasing, so absl::string_view (what
// Status::message() returns) is its own type: convert with std::string(s.message()).
//
// Codes used across the project:
//   InvalidArgument   the input (bytes, landmarks, settings) is wrong; retrying will not help
//   NotFound          a named thing (file, template, landmark, job) does not exist
//   ResourceExhausted a cap was hit (size, count, memory)
//   FailedPrecondition the input is well-formed but the stage cannot use it (e.g. no skin)
//   Cancelled         a stop token fired
//   Internal          a dependency failed in a way that is our bug or theirs, not the user's
#include <string_view>
#include <utility>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace scanrig {

using absl::Status;
using absl::StatusOr;

/// Prefixes a failed status' message with `context` ("reading scan.ply: ...") and keeps its code.
Status annotate(const Status& status, std::string_view context);

}  // namespace scanrig

#define SCANRIG_STATUS_CONCAT_INNER_(a, b) a##b
#define SCANRIG_STATUS_CONCAT_(a, b) SCANRIG_STATUS_CONCAT_INNER_(a, b)

/// Returns from the enclosing function if `expr` (a Status) is not OK.
#define SCANRIG_RETURN_IF_ERROR(expr)                  \
  do {                                                 \
    ::absl::Status scanrig_status_ = (expr);           \
    if (!scanrig_status_.ok()) return scanrig_status_; \
  } while (false)

/// `SCANRIG_ASSIGN_OR_RETURN(auto mesh, read_mesh(path));`
#define SCANRIG_ASSIGN_OR_RETURN(lhs, expr) \
  SCANRIG_ASSIGN_OR_RETURN_IMPL_(SCANRIG_STATUS_CONCAT_(scanrig_statusor_, __LINE__), lhs, expr)
#define SCANRIG_ASSIGN_OR_RETURN_IMPL_(tmp, lhs, expr) \
  auto tmp = (expr);                                   \
  if (!tmp.ok()) return tmp.status();                  \
  lhs = std::move(tmp).value()
