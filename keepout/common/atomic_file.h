#pragma once

#include <filesystem>
#include <functional>
#include <ostream>
#include <string_view>

namespace keepout {

/// Writes `path` through `write`, so that a failure leaves nothing half-written: the bytes go to a
/// temporary file beside `path`, which is renamed over `path` only after `write` returned and the
/// stream flushed without error. If `write` throws, the temporary file is removed and the exception
/// propagates; an existing `path` is left untouched.
/// @throws InputError if the file cannot be created or written (names the path).
void WriteFileAtomically(const std::filesystem::path& path,
                         const std::function<void(std::ostream&)>& write);

/// The same for bytes already in memory.
void WriteFileAtomically(const std::filesystem::path& path, std::string_view bytes);

}  // namespace keepout
