#pragma once

// What every harness of fuzz/ does with a reader's outcome: an InputError is the defined answer
// to bad bytes; a broken promise about what the reader returned aborts, so that libFuzzer keeps
// the input and the regression test fails loudly (never an exception, which a caller might take
// for an InputError).

#include <cstdio>
#include <cstdlib>

#include "keepout/common/error.h"

namespace keepout::fuzz {

[[noreturn]] inline void Broken(const char* what) {
  std::fprintf(stderr, "fuzz harness: %s\n", what);
  std::abort();
}

inline void Expect(bool ok, const char* what) {
  if (!ok) Broken(what);
}

/// Runs `read`: 1 if it accepted the input, 0 if it refused it with an InputError. Any other
/// exception escapes to libFuzzer, which reports it as the defect it is.
template <typename F>
int Tolerate(F&& read) {
  try {
    read();
    return 1;
  } catch (const InputError&) {
    return 0;
  }
}

}  // namespace keepout::fuzz
