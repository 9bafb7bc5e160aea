#include "keepout/common/contract.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace keepout {

std::string ShowValue(double value) {
  char text[32];  // the longest shortest form, -2.2250738585072014e-308, is 24 characters
  const auto [end, error] = std::to_chars(text, text + sizeof text, value);  // nan, inf, -inf too
  return error == std::errc() ? std::string(text, end) : std::to_string(value);
}

std::string ShowValue(std::string_view value) {
  std::string quoted;
  quoted.reserve(value.size() + 2);
  quoted.push_back('\'');
  quoted.append(value);
  quoted.push_back('\'');
  return quoted;
}

void RequireFinite(std::string_view name, double value) {
  Require(std::isfinite(value), name, "finite", value);
}

void RequireAtLeast(std::string_view name, double value, double lo) {
  Require(std::isfinite(value) && value >= lo, name, "finite and >= " + ShowValue(lo), value);
}

void RequireAbove(std::string_view name, double value, double lo) {
  Require(std::isfinite(value) && value > lo, name, "finite and > " + ShowValue(lo), value);
}

void RequireWithin(std::string_view name, double value, double lo, double hi) {
  Require(value >= lo && value <= hi, name, "in [" + ShowValue(lo) + ", " + ShowValue(hi) + "]",
          value);
}

void RequireWithin(std::string_view name, long long value, long long lo, long long hi) {
  Require(value >= lo && value <= hi, name,
          "a whole number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]", value);
}

namespace internal {

std::string_view NameList::Next() {
  int depth = 0;
  std::size_t i = 0;
  for (; i < rest_.size(); ++i) {
    const char c = rest_[i];
    if (c == '(' || c == '[' || c == '{') ++depth;
    if (c == ')' || c == ']' || c == '}') --depth;
    if (c == ',' && depth == 0) break;
  }
  std::string_view item = rest_.substr(0, i);
  rest_ = i < rest_.size() ? rest_.substr(i + 1) : std::string_view();
  while (!item.empty() && item.front() == ' ') item.remove_prefix(1);
  while (!item.empty() && item.back() == ' ') item.remove_suffix(1);
  return item;
}

void AbortOnFailedAssertion(const char* condition, const char* file, int line) {
  std::fprintf(stderr, "keepout: internal invariant failed: %s at %s:%d\n", condition, file, line);
  std::abort();
}

}  // namespace internal
}  // namespace keepout
