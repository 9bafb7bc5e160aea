#pragma once

#include <filesystem>
#include <functional>
#include <ostream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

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

/// Several files, all or none: every one is written to its temporary file first, and only when
/// all of them were written are they renamed into place. If any cannot be written, none of the
/// paths is touched and every temporary file is removed. (A rename failing after others
/// succeeded, which needs the directory to change under us, leaves those renamed.)
/// @throws InputError naming the path that failed.
void WriteFilesAtomically(
    const std::vector<std::pair<std::filesystem::path, std::string>>& files);

}  // namespace keepout
