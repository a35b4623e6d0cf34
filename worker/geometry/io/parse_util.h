#pragma once
// Internal helpers of the io readers (not part of the module's interface).
#include <charconv>
#include <cstdint>
#include <string_view>
#include <system_error>

#include "absl/strings/string_view.h"

namespace scanrig::io_internal {

inline bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v';
}

/// Whitespace-separated tokens of a byte range, with the current line number for messages.
class Tokenizer {
 public:
  Tokenizer(const char* begin, const char* end, int64_t first_line = 1)
      : p_(begin), end_(end), line_(first_line) {}

  /// Next token, or empty at the end.
  std::string_view next() {
    while (p_ < end_ && is_space(*p_)) {
      if (*p_ == '\n') ++line_;
      ++p_;
    }
    const char* s = p_;
    while (p_ < end_ && !is_space(*p_)) ++p_;
    return {s, static_cast<size_t>(p_ - s)};
  }
  int64_t line() const { return line_; }
  bool at_end() const { return p_ >= end_; }

 private:
  const char* p_;
  const char* end_;
  int64_t line_;
};

/// Debian's absl::string_view is its own type: StrCat needs this for std::string_view.
inline absl::string_view av(std::string_view s) { return {s.data(), s.size()}; }

inline bool parse_int(std::string_view t, int64_t* out) {
  if (!t.empty() && t.front() == '+') t.remove_prefix(1);
  const auto r = std::from_chars(t.data(), t.data() + t.size(), *out);
  return r.ec == std::errc() && r.ptr == t.data() + t.size() && !t.empty();
}

inline bool parse_double(std::string_view t, double* out) {
  if (!t.empty() && t.front() == '+') t.remove_prefix(1);
  const auto r = std::from_chars(t.data(), t.data() + t.size(), *out);
  return r.ec == std::errc() && r.ptr == t.data() + t.size() && !t.empty();
}

inline bool parse_float(std::string_view t, float* out) {
  if (!t.empty() && t.front() == '+') t.remove_prefix(1);
  const auto r = std::from_chars(t.data(), t.data() + t.size(), *out);
  return r.ec == std::errc() && r.ptr == t.data() + t.size() && !t.empty();
}

}  // namespace scanrig::io_internal
