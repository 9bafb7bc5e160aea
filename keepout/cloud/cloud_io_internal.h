#pragma once

// Helpers shared by the PLY and PCD readers and writers. Not part of the public API.

#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "keepout/common/error.h"

namespace keepout::cloud_io {

/// a x b, or false if it does not fit in a size_t (header counts are untrusted).
inline bool MultiplyCounts(std::size_t a, std::size_t b, std::size_t* out) {
  return !__builtin_mul_overflow(a, b, out);
}
/// a + b, or false if it does not fit in a size_t.
inline bool AddCounts(std::size_t a, std::size_t b, std::size_t* out) {
  return !__builtin_add_overflow(a, b, out);
}

/// Scalar types a file may store.
enum class Scalar { kI8, kU8, kI16, kU16, kI32, kU32, kI64, kU64, kF32, kF64 };

inline std::size_t ScalarSize(Scalar s) {
  switch (s) {
    case Scalar::kI8:
    case Scalar::kU8:
      return 1;
    case Scalar::kI16:
    case Scalar::kU16:
      return 2;
    case Scalar::kI32:
    case Scalar::kU32:
    case Scalar::kF32:
      return 4;
    case Scalar::kI64:
    case Scalar::kU64:
    case Scalar::kF64:
      return 8;
  }
  return 0;
}

inline bool IsFloat(Scalar s) { return s == Scalar::kF32 || s == Scalar::kF64; }

/// Reads one scalar at `p` as a double, swapping bytes if the file's order is not ours.
inline double LoadScalar(const char* p, Scalar s, bool swap) {
  unsigned char b[8];
  const std::size_t n = ScalarSize(s);
  std::memcpy(b, p, n);
  if (swap) {
    for (std::size_t i = 0; i < n / 2; ++i) std::swap(b[i], b[n - 1 - i]);
  }
  switch (s) {
    case Scalar::kI8: {
      std::int8_t v;
      std::memcpy(&v, b, 1);
      return v;
    }
    case Scalar::kU8: {
      std::uint8_t v;
      std::memcpy(&v, b, 1);
      return v;
    }
    case Scalar::kI16: {
      std::int16_t v;
      std::memcpy(&v, b, 2);
      return v;
    }
    case Scalar::kU16: {
      std::uint16_t v;
      std::memcpy(&v, b, 2);
      return v;
    }
    case Scalar::kI32: {
      std::int32_t v;
      std::memcpy(&v, b, 4);
      return v;
    }
    case Scalar::kU32: {
      std::uint32_t v;
      std::memcpy(&v, b, 4);
      return v;
    }
    case Scalar::kI64: {
      std::int64_t v;
      std::memcpy(&v, b, 8);
      return static_cast<double>(v);
    }
    case Scalar::kU64: {
      std::uint64_t v;
      std::memcpy(&v, b, 8);
      return static_cast<double>(v);
    }
    case Scalar::kF32: {
      float v;
      std::memcpy(&v, b, 4);
      return v;
    }
    case Scalar::kF64: {
      double v;
      std::memcpy(&v, b, 8);
      return v;
    }
  }
  return 0;
}

/// Splits on spaces and tabs (and drops a trailing '\r').
inline std::vector<std::string_view> Words(std::string_view line) {
  std::vector<std::string_view> words;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    std::size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t' && line[j] != '\r') ++j;
    if (j > i) words.push_back(line.substr(i, j - i));
    i = j;
  }
  return words;
}

/// Parses a number of an ascii body ("nan" and "inf" included); false if the word is not one.
inline bool ParseNumber(std::string_view word, double* value) {
  const char* first = word.data();
  const char* last = word.data() + word.size();
  if (first != last && *first == '+') ++first;
  const auto [ptr, error] = std::from_chars(first, last, *value);
  return error == std::errc() && ptr == last;
}

inline bool ParseCount(std::string_view word, std::size_t* value) {
  const auto [ptr, error] = std::from_chars(word.data(), word.data() + word.size(), *value);
  return error == std::errc() && ptr == word.data() + word.size();
}

/// Tokens of an ascii body, one after another, across lines.
class AsciiTokens {
 public:
  AsciiTokens(const std::string& bytes, std::size_t offset) : bytes_(bytes), pos_(offset) {}
  /// The next token, or an empty view at the end.
  std::string_view Next() {
    while (pos_ < bytes_.size() && IsSpace(bytes_[pos_])) ++pos_;
    const std::size_t start = pos_;
    while (pos_ < bytes_.size() && !IsSpace(bytes_[pos_])) ++pos_;
    return std::string_view(bytes_).substr(start, pos_ - start);
  }
  std::size_t remaining() const { return bytes_.size() - pos_; }

 private:
  static bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }
  const std::string& bytes_;
  std::size_t pos_;
};

inline std::uint8_t ColourByte(double value, Scalar type) {
  // Float colours are in [0, 1] (MeshLab, Open3D); integer colours in [0, 255].
  const double scaled = IsFloat(type) ? value * 255.0 : value;
  if (!(scaled > 0)) return 0;
  if (scaled >= 255) return 255;
  return static_cast<std::uint8_t>(std::lround(scaled));
}

/// A float as ascii PLY and PCD text: 9 significant digits (exact for float), "nan", "inf".
inline std::string FloatText(float value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.9g", static_cast<double>(value));
  return buffer;
}

std::string ReadWholeFile(const std::string& path);

}  // namespace keepout::cloud_io
