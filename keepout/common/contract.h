#pragma once

// Checks with the values in them (after Drake's drake_assert.h and drake_throw.h).
//
// Settings a person writes (a config file, a command-line option, a struct a caller fills in)
// are checked with the Require functions: a failure is an InputError that names the setting as
// the person wrote it, the rule, and the value, e.g.
//   "haptics.kp must be finite and >= 0, got -1"
// Values are shown as the shortest text that reads back as the same number.
//
// Conditions between values use KEEPOUT_THROW_UNLESS(condition, values...): always on, an
// InputError naming the failed expression and each value by its own expression:
//   KEEPOUT_THROW_UNLESS(close < open, close, open)
//   -> "failed: close < open (close = 0.5, open = 0.45)"
// (wrap it with the setting's context where a person needs one).
//
// Internal invariants, which only a bug can break, use KEEPOUT_DASSERT(condition): checked in
// Debug, sanitizer and fuzz builds, where a failure aborts with the expression, the file and the
// line; not evaluated in release builds. Never use it on input.

#include <cstdint>
#include <sstream>
#include <string>
#include <string_view>

#include "keepout/common/error.h"

namespace keepout {

/// The shortest text that reads back as the same double ("0.1", "-1", "1e+300", "nan", "inf").
std::string ShowValue(double value);
inline std::string ShowValue(float value) { return ShowValue(static_cast<double>(value)); }
inline std::string ShowValue(int value) { return std::to_string(value); }
inline std::string ShowValue(long value) { return std::to_string(value); }
inline std::string ShowValue(long long value) { return std::to_string(value); }
inline std::string ShowValue(unsigned value) { return std::to_string(value); }
inline std::string ShowValue(unsigned long value) { return std::to_string(value); }
inline std::string ShowValue(unsigned long long value) { return std::to_string(value); }
inline std::string ShowValue(bool value) { return value ? "true" : "false"; }
std::string ShowValue(std::string_view value);  ///< quoted: 'text'
inline std::string ShowValue(const char* value) { return ShowValue(std::string_view(value)); }
inline std::string ShowValue(const std::string& value) { return ShowValue(std::string_view(value)); }

/// @throws InputError "NAME must be finite, got VALUE".
void RequireFinite(std::string_view name, double value);
/// @throws InputError "NAME must be finite and >= LO, got VALUE".
void RequireAtLeast(std::string_view name, double value, double lo);
/// @throws InputError "NAME must be finite and > LO, got VALUE".
void RequireAbove(std::string_view name, double value, double lo);
/// @throws InputError "NAME must be in [LO, HI], got VALUE" (NaN and infinities fail).
void RequireWithin(std::string_view name, double value, double lo, double hi);
/// @throws InputError "NAME must be a whole number in [LO, HI], got VALUE".
void RequireWithin(std::string_view name, long long value, long long lo, long long hi);
inline void RequireWithin(std::string_view name, int value, int lo, int hi) {
  RequireWithin(name, static_cast<long long>(value), static_cast<long long>(lo),
                static_cast<long long>(hi));
}
/// @throws InputError "NAME must be RULE, got VALUE" unless `ok`: for rules the ones above do
///         not cover.
template <typename T>
void Require(bool ok, std::string_view name, std::string_view rule, const T& value) {
  if (!ok)
    throw InputError(std::string(name) + " must be " + std::string(rule) + ", got " +
                     ShowValue(value));
}

namespace internal {

// "a, f(b, c), d" -> its top-level items, one at a time (the names of KEEPOUT_THROW_UNLESS's
// values, from the preprocessor's single string).
class NameList {
 public:
  explicit NameList(std::string_view names) : rest_(names) {}
  std::string_view Next();

 private:
  std::string_view rest_;
};

template <typename... Values>
[[noreturn]] void ThrowFailedCheck(const char* condition, const char* names,
                                   const Values&... values) {
  std::ostringstream what;
  what << "failed: " << condition;
  if constexpr (sizeof...(Values) > 0) {
    NameList list(names);
    const char* separator = " (";
    ((what << separator << list.Next() << " = " << ShowValue(values), separator = ", "), ...);
    what << ")";
  }
  throw InputError(what.str());
}

[[noreturn]] void AbortOnFailedAssertion(const char* condition, const char* file, int line);

}  // namespace internal
}  // namespace keepout

#if __cplusplus >= 202002L  // __VA_OPT__; ros/ builds as C++17 and includes only the rest
/// Always on: throws InputError naming the failed condition and each listed value.
#define KEEPOUT_THROW_UNLESS(condition, ...)                                               \
  do {                                                                                     \
    if (!(condition))                                                                      \
      ::keepout::internal::ThrowFailedCheck(#condition, #__VA_ARGS__ __VA_OPT__(, )        \
                                                __VA_ARGS__);                              \
  } while (false)
#endif

/// An internal invariant: aborts with the expression, file and line in Debug, sanitizer and fuzz
/// builds (KEEPOUT_DASSERT_ON); not evaluated in release builds. Never for input.
#if defined(NDEBUG) && !defined(KEEPOUT_DASSERT_ON)
#define KEEPOUT_DASSERT(condition)    \
  do {                                \
    static_cast<void>(sizeof(!(condition))); \
  } while (false)
#else
#define KEEPOUT_DASSERT(condition)                                                    \
  do {                                                                                \
    if (!(condition))                                                                 \
      ::keepout::internal::AbortOnFailedAssertion(#condition, __FILE__, __LINE__);   \
  } while (false)
#endif
